"""The 3D gear of the replay (``world/...``), one row per branch point on the replay's timelines.

Frame: X strut axis, Y retraction direction, Z down (``ViewCoordinates.RIGHT_HAND_Z_DOWN``), metres.

* The strut (link 1) is a rigid body: ``<gear>/strut`` carries a ``Transform3D`` per point, the
  rotation by Theta1 about X, and its children are drawn in the strut's own frame (the link O to
  L1 along its local Y axis, the wheel at its end, the same at every point): the recorded Theta1
  moves them.
* The closed-loop links are logged per point at the recorded joint positions: stay 1 at
  ``<gear>/{sidestay,lockstay,joints}`` (sidestay orange, lockstay green, traces red), stay N at
  ``<gear>/stayN/...`` in its own colours (colours.STAY_COLOURS); the sidestay plane's normal.
* The actuator of every branch, P = b e_s to Q = (0, c, -a) with c = (a + b) tan psi_d, at
  ``<gear>/actuator/<branch>``, in the branch's colour and labelled with its force F_act (a
  family: only the end members are labelled); the traces of the moving joints (paper Fig. 3);
  the folds at the wheel's position, labelled with their force when there are few.

Joints and links carry their names as labels shown on hover only. Several bags replayed together:
each bag's gear is drawn, the first at ``world/gear``, bag k at ``world/<stem>/gear``, moved along
Y (``world/<stem>`` Transform3D) beside the previous one, as the camera sees them (it looks along
X), and labelled with the bag's file stem.
"""

from __future__ import annotations

import math

import numpy as np

from mlg_ros.bags.reader import FOLD_MAXIMUM, JOINTS, Branch
from mlg_ros.replay.colours import C_JOINT, C_NORMAL, C_STRUT, C_TEXT, C_TRACE, C_WHEEL, fold_colour, stay_colours

WHEEL_WIDTH = 0.3  # [m], drawn only
BAG_GAP = 1.0  # [m] between the gears of bags replayed together
MAX_FOLD_LABELS = 6
EYE_DISTANCE = 1.85  # camera distance from the scene's centre / the scene's half diagonal


def log_frame(rec):
    """World frame (Z down) and short axis arrows X (red), Y (green), Z (blue) at O."""
    import rerun as rr

    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    rec.log("world/frame", rr.Arrows3D(
        origins=np.zeros((3, 3)), vectors=np.eye(3) * 0.4, colors=[(255, 80, 80), (80, 255, 80), (80, 140, 255)],
        labels=["X", "Y", "Z"], radii=0.008, show_labels=False), static=True)  # fmt: skip


def stay_root(gear: str, k: int) -> str:
    """Entity root of stay ``k``'s links and joints: stay 1 ``<gear>``, stay N ``<gear>/stayN``."""
    return gear if k == 0 else f"{gear}/stay{k + 1}"


def gear_branch(branches: list) -> Branch | None:
    """The branch whose points draw the gear: the gear's kinematics depend on Theta1 only (a family
    varies the actuator), so the longest branch that is not a fold curve, else the longest."""
    if not branches:
        return None
    plain = [b for b in branches if not b.is_fold_curve] or branches
    return max(plain, key=lambda b: b.n)


def wheel_centres(L1: float, theta1) -> np.ndarray:
    """L1 e_s, e_s = (0, cos Theta1, sin Theta1)."""
    t = np.asarray(theta1, float)
    return L1 * np.stack([np.zeros_like(t), np.cos(t), np.sin(t)], axis=-1)


def log_stay_links(rec, gear: str, k: int, J, times):
    """Stay ``k``'s sidestay (A-C, C-B) and lockstay (D-C, D-E) and its joints, one row per point."""
    import rerun as rr

    n = len(J)
    A, B, C, D, E = (J[:, i] for i in range(1, 6))  # O (index 0) is shared by every stay
    c2, c3, c4, c5, _ = stay_colours(k)
    root, tag = stay_root(gear, k), "" if k == 0 else f"stay {k + 1} "
    for name, links, cols, radius, labels in (
        ("sidestay", ((A, C), (C, B)), (c2, c3), 0.022, ("link 2 (A-C)", "link 3 (C-B)")),
        ("lockstay", ((D, C), (D, E)), (c4, c5), 0.014, ("link 4 (D-C)", "link 5 (D-E)")),
    ):  # fmt: skip
        seg = np.stack([np.stack(ab, 1) for ab in links], axis=1)  # (n, 2, 2, 3)
        rec.send_columns(f"{root}/{name}", times,
                         rr.LineStrips3D.columns(strips=seg.reshape(-1, 2, 3)).partition([2] * n))  # fmt: skip
        rec.log(f"{root}/{name}", rr.LineStrips3D.from_fields(
            colors=list(cols), radii=radius, labels=[tag + lab for lab in labels], show_labels=False), static=True)
    names = list(JOINTS) if k == 0 else [f"stay{k + 1}.{j}" for j in JOINTS[1:]]
    pts = J if k == 0 else J[:, 1:]
    rec.send_columns(f"{root}/joints", times,
                     rr.Points3D.columns(positions=pts.reshape(-1, 3)).partition([len(names)] * n))  # fmt: skip
    rec.log(f"{root}/joints", rr.Points3D.from_fields(
        labels=names, colors=[C_JOINT if k == 0 else c2], radii=0.035, show_labels=False), static=True)


def log_gear(rec, gear: str, br: Branch, L1: float, wheel_radius: float, times):
    """The strut as a rigid body rotated by Theta1 about X, the stays' links per point, the plane normal."""
    import rerun as rr

    n = br.n
    rec.send_columns(f"{gear}/strut", times, rr.Transform3D.columns(
        rotation_axis_angle=[rr.RotationAxisAngle(axis=(1.0, 0.0, 0.0), radians=float(t)) for t in br.theta1]))
    # the strut's own geometry, constant in its frame; logged at every point (not static) so that
    # nothing is drawn where the branch has no point yet, as for the links
    rec.send_columns(f"{gear}/strut/link", times, rr.LineStrips3D.columns(
        strips=np.broadcast_to([[0.0, 0.0, 0.0], [0.0, L1, 0.0]], (n, 2, 3))))  # fmt: skip
    rec.log(f"{gear}/strut/link", rr.LineStrips3D.from_fields(colors=[C_STRUT], radii=0.03, labels=["strut (link 1)"],
                                                              show_labels=False), static=True)  # fmt: skip
    rec.send_columns(f"{gear}/strut/wheel", times, rr.Cylinders3D.columns(centers=np.tile([0.0, L1, 0.0], (n, 1))))
    rec.log(f"{gear}/strut/wheel", rr.Cylinders3D.from_fields(
        lengths=[WHEEL_WIDTH], radii=[wheel_radius], colors=[C_WHEEL], labels=["wheel"], fill_mode="solid",
        show_labels=False), static=True)  # fmt: skip
    for k, SJ in enumerate(br.stay_joints or [br.joints]):
        log_stay_links(rec, gear, k, SJ, times)
    J = br.joints
    mid = (J[:, 1] + J[:, 2] + J[:, 5]) / 3.0  # the centroid of A, B, E
    rec.send_columns(f"{gear}/sidestay_normal", times, rr.Arrows3D.columns(origins=mid, vectors=0.5 * br.normal))
    rec.log(f"{gear}/sidestay_normal", rr.Arrows3D.from_fields(
        colors=[C_NORMAL], radii=0.01, labels=["sidestay plane normal n"], show_labels=False), static=True)  # fmt: skip


def log_actuator(rec, gear: str, br: Branch, times, label: str | None):
    """Branch ``br``'s actuator P-Q per point; when ``label`` is not None its force is written at
    the airframe end Q (``<actuator>/force``: ``<label>F_act .. kN``, light grey: readable whatever
    the branch's colour), clear of the joints at O."""
    import rerun as rr

    P, Q = br.actuator_points()
    path = f"{gear}/actuator/{br.key}"
    labels = [f"{label or ''}F_act {f / 1e3:.1f} kN" for f in br.actuator_force]
    rec.send_columns(path, times, rr.LineStrips3D.columns(strips=np.stack([P, Q], axis=1), labels=labels))
    rec.log(path, rr.LineStrips3D.from_fields(colors=[br.colour], radii=0.018, show_labels=False), static=True)
    if label is not None:
        rec.send_columns(f"{path}/force", times, rr.Points3D.columns(positions=Q, labels=labels))
        rec.log(f"{path}/force", rr.Points3D.from_fields(colors=[C_TEXT], radii=0.03, show_labels=True),
                static=True)  # fmt: skip


def log_traces(rec, path: str, br: Branch, L1: float):
    """Paths of the moving joints, the wheel centre and P over the branch (paper Fig. 3, red); the
    moving joints of stays 2.. at ``<path>/stayN`` in their stay's trace colour."""
    import rerun as rr

    paths = {j: br.joints[:, JOINTS.index(j)] for j in "BCDE"}
    paths["wheel"] = wheel_centres(L1, br.theta1)
    paths["P"] = br.actuator_points()[0]
    rec.log(path, rr.LineStrips3D(list(paths.values()), colors=[C_TRACE], radii=0.006,
                                              labels=[f"trace of {k}" for k in paths], show_labels=False),
            static=True)  # fmt: skip
    for k, SJ in enumerate(br.stay_joints[1:], start=1):
        rec.log(f"{path}/stay{k + 1}", rr.LineStrips3D(
            [SJ[:, JOINTS.index(j)] for j in "BCDE"], colors=[stay_colours(k)[4]], radii=0.006,
            labels=[f"trace of stay{k + 1}.{j}" for j in "BCDE"], show_labels=False), static=True)  # fmt: skip


def log_folds(rec, path: str, branches: list, L1: float):
    """The folds of ``branches`` at the wheel's position, labelled when there are at most MAX_FOLD_LABELS."""
    import rerun as rr

    folds = [f for br in branches for f in br.folds]
    if not folds:
        return
    pos = wheel_centres(L1, [f.theta1 for f in folds])
    labels = [f"{f.kind_name} {f.actuator_force / 1e3:.1f} kN at {math.degrees(f.theta1):.1f} deg" for f in folds]
    rec.log(path, rr.Points3D(pos, colors=[fold_colour(f.kind == FOLD_MAXIMUM) for f in folds],
                                         labels=labels, radii=0.05, show_labels=len(folds) <= MAX_FOLD_LABELS),
            static=True)  # fmt: skip


def extent(br: Branch, L1: float, wheel_radius: float) -> tuple:
    """(lo, hi) corners of the box holding the gear of ``br`` over the branch [m]."""
    P, Q = br.actuator_points()
    pts = np.concatenate([np.concatenate(br.stay_joints or [br.joints]).reshape(-1, 3), P, Q,
                          wheel_centres(L1, br.theta1)])  # fmt: skip
    pad = np.array([WHEEL_WIDTH / 2, wheel_radius, wheel_radius])
    return pts.min(axis=0) - pad, pts.max(axis=0) + pad


def log_scene(rec, parts: list, time_columns) -> tuple:
    """Every bag's gear (``parts``: (stem, branches, L1, wheel radius) per bag, the first at
    ``world/gear``); ``time_columns(branch)`` gives a branch's time columns. Returns the (lo, hi)
    corners of the box holding every gear, for the camera."""
    import rerun as rr

    log_frame(rec)
    lo, hi, y_next = None, None, 0.0
    for i, (stem, branches, L1, wheel_radius) in enumerate(parts):
        gb = gear_branch(branches)
        if gb is None:
            continue
        blo, bhi = extent(gb, L1, wheel_radius)
        dy = 0.0 if i == 0 else y_next - blo[1]
        root = "world" if i == 0 else f"world/{stem}"
        if i > 0:
            rec.log(root, rr.Transform3D(translation=(0.0, dy, 0.0)), static=True)
            rec.log(f"{root}/name", rr.Points3D([(0.0, 0.0, blo[2])], labels=[stem], colors=[C_TEXT], radii=0.01,
                                                show_labels=True), static=True)  # fmt: skip
        gear = f"{root}/gear"
        log_gear(rec, gear, gb, L1, wheel_radius, time_columns(gb))
        log_traces(rec, f"{root}/traces", gb, L1)
        log_folds(rec, f"{root}/folds", branches, L1)
        members = [b for b in branches if not b.is_fold_curve]
        ends = {members[0].key, members[-1].key} if len(members) > 1 else set()
        for br in branches:
            if br.is_fold_curve:
                label = None
            elif len(members) == 1:
                label = f"{stem}: " if len(parts) > 1 else ""
            else:
                label = f"{br.label}: " if br.key in ends else None
            log_actuator(rec, gear, br, time_columns(br), label)
        blo, bhi = blo + [0, dy, 0], bhi + [0, dy, 0]
        lo = blo if lo is None else np.minimum(lo, blo)
        hi = bhi if hi is None else np.maximum(hi, bhi)
        y_next = bhi[1] + BAG_GAP
    if lo is None:
        lo, hi = np.array([-0.5, -0.5, -0.5]), np.array([0.5, 0.5, 0.5])
    return lo, hi


def eye(lo, hi):
    """Camera that frames the box (lo, hi): from -X (the retraction plane Y-Z faces the viewer,
    Y to the right), a little in front and above, Z down."""
    import rerun.blueprint as rrb

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    d = np.array([-1.0, -0.3, -0.35])
    d /= np.linalg.norm(d)
    return rrb.EyeControls3D(position=tuple(centre + EYE_DISTANCE * radius * d), look_target=tuple(centre),
                             eye_up=(0.0, 0.0, -1.0))  # fmt: skip
