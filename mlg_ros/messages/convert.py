"""Message <-> dataclass conversions: the only module that imports both mlg_msgs and mlg_solver.

Parameter names on the ROS side are the field names of ``mlg_msgs/GearParameters`` (see
msg_defs/README.md): ``l1`` .. ``l5``, ``m1`` .. ``m5``, ``m_wheel``, ``hardpoint_a.x|y|z``,
``hardpoint_b.x|s|p``, ``hardpoint_e.x|s|p``, ``actuator.a|b|psi_d``, ``unlock_force``, ``moment``,
``cd_strut``, ``cd_wheel``, ``strut_diameter``, ``wheel_radius``, ``flow_angle``, ``flow_speed``,
``air_density``, ``gravity``, ``other_lock_knee`` (value != 0 is true). SI units and radians.
Sidestay names also take a ``stayN.`` prefix (``stay2.l3``, ``stay2.L3``) for gears with several
stays. The table of these names and the canonical ``mlg --set`` names they stand for is
:mod:`mlg_ros.messages.aliases`; the overrides are applied by
:func:`mlg_solver.gears.params.apply_overrides`.

Requests (SolveEquilibrium, Sweep goals) are resolved against a base parameter set in this order:
the gear (the request's ``gear_toml`` if not empty, else the node's default gear), the request's
``sidestays[]`` (if not empty: they replace stays 2..N), the ``actuator`` fields that are not 0, then the request's
``unlock_force`` and ``other_lock_knee`` fields, then ``override_names[i] = override_values[i]``
(so an override wins). Errors are :class:`~mlg_solver.gears.params.ParameterError` whose ``field`` is
the request's name for the offending value.
"""

from __future__ import annotations

import array
import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from mlg_msgs.action import Design, Sweep
from geometry_msgs.msg import Point
from mlg_msgs.msg import ActuatorGeometry, BranchPoint, BranchSummary, DesignConstraint, DesignPoint, Fold, GearParameters, GearState, Sidestay as SidestayMsg
from mlg_msgs.srv import SolveEquilibrium

from mlg_solver.analysis import design as _design
from mlg_solver.analysis.metrics import DEFAULT_START, PEAK_FOLD_MAXIMUM, PEAK_RETRACTED_HOLD, PEAK_START
from mlg_solver.gears.params import AssemblyError, GearParams, ParameterError, Sidestay, apply_overrides, finite_number

from mlg_ros.messages import aliases
from mlg_ros.messages.bounds import check_bounds, check_overrides_size

from mlg_ros.nodes.compute import MAX_STAYS, DesignRequest, GearStateData, SweepBranchEnd, SweepFold, SweepKind, SweepPoint, SweepSpec, Unlock

# --- parameter names --------------------------------------------------------------------------
# The ROS names and the canonical names they stand for: mlg_ros.messages.aliases (one table).
POINT_AXES = aliases.POINT_AXES
ACTUATOR_FIELDS = aliases.ACTUATOR_FIELDS
OVERRIDE_NAMES = aliases.OVERRIDE_NAMES
# Per-request quantities that are not node defaults (a request always states them).
PER_REQUEST_FIELDS = ("unlock_force", "other_lock_knee")
MAX_GEAR_TOML_BYTES = 65536  # longest gear_toml a request may send (UTF-8 bytes)
# Sidestay message field -> Sidestay (mlg_solver) field
SIDESTAY_FIELDS = {"hardpoint_a": "A", "hardpoint_b": "B", "hardpoint_e": "E", "l2": "L2", "l3": "L3", "l4": "L4",
                   "l5": "L5", "m2": "m2", "m3": "m3", "m4": "m4", "m5": "m5", "other_lock_knee": "other_lock_knee",
                   "unlock_force": "unlock_force"}  # fmt: skip

MODE_NAMES = {
    SolveEquilibrium.Request.MODE_THETA: "theta",
    SolveEquilibrium.Request.MODE_FORCE: "force",
    SolveEquilibrium.Request.MODE_START_POINT: "start_point",
}
KIND_NAMES = {
    Sweep.Goal.KIND_BRANCH: SweepKind.BRANCH,
    Sweep.Goal.KIND_FAMILY_PSI_D: SweepKind.FAMILY_PSI_D,
    Sweep.Goal.KIND_FAMILY_B: SweepKind.FAMILY_B,
    Sweep.Goal.KIND_FOLD_CURVE: SweepKind.FOLD_CURVE,
}
UNLOCK_NAMES = {Sweep.Goal.UNLOCK_FIXED: Unlock.FIXED, Sweep.Goal.UNLOCK_FROM_START_POINT: Unlock.FROM_START_POINT}
FOLD_PARAMETER_NAMES = {Sweep.Goal.FOLD_PARAMETER_PSI_D: "psi_d", Sweep.Goal.FOLD_PARAMETER_B: "b"}
FOLD_KIND_NAMES = {Sweep.Goal.FOLD_KIND_MAXIMUM: "maximum", Sweep.Goal.FOLD_KIND_MINIMUM: "minimum"}
FOLD_KINDS = {"maximum": Fold.KIND_MAXIMUM, "minimum": Fold.KIND_MINIMUM}
PEAK_KINDS = {
    PEAK_FOLD_MAXIMUM: BranchSummary.PEAK_FOLD_MAXIMUM,
    PEAK_RETRACTED_HOLD: BranchSummary.PEAK_RETRACTED_HOLD,
    PEAK_START: BranchSummary.PEAK_START,
}


def _choices(table) -> str:
    return ", ".join(f"{k} ({v.value if hasattr(v, 'value') else v})" for k, v in table.items())


def ros_name(solver_field: str) -> str:
    """The message / ROS parameter name of a canonical name (or of a component, ``A[1]``)."""
    return aliases.ros_name(solver_field)


def _renamed(exc: ParameterError, prefix: str = "", stay: int | None = None) -> ParameterError:
    """The same error with its field in ROS naming (AssemblyError keeps its closure name)."""
    if isinstance(exc, AssemblyError):
        return exc
    field = exc.field
    if stay and not field.startswith(f"stay{stay + 1}."):
        field = f"stay{stay + 1}.{field}"
    name = prefix + ros_name(field)
    text = str(exc)
    if text.startswith(f"{exc.field}: "):
        text = text[len(exc.field) + 2 :]
    return ParameterError(name, text)


_number = finite_number  # ParameterError naming the field unless a finite number


def _flag(value) -> str:
    return "true" if bool(value) else "false"


def apply_named(base: GearParams, named: dict, *, prefix: str = "") -> GearParams:
    """``base`` with ``{ros name: value}`` applied (names as in OVERRIDE_NAMES, or stayN.NAME),
    translated through :mod:`mlg_ros.messages.aliases` and applied by
    :func:`mlg_solver.gears.params.apply_overrides`."""
    groups: dict = {}  # stay index (None: strut, actuator, loads and stay 1) -> {key: value}
    points: dict = {}  # (stay, canonical point) -> coordinates
    for name, value in named.items():
        try:
            r = aliases.resolve(name, base.n_stays)
        except ParameterError as exc:
            raise ParameterError(prefix + name, str(exc).split(": ", 1)[-1]) from None
        group = groups.setdefault(r.stay or None, {})
        if r.name in aliases.FLAG_NAMES:
            group[r.key] = _flag(value)
        elif r.component is not None:
            v = _number(prefix + name, value)
            xyz = points.setdefault((r.stay, r.name), list(getattr(base.stays[r.stay], r.name)))
            xyz[r.component] = v
            group[r.key] = tuple(xyz)
        else:
            group[r.key] = _number(prefix + name, value)
    out = base
    with np.errstate(all="ignore"):  # absurd values end as ParameterError, without warnings
        for stay, overrides in groups.items():  # stays are independent: validated one by one
            try:
                out = apply_overrides(out, overrides)
            except ParameterError as exc:
                raise _renamed(exc, prefix, stay) from None
    return out


def params_from_fields(
    base: GearParams,
    actuator: ActuatorGeometry | None,
    override_names: Sequence[str],
    override_values: Sequence[float],
    *,
    unlock_force: float | None = None,
    other_lock_knee: bool | None = None,
) -> GearParams:
    """Resolve the parameter fields of a request against ``base`` (see the module docstring); the
    result is within :mod:`mlg_ros.messages.bounds`."""
    check_overrides_size(override_names, override_values)
    names = list(override_names)
    values = list(override_values)
    if len(names) != len(values):
        raise ParameterError(
            "override_values", f"has {len(values)} entries but override_names has {len(names)}: they must pair up"
        )
    named: dict = {}
    if actuator is not None:
        for n in ACTUATOR_FIELDS:
            v = getattr(actuator, n)
            if v != 0.0:  # 0 means "the default" (every valid value is > 0); NaN is not 0
                named[f"actuator.{n}"] = v
    if unlock_force is not None:
        named["unlock_force"] = unlock_force
    if other_lock_knee is not None:
        named["other_lock_knee"] = bool(other_lock_knee)
    seen = {}
    for i, (name, value) in enumerate(zip(names, values)):
        try:
            r = aliases.resolve(name, base.n_stays)
        except ParameterError as exc:
            raise ParameterError(f"override_names[{i}]", str(exc).split(": ", 1)[-1]) from None
        ident = (r.stay, r.name, r.component)  # stay2.l3 and stay2.L3 are the same parameter
        if ident in seen:
            raise ParameterError(f"override_names[{i}]", f"{name!r} is given twice")
        seen[ident] = name
        if not (isinstance(value, float) and math.isfinite(value)):
            raise ParameterError(f"override_values[{i}] ({name})", f"must be finite, got {value!r}")
        # an override wins over the request's fields for the same parameter
        for other in [n for n in named if n not in seen.values() and _same(n, r, base)]:
            del named[other]
        named[name] = (value != 0.0) if r.name in aliases.FLAG_NAMES else value
    return check_bounds(apply_named(base, named))


def _same(name: str, r, base: GearParams) -> bool:
    q = aliases.resolve(name, base.n_stays)
    return (q.stay, q.name, q.component) == (r.stay, r.name, r.component)


def _stay_overrides(params_stay, base_stay, stay: int) -> tuple[list[str], list[float]]:
    prefix = "" if stay == 0 else f"stay{stay + 1}."
    names, values = [], []
    for ros, canonical in aliases.ALIASES.items():
        if not aliases.is_stay_field(canonical) or (stay == 0 and ros in PER_REQUEST_FIELDS):
            continue
        new, old = getattr(params_stay, canonical), getattr(base_stay, canonical)
        if ros in aliases.POINT_AXES:
            for axis, n, o in zip(aliases.POINT_AXES[ros], new, old):
                if n != o:
                    names.append(f"{prefix}{ros}.{axis}")
                    values.append(float(n))
        elif new != old:
            names.append(prefix + ros)
            values.append(float(new))
    return names, values


def overrides_from_params(params: GearParams, base: GearParams | None = None) -> tuple[list[str], list[float]]:
    """(override_names, override_values) that turn ``base`` into ``params`` (the per-request
    fields unlock_force and other_lock_knee of stay 1 are not included: requests carry them as
    fields). Stays 2.. appear as ``stayN.<name>`` (both gears must have them)."""
    base = base or GearParams()
    names, values = [], []
    for ros, canonical in aliases.ALIASES.items():
        if aliases.is_stay_field(canonical):
            continue
        if ros.startswith("actuator."):
            new, old = getattr(params.actuator, canonical), getattr(base.actuator, canonical)
        else:
            new, old = getattr(params, canonical), getattr(base, canonical)
        if new != old:
            names.append(ros)
            values.append(float(new))
    for k, (s_new, s_old) in enumerate(zip(params.stays, base.stays)):
        n, v = _stay_overrides(s_new, s_old, k)
        names += n
        values += v
    return names, values


# --- node parameters (defaults of the gear) ---------------------------------------------------
@dataclasses.dataclass(frozen=True)
class RosParameter:
    name: str  # without the namespace prefix
    default: object  # float or a list of 3 floats
    description: str


def _scalar_aliases():
    """(ROS name, canonical name) of the scalar parameters (not points, actuator or flags)."""
    return [(ros, c) for ros, c in aliases.ALIASES.items()
            if ros not in aliases.POINT_AXES and not ros.startswith("actuator.") and c not in aliases.FLAG_NAMES]  # fmt: skip


def _value(params: GearParams, ros: str, canonical: str):
    return getattr(params.actuator if ros.startswith("actuator.") else params, canonical)


def gear_parameter_table(base: GearParams | None = None) -> list[RosParameter]:
    """The gear defaults a node declares (all but the per-request unlock_force, other_lock_knee)."""
    base = base or GearParams()
    meta = {f.name: f.metadata for cls in (GearParams, Sidestay) for f in dataclasses.fields(cls)}
    act_meta = {f.name: f.metadata for f in dataclasses.fields(type(base.actuator))}
    rows = []
    for name, field in _scalar_aliases():
        if name in PER_REQUEST_FIELDS:
            continue
        m = meta[field]
        rows.append(RosParameter(name, float(getattr(base, field)), f"{m['doc']} [{m['unit']}]"))
    for name, axes in POINT_AXES.items():
        field = aliases.ALIASES[name]
        m = meta[field]
        rows.append(RosParameter(name, [float(x) for x in getattr(base, field)],
                                 f"{m['doc']}: [{', '.join(axes)}] [m]"))  # fmt: skip
    for n in ACTUATOR_FIELDS:
        m = act_meta[n]
        rows.append(RosParameter(f"actuator.{n}", float(getattr(base.actuator, n)), f"{m['doc']} [{m['unit']}]"))
    return rows


def gear_params_from_ros(values: dict, prefix: str = "") -> GearParams:
    """GearParams from node parameter values ``{name: value}`` (names as in gear_parameter_table),
    within :mod:`mlg_ros.messages.bounds`."""
    named = {}
    for name, value in values.items():
        if name in POINT_AXES:
            axes = POINT_AXES[name]
            seq = list(value)
            if len(seq) != 3:
                raise ParameterError(prefix + name, f"needs 3 values [{', '.join(axes)}], got {seq!r}")
            for axis, v in zip(axes, seq):
                named[f"{name}.{axis}"] = v
        else:
            named[name] = value
    return check_bounds(apply_named(GearParams(), named, prefix=prefix), prefix)


# --- messages out -----------------------------------------------------------------------------
def _point(msg, xyz):
    msg.x, msg.y, msg.z = (float(v) for v in xyz)
    return msg


def gear_parameters_msg(params: GearParams, msg: GearParameters | None = None) -> GearParameters:
    msg = msg if msg is not None else GearParameters()
    for name, field in _scalar_aliases():
        setattr(msg, name, float(getattr(params, field)))
    _point(msg.hardpoint_a, params.A)
    _point(msg.hardpoint_b, params.B)  # x, s, p in the x, y, z slots
    _point(msg.hardpoint_e, params.E)
    msg.actuator.a = float(params.actuator.a)
    msg.actuator.b = float(params.actuator.b)
    msg.actuator.psi_d = float(params.actuator.psi_d)
    msg.other_lock_knee = bool(params.other_lock_knee)
    msg.sidestays = [sidestay_msg(s) for s in params.stays[1:]]
    return msg


def sidestay_msg(stay: Sidestay, msg: SidestayMsg | None = None) -> SidestayMsg:
    """The mlg_msgs/Sidestay of one stay (B and E: x, s, p in the x, y, z slots)."""
    msg = msg if msg is not None else SidestayMsg()
    for name, field in SIDESTAY_FIELDS.items():
        value = getattr(stay, field)
        if name.startswith("hardpoint_"):
            _point(getattr(msg, name), value)
        else:
            setattr(msg, name, bool(value) if name == "other_lock_knee" else float(value))
    return msg


def sidestay_from_msg(msg: SidestayMsg, field_name: str) -> Sidestay:
    """The Sidestay of a message; ParameterError naming ``field_name.<field>`` if invalid."""
    kw = {}
    for name, field in SIDESTAY_FIELDS.items():
        value = getattr(msg, name)
        if name.startswith("hardpoint_"):
            kw[field] = tuple(_number(f"{field_name}.{name}.{axis}", getattr(value, slot))
                              for axis, slot in zip(POINT_AXES[name], "xyz"))  # fmt: skip
        elif name == "other_lock_knee":
            kw[field] = bool(value)
        else:
            kw[field] = _number(f"{field_name}.{name}", value)
    try:
        with np.errstate(all="ignore"):
            return Sidestay(**kw)
    except ParameterError as exc:
        raise ParameterError(f"{field_name}.{ros_name(exc.field)}", str(exc).split(": ", 1)[-1]) from None


def request_gear(base: GearParams, gear_toml: str, sidestays: Sequence) -> GearParams:
    """The gear a request starts from: ``gear_toml`` (if not empty) or ``base``, with stays 2..N
    replaced by ``sidestays`` (if not empty). Bounded: gear_toml at most MAX_GEAR_TOML_BYTES, at
    most MAX_STAYS stays in all; ParameterError naming the field otherwise."""
    gear = base
    if gear_toml:
        size = len(gear_toml.encode("utf-8", "surrogatepass"))
        if size > MAX_GEAR_TOML_BYTES:
            raise ParameterError("gear_toml", f"is {size} bytes long; at most {MAX_GEAR_TOML_BYTES} bytes are allowed")
        from mlg_solver.gears.gearfile import gear_from_toml_text

        try:
            with np.errstate(all="ignore"):
                gear = gear_from_toml_text(gear_toml, source="gear_toml")
        except ParameterError as exc:
            raise ParameterError("gear_toml", str(exc)) from None
        except Exception as exc:  # noqa: BLE001 - any reader failure is the request's gear_toml
            raise ParameterError("gear_toml", f"cannot be read ({type(exc).__name__}: {exc})") from None
        if gear.n_stays > MAX_STAYS:
            raise ParameterError("gear_toml", f"has {gear.n_stays} sidestays; at most {MAX_STAYS} are allowed")
    stays = list(sidestays)
    if stays:
        if len(stays) > MAX_STAYS - 1:
            raise ParameterError(
                "sidestays", f"has {len(stays)} entries (stays 2..{len(stays) + 1}); at most {MAX_STAYS - 1} are "
                f"allowed (stays 2..{MAX_STAYS}, {MAX_STAYS} in all)")  # fmt: skip
        extra = tuple(sidestay_from_msg(s, f"sidestays[{i}]") for i, s in enumerate(stays))
        gear = dataclasses.replace(gear, stays=(gear.stays[0], *extra))
    return gear


def gear_state_msg(state: GearStateData, msg: GearState | None = None) -> GearState:
    msg = msg if msg is not None else GearState()
    msg.theta1 = state.theta1
    for name in "OABCDE":
        _point(getattr(msg, f"joint_{name.lower()}"), state.joints[name])
    msg.theta2, msg.theta3, msg.theta4, msg.theta5 = state.link_angles
    _point(msg.sidestay_normal, state.sidestay_normal)
    msg.actuator_force = state.actuator_force
    msg.actuator_length = state.actuator_length
    msg.unlock_force = state.unlock_force
    all_joints = state.all_joints or state.joints
    msg.joint_names = list(all_joints)
    msg.joints = [_point(Point(), xyz) for xyz in all_joints.values()]
    msg.state_names = list(state.state_names)
    msg.state_values = array.array("d", state.state_values)
    msg.residual_norm = state.residual_norm
    msg.converged = state.converged
    return msg


def stamp_msg(msg, time_ns: int):
    msg.sec, msg.nanosec = divmod(int(time_ns), 1_000_000_000)
    return msg


def branch_point_msg(point: SweepPoint, run_id: str, time_ns: int) -> BranchPoint:
    msg = BranchPoint()
    stamp_msg(msg.stamp, time_ns)
    msg.run_id = run_id
    msg.index = int(point.index)
    msg.parameter_name = point.parameter_name
    msg.parameter_value = float(point.parameter_value)
    msg.theta1 = point.theta1
    msg.actuator_force = point.actuator_force
    msg.actuator_length = point.actuator_length
    msg.unlock_force = point.unlock_force
    gear_state_msg(point.state, msg.state)
    return msg


def fold_msg(fold: SweepFold, run_id: str) -> Fold:
    lo, hi = sorted(fold.bracket_theta1)
    return Fold(
        kind=FOLD_KINDS[fold.kind], run_id=run_id, parameter_name=fold.parameter_name,
        parameter_value=float(fold.parameter_value), theta1=fold.theta1, actuator_force=fold.actuator_force,
        actuator_length=fold.actuator_length, theta1_lo=float(lo), theta1_hi=float(hi),
        index_lo=int(fold.index_interval[0]), index_hi=int(fold.index_interval[1]), located=bool(fold.located),
    )  # fmt: skip


def summary_msg(end: SweepBranchEnd, run_id: str, gear_toml: str = "") -> BranchSummary:
    msg = BranchSummary(run_id=run_id, parameter_name=end.parameter_name, parameter_value=float(end.parameter_value),
                        gear_toml=gear_toml)  # fmt: skip
    m = end.metrics
    if m is not None:
        msg.peak_force = float(m.peak_force)
        msg.peak_kind = PEAK_KINDS.get(m.peak_kind, 0)
        msg.peak_theta1 = float(m.peak_theta1)
        msg.efficiency = float(m.efficiency)
        msg.stroke = float(m.stroke)
        msg.work = float(m.work)
    else:  # fold curves: no branch metrics
        msg.peak_force = msg.peak_theta1 = msg.efficiency = msg.stroke = msg.work = math.nan
    msg.theta1_start = float(end.theta1_start)
    msg.theta1_end = float(end.theta1_end)
    msg.actuator_length_min = float(end.actuator_length_min)
    msg.actuator_length_max = float(end.actuator_length_max)
    msg.n_points = int(end.n_points)
    msg.n_folds = int(end.n_folds)
    msg.stop_reason = f"{end.stop_reason}: {end.stop_message}" if end.stop_message else end.stop_reason
    return msg


# --- requests in ------------------------------------------------------------------------------
def solve_arguments(base: GearParams, request: SolveEquilibrium.Request) -> tuple[GearParams, dict]:
    """(GearParams, keyword arguments of mlg_solver.analysis.equilibrium.solve) of a request."""
    if request.mode not in MODE_NAMES:
        raise ParameterError("mode", f"must be one of {_choices(MODE_NAMES)}, got {request.mode}")
    mode = MODE_NAMES[request.mode]
    unlock = 0.0 if mode == "start_point" else request.unlock_force  # solved for at the start point
    params = params_from_fields(
        request_gear(base, request.gear_toml, request.sidestays), request.actuator, request.override_names,
        request.override_values, unlock_force=unlock, other_lock_knee=request.other_lock_knee,
    )  # fmt: skip
    kwargs = {"mode": mode}
    if mode == "force":
        kwargs["actuator_force"] = request.actuator_force
    return params, kwargs


def fill_solve_response(response, *, success: bool, message: str, state: GearStateData | None = None,
                        params: GearParams | None = None):  # fmt: skip
    response.success = bool(success)
    response.message = message
    if state is not None:
        gear_state_msg(state, response.state)
    if params is not None:
        gear_parameters_msg(params, response.parameters)
    return response


def sweep_spec(base: GearParams, goal: Sweep.Goal, **options) -> SweepSpec:
    """SweepSpec of a goal (``options``: ds_max, max_steps, max_members from the node)."""
    if goal.kind not in KIND_NAMES:
        raise ParameterError("kind", f"must be one of {_choices(KIND_NAMES)}, got {goal.kind}")
    kind = KIND_NAMES[goal.kind]
    if goal.unlock_mode not in UNLOCK_NAMES:
        raise ParameterError("unlock_mode", f"must be one of {_choices(UNLOCK_NAMES)}, got {goal.unlock_mode}")
    unlock = UNLOCK_NAMES[goal.unlock_mode]
    params = params_from_fields(
        request_gear(base, goal.gear_toml, goal.sidestays), goal.actuator, goal.override_names, goal.override_values,
        unlock_force=goal.unlock_force if unlock is Unlock.FIXED else 0.0, other_lock_knee=goal.other_lock_knee,
    )  # fmt: skip
    theta_from, theta_to = goal.theta1_from, goal.theta1_to
    if theta_from == 0.0 and theta_to == 0.0:
        theta_from, theta_to = DEFAULT_START, 0.0
    extra = {}
    if kind is SweepKind.FOLD_CURVE:
        if goal.fold_parameter not in FOLD_PARAMETER_NAMES:
            raise ParameterError(
                "fold_parameter", f"must be one of {_choices(FOLD_PARAMETER_NAMES)}, got {goal.fold_parameter}"
            )
        if goal.fold_kind not in FOLD_KIND_NAMES:
            raise ParameterError("fold_kind", f"must be one of {_choices(FOLD_KIND_NAMES)}, got {goal.fold_kind}")
        extra = {"fold_parameter": FOLD_PARAMETER_NAMES[goal.fold_parameter],
                 "fold_kind": FOLD_KIND_NAMES[goal.fold_kind]}  # fmt: skip
    return SweepSpec(
        kind=kind, params=params, theta1_from=theta_from, theta1_to=theta_to, unlock=unlock,
        parameter_from=goal.parameter_from, parameter_to=goal.parameter_to, parameter_step=goal.parameter_step,
        **extra, **options,
    )  # fmt: skip


# --- design goals ------------------------------------------------------------------------------
DESIGN_LIMITS = {"stroke_max": _design.DEFAULT_STROKE_MAX, "dead_length": _design.DEFAULT_DEAD_LENGTH,
                 "efficiency_min": _design.DEFAULT_EFFICIENCY_MIN}  # fmt: skip


def request_cases(gear_toml: str) -> tuple:
    """The load cases of a request's gear_toml (its ``[[case]]`` tables); () when it has none.
    Call after :func:`request_gear` (which validates and bounds the text)."""
    if not gear_toml:
        return ()
    from mlg_solver.gears.gearfile import gear_file_from_text

    try:
        return gear_file_from_text(gear_toml, source="gear_toml").cases
    except ParameterError as exc:
        raise ParameterError("gear_toml", str(exc)) from None


def _design_bounds(goal, variables) -> dict:
    """``{variable: (lo, hi)}`` of the goal's bound lists (empty lists, or NaN entries: the defaults)."""
    lists = {"lower_bounds": list(goal.lower_bounds), "upper_bounds": list(goal.upper_bounds)}
    for name, values in lists.items():
        if values and len(values) != len(variables):
            raise ParameterError(name, f"has {len(values)} entries: give none (the default boxes) or one per "
                                 f"variable ({len(variables)}: {', '.join(variables)})")  # fmt: skip
    bounds = {}
    for i, v in enumerate(variables):
        given = [lists[n][i] if lists[n] else math.nan for n in lists]
        if all(math.isnan(x) for x in given):
            continue  # the variable's default box
        default = _design.DEFAULT_BOUNDS.get(v, (math.nan, math.nan))
        bounds[v] = tuple(d if math.isnan(x) else x for x, d in zip(given, default))
        for name, x in zip(lists, bounds[v]):
            if not math.isfinite(x):
                raise ParameterError(f"{name}[{i}] ({v})", "must be finite" + (
                    "" if v in _design.DEFAULT_BOUNDS else f": {v} has no default box, give both bounds"))  # fmt: skip
    return bounds


def design_request(base: GearParams, goal: Design.Goal, *, max_variables: int) -> DesignRequest:
    """DesignRequest of a Design goal (the gear as :func:`sweep_spec` resolves a Sweep goal's);
    ParameterError naming the goal's field (``lower_bounds[1] (b)``, ``stroke_max``, ...)."""
    params = params_from_fields(request_gear(base, goal.gear_toml, goal.sidestays), goal.actuator,
                                goal.override_names, goal.override_values, other_lock_knee=goal.other_lock_knee)  # fmt: skip
    cases = request_cases(goal.gear_toml)
    variables = tuple(goal.variables) or _design.DesignSpec().variables
    if len(variables) > max_variables:
        raise ParameterError("variables", f"has {len(variables)} entries; at most {max_variables} are allowed "
                             "(design.max_variables)")  # fmt: skip
    bounds = _design_bounds(goal, variables)
    limits = {}
    for name, default in DESIGN_LIMITS.items():
        x = finite_number(name, getattr(goal, name)) if not math.isnan(getattr(goal, name)) else 0.0
        limits[name] = default if x == 0.0 else x
    try:
        spec = _design.DesignSpec(variables=variables, bounds=bounds, **limits)
        spec.check(params)
    except ParameterError as exc:
        if exc.field in variables:
            i = variables.index(exc.field)
            where = f"lower_bounds[{i}], upper_bounds[{i}]" if exc.field in bounds else f"variables[{i}]"
            raise ParameterError(f"{where} ({exc.field})", str(exc).split(": ", 1)[-1]) from None
        raise
    return DesignRequest(params, spec, tuple(cases), bool(goal.multistart))


def design_goal(request: DesignRequest, base: GearParams | None = None, *, gear_toml: str = "") -> Design.Goal:
    """The Design goal that asks a node with defaults ``base`` for ``request`` (used by clients).
    ``gear_toml``: the gear file's text to send (its [[case]] tables are the load cases); then
    ``base`` is its gear and the overrides are the differences from it."""
    goal = Design.Goal(gear_toml=gear_toml, multistart=bool(request.multistart))
    goal.override_names, values = overrides_from_params(request.params, base)
    goal.override_values = array.array("d", values)
    goal.other_lock_knee = bool(request.params.other_lock_knee)
    spec = request.spec
    goal.variables = list(spec.variables)
    goal.lower_bounds = array.array("d", [spec.bounds[v][0] for v in spec.variables])
    goal.upper_bounds = array.array("d", [spec.bounds[v][1] for v in spec.variables])
    for name in DESIGN_LIMITS:
        setattr(goal, name, float(getattr(spec, name)))
    return goal


def design_point_msg(point) -> DesignPoint:
    """DesignPoint of a :class:`mlg_solver.analysis.design.DesignPoint`."""
    act = point.params.actuator
    return DesignPoint(
        a=float(act.a), b=float(act.b), psi_d=float(act.psi_d), peak_force=float(point.peak_force),
        peak_kind=PEAK_KINDS.get(point.peak_kind, 0), peak_theta1=float(point.peak_theta1), stroke=float(point.stroke),
        efficiency=float(point.efficiency), work=float(point.work), case_name=point.case,
        variable_names=list(point.values), variable_values=[float(v) for v in point.values.values()],
    )  # fmt: skip


def design_point_dict(msg: DesignPoint) -> dict:
    """A DesignPoint message with the keys and units of `mlg design --json`'s designs (degrees)."""
    kinds = {code: kind for kind, code in PEAK_KINDS.items()}
    return {
        "a": msg.a, "b": msg.b, "psi_d_deg": math.degrees(msg.psi_d), "peak_force": msg.peak_force,
        "peak_kind": str(kinds.get(msg.peak_kind, "")), "peak_theta1_deg": math.degrees(msg.peak_theta1),
        "stroke": msg.stroke, "efficiency": msg.efficiency, "work": msg.work,
    }  # fmt: skip


def fill_design_result(msg, result) -> None:
    """The optimisation's part of a Design result from a :class:`~mlg_solver.analysis.design.DesignResult`."""
    msg.success, msg.message = bool(result.success), str(result.message)
    msg.optimum, msg.baseline = design_point_msg(result.optimum), design_point_msg(result.baseline)
    msg.constraints = [DesignConstraint(name=c.name, value=float(c.value), bound=float(c.bound), sense=c.sense,
                                        active=bool(c.active)) for c in result.constraints]  # fmt: skip
    msg.iterations, msg.n_evaluations = int(result.iterations), int(result.n_evaluations)
    msg.elapsed_s = float(result.elapsed_s)
    msg.bore, msg.rod = float(result.sizing.bore), float(result.sizing.rod)


def _gear_toml_of(params: GearParams) -> str:
    from mlg_solver.gears.gearfile import gear_to_toml

    return gear_to_toml(params)


def sweep_goal(spec: SweepSpec, base: GearParams | None = None, *, send_gear: bool = False) -> Sweep.Goal:
    """The Sweep goal that asks a node with defaults ``base`` for ``spec`` (used by clients).
    ``send_gear``: send the whole gear as ``gear_toml`` (then no overrides are needed)."""
    goal = Sweep.Goal()
    goal.kind = {v: k for k, v in KIND_NAMES.items()}[spec.kind]
    if send_gear:
        goal.gear_toml = _gear_toml_of(spec.params)
        base = spec.params
    goal.override_names, values = overrides_from_params(spec.params, base)
    goal.override_values = array.array("d", values)
    goal.other_lock_knee = bool(spec.params.other_lock_knee)
    goal.theta1_from = float(spec.theta1_from)
    goal.theta1_to = float(spec.theta1_to)
    goal.unlock_mode = {v: k for k, v in UNLOCK_NAMES.items()}[spec.unlock]
    goal.unlock_force = float(spec.params.unlock_force)
    for name in ("parameter_from", "parameter_to", "parameter_step"):
        v = getattr(spec, name)
        setattr(goal, name, 0.0 if math.isnan(v) else float(v))
    if spec.kind is SweepKind.FOLD_CURVE:
        goal.fold_parameter = {v: k for k, v in FOLD_PARAMETER_NAMES.items()}[spec.fold_parameter]
        goal.fold_kind = {v: k for k, v in FOLD_KIND_NAMES.items()}[spec.fold_kind]
    return goal


def solve_request(params: GearParams, theta1: float, mode: str = "theta", actuator_force: float = 0.0,
                  base: GearParams | None = None, *, send_gear: bool = False) -> SolveEquilibrium.Request:  # fmt: skip
    """The SolveEquilibrium request for ``solve(params, theta1, mode=..., actuator_force=...)``
    sent to a node whose defaults are ``base``; ``send_gear``: the whole gear as ``gear_toml``
    (then no overrides are needed)."""
    request = SolveEquilibrium.Request()
    if send_gear:
        request.gear_toml = _gear_toml_of(params)
        base = params
    request.mode = {v: k for k, v in MODE_NAMES.items()}[mode]
    request.theta1 = float(theta1)
    request.actuator_force = float(actuator_force)
    request.unlock_force = float(params.unlock_force)
    request.override_names, values = overrides_from_params(params, base)
    request.override_values = array.array("d", values)
    request.other_lock_knee = bool(params.other_lock_knee)
    return request


# --- generic ----------------------------------------------------------------------------------
def message_to_dict(msg):
    """A message as plain Python data (nested dicts and lists; floats as they are)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_to_dict(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple, array.array)):
        return [message_to_dict(v) for v in msg]
    if hasattr(msg, "tolist"):  # numpy arrays of fixed-size fields
        return msg.tolist()
    return msg
