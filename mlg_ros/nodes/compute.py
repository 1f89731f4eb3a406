"""What the ROS nodes compute, without ROS: equilibria and sweeps as plain data.

This module is the nodes' only way into mlg_solver and imports no rclpy and no message types,
so everything the nodes compute can be used and tested without ROS. The nodes call into it from
their callbacks (one call per request or goal) and turn its dataclasses into messages with
:mod:`mlg_ros.messages.convert`.

* :func:`solve_equilibrium`: one equilibrium (mlg_solver.analysis.equilibrium.solve) and its state.
* :class:`DesignRequest` + :func:`run_design`: actuator placement by optimisation
  (:func:`mlg_solver.analysis.design.optimise`) with a callback per SLSQP iteration and
  ``should_stop``; :func:`optimum_branch_spec`: the SweepSpec of the optimum's retraction branch.
* :func:`gear_state` / :func:`state_of_equilibrium`: the full state of one equilibrium (joints
  O..E, link angles, sidestay normal, forces, the solver's unknowns, the SI residual), as drawn
  by a replay of a recorded run.
* :class:`SweepSpec` + :func:`run_sweep`: a retraction branch, a family of branches over psi_d or
  b, or a fold curve, reported point by point through a callback (``emit``) so that a caller can
  stream, record and report progress as the points are computed, and stopped between
  continuation steps by ``should_stop``. The outcome is data (:class:`SweepOutcome`); exceptions
  (:class:`~mlg_solver.gears.params.ParameterError`) only for bad specifications, raised before anything
  is computed.

Units are SI and radians throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Callable

import numpy as np

from mlg_solver.numerics.continuation import BranchPoint as _EnginePoint
from mlg_solver.numerics.continuation import FoldPoint as _EngineFold
from mlg_solver.numerics.continuation import StopInfo as _EngineStop
from mlg_solver.analysis.cases import DEFAULT_CASE
from mlg_solver.analysis.design import DesignIteration, DesignResult, DesignSpec, optimise
from mlg_solver.analysis.equilibrium import Equilibrium, Reason, solve
from mlg_solver.gears.kinematics import P, kinematics, stay_views
from mlg_solver.gears.layout import BRANCH, IDX, VariablesView, layout_for
from mlg_solver.analysis.metrics import DEFAULT_START, Metrics, metrics_from_curve
from mlg_solver.gears.model import residual
from mlg_solver.gears.params import AssemblyError, GearParams, ParameterError, finite_number, param_vector
from mlg_solver.analysis.problem import GearProblem
from mlg_solver.analysis.retraction import branch_stream, fold_curve_run, member_params, resolve_unlock

JOINT_NAMES = ("O", "A", "B", "C", "D", "E")
BRANCH_STATE_NAMES = BRANCH.unknowns()  # the 39 unknowns of a continuation point (theta1 a state)
MAX_STAYS = 8  # sidestay assemblies a request may ask for (the messages' sequences are unbounded)


def branch_state_names(n_stays: int = 1) -> tuple[str, ...]:
    """The unknowns of a continuation point of a gear with ``n_stays`` stays (39 + 35 per further stay)."""
    return BRANCH_STATE_NAMES if n_stays == 1 else layout_for(n_stays).unknowns(BRANCH)


def joint_names(n_stays: int = 1) -> tuple[str, ...]:
    """Stay 1's joints O, A..E, then "stayN.A" .. "stayN.E" of every further stay."""
    return JOINT_NAMES + tuple(f"stay{k + 1}.{j}" for k in range(1, n_stays) for j in JOINT_NAMES[1:])
MAX_FAMILY_MEMBERS = 1000

__all__ = [
    "AssemblyError", "DesignRequest", "GearParams", "GearStateData", "ParameterError", "SweepBranchEnd", "SweepFold", "SweepKind",
    "SweepOutcome", "SweepPoint", "SweepProgress", "SweepSpec", "Unlock", "gear_state", "run_sweep",
    "solve_equilibrium", "state_of_equilibrium", "run_design", "optimum_gear", "optimum_branch_spec",
]  # fmt: skip


# --------------------------------------------------------------------------------------------
# One equilibrium state
@dataclass(frozen=True)
class GearStateData:
    """One equilibrium of the gear: everything a replay draws. SI units, radians, global frame."""

    theta1: float
    joints: dict  # stay 1's joints, name (O..E) -> (X, Y, Z) [m]
    link_angles: tuple  # theta2..theta5 [rad] in the sidestay plane
    sidestay_normal: tuple  # unit normal n [1]
    actuator_force: float  # [N]
    actuator_length: float  # [m]
    unlock_force: float  # [N]
    state_names: tuple  # the solve mode's unknowns, in the published order
    state_values: tuple
    residual_norm: float  # 2-norm of the 39 unscaled residuals (mixed m, N, N m)
    converged: bool
    all_joints: dict = field(default_factory=dict)  # every stay's joints by name (see joint_names)


def gear_state(params: GearParams, z, state_names, converged: bool, p: P | None = None) -> GearStateData:
    """GearStateData of the variables ``z`` (the gear's layout order; the 41 published ones for one
    stay) for ``params``. Joints, link angles and the normal are those of the first stay
    (``all_joints``: every stay's); the residual norm is over every equation of the gear. ``p``:
    the first stay's :class:`P` view."""
    z = np.asarray(z, dtype=float)
    layout = layout_for(params.n_stays)
    index = layout.index
    p = p or P.of(params)
    theta = float(z[IDX["theta1"]])
    nan3 = (math.nan,) * 3
    all_joints = {name: nan3 for name in joint_names(params.n_stays)}
    normal = nan3
    if math.isfinite(theta):
        views = [p] + (list(stay_views(params))[1:] if params.n_stays > 1 else [])
        for k, view in enumerate(views):
            kin = kinematics(np.array(theta), view)
            if k == 0:
                normal = tuple(float(x) for x in kin.frame.n)
            for name in JOINT_NAMES if k == 0 else JOINT_NAMES[1:]:
                all_joints[name if k == 0 else f"stay{k + 1}.{name}"] = tuple(float(x) for x in kin.joints[name])
    joints = {name: all_joints[name] for name in JOINT_NAMES}
    r = math.nan
    if np.all(np.isfinite(z)):
        r = float(np.linalg.norm(residual(z, param_vector(params), layout)))
    return GearStateData(
        theta1=theta,
        joints=joints,
        link_angles=tuple(float(z[IDX[f"theta{i}"]]) for i in range(2, 6)),
        sidestay_normal=normal,
        actuator_force=float(z[IDX["F_act"]]),
        actuator_length=float(z[IDX["L_act"]]),
        unlock_force=float(z[IDX["F_unlock"]]),
        state_names=tuple(state_names),
        state_values=tuple(float(z[index[n]]) for n in state_names),
        residual_norm=r,
        converged=bool(converged),
        all_joints=all_joints,
    )


def state_of_equilibrium(eq: Equilibrium) -> GearStateData:
    """GearStateData of an :class:`mlg_solver.analysis.equilibrium.Equilibrium`."""
    return gear_state(eq.params, eq.z, tuple(eq.states()), eq.converged)


def solve_equilibrium(params: GearParams, theta1: float, *, mode: str = "theta", actuator_force=None,
                      tol: float = 1e-10, max_iter: int = 30,
                      other_roots: bool = False) -> tuple[Equilibrium, GearStateData]:  # fmt: skip
    """:func:`mlg_solver.analysis.equilibrium.solve` and the state of its result (ParameterError on bad input).

    Floating-point warnings (overflow in the kinematics of absurd geometries, say) are silenced:
    such inputs end as a ParameterError or a failed result with its reason, not as log noise."""
    with np.errstate(all="ignore"):
        eq = solve(params, theta1, mode=mode, actuator_force=actuator_force, tol=tol, max_iter=max_iter,
                   other_roots=other_roots)  # fmt: skip
        return eq, state_of_equilibrium(eq)


def honest_outcome(eq: Equilibrium, state: GearStateData) -> tuple[bool, str]:
    """(success, message) of a solve as a node reports it: success only if the solve converged
    (scaled residual within tolerance, every variable finite: :func:`solve`) and every number of
    the reported state (joints, normal, forces, unknowns, SI residual) is finite too."""
    if not eq.converged:
        return False, f"{eq.reason.value}: {eq.message}"
    numbers = [state.theta1, *state.link_angles, *state.sidestay_normal, state.actuator_force,
               state.actuator_length, state.unlock_force, *state.state_values, state.residual_norm,
               *(x for xyz in state.all_joints.values() for x in xyz)]  # fmt: skip
    bad = sum(1 for x in numbers if not math.isfinite(x))
    if bad:
        return False, f"{Reason.NEWTON_FAILED.value}: not a valid solution: {bad} non-finite numbers in the state"
    return True, eq.message


# --------------------------------------------------------------------------------------------
# Sweeps
class SweepKind(str, Enum):
    BRANCH = "branch"
    FAMILY_PSI_D = "family_psi_d"
    FAMILY_B = "family_b"
    FOLD_CURVE = "fold_curve"


class Unlock(str, Enum):
    FIXED = "fixed"  # F_unlock = params.unlock_force along the branch
    FROM_START_POINT = "start"  # F_unlock held at its start-point value (F_act = 0 at the start)


_finite = finite_number  # ParameterError naming the field unless a finite number


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep request. Field names follow mlg_msgs/action/Sweep's goal.

    ``params`` is the base parameter set; its ``unlock_force`` is the fixed unlock force of
    ``unlock = FIXED``. For families, ``parameter_from/to/step`` give the members (psi_d [rad] or
    b [m]); for fold curves ``parameter_from`` is the start value, ``parameter_to`` the end value
    and ``parameter_step`` is not used (the engine's step control chooses the steps).
    """

    kind: SweepKind
    params: GearParams = field(default_factory=GearParams)
    theta1_from: float = DEFAULT_START
    theta1_to: float = 0.0
    unlock: Unlock = Unlock.FIXED
    parameter_from: float = math.nan
    parameter_to: float = math.nan
    parameter_step: float = math.nan
    fold_parameter: str = "psi_d"  # "psi_d" | "b" (fold curves)
    fold_kind: str = "maximum"  # "maximum" | "minimum" (fold curves)
    ds_max: float = 0.05  # largest scaled continuation step
    max_steps: int = 2000  # continuation step budget per branch
    max_members: int = MAX_FAMILY_MEMBERS

    def __post_init__(self):
        object.__setattr__(self, "kind", SweepKind(self.kind))
        object.__setattr__(self, "unlock", Unlock(self.unlock))
        if not isinstance(self.params, GearParams):
            raise ParameterError("params", f"must be GearParams, got {type(self.params).__name__}")
        t0 = _finite("theta1_from", self.theta1_from)
        t1 = _finite("theta1_to", self.theta1_to)
        if not 0.0 < t0 < math.pi / 2:
            raise ParameterError("theta1_from", f"must be in (0, 90) deg, got {math.degrees(t0):.6g} deg")
        if not 0.0 <= t1 < t0:
            raise ParameterError(
                "theta1_to",
                f"must be in [0, theta1_from) = [0, {math.degrees(t0):.6g}) deg, got {math.degrees(t1):.6g} deg",
            )
        if not (_finite("ds_max", self.ds_max) > 0):
            raise ParameterError("ds_max", f"must be > 0, got {self.ds_max!r}")
        if int(self.max_steps) != self.max_steps or not self.max_steps >= 1:
            raise ParameterError("max_steps", f"must be a positive integer, got {self.max_steps!r}")
        if self.kind is SweepKind.BRANCH:
            return
        if self.kind is SweepKind.FOLD_CURVE:
            if self.fold_parameter not in ("psi_d", "b"):
                raise ParameterError("fold_parameter", f"must be psi_d or b, got {self.fold_parameter!r}")
            if self.fold_kind not in ("maximum", "minimum"):
                raise ParameterError("fold_kind", f"must be maximum or minimum, got {self.fold_kind!r}")
            a = _finite("parameter_from", self.parameter_from)
            b = _finite("parameter_to", self.parameter_to)
            if a == b:
                raise ParameterError("parameter_to", f"must differ from parameter_from ({a!r})")
            for name, v in (("parameter_from", a), ("parameter_to", b)):
                self._check_member(name, v)
            return
        self.values()  # families: validates the range and every member

    @property
    def parameter_name(self) -> str:
        """The family / fold-curve parameter ("psi_d" or "b"); empty for a single branch."""
        return {SweepKind.BRANCH: "", SweepKind.FAMILY_PSI_D: "psi_d", SweepKind.FAMILY_B: "b"}.get(
            self.kind, self.fold_parameter
        )

    def _check_member(self, name, value):
        try:
            member_params(self.params, self.parameter_name, value)
        except ParameterError as exc:
            unit = "rad" if self.parameter_name == "psi_d" else "m"
            raise ParameterError(name, f"{self.parameter_name} = {value!r} {unit} is invalid: {exc}") from None

    def values(self) -> list[float]:
        """Family members: parameter_from, parameter_from +- parameter_step, ... up to parameter_to."""
        if self.kind not in (SweepKind.FAMILY_PSI_D, SweepKind.FAMILY_B):
            return []
        a = _finite("parameter_from", self.parameter_from)
        b = _finite("parameter_to", self.parameter_to)
        step = _finite("parameter_step", self.parameter_step)
        if not step > 0:
            raise ParameterError("parameter_step", f"must be > 0, got {step!r}")
        count = math.floor(abs(b - a) / step * (1 + 1e-12) + 1e-9) + 1
        if count > self.max_members:
            raise ParameterError(
                "parameter_step",
                f"gives {count} family members from {a!r} to {b!r}; at most {self.max_members} are allowed",
            )
        sign = 1.0 if b >= a else -1.0
        values = [a + sign * k * step for k in range(count)]
        for k, v in ((0, values[0]), (count - 1, values[-1])):
            self._check_member("parameter_from" if k == 0 else "parameter_to", v)
        return values

    def branches_total(self) -> int:
        return len(self.values()) if self.kind in (SweepKind.FAMILY_PSI_D, SweepKind.FAMILY_B) else 1


@dataclass(frozen=True)
class SweepPoint(VariablesView):
    """One computed point: a branch point, or a point of a fold curve (then itself a fold)."""

    branch: int  # member index (0 for a branch and a fold curve)
    index: int  # step index along the branch, 0 at the start point
    parameter_name: str
    parameter_value: float  # [rad for psi_d, m for b]; nan for a single branch
    params: GearParams = field(repr=False)  # the member's parameters (F_unlock as used)
    z: np.ndarray = field(repr=False)  # the 41 variables
    state: GearStateData = field(repr=False)


@dataclass(frozen=True)
class SweepFold:
    """A fold (local maximum or minimum of F_act in Theta1) found on a branch."""

    branch: int
    parameter_name: str
    parameter_value: float
    kind: str  # "maximum" | "minimum"
    theta1: float  # [rad]
    actuator_force: float  # [N]
    actuator_length: float  # [m]
    bracket_theta1: tuple  # [rad] at the two bracketing branch points
    index_interval: tuple  # indices of the two bracketing branch points
    located: bool


@dataclass(frozen=True)
class SweepBranchEnd:
    """A branch (or the fold curve) is complete: its metrics and why it ended."""

    branch: int
    parameter_name: str
    parameter_value: float
    n_points: int
    n_folds: int
    stop_reason: str  # the engine's reason (state_bound, cancelled, ...) or the fold curve's end
    stop_message: str
    reached_end: bool  # a branch: reached theta1_to; a fold curve: ended regularly
    metrics: Metrics | None  # None for fold curves
    theta1_start: float
    theta1_end: float
    actuator_length_min: float
    actuator_length_max: float
    details: dict = field(default_factory=dict)  # fold curves: cusps and the end point


@dataclass(frozen=True)
class SweepProgress:
    """Something is running that produces no points for a while (feedback only)."""

    branch: int
    phase: str


@dataclass(frozen=True)
class SweepOutcome:
    success: bool
    reason: str  # "completed", "cancelled", "incomplete"
    message: str
    n_points: int
    n_folds: int
    branches_done: int
    branches_total: int
    parameters: GearParams = field(repr=False)  # the base set, F_unlock as used


Event = SweepPoint | SweepFold | SweepBranchEnd | SweepProgress


class _Counter:
    def __init__(self):
        self.points = 0
        self.folds = 0
        self.branches = 0


def run_sweep(spec: SweepSpec, emit: Callable[[Event], None],
              should_stop: Callable[[], bool] = lambda: False) -> SweepOutcome:  # fmt: skip
    """Run ``spec``, calling ``emit`` with every SweepPoint, SweepFold and SweepBranchEnd as soon
    as it is computed (and SweepProgress before long phases without points). ``should_stop`` is
    polled between continuation steps (and between family members); a stopped sweep returns
    ``reason = "cancelled"`` with everything computed so far already emitted.
    """
    count = _Counter()
    total = spec.branches_total()
    unlock_force = resolve_unlock(spec.params, spec.unlock.value, spec.theta1_from)
    base = spec.params.replace(unlock_force=unlock_force)

    def outcome(success, reason, message):
        return SweepOutcome(success, reason, message, count.points, count.folds, count.branches, total, base)

    if spec.kind is SweepKind.FOLD_CURVE:
        end = _fold_curve(spec, base, emit, should_stop, count)
        if end.stop_reason == "cancelled":
            return outcome(False, "cancelled", f"cancelled after {count.points} fold-curve points")
        return outcome(end.reached_end, "completed" if end.reached_end else "incomplete", end.stop_message)

    members = [(0, "", math.nan, base)] if spec.kind is SweepKind.BRANCH else [
        (k, spec.parameter_name, v, member_params(base, spec.parameter_name, v)) for k, v in enumerate(spec.values())
    ]
    failed = []
    for k, name, value, params in members:
        if should_stop():
            return outcome(False, "cancelled",
                           f"cancelled after {count.branches} of {total} branches, {count.points} points")  # fmt: skip
        try:
            end = _branch(spec, k, name, value, params, emit, should_stop, count)
        except ParameterError as exc:
            if spec.kind is SweepKind.BRANCH:
                raise
            failed.append(f"branch {k} ({name} = {value:.6g}): {exc}")
            continue
        if end.stop_reason == "cancelled":
            return outcome(
                False, "cancelled", f"cancelled during branch {k + 1} of {total}, after {count.points} points"
            )
        if not end.reached_end:
            failed.append(f"branch {k}{f' ({name} = {value:.6g})' if name else ''}: {end.stop_message}")
    if failed:
        text = f"{len(failed)} of {total} branches did not reach theta1_to: " + "; ".join(failed)
        return outcome(False, "incomplete", text)
    return outcome(
        True, "completed",
        f"{total} branch{'es' if total != 1 else ''} computed: {count.points} points, {count.folds} folds",
    )  # fmt: skip


def _branch(spec, k, name, value, params, emit, should_stop, count) -> SweepBranchEnd:
    """One branch (or family member) from :func:`mlg_solver.analysis.retraction.branch_stream`,
    the runner of ``mlg branch``: its BranchPoint / FoldPoint / StopInfo items become SweepPoint /
    SweepFold / SweepBranchEnd events as they arrive.

    Family members run this too, one continuation each: ``retraction.family``'s exact rescaling
    gives F_act and L_act on a shared angle grid, not the per-point full states (the 39 unknowns,
    continuation indices, fold index intervals) that BranchPoint messages and recorded bags carry.
    """
    emit(SweepProgress(k, "start point"))
    stream = branch_stream(params, spec.theta1_from, spec.theta1_to, "fixed", spec.ds_max, spec.max_steps, should_stop)
    try:
        head = next(stream)
    except ParameterError as exc:  # named in the goal's terms (the library says "from", "to")
        if exc.field in ("from", "to", "from/to"):
            field = {"to": "theta1_to"}.get(exc.field, "theta1_from")
            raise ParameterError(field, str(exc).split(": ", 1)[-1]) from None
        raise
    problem = head.problem
    p_run = problem.params
    p_num = P.of(p_run)  # the first stay's view, computed once per branch
    names = branch_state_names(p_run.n_stays)
    theta, force, length, maxima, folds = [], [], [], [], 0
    stop = None
    for item in stream:
        if isinstance(item, _EnginePoint):
            z = problem.z(item.u, item.lam)
            state = gear_state(p_run, z, names, True, p_num)
            point = SweepPoint(k, item.index, name, value, p_run, z, state)
            theta.append(point.theta1)
            force.append(point.actuator_force)
            length.append(point.actuator_length)
            count.points += 1
            emit(point)
        elif isinstance(item, _EngineFold):
            z = problem.z(item.u, item.lam)
            i, j = item.index_interval
            fold = SweepFold(
                k, name, value, item.kind, float(z[IDX["theta1"]]), float(item.lam), float(z[IDX["L_act"]]),
                (theta[i], theta[j]), (int(i), int(j)), bool(item.located),
            )  # fmt: skip
            if fold.kind == "maximum" and fold.located:
                maxima.append((fold.theta1, fold.actuator_force))
            folds += 1
            count.folds += 1
            emit(fold)
        elif isinstance(item, _EngineStop):
            stop = item
    if theta:
        t_end = theta[-1]
        metrics = metrics_from_curve(p_run, np.array(theta), np.array(force), spec.theta1_from, t_end,
                                     p_run.unlock_force, maxima)  # fmt: skip
        l_min, l_max = min(length), max(length)
    else:  # Newton failed at the start point
        t_end, metrics, l_min, l_max = math.nan, None, math.nan, math.nan
    reached = stop.reason.value == "state_bound" and abs(t_end - spec.theta1_to) < 1e-9
    end = SweepBranchEnd(
        k, name, value, len(theta), folds, stop.reason.value, stop.message, reached, metrics,
        spec.theta1_from, t_end, l_min, l_max,
    )  # fmt: skip
    count.branches += 1
    emit(end)
    return end


def _fold_curve(spec, base, emit, should_stop, count) -> SweepBranchEnd:
    vary = spec.fold_parameter
    problem = GearProblem(base)  # maps a fold-curve state (u, v, F_act) back to the 41 variables
    n = problem.n
    theta, length = [], []

    def on_point(item):
        x = np.asarray(item.u)
        mu = float(item.lam)
        params = member_params(base, vary, mu)
        z = problem.z(x[:n], float(x[2 * n]))
        point = SweepPoint(0, item.index, vary, mu, params, z, gear_state(params, z, branch_state_names(params.n_stays), True))
        theta.append(point.theta1)
        length.append(point.actuator_length)
        count.points += 1
        emit(point)

    emit(SweepProgress(0, "locating the first fold"))
    fc = fold_curve_run(
        spec.params, vary, spec.parameter_from, spec.parameter_to, spec.fold_kind, spec.theta1_from, spec.theta1_to,
        spec.unlock.value, ds_max=spec.ds_max, max_steps=spec.max_steps, should_stop=should_stop, on_point=on_point,
    )  # fmt: skip
    reason = fc.end.get("reason", "")
    message = fc.end.get("message", "")
    if fc.cusps:
        message += "; cusps at " + ", ".join(
            f"(psi_d = {c['psi_d_deg']:.6g} deg, b = {c['b']:.6g} m, theta1 = {c['theta1_deg']:.6g} deg, "
            f"F_act = {c['actuator_force']:.6g} N)"
            for c in fc.cusps
        )
    reached = reason in ("param_bound", "left_retraction_range", "event") and len(theta) > 0
    nan = math.nan
    end = SweepBranchEnd(
        0, vary, nan, len(theta), 0, reason, message, reached, None,
        theta[0] if theta else nan, theta[-1] if theta else nan,
        min(length) if length else nan, max(length) if length else nan,
        {"cusps": list(fc.cusps), "end": dict(fc.end)},
    )  # fmt: skip
    count.branches += 1
    emit(end)
    return end



# --------------------------------------------------------------------------------------------
# Actuator design (mlg_solver.analysis.design)
@dataclass(frozen=True)
class DesignRequest:
    """A validated Design goal: the starting gear, the problem, its load cases (none: the gear's
    own loads) and whether to start from a coarse grid's best cells too."""

    params: GearParams
    spec: DesignSpec
    cases: tuple = ()
    multistart: bool = False


def run_design(request: DesignRequest, on_iteration: Callable[[DesignIteration], None] | None = None,
               should_stop: Callable[[], bool] | None = None, max_iter: int = 100) -> DesignResult:  # fmt: skip
    """:func:`mlg_solver.analysis.design.optimise` of ``request`` (``max_iter`` SLSQP iterations
    per start); ParameterError for a problem the library refuses (e.g. a case whose branch does
    not reach the end of the range)."""
    with np.errstate(all="ignore"):
        return optimise(request.params, request.spec, request.cases, multistart=request.multistart,
                        max_iter=max_iter, on_iteration=on_iteration, should_stop=should_stop)  # fmt: skip


def optimum_gear(request: DesignRequest, result: DesignResult) -> GearParams:
    """The optimum design under its enveloping load case (the loads its peak force is from)."""
    cases = {c.name: c for c in (request.cases or (DEFAULT_CASE,))}
    return cases[result.optimum.case].apply(result.optimum.params)


def optimum_branch_spec(request: DesignRequest, result: DesignResult, **options) -> SweepSpec:
    """The retraction branch of the optimum over the design's range (``options``: ds_max, max_steps)."""
    return SweepSpec(SweepKind.BRANCH, params=optimum_gear(request, result), theta1_from=request.spec.theta_start,
                     theta1_to=request.spec.theta_end, **options)  # fmt: skip
