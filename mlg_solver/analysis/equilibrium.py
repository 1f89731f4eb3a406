"""Equilibrium at one point, in any solve mode: the explicit free/fixed choice of the 41 quantities.

``solve(params, theta1)`` (Theta1 given, F_act free) starts from the closed-form kinematics and
the eliminated force system (:mod:`mlg_solver.gears.statics`) and polishes with Newton on the full
39 x 39 system; ``mode="force"`` gives F_act and frees Theta1; ``mode="start_point"`` sets
F_act = M = 0 and frees F_unlock (paper Sec. 2.4). Failures and singular points come back as an
:class:`Equilibrium` with ``converged = False`` and a :class:`Reason`, never as garbage numbers.
Bad parameters raise :class:`~mlg_solver.gears.params.ParameterError` before anything is solved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from mlg_solver.gears.kinematics import check_gear_assembly, frame, kinematics, stay_views
from mlg_solver.gears.layout import IDX, MODES, Mode, VariablesView, layout_for
from mlg_solver.gears.model import GearModel
from mlg_solver.numerics.newton import newton
from mlg_solver.gears.params import GearParams, ParameterError
from mlg_solver.gears.statics import statics

DEAD_POINT_DET = 2e-3  # |sin| of a stay's knee angle below which the point is called singular
NEAR_DEAD_POINT_DET = 0.05  # ... below which the result carries a warning
UNLOCK_NO_WORK = 1e-6  # [relative to L1] unlock lever below which the start point is singular
THETA_RANGE = (-math.pi / 2, math.pi / 2)


class Reason(str, Enum):
    CONVERGED = "converged"
    NEWTON_FAILED = "newton_failed"
    DEAD_POINT = "dead_point"
    UNLOCK_NO_WORK = "unlock_no_work"
    FRAME_SINGULAR = "frame_singular"
    NO_SOLUTION = "no_solution"


@dataclass(frozen=True)
class Equilibrium(VariablesView):
    """One solved (or failed) equilibrium. Forces in N, lengths in m, angles in rad."""

    converged: bool
    mode: str
    reason: Reason
    message: str
    z: np.ndarray  # every variable of the gear, in its GearLayout order (41 for one stay)
    residual_norm: float  # scaled inf-norm of the residuals (dimensionless)
    iterations: int
    params: GearParams = field(repr=False)
    warnings: tuple = ()
    other_theta1: tuple = ()  # mode "force" with other_roots: the other roots [rad], nearest the guess first

    @property
    def layout(self):
        return layout_for(self.params.n_stays)

    def states(self) -> dict[str, float]:
        """The unknowns of this mode, by name, in the published order."""
        L = self.layout
        return {n: float(self.z[L.index[n]]) for n in L.unknowns(MODES[self.mode])}

    def stay_joints(self) -> list[dict[str, np.ndarray]]:
        """Per stay: joints O, A, B, C, D, E [m], global frame."""
        th = np.array(self.theta1)
        return [{n: np.asarray(v) for n, v in kinematics(th, p).joints.items()} for p in stay_views(self.params)]

    def joints(self) -> dict[str, np.ndarray]:
        """The first stay's joints (O, A, B, C, D, E)."""
        return self.stay_joints()[0]

    def variables(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.layout.variable_names, self.z)}


def _check_theta(theta1):
    if theta1 is None:
        raise ParameterError("theta1", "is required")
    try:
        t = float(theta1)
    except (TypeError, ValueError):
        raise ParameterError("theta1", f"must be a number, got {theta1!r}") from None
    if not math.isfinite(t):
        raise ParameterError("theta1", f"must be finite, got {theta1!r}")
    lo, hi = THETA_RANGE
    if not lo <= t <= hi:
        raise ParameterError(
            "theta1", f"must be in [{math.degrees(lo):.0f}, {math.degrees(hi):.0f}] deg, got {math.degrees(t):.6g} deg"
        )
    return t


class System:
    """The square system of one mode: unknown vector x <-> every variable z (generated derivatives)."""

    def __init__(self, params: GearParams, mode: Mode, z_fixed: np.ndarray):
        self.params = params
        self.model = GearModel(params)
        self.layout = self.model.layout
        self.mode = mode
        self.cols = self.layout.unknown_indices(mode)
        self.z_fixed = np.array(z_fixed, dtype=float)
        self.w = self.model.scale
        self._last = (None, None)

    def embed(self, x):
        z = self.z_fixed.copy()
        z[self.cols] = x
        return z

    def _eval(self, x):
        if self._last[0] is not None and np.array_equal(self._last[0], x):
            return self._last[1]
        r, jz, _ = self.model.jacobian(self.embed(x))
        self._last = (np.array(x), (r, jz[:, self.cols]))
        return self._last[1]

    def fun(self, x):
        return self._eval(x)[0]

    def jac(self, x):
        return self._eval(x)[1]


def _max_step(layout, cols):
    """Componentwise Newton step bound: 0.2 rad on angles, 0.5 m on positions, none on forces."""
    out = []
    for c in cols:
        name = layout.variable_names[c].split(".")[-1]
        out.append(0.2 if name.startswith("theta") else (0.5 if name[0] in "XYZ" or name == "L_act" else np.inf))
    return np.array(out)


def solve(
    params: GearParams | None = None,
    theta1: float | None = None,
    *,
    mode: str = "theta",
    actuator_force: float | None = None,
    guess: "Equilibrium | np.ndarray | None" = None,
    tol: float = 1e-10,
    max_iter: int = 30,
    other_roots: bool = False,
) -> Equilibrium:
    """Equilibrium of the gear.

    mode ``"theta"``: ``theta1`` [rad] given, F_act free (F_unlock = ``params.unlock_force``).
    mode ``"force"``: ``actuator_force`` [N] given, Theta1 free: the root of F_act(Theta1) =
    ``actuator_force`` nearest the guess ``theta1`` (:func:`force_roots`); ``other_roots``: the other
    roots are kept in ``Equilibrium.other_theta1`` and named in a warning.
    mode ``"start_point"``: ``theta1`` given, F_act = 0 and M = 0, F_unlock free.
    ``guess``: a nearby :class:`Equilibrium` (or 41-vector) to start Newton from instead of the
    closed form.
    """
    params = params or GearParams()
    if mode not in ("theta", "force", "start_point"):
        raise ParameterError("mode", f"must be one of theta, force, start_point; got {mode!r}")
    m = MODES[mode]
    t = _check_theta(theta1)
    layout = layout_for(params.n_stays)
    IDX = layout.index
    if mode == "start_point" and params.moment != 0:
        raise ParameterError("moment", f"must be 0 at the start point (F_act = M = 0), got {params.moment!r}")
    if mode == "force":
        if actuator_force is None or not math.isfinite(float(actuator_force)):
            raise ParameterError("actuator_force", f"must be a finite force [N] in force mode, got {actuator_force!r}")
    warnings = []
    others = ()
    if guess is not None or mode == "force":
        check_gear_assembly(np.array(t), params)
    if guess is not None:
        z0 = np.array(guess.z if isinstance(guess, Equilibrium) else guess, dtype=float)
        if z0.shape != (layout.n_variables,):
            raise ParameterError("guess", f"must have {layout.n_variables} entries, got shape {z0.shape}")
        if mode != "force":
            z0[IDX["theta1"]] = t
    elif mode == "force":
        roots, note = force_roots(params, float(actuator_force), t)
        if not roots:
            z = np.full(layout.n_variables, np.nan)
            z[IDX["F_act"]] = float(actuator_force)
            z[IDX["F_unlock"]] = params.unlock_force
            return Equilibrium(False, mode, Reason.NO_SOLUTION, note, z, math.nan, 0, params)
        t_root, others = roots[0], tuple(roots[1:])
        if others and other_roots:
            warnings.append(
                "other equilibria with this force at Theta1 = "
                + ", ".join(f"{math.degrees(o):.4f}" for o in others)
                + " deg (the one nearest the guess is returned)"
            )
        z0 = statics(np.array([t_root]), params).z[0]
    else:
        st = statics(np.array([t]), params, start_point=(mode == "start_point"))
        check_gear_assembly(np.array(t), params, st.kins)
        z0 = st.z[0]
    if mode == "theta":
        z0[IDX["F_unlock"]] = params.unlock_force
    elif mode == "force":
        z0[IDX["F_unlock"]] = params.unlock_force
        z0[IDX["F_act"]] = float(actuator_force)
    else:
        z0[IDX["F_act"]] = 0.0
    sysm = System(params, m, z0)
    x0 = z0[sysm.cols]
    if not np.all(np.isfinite(x0)):
        x0 = np.nan_to_num(x0, nan=0.0, posinf=0.0, neginf=0.0)
    res = newton(sysm.fun, sysm.jac, x0, sysm.w, tol=tol, max_iter=max_iter, max_step=_max_step(layout, sysm.cols))
    z = sysm.embed(res.x)
    reason = Reason.CONVERGED if res.converged else Reason.NEWTON_FAILED
    message = res.message
    # Singular points: say so instead of returning numbers that mean nothing.
    zt = z[IDX["theta1"]]
    dets = []  # (|sin(knee angle)|, which) of every stay's sidestay and lockstay
    for k in range(params.n_stays):
        pre, stay = layout.stay_prefix(k), ("" if params.n_stays == 1 else f"stay {k + 1} ")
        th = {i: z[IDX[f"{pre}theta{i}"]] for i in range(2, 6)}
        dets += [(abs(math.sin(th[3] - th[2])), stay + "sidestay"), (abs(math.sin(th[5] - th[4])), stay + "lockstay")]
    det, which = min(dets)
    fr_margin = min(float(frame(np.array(zt), sv).frame_margin) for sv in stay_views(params))
    unlock_lever = (
        float(statics(np.array([zt]), params, 0.0).unlock_lever[0]) if mode == "start_point" else math.inf
    )
    deg = math.degrees(zt)
    if fr_margin < 1e-8:
        reason = Reason.FRAME_SINGULAR
        message = (
            f"sidestay plane normal is parallel to the global Y axis at Theta1 = {deg:.6g} deg: "
            "the paper's local frame is singular there"
        )
    elif det < DEAD_POINT_DET:
        reason = Reason.DEAD_POINT
        message = (
            f"singular: Theta1 = {deg:.6g} deg is at the deployed dead point ({which} straight, "
            f"|sin(knee angle)| = {det:.2e}); the required force grows like (90 deg - Theta1)^(-1/2) there. "
            "Start from a partially retracted angle (e.g. 89.5 deg) or apply an unlock force"
        )
    elif abs(unlock_lever) < UNLOCK_NO_WORK * params.L1:
        reason = Reason.UNLOCK_NO_WORK
        message = (
            f"singular: at Theta1 = {deg:.6g} deg the unlock force does no virtual work "
            f"(lever {unlock_lever:.2e} m), so it cannot hold the gear with F_act = 0"
        )
    elif res.converged:
        message = f"converged in {res.iterations} Newton iterations"
        if det < NEAR_DEAD_POINT_DET:
            warnings.append(
                f"near the deployed dead point (|sin(knee angle)| = {det:.3g}): the force is very sensitive to Theta1"
            )
        if abs(unlock_lever) < 1e-2 * params.L1:
            warnings.append(
                f"near the angle where the unlock force does no virtual work (lever {unlock_lever:.3g} m)"
            )
    ok = res.converged and reason == Reason.CONVERGED
    if ok and not (np.all(np.isfinite(z)) and res.residual_norm <= tol):  # honest: no inf/NaN "solutions"
        ok, reason = False, Reason.NEWTON_FAILED
        message = (f"not a valid solution: scaled residual {res.residual_norm:.3g} (tolerance {tol:.3g}), "
                   f"{int(np.sum(~np.isfinite(z)))} non-finite variables")  # fmt: skip
    if reason in (Reason.DEAD_POINT, Reason.UNLOCK_NO_WORK, Reason.FRAME_SINGULAR):
        # the free force and the internal forces mean nothing at a singular point
        free_force = [c for c in sysm.cols if layout.variable_names[c].split(".")[-1][0] in "FG"]
        z[free_force] = np.nan
    if warnings:
        message += "; warning: " + "; ".join(warnings)
    return Equilibrium(ok, mode, reason, message, z, res.residual_norm, res.iterations, params, tuple(warnings),
                       others if other_roots else ())


def unlock_no_work_angle(params: GearParams, lo=math.radians(60), hi=math.radians(89.9)) -> float | None:
    """Theta1 [rad] in (lo, hi) where the unlock force does no virtual work (start-point singular)."""
    th = np.linspace(lo, hi, 400)
    lev = statics(th, params).unlock_lever
    idx = np.nonzero(np.sign(lev[:-1]) * np.sign(lev[1:]) < 0)[0]
    if not len(idx):
        return None
    a, b = th[idx[-1]], th[idx[-1] + 1]
    fa = lev[idx[-1]]
    for _ in range(60):
        mid = 0.5 * (a + b)
        fm = float(statics(np.array([mid]), params).unlock_lever[0])
        if np.sign(fm) == np.sign(fa):
            a, fa = mid, fm
        else:
            b = mid
    return 0.5 * (a + b)


def force_roots(params, target, guess, n_grid=721, rounds=4, sub=32):
    """Strut angles [rad] with F_act(Theta1) = ``target`` on the assembling part of [0, 89.99] deg
    (closed form), nearest ``guess`` first; or (empty, message) if there is none.

    Every sign change of F_act - target on a grid of ``n_grid`` angles brackets a root; all
    brackets are narrowed together, ``rounds`` times, by a grid of ``sub`` + 1 angles inside each
    (one vectorised closed-form evaluation per round), to a width of
    89.99 deg / (n_grid - 1) / sub^rounds (about 1e-7 deg), and the root is the secant's zero in
    the last bracket. Newton on the full system polishes it afterwards. One rule for ``mlg solve --force`` and the solver node.
    """
    F_ACT = layout_for(params.n_stays).index["F_act"]

    def g(theta):
        st = statics(theta.ravel(), params)
        return np.where(st.assembles & np.isfinite(st.z[:, F_ACT]), st.z[:, F_ACT] - target, np.nan), st

    th = np.linspace(0.0, math.radians(89.99), n_grid)
    gv, st = g(th)
    idx = np.nonzero((gv[:-1] * gv[1:] <= 0) & np.isfinite(gv[:-1]) & np.isfinite(gv[1:]))[0]
    if not len(idx):
        ok = np.isfinite(gv)
        Fo = st.z[ok, F_ACT]
        rng = f"[{Fo.min():.6g}, {Fo.max():.6g}] N" if len(Fo) else "empty"
        return [], (f"no equilibrium with F_act = {target:.6g} N for Theta1 in [0, 89.99] deg "
                    f"(F_act ranges over {rng} there)")  # fmt: skip
    a, b, ga, gb = th[idx], th[idx + 1], gv[idx], gv[idx + 1]
    t = np.linspace(0.0, 1.0, sub + 1)
    rows = np.arange(len(a))
    for _ in range(rounds):
        grid = a[:, None] + (b - a)[:, None] * t[None, :]  # one row per bracket
        gg = g(grid)[0].reshape(grid.shape)
        change = (gg[:, :-1] * gg[:, 1:] <= 0) & np.isfinite(gg[:, :-1]) & np.isfinite(gg[:, 1:])
        keep = change.any(axis=1)  # a bracket whose ends only just assemble may lose its root
        j = np.argmax(change, axis=1)
        a, ga = np.where(keep, grid[rows, j], a), np.where(keep, gg[rows, j], ga)
        b, gb = np.where(keep, grid[rows, j + 1], b), np.where(keep, gg[rows, j + 1], gb)
    with np.errstate(invalid="ignore", divide="ignore"):  # last step: the secant in the bracket
        r = np.where(gb != ga, a - ga * (b - a) / (gb - ga), 0.5 * (a + b))
    r = np.where((r >= a) & (r <= b), r, 0.5 * (a + b))
    roots = sorted({round(float(x), 12) for x in r}, key=lambda r: abs(r - guess))
    return roots, ""

