"""Reading a recorded sweep from its bag, without ROS: ``read_bag(path) -> Recording``.

``path``: the bag's run directory (``<run_id>/`` with ``<run_id>.mcap`` and ``metadata.yaml``, as
rosbag2 lays it out) or its MCAP file. Reads the MCAP file written by the sweep recorder (profile
``ros2``, ``cdr`` messages of ``mlg_msgs``: BranchPoint with its full GearState, Fold,
BranchSummary, GearParameters) with the MCAP libraries alone (``mcap`` and ``mcap_ros2.decoder``;
no ROS graph, no rclpy, no rerun), groups the points into branches (family members: ``run_id/k``)
and takes the gear from the recorded ``gear_toml`` (or the GearParameters message). A file cut
short (a run that was killed: no summary, no footer, maybe a torn chunk) is read up to the last
complete record, with a note.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from mlg_ros.bags.contents import scan_bag
from mlg_ros.bags.layout import resolve_bag

JOINTS = ("O", "A", "B", "C", "D", "E")
FOLD_MAXIMUM, FOLD_MINIMUM = 1, 2  # mlg_msgs/Fold KIND_*
PEAK_KINDS = {1: "fold_maximum", 2: "retracted_hold", 3: "start"}  # mlg_msgs/BranchSummary PEAK_*

# Colours (RGB), shared by the 3D view and the plots.

@dataclass
class FoldRecord:
    kind: int  # FOLD_MAXIMUM | FOLD_MINIMUM
    run_id: str
    parameter_name: str
    parameter_value: float
    theta1: float  # [rad]
    actuator_force: float  # [N]
    actuator_length: float  # [m]
    theta1_lo: float
    theta1_hi: float
    index_lo: int
    index_hi: int
    located: bool

    @property
    def kind_name(self) -> str:
        return {FOLD_MAXIMUM: "maximum", FOLD_MINIMUM: "minimum"}.get(self.kind, f"kind {self.kind}")


@dataclass
class Branch:
    """The points of one branch (one run_id, or one family member), in file order.

    A fold-curve run (its points carry a changing parameter value) is kept as one "branch"
    whose points are folds: ``is_fold_curve`` is then true."""

    key: str
    run_id: str
    parameter_name: str
    parameter_value: float  # of the first point (nan for a single branch)
    parameter_values: np.ndarray = None  # per point
    step: np.ndarray = None  # position of each point in the file (global over branches)
    index: np.ndarray = None  # BranchPoint.index
    stamp_ns: np.ndarray = None
    theta1: np.ndarray = None  # [rad]
    actuator_force: np.ndarray = None  # [N]
    actuator_length: np.ndarray = None  # [m]
    unlock_force: np.ndarray = None  # [N]
    joints: np.ndarray = None  # (n, 6, 3) [m], order JOINTS: stay 1 (= stay_joints[0])
    stay_joints: list = field(default_factory=list)  # per stay, (n, 6, 3) [m], order JOINTS (O shared)
    normal: np.ndarray = None  # (n, 3)
    link_angles: np.ndarray = None  # (n, 4) theta2..5 [rad]
    state_names: tuple = ()
    state_values: np.ndarray = None  # (n, k) when every point has the same state names
    folds: list = field(default_factory=list)
    summary: dict | None = None
    actuator: dict = field(default_factory=dict)  # a, b, psi_d [m, m, rad]: arrays of n
    actuator_source: str = ""
    actuator_length_error: float = math.nan  # max |L_recorded - |PQ|| [m]
    colour: tuple = (200, 90, 230)  # set by the viewer (mlg_ros.replay.viewer.assign_colours)
    bag: str = ""  # the bag's file stem when several bags are replayed together (labels), else ''
    bag_index: int = 0  # position of the bag among those replayed together

    @property
    def n_stays(self) -> int:
        return len(self.stay_joints) or (0 if self.joints is None else 1)

    @property
    def n(self) -> int:
        return 0 if self.theta1 is None else len(self.theta1)

    @property
    def is_fold_curve(self) -> bool:
        v = self.parameter_values
        return bool(self.parameter_name) and v is not None and len(v) > 1 and np.ptp(v) > 0

    @property
    def is_member(self) -> bool:
        """A member of a psi_d or b family."""
        return self.parameter_name in ("psi_d", "b") and not self.is_fold_curve

    @property
    def label(self) -> str:
        return f"{self.bag}: {self._label}" if self.bag else self._label

    @property
    def _label(self) -> str:
        if self.is_fold_curve:
            return f"fold curve in {self.parameter_name} ({self.run_id})"
        if self.parameter_name == "psi_d":
            return f"psi_d = {math.degrees(self.parameter_value):.4g} deg"
        if self.parameter_name == "b":
            return f"b = {self.parameter_value:.4g} m"
        return self.run_id or "branch"

    def actuator_points(self):
        """P = b e_s and Q = (0, c, -a) at every point, (n, 3) each."""
        a, b, psi = self.actuator["a"], self.actuator["b"], self.actuator["psi_d"]
        c = (a + b) * np.tan(psi)
        es = np.stack([np.zeros(self.n), np.cos(self.theta1), np.sin(self.theta1)], axis=-1)
        return b[:, None] * es, np.stack([np.zeros(self.n), c, -a], axis=-1)

    def efficiency_rectangle(self):
        """(L_end, L_start, F_max, work, efficiency, how): the recorded summary's when it has
        metrics, else from the points (trapezoid rule)."""
        L, F = self.actuator_length, self.actuator_force
        s = self.summary
        if s and math.isfinite(s.get("peak_force", math.nan)):
            from mlg_solver.gears.kinematics import actuator_length

            a, b, psi = (float(self.actuator[k][0]) for k in ("a", "b", "psi_d"))
            l0 = float(actuator_length(s["theta1_start"], a, b, psi))
            l1 = float(actuator_length(s["theta1_end"], a, b, psi))
            return l1, l0, s["peak_force"], s["work"], s["efficiency"], "recorded"
        fmax = float(np.max(F))
        work = float(np.sum(0.5 * (F[1:] + F[:-1]) * -np.diff(L)))
        stroke = float(L[0] - L[-1])
        eff = work / (fmax * stroke) if fmax > 0 and stroke > 0 else math.nan
        return float(L[-1]), float(L[0]), fmax, work, eff, "from the points (trapezoid rule)"


@dataclass
class Recording:
    path: str
    branches: list  # of Branch, in order of first appearance
    folds: list  # all FoldRecords
    summaries: list  # dicts
    parameters: dict | None  # GearParameters as a nested dict (first one in the file)
    metadata: dict  # MCAP metadata records: name -> {key: value}
    topics: dict  # topic -> (schema name, message count)
    complete: bool
    problem: str  # why the file is incomplete ('' when complete)
    n_messages: int
    n_undecodable: int
    L1: float  # strut length used for the wheel [m]
    wheel_radius: float
    notes: list  # remarks about what had to be assumed

    @property
    def members(self) -> list:
        """The branches of a psi_d or b family (at least two), else []."""
        m = [b for b in self.branches if b.is_member]
        return m if len(m) > 1 and len({b.parameter_name for b in m}) == 1 else []

    @property
    def is_family(self) -> bool:
        return bool(self.members)

    @property
    def family_parameter(self) -> str:
        """psi_d or b when the file holds a family or a fold curve in one of them, else ''."""
        names = {b.parameter_name for b in self.members} | {b.parameter_name for b in self.branches if b.is_fold_curve}
        return names.pop() if len(names) == 1 else ""


def _to_dict(msg):
    """A decoded mcap_ros2 message as nested dicts / lists / numbers."""
    slots = getattr(msg, "__slots__", None)
    if slots:
        return {k: _to_dict(getattr(msg, k)) for k in slots}
    if isinstance(msg, (list, tuple)):
        return [_to_dict(v) for v in msg]
    if hasattr(msg, "tolist") and not isinstance(msg, (int, float)):
        return msg.tolist()
    return msg


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


# The recorded gear, by the ROS names of mlg_msgs/GearParameters (mlg_ros.messages.aliases), as in
# the recorded GearParameters message and in the ``gear.*`` keys of older ``mlg_run`` records.
_ROS_NAMES = {"a": "actuator.a", "b": "actuator.b", "psi_d": "actuator.psi_d", "l1": "l1",
              "wheel_radius": "wheel_radius"}  # fmt: skip


def _numbers_from(mapping: dict) -> dict:
    """The actuator / strut numbers of a run: from the resolved gear file ``gear_toml`` when the
    record has one (canonical names), else from the ROS names of a GearParameters mapping (flat or
    nested; values may be JSON text)."""
    if isinstance(mapping.get("gear_toml"), str):
        from mlg_solver.gears.gearfile import gear_from_toml_text

        g = gear_from_toml_text(mapping["gear_toml"], "the recorded gear_toml")
        act = g.actuator
        return {"a": act.a, "b": act.b, "psi_d": act.psi_d, "l1": g.L1, "wheel_radius": g.wheel_radius}
    flat = {}
    for k, v in mapping.items():
        if isinstance(v, str):
            try:
                v = json.loads(v)
            except ValueError:
                continue
        if isinstance(v, dict):
            flat.update(_flatten(v, ""))
        flat[k] = v
    found = {}
    for name, key in _ROS_NAMES.items():
        for cand in (key, f"gear.{key}"):
            v = flat.get(cand)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0:
                found.setdefault(name, float(v))
    return found


MCAP_MAGIC = b"\x89MCAP0\r\n"


def is_mcap(path) -> bool:
    """True if the file starts with the MCAP magic."""
    with open(path, "rb") as fh:
        return fh.read(len(MCAP_MAGIC)) == MCAP_MAGIC


def _is(schema_name: str, typ: str) -> bool:
    return schema_name in (f"mlg_msgs/msg/{typ}", f"mlg_msgs/{typ}")


def read_bag(path) -> Recording:
    """Read a sweep recording: ``path`` is the bag's run directory or its MCAP file
    (:func:`mlg_ros.bags.layout.resolve_bag`). One pass, never seeking (:func:`scan_bag`):
    the ``mlg_run`` metadata at the start, then schemas, channels and chunked messages, decoded
    with ``mcap_ros2.decoder``, then the summary and footer. No index or summary is needed, so a
    file cut short is read up to its last complete record; the reason it ends is kept in
    ``problem``. ``Recording.path`` is the MCAP file. Raises only OSError (BagPathError: the path
    names no bag; or the file cannot be opened)."""
    from mcap.records import Message
    from mcap_ros2.decoder import DecoderFactory

    mcap_path = os.fspath(resolve_bag(path).mcap)
    factory = DecoderFactory()
    decoders = {}
    points, folds, summaries, params_msgs = [], [], [], []
    n_bad = 0

    def on_record(rec, seen):
        nonlocal n_bad
        if not isinstance(rec, Message):
            return
        ch = seen.channels.get(rec.channel_id)
        sc = seen.schemas.get(ch.schema_id) if ch is not None else None
        if sc is None:
            n_bad += 1
            return
        if not any(_is(sc.name, t) for t in ("BranchPoint", "Fold", "BranchSummary", "GearParameters")):
            return
        try:
            if sc.id not in decoders:
                decoders[sc.id] = factory.decoder_for(ch.message_encoding, sc)
            msg = decoders[sc.id](rec.data)
        except Exception:  # noqa: BLE001 - one bad message must not hide the rest
            n_bad += 1
            return
        if _is(sc.name, "BranchPoint"):
            points.append(msg)
        elif _is(sc.name, "Fold"):
            folds.append(msg)
        elif _is(sc.name, "BranchSummary"):
            summaries.append(_to_dict(msg))
        else:
            params_msgs.append(_to_dict(msg))

    seen = scan_bag(mcap_path, on_record)
    metadata = {m.name: dict(m.metadata) for m in seen.metadata}  # the last record of each name
    topics = {t.name: (t.type, t.message_count) for t in seen.topics() if t.type and t.message_count}
    orphans = sum(n for cid, n in seen.counts.items()  # messages without channel or schema
                  if cid not in seen.channels or seen.channels[cid].schema_id not in seen.schemas)  # fmt: skip
    n_msg = seen.message_count - orphans
    return _assemble(mcap_path, points, folds, summaries, params_msgs, metadata, topics, seen.complete,
                     seen.problem, n_msg, n_bad)  # fmt: skip


def _same(x, y) -> bool:
    """Equal parameter values (nan equals nan: a single branch's parameter_value)."""
    return (math.isnan(x) and math.isnan(y)) or x == y


def _split_runs(points):
    """Group BranchPoints by run_id, and split a run where its index restarts (a recorder that
    gives every family member the same run_id). Returns lists of (file position, message)."""
    runs: dict = {}
    for seq, m in enumerate(points):
        runs.setdefault(m.run_id, []).append((seq, m))
    groups = []
    for rows in runs.values():
        cur = [rows[0]]
        for row in rows[1:]:
            prev = cur[-1][1]
            if row[1].index <= prev.index or row[1].parameter_name != prev.parameter_name:
                groups.append(cur)
                cur = []
            cur.append(row)
        groups.append(cur)
    return groups


def _assemble(path, points, folds, summaries, params_msgs, metadata, topics, complete, problem, n_msg, n_bad):
    from mlg_solver.gears.kinematics import actuator_length
    from mlg_solver.gears.params import GearParams

    notes = [f"{n_bad} message(s) could not be decoded and were skipped"] if n_bad else []
    defaults = GearParams()
    base = {}
    base_source = ""
    if params_msgs:
        base = _numbers_from(params_msgs[0])
        base_source = "the recorded GearParameters"
    for name, md in metadata.items():
        for k, v in _numbers_from(md).items():
            if k not in base:
                base[k] = v
                base_source = base_source or f"the MCAP metadata record '{name}'"
    L1 = base.get("l1", defaults.L1)
    wheel_r = base.get("wheel_radius", defaults.wheel_radius)
    if "l1" not in base:
        notes.append(f"strut length not recorded: L1 = {L1:g} m (model default) used for the wheel")
    branches = []
    for rows in _split_runs(points):
        ms = [m for _, m in rows]
        m0 = ms[0]
        pname = m0.parameter_name
        br = Branch("", m0.run_id, pname, float(m0.parameter_value))
        br.parameter_values = np.array([m.parameter_value for m in ms], float)
        br.step = np.array([s for s, _ in rows], dtype=np.int64)
        br.index = np.array([m.index for m in ms], dtype=np.int64)
        br.stamp_ns = np.array([m.stamp.sec * 1_000_000_000 + m.stamp.nanosec for m in ms], dtype=np.int64)
        br.theta1 = np.array([m.theta1 for m in ms], float)
        br.actuator_force = np.array([m.actuator_force for m in ms], float)
        br.actuator_length = np.array([m.actuator_length for m in ms], float)
        br.unlock_force = np.array([m.unlock_force for m in ms], float)
        jn = [f"joint_{j.lower()}" for j in JOINTS]
        br.joints = np.array([[[getattr(m.state, j).x, getattr(m.state, j).y, getattr(m.state, j).z] for j in jn]
                              for m in ms], float)  # fmt: skip
        br.stay_joints = _stay_joints(ms, br.joints, br.label, notes)
        br.normal = np.array([[m.state.sidestay_normal.x, m.state.sidestay_normal.y, m.state.sidestay_normal.z]
                              for m in ms], float)  # fmt: skip
        br.link_angles = np.array([[m.state.theta2, m.state.theta3, m.state.theta4, m.state.theta5] for m in ms])
        names = tuple(m0.state.state_names)
        if names and all(tuple(m.state.state_names) == names for m in ms):
            br.state_names = names
            br.state_values = np.array([list(m.state.state_values) for m in ms], float)
        br.key = _branch_key(br, len(branches))
        _resolve_actuator(br, base, base_source, defaults, notes)
        act = br.actuator
        err = np.abs(br.actuator_length - actuator_length(br.theta1, act["a"], act["b"], act["psi_d"]))
        br.actuator_length_error = float(np.max(err)) if len(err) else math.nan
        if br.actuator_length_error > 1e-6:
            notes.append(f"{br.label}: the drawn actuator differs from the recorded length by up to "
                         f"{1e3 * br.actuator_length_error:.3g} mm (geometry not fully recorded?)")  # fmt: skip
        branches.append(br)
    fold_recs = []
    for f in folds:
        fr = FoldRecord(int(f.kind), f.run_id, f.parameter_name, float(f.parameter_value), float(f.theta1),
                        float(f.actuator_force), float(f.actuator_length), float(f.theta1_lo), float(f.theta1_hi),
                        int(f.index_lo), int(f.index_hi), bool(f.located))  # fmt: skip
        fold_recs.append(fr)
        br = _owner(branches, fr.run_id, fr.parameter_name, fr.parameter_value)
        if br is not None:
            br.folds.append(fr)
    for s in summaries:
        br = _owner(branches, s["run_id"], s["parameter_name"], float(s["parameter_value"]))
        if br is not None:
            br.summary = s
    return Recording(path, branches, fold_recs, summaries, params_msgs[0] if params_msgs else None, metadata, topics,
                     complete, problem, n_msg, n_bad, L1, wheel_r, notes)  # fmt: skip


def stay_joint_names(k: int) -> tuple:
    """The GearState.joint_names of stay ``k`` (0-based), in JOINTS order: stay 1 "O", "A" .. "E";
    stay N >= 2 "O" (the strut pivot, shared) and "stayN.A" .. "stayN.E"."""
    return JOINTS if k == 0 else ("O",) + tuple(f"stay{k + 1}.{j}" for j in JOINTS[1:])


def _stay_joints(ms, joints1, label, notes) -> list:
    """Every stay's joints (list of (n, 6, 3)) from GearState.joint_names / joints when every point
    carries the same names, else stay 1 alone from joint_o .. joint_e."""
    names = tuple(ms[0].state.joint_names)
    if not names or not all(tuple(m.state.joint_names) == names for m in ms):
        if names:
            notes.append(f"{label}: the points name different joints; only stay 1 (joint_o .. joint_e) is shown")
        return [joints1]
    pos = {nm: i for i, nm in enumerate(names)}
    xyz = np.array([[(p.x, p.y, p.z) for p in m.state.joints] for m in ms], float)  # (n, k, 3)
    if xyz.shape[1] != len(names):
        notes.append(f"{label}: joint_names and joints differ in length; only stay 1 is shown")
        return [joints1]
    out = []
    for k in range(1 + sum(1 for nm in names if nm.endswith(".A") and nm.startswith("stay"))):
        want = stay_joint_names(k)
        if not all(nm in pos for nm in want):
            if k == 0:
                out.append(joints1)
                continue
            notes.append(f"{label}: stay {k + 1} lacks some of the joints {', '.join(want)}; not shown")
            break
        out.append(xyz[:, [pos[nm] for nm in want]])
    return out


def _owner(branches, run_id, pname, pval):
    """The branch a Fold or BranchSummary belongs to (fold curves: by run_id alone)."""
    for br in branches:
        if br.run_id != run_id:
            continue
        if br.is_fold_curve or (br.parameter_name == pname and _same(br.parameter_value, pval)):
            return br
    return None


def _resolve_actuator(br: Branch, base: dict, base_source: str, defaults, notes):
    """a, b, psi_d per point: the family parameter, then the states, then the run's parameters."""
    n = br.n
    act, src = {}, []
    if br.parameter_name in ("psi_d", "b") and np.all(br.parameter_values > 0):
        act[br.parameter_name] = br.parameter_values.copy()
        src.append(f"{br.parameter_name} from BranchPoint.parameter_value")
    for k in ("a", "b", "psi_d"):
        if k not in act and k in br.state_names:
            act[k] = br.state_values[:, br.state_names.index(k)].copy()
            src.append(f"{k} from the state")
    for k in ("a", "b", "psi_d"):
        if k not in act and k in base:
            act[k] = np.full(n, base[k])
            src.append(f"{k} from {base_source}")
    dflt = {"a": defaults.actuator.a, "b": defaults.actuator.b, "psi_d": defaults.actuator.psi_d}
    missing = [k for k in ("a", "b", "psi_d") if k not in act]
    for k in missing:
        act[k] = np.full(n, dflt[k])
    if missing:
        src.append(f"{', '.join(missing)}: not recorded, model default")
        notes.append(f"{br.label}: actuator {', '.join(missing)} not recorded, model defaults used")
    br.actuator, br.actuator_source = act, "; ".join(src)


def _branch_key(br: Branch, i: int) -> str:
    """An entity-path-safe name for a branch."""
    if br.is_member and br.parameter_name == "psi_d":
        txt = f"psi_d_{math.degrees(br.parameter_value):.4g}deg"
    elif br.is_member:
        txt = f"b_{br.parameter_value:.4g}m"
    else:
        txt = br.run_id or f"branch{i}"
    txt = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in txt.replace(".", "p"))
    return f"{i:02d}_{txt}"
