"""`mlg replay`: MCAP recordings of real sweeps (mlg_ros.bags.recorder) -> .rrd, read back with rerun's
chunk reader and compared with the solver: entity paths, number of steps, joint positions, the
force series, the folds; families and fold curves; files cut short; what is imported; binding.
"""

import math
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rr = pytest.importorskip("rerun")
pytest.importorskip("rerun.chunk")
pytest.importorskip("mcap_ros2")

from conftest import cut  # noqa: E402

from mlg_ros.replay import viewer as rp  # noqa: E402
from mlg_solver.cli.main import main as mlg  # noqa: E402
from mlg_solver.gears.kinematics import P, kinematics  # noqa: E402
from mlg_solver.gears.params import GearParams  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


class Rrd:
    """An .rrd read back: the static row and the rows of the ``step`` timeline, by column."""

    def __init__(self, path):
        from rerun.chunk import RrdReader

        self.path = path
        reader = RrdReader(str(path))
        self.recordings = reader.recordings()
        self.blueprints = reader.blueprints()
        self.store = store = reader.stream().collect()
        self.static = store.reader(None).to_arrow_table()
        try:
            self.steps = store.reader("step").to_arrow_table()
        except ValueError:  # no point at all: the timeline does not exist
            self.steps = self.static.slice(0, 0)
        self.entities = {name.split(":")[0] for name in self.static.column_names + self.steps.column_names if
                         name.startswith("/")}  # fmt: skip

    def log(self, component):
        """The text log's entries (logged at the first point of the timelines)."""
        return [v[0] for v in self.store.reader("step").to_arrow_table().column(f"/log:TextLog:{component}").to_pylist()
                if v]  # fmt: skip

    def s(self, entity, component):
        """A static component (its one value)."""
        return self.static.column(f"{entity}:{component}").to_pylist()[0]

    def t(self, entity, component):
        """A component per step row (None where the entity has no row)."""
        return self.steps.column(f"{entity}:{component}").to_pylist()

    def views(self):
        """(display name, origin) of every view of the blueprint saved with the recording."""
        from rerun.chunk import RrdReader

        out = []
        reader = RrdReader(str(self.path))
        for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
            rb = chunk.to_record_batch()
            names = rb.schema.names
            if "ViewBlueprint:display_name" in names and "ViewBlueprint:space_origin" in names:
                out.append((rb.column("ViewBlueprint:display_name").to_pylist()[0][0],
                            rb.column("ViewBlueprint:space_origin").to_pylist()[0][0]))  # fmt: skip
        return out

    def timeline(self, name):
        return self.store.reader(name).to_arrow_table().column(name).to_pylist()

    def axes(self, plot):
        cols = ("x_min", "x_max", "y_min", "y_max", "x_label", "y_label")
        return rp.PlotAxes.from_values({c: self.s(f"/plots/{plot}/axes", c)[0] for c in cols})


@pytest.fixture(scope="module")
def branch_rrd(bags, tmp_path_factory):
    out = tmp_path_factory.mktemp("rrd") / "branch.rrd"
    assert mlg(["replay", str(bags["branch"]), "--save", str(out)]) == 0
    return Rrd(out)


def _key(rrd, prefix="/series/L_act/"):
    (key,) = {e[len(prefix):].split("/")[0] for e in rrd.entities if e.startswith(prefix)}
    return key


def _rotate_x(angle, v):
    """R_x(angle) v: the rotation about X by ``angle`` [rad] (right-handed), of one vector v."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]])


def test_branch_entities_and_steps(branch_rrd, branch):
    r = branch_rrd
    assert len(r.recordings) == 1 and len(r.blueprints) == 1  # the layout travels with the data
    key = _key(r)
    expected = {
        "/world", "/world/frame", "/world/traces", "/world/folds",
        *(f"/world/gear/{e}" for e in ("strut", "strut/link", "strut/wheel", "sidestay", "lockstay", "joints",
                                       "sidestay_normal", f"actuator/{key}", f"actuator/{key}/force")),
        *(f"/plots/force_length/{e}" for e in ("axes", "grid", "ticks/x", "ticks/y", "title", f"cursor/{key}",
                                               f"curves/{key}", "folds", f"rectangle/{key}", f"efficiency/{key}")),
        *(f"/series/{n}/{key}" for n in ("F_act", "L_act", "F_unlock")),
        "/series/F_act/folds/maxima", "/series/F_act/folds/minima", "/notes", "/log",
    }  # fmt: skip
    assert expected <= r.entities, sorted(expected - r.entities)
    assert not any(e.startswith(("/plots/family", "/plots/force_theta", "/plots/length_theta")) for e in r.entities)
    n = len(branch.theta1)
    rows = [i for i, v in enumerate(r.t("/world/gear/joints", "Points3D:positions")) if v is not None]
    assert len(rows) == n == len(r.steps)  # one row per branch point
    assert r.steps.column("step").to_pylist() == list(range(n))  # step = BranchPoint.index for one branch
    # the Theta1 timeline, in millidegrees, and the wall clock of the recording
    th = r.timeline("theta1_mdeg")
    assert set(np.round(np.degrees(branch.theta1) * 1e3).astype(int).tolist()) <= set(th)
    assert len(r.timeline("computed_at")) == n
    # Z down: ViewCoordinates RIGHT_HAND_Z_DOWN (X right, Y back, Z down) on the world
    assert r.s("/world", "ViewCoordinates:xyz") == [[3, 6, 2]]


def test_joints_and_gear_equal_the_solver(branch_rrd, branch):
    r = branch_rrd
    p = GearParams()
    k = kinematics(branch.theta1, P.of(p))
    J = np.array(r.t("/world/gear/joints", "Points3D:positions"), float)  # (n, 6, 3), float32 in the file
    want = np.stack([k.joints[j] for j in "OABCDE"], axis=1)
    assert J.shape == want.shape
    assert np.max(np.abs(J - want)) < 2e-6  # metres; rerun stores positions as float32
    assert r.s("/world/gear/joints", "Points3D:labels") == list("OABCDE")
    assert r.s("/world/gear/joints", "Points3D:show_labels") == [False]  # names on hover only
    # the strut: a rigid body rotated by Theta1 about X; its link runs O to L1 along its own Y axis,
    # so the wheel centre R_x(Theta1) (0, L1, 0) is L1 e_s with e_s = (0, cos Theta1, sin Theta1)
    rot = [v[0] for v in r.t("/world/gear/strut", "Transform3D:rotation_axis_angle")]
    assert all(v["axis"] == [1.0, 0.0, 0.0] for v in rot)
    angle = np.array([v["angle"] for v in rot], float)
    np.testing.assert_allclose(angle, branch.theta1, atol=1e-6)  # float32
    link = np.array(r.t("/world/gear/strut/link", "LineStrips3D:strips"), float)[:, 0]  # (n, 2, 3), strut frame
    assert np.all(link[:, 0] == 0.0)
    tip = np.array([_rotate_x(a, v) for a, v in zip(angle, link[:, 1])])
    es = np.stack([0 * branch.theta1, np.cos(branch.theta1), np.sin(branch.theta1)], axis=-1)
    assert np.max(np.abs(tip - p.L1 * es)) < 5e-6
    wheel = np.array(r.t("/world/gear/strut/wheel", "Cylinders3D:centers"), float)[:, 0]
    assert np.max(np.abs(np.array([_rotate_x(a, v) for a, v in zip(angle, wheel)]) - p.L1 * es)) < 5e-6
    # actuator P = b e_s to Q = (0, c, -a): its length is the recorded (solver's) actuator length
    key = _key(r)
    act = np.array(r.t(f"/world/gear/actuator/{key}", "LineStrips3D:strips"), float)[:, 0]
    a, b, psi = p.actuator.a, p.actuator.b, p.actuator.psi_d
    assert np.max(np.abs(act[:, 0] - b * es)) < 2e-6
    assert np.max(np.abs(act[:, 1] - [0.0, (a + b) * math.tan(psi), -a])) < 2e-6
    assert np.max(np.abs(np.linalg.norm(act[:, 1] - act[:, 0], axis=1) - branch.actuator_length)) < 5e-6
    # its force, written at Q
    labels = [v[0] for v in r.t(f"/world/gear/actuator/{key}/force", "Points3D:labels")]
    assert labels == [f"F_act {f / 1e3:.1f} kN" for f in branch.actuator_force]
    assert r.s(f"/world/gear/actuator/{key}/force", "Points3D:show_labels") == [True]
    # sidestay links A-C, C-B and lockstay D-C, D-E
    side = np.array(r.t("/world/gear/sidestay", "LineStrips3D:strips"), float)
    assert np.max(np.abs(side[:, 0, 1] - k.joints["C"])) < 2e-6 and np.max(np.abs(side[:, 1, 1] - k.joints["B"])) < 2e-6
    lock = np.array(r.t("/world/gear/lockstay", "LineStrips3D:strips"), float)
    assert np.max(np.abs(lock[:, 0, 0] - k.joints["D"])) < 2e-6 and np.max(np.abs(lock[:, 1, 1] - k.joints["E"])) < 2e-6
    # the plane normal
    n = np.array(r.t("/world/gear/sidestay_normal", "Arrows3D:vectors"), float)[:, 0]
    assert np.max(np.abs(n / 0.5 - k.frame.n)) < 2e-6
    # joint traces: B, C, D, E, wheel, P over the branch
    traces = r.s("/world/traces", "LineStrips3D:strips")
    assert len(traces) == 6 and np.max(np.abs(np.array(traces[1]) - k.joints["C"])) < 2e-6


def test_3d_labels_only_where_they_inform(branch_rrd):
    """In 3D only the actuator's force and the folds (two here) are labelled; joints, links,
    traces, the strut, the wheel and the frame carry names shown on hover only."""
    r = branch_rrd
    shown = {c.split(":")[0] for c in r.static.column_names if c.startswith("/world") and c.endswith(":show_labels")
             and r.static.column(c).to_pylist()[0] == [True]}  # fmt: skip
    assert shown == {f"/world/gear/actuator/{_key(r)}/force", "/world/folds"}
    flagged = {c.split(":")[0] for c in r.static.column_names if c.startswith("/world") and c.endswith(":show_labels")}
    assert {"/world/gear/joints", "/world/gear/sidestay", "/world/gear/lockstay", "/world/traces", "/world/frame",
            "/world/gear/strut/link", "/world/gear/strut/wheel"} <= flagged - shown  # named, labels off  # fmt: skip


def test_force_series_and_curves_equal_the_branch(branch_rrd, branch):
    r = branch_rrd
    key = _key(r)
    for name, want in (("F_act", branch.actuator_force / 1e3), ("L_act", branch.actuator_length)):
        got = np.array([v[0] for v in r.t(f"/series/{name}/{key}", "Scalars:scalars")])
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)  # float64: exact
    # the native series are on the Theta1 timeline: each value at its point's Theta1
    tab = r.store.reader("theta1_mdeg").to_arrow_table()
    rows = [(t, v[0]) for t, v in zip(tab.column("theta1_mdeg").to_pylist(),
                                      tab.column(f"/series/F_act/{key}:Scalars:scalars").to_pylist()) if v]  # fmt: skip
    want = dict(zip(np.round(np.degrees(branch.theta1) * 1e3).astype(int).tolist(), branch.actuator_force / 1e3))
    assert len(rows) == len(branch.theta1) and all(abs(want[t] - v) < 1e-12 for t, v in rows)
    # the retraction diagram's line strip, mapped back through the plot's logged axes
    ax = r.axes("force_length")
    assert (ax.x_label, ax.y_label) == ("L_act [m]", "F_act [kN]")
    (strip,) = r.s(f"/plots/force_length/curves/{key}", "LineStrips2D:strips")
    xy = ax.from_view(np.array(strip, float))
    np.testing.assert_allclose(xy[:, 0], branch.actuator_length, atol=1e-6)
    np.testing.assert_allclose(xy[:, 1], branch.actuator_force / 1e3, atol=1e-3)
    # the cursor follows the branch point by point
    cur = ax.from_view(np.array([v[0] for v in r.t(f"/plots/force_length/cursor/{key}", "Points2D:positions")], float))
    np.testing.assert_allclose(cur[:, 1], branch.actuator_force / 1e3, atol=1e-3)
    # the axes hold every curve: ticks cover the data, the box is the plot's
    (L0, L1), (F0, F1) = ax.x_range, ax.y_range
    assert L0 <= branch.actuator_length.min() and branch.actuator_length.max() <= L1
    assert F0 <= 0 and branch.actuator_force.max() / 1e3 <= F1


def test_folds_where_the_branch_says(branch_rrd, branch):
    r = branch_rrd
    assert len(branch.folds) == 2
    ax = r.axes("force_length")
    pts = ax.from_view(np.array(r.s("/plots/force_length/folds", "Points2D:positions"), float))
    want = np.array([(f.actuator_length, f.actuator_force / 1e3) for f in branch.folds])
    np.testing.assert_allclose(pts, want, atol=1e-3)
    labels = r.s("/plots/force_length/folds", "Points2D:labels")
    assert [lab.split()[0] for lab in labels] == [f.kind for f in branch.folds]
    assert r.s("/plots/force_length/folds", "Points2D:show_labels") == [True]  # two folds: labelled
    # on the F_act series: a point per fold at its Theta1
    tab = r.store.reader("theta1_mdeg").to_arrow_table()
    for kind, what in (("maximum", "maxima"), ("minimum", "minima")):
        col = tab.column(f"/series/F_act/folds/{what}:Scalars:scalars").to_pylist()
        got = sorted((t, v[0]) for t, v in zip(tab.column("theta1_mdeg").to_pylist(), col) if v)
        f = [f for f in branch.folds if f.kind == kind]
        assert got == [(round(math.degrees(f[0].theta1) * 1e3), f[0].actuator_force / 1e3)]
    p3 = np.array(r.s("/world/folds", "Points3D:positions"), float)  # the wheel at the fold angles
    t = np.array([f.theta1 for f in branch.folds])
    np.testing.assert_allclose(p3, GearParams().L1 * np.stack([0 * t, np.cos(t), np.sin(t)], -1), atol=2e-6)
    # the retraction diagram's bounding rectangle: F_max x stroke, with the recorded efficiency
    key = _key(r)
    (rect,) = r.s(f"/plots/force_length/rectangle/{key}", "LineStrips2D:strips")
    xy = ax.from_view(np.array(rect, float))
    m = branch.metrics
    assert abs(xy[:, 1].max() - m.peak_force / 1e3) < 1e-3 and abs(np.ptp(xy[:, 0]) - m.stroke) < 1e-6
    assert r.s(f"/plots/force_length/efficiency/{key}", "Points2D:labels") == [f"efficiency {100 * m.efficiency:.1f} %"]


def test_colours_consistent_between_3d_and_plots(branch_rrd):
    r = branch_rrd
    key = _key(r)
    curve = r.s(f"/plots/force_length/curves/{key}", "LineStrips2D:colors")
    assert curve == r.s(f"/world/gear/actuator/{key}", "LineStrips3D:colors")
    assert curve == r.s(f"/series/F_act/{key}", "SeriesLines:colors")
    assert r.s("/plots/force_length/folds", "Points2D:colors") == r.s("/world/folds", "Points3D:colors")


def _blueprint_of(bag):
    import rerun as rr

    r = rp.load_recording(bag)
    rec = rr.RecordingStream("mlg_replay_test")
    rec.memory_recording()
    return r, rp.blueprint(r, rp.log_recording(rec, r))


def test_blueprint(branch_rrd, bags, tmp_path):
    """The saved layout: the 3D gear as the largest view (left, full height, 3/5 of the width);
    F_act and L_act against Theta1 as native time series, one quantity per view with its unit in
    the name; the retraction diagram, F_unlock, notes and log in tabs; every view's origin holds
    data; the time panel on the Theta1 timeline, paused. A family adds the family plot."""
    import rerun.blueprint as rrb

    views = dict((o, n) for n, o in branch_rrd.views())
    assert set(views) == {"world", "series/F_act", "series/L_act", "series/F_unlock", "plots/force_length", "notes",
                          "log"}  # fmt: skip
    assert "Z down" in views["world"]
    assert views["series/F_act"].startswith("F_act [kN] vs Theta1 [mdeg]")
    assert views["series/L_act"].startswith("L_act [m] vs Theta1 [mdeg]")
    for origin in views:
        assert any(e == f"/{origin}" or e.startswith(f"/{origin}/") for e in branch_rrd.entities), origin
    r, bp = _blueprint_of(bags["branch"])
    root = bp.root_container
    assert isinstance(root, rrb.Horizontal) and list(root.column_shares) == [3, 2]
    gear, right = root.contents
    assert isinstance(gear, rrb.Spatial3DView) and isinstance(right, rrb.Vertical)
    assert all(isinstance(v, rrb.TimeSeriesView) for v in right.contents[:2])
    panel = bp.time_panel
    assert panel.timeline == "theta1_mdeg" and panel.play_state == "paused"
    out = tmp_path / "family.rrd"
    assert mlg(["replay", str(bags["family"]), "--save", str(out)]) == 0
    assert "plots/family" in {o for _, o in Rrd(out).views()}


def test_camera_frames_the_gear(bags):
    """The 3D view's eye looks at the centre of the box holding the gear over the whole branch
    (every joint, the wheel, the actuator ends), from where the whole box is in front of it."""
    from mlg_ros.replay import scene3d

    r = rp.load_recording(bags["branch"])
    (br,) = r.branches
    lo, hi = scene3d.extent(br, r.L1, r.wheel_radius)
    pts = np.concatenate([br.joints.reshape(-1, 3), *br.actuator_points(), scene3d.wheel_centres(r.L1, br.theta1)])
    assert np.all(pts >= lo) and np.all(pts <= hi)
    eye = scene3d.eye(lo, hi)
    pos = np.array(eye.position.as_arrow_array().to_pylist()[0])
    target = np.array(eye.look_target.as_arrow_array().to_pylist()[0])
    np.testing.assert_allclose(target, 0.5 * (lo + hi), atol=1e-6)
    radius = 0.5 * np.linalg.norm(hi - lo)
    assert abs(np.linalg.norm(pos - target) - scene3d.EYE_DISTANCE * radius) < 1e-5
    assert pos[0] < lo[0] and pos[2] < 0  # from -X (the retraction plane faces the eye), above (Z down)


def test_notes_complete(branch_rrd):
    text = branch_rrd.s("/notes", "TextDocument:text")[0]
    assert "Incomplete" not in text and "branch.mcap" in text and "Z down" in text
    assert branch_rrd.log("level") == ["INFO"]


# --------------------------------------------------------------------------------------------
def test_family(bags, tmp_path):
    from mlg_solver.analysis.retraction import compute_branch

    rec = rp.load_recording(bags["family"])
    assert rec.complete and rec.is_family and rec.family_parameter == "psi_d"
    psis = [round(math.degrees(b.parameter_value), 9) for b in rec.branches]
    assert psis == [6, 18, 30, 42]
    assert len({b.colour for b in rec.branches}) == 4
    for b in rec.branches:  # every member's actuator drawn with its own psi_d matches its recorded length
        assert b.actuator_length_error < 1e-9 and b.summary is not None
    m18 = compute_branch(GearParams().with_actuator(psi_d=math.radians(18)))
    np.testing.assert_allclose(rec.branches[1].actuator_force, m18.actuator_force, rtol=1e-14)
    out = tmp_path / "family.rrd"
    assert mlg(["replay", str(bags["family"]), "--save", str(out)]) == 0
    r = Rrd(out)
    curves = sorted(e for e in r.entities if e.startswith("/plots/force_length/curves/"))
    assert len(curves) == 4 and len({e for e in r.entities if e.startswith("/series/F_act/") and "folds" not in e}) == 4
    assert {"/plots/family/axes", "/plots/family/peak_force", "/plots/family/fold_locus/maxima"} <= r.entities
    # labels only for the end members (psi_d 6 and 42 deg), on the diagram and on the 3D actuators
    keys = [b.key for b in rec.branches]
    shown = [r.s(f"/plots/force_length/curves/{k}", "LineStrips2D:show_labels") == [True] for k in keys]
    assert shown == [True, False, False, True]
    assert {e for e in r.entities if e.endswith("/force")} == {f"/world/gear/actuator/{k}/force" for k in
                                                               (keys[0], keys[-1])}  # fmt: skip
    assert {f"/world/gear/actuator/{k}" for k in keys} <= r.entities  # every member's actuator in 3D
    # no rectangle for members: the efficiency of each is in the notes
    assert not any(e.startswith("/plots/force_length/rectangle") for e in r.entities)
    # the locus of maxima joins the members' maxima in psi_d order (family plot: F_act against psi_d)
    maxima = sorted((f for f in rec.folds if f.kind == rp.FOLD_MAXIMUM), key=lambda f: f.parameter_value)
    assert len(maxima) >= 2
    (strip,) = r.s("/plots/family/fold_locus/maxima", "LineStrips2D:strips")
    xy = r.axes("family").from_view(np.array(strip, float))
    np.testing.assert_allclose(xy, [(math.degrees(f.parameter_value), f.actuator_force / 1e3) for f in maxima],
                               atol=1e-3)  # fmt: skip
    # the family plot: peak force against psi_d, from the recorded summaries
    (strip,) = r.s("/plots/family/peak_force", "LineStrips2D:strips")
    xy = r.axes("family").from_view(np.array(strip, float))
    np.testing.assert_allclose(xy[:, 0], psis, atol=1e-4)
    np.testing.assert_allclose(xy[:, 1], [b.summary["peak_force"] / 1e3 for b in rec.branches], atol=1e-3)
    assert len(r.steps) == sum(b.n for b in rec.branches)  # the step timeline runs over every member
    assert rp.force_cap(rec) is None  # peaks within 2x their median: no capped axis


def test_family_with_a_dominant_member_has_a_capped_axis(tmp_path):
    """psi_d = 1, 11, 21 deg: the 1 deg member's peak is about 5 x the others' (the actuator nearly
    along the strut), so the force axes are capped above the other members and the curves are cut
    there, never drawn outside the box; the native F_act view has the same range."""
    from conftest import record_sweep

    from mlg_ros.nodes import compute
    from mlg_solver.analysis.retraction import compute_branch

    spec = compute.SweepSpec(kind="family_psi_d", parameter_from=math.radians(1), parameter_to=math.radians(21),
                             parameter_step=math.radians(10))  # fmt: skip
    bag = record_sweep(spec, tmp_path / "fam.mcap", chunk_size=16384)
    rec = rp.load_recording(bag)
    peaks = [compute_branch(GearParams().with_actuator(psi_d=math.radians(d))).actuator_force.max() / 1e3
             for d in (1, 11, 21)]  # fmt: skip
    assert peaks[0] > 2 * np.median(peaks) >= max(peaks[1:])  # the premise
    cap = rp.force_cap(rec)
    assert max(peaks[1:]) <= cap < peaks[0]
    assert cap <= 1.5 * max(peaks[1:])  # the other members fill the axis
    out = tmp_path / "fam.rrd"
    assert mlg(["replay", str(bag), "--save", str(out)]) == 0
    r = Rrd(out)
    ax = r.axes("force_length")
    assert ax.y_range[1] == cap and "capped" in ax.y_label
    for b in rec.branches:
        strips = r.s(f"/plots/force_length/curves/{b.key}", "LineStrips2D:strips")
        v = np.concatenate([np.array(s, float) for s in strips])
        assert v[:, 1].min() >= -1e-6 and v[:, 1].max() <= 100.0 + 1e-6  # inside the box (H = 100)
        xy = ax.from_view(v)
        inside = b.actuator_force / 1e3 <= cap
        assert len(v) >= inside.sum()  # every point under the cap is drawn
    assert "capped at" in dict((o, n) for n, o in r.views())["series/F_act"]


def test_fold_curve(bags, tmp_path):
    rec = rp.load_recording(bags["fold_curve"])
    (fc,) = rec.branches
    assert fc.is_fold_curve and not rec.is_family and rec.family_parameter == "psi_d"
    assert fc.actuator_length_error < 1e-9  # psi_d per point from BranchPoint.parameter_value
    out = tmp_path / "fc.rrd"
    assert mlg(["replay", str(bags["fold_curve"]), "--save", str(out)]) == 0
    r = Rrd(out)
    (e,) = [e for e in r.entities if e.startswith("/plots/family/fold_curves/")]
    (strip,) = r.s(e, "LineStrips2D:strips")
    xy = r.axes("family").from_view(np.array(strip, float))
    np.testing.assert_allclose(xy[:, 0], np.degrees(fc.parameter_values), atol=1e-4)


# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fraction", [0.08, 0.5, 0.97])
def test_truncated_file(bags, branch, tmp_path, fraction):
    """A run killed mid-write: the file ends anywhere (inside a chunk, in the summary); what was
    written before is shown, and the replay says the file is incomplete."""
    bag = cut(bags["branch"], tmp_path / "cut.mcap", fraction)
    rec = rp.load_recording(bag)
    assert not rec.complete and rec.problem
    (b,) = rec.branches
    k = b.n
    assert 0 < k <= len(branch.theta1)
    np.testing.assert_array_equal(b.theta1, branch.theta1[:k])  # a prefix of the branch
    np.testing.assert_array_equal(b.actuator_force, branch.actuator_force[:k])
    out = tmp_path / "cut.rrd"
    assert mlg(["replay", str(bag), "--save", str(out)]) == 0
    r = Rrd(out)
    assert len(r.steps) == k
    assert r.log("level") == ["WARN"] and "INCOMPLETE" in r.log("text")[0]
    assert "Incomplete recording" in r.s("/notes", "TextDocument:text")[0]


def test_file_with_no_complete_chunk(bags, tmp_path):
    bag = cut(bags["branch"], tmp_path / "head.mcap", size=200)
    rec = rp.load_recording(bag)
    assert not rec.complete and rec.branches == []
    out = tmp_path / "head.rrd"
    assert mlg(["replay", str(bag), "--save", str(out)]) == 0
    assert "INCOMPLETE" in Rrd(out).log("text")[0]


def test_default_output_and_bad_input(bags, tmp_path, capsys):
    bag = tmp_path / "b.mcap"
    bag.write_bytes(Path(bags["branch"]).read_bytes())
    assert mlg(["replay", str(bag)]) == 0
    assert (tmp_path / "b.rrd").stat().st_size > 10_000 and "b.rrd" in capsys.readouterr().out
    assert mlg(["replay", str(tmp_path / "missing.mcap")]) == 2
    (tmp_path / "text.mcap").write_text("not a bag")
    assert mlg(["replay", str(tmp_path / "text.mcap")]) == 2
    assert rp.load_recording(tmp_path / "text.mcap").problem.startswith("not an MCAP file")
    with pytest.raises(SystemExit) as exc:
        mlg(["replay", str(bag), "--spawn", "--serve"])
    assert exc.value.code == 2


def _run(code, env=None):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO, env=env)


def test_imports(bags):
    """Reading a bag needs neither rclpy nor rerun; the replay imports no rclpy; `mlg solve`
    imports neither rerun nor matplotlib."""
    bag, rrd = str(bags["branch"]), str(Path(bags["branch"]).with_suffix(".imports.rrd"))
    code = (
        "import sys\nfrom mlg_ros.bags.reader import read_bag\n"
        f"r = read_bag({bag!r})\nassert r.complete and r.branches[0].n > 50\n"
        "assert 'rclpy' not in sys.modules and 'rerun' not in sys.modules, sorted(sys.modules)\n"
        "from mlg_solver.cli.main import main\n"
        f"assert main(['replay', {bag!r}, '--save', {rrd!r}]) == 0\n"
        "assert 'rerun' in sys.modules and 'rclpy' not in sys.modules\n"
    )  # fmt: skip
    res = _run(code)
    assert res.returncode == 0, res.stderr
    res = _run("import sys\nfrom mlg_solver.cli.main import main\nassert main(['solve', '--theta1', '40', '--json']) == 0\n"
               "assert 'rerun' not in sys.modules and 'matplotlib' not in sys.modules")  # fmt: skip
    assert res.returncode == 0, res.stderr


def test_serve_binds_localhost(bags):
    psutil = pytest.importorskip("psutil")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "mlg_solver.cli.main", "replay", str(bags["branch"]), "--serve",
                             "--port", str(port), "--serve-seconds", "60"], stdout=subprocess.PIPE, text=True,
                            cwd=REPO)  # fmt: skip
    try:
        t0 = time.monotonic()
        line = ""
        while "serving on" not in line and time.monotonic() - t0 < 60:
            line = proc.stdout.readline()
            assert line or proc.poll() is None, "replay exited before serving"
        assert "serving on" in line and "127.0.0.1" in line
        listening = [c for c in psutil.Process(proc.pid).net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert any(c.laddr.port == port for c in listening), listening
        assert all(c.laddr.ip == "127.0.0.1" for c in listening), listening
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)

