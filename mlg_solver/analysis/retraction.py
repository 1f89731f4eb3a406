"""The gear's continuation runs: retraction branches, families, fold curves, other parameters.

* :func:`branch_stream` / :func:`compute_branch`: the retraction from a start angle (default
  89.5 deg, before the dead point of docs/model.md) to 0 deg, continued in F_act with Theta1 as a state, through
  folds, by :mod:`mlg_solver.numerics.continuation` on the full 39-equation model. F_unlock fixed (default
  0) or held at its start-point value (``unlock="start"``, the paper's curves, which start at
  F_act = 0).
* :func:`family`: branches over psi_d or b. The sidestay's positions and internal forces do not
  depend on the actuator, so F_act of another design at the same state is exactly
  M_req / (b sin psi); members are evaluated on the branch's angles plus a uniform grid, and their
  folds are located by Newton on the extended system of the full model (``method="continue"``
  runs the engine for every member instead; a test shows both agree).
* :func:`fold_curve_run`: the locus of maxima or minima of F_act continued in (psi_d, F_act) or
  (b, F_act) on the extended system, with cusps and where the locus leaves the retraction range.
* :func:`parameter_stream`: continuation in any other parameter from a converged point.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from mlg_solver.numerics.continuation import (
    BranchPoint,
    ContinuationOptions,
    CuspPoint,
    EventPoint,
    FoldPoint,
    StopInfo,
    continuation,
    fold_curve,
)
from mlg_solver.analysis.equilibrium import solve
from mlg_solver.gears.kinematics import actuator_length, actuator_lever
from mlg_solver.gears.layout import IDX
from mlg_solver.analysis.metrics import DEFAULT_START, Metrics, metrics_from_curve, start_point_unlock_force, work
from mlg_solver.gears.params import GearParams, ParameterError
from mlg_solver.analysis.problem import GearProblem, ParameterPath
from mlg_solver.gears.statics import statics


@dataclass(frozen=True)
class GearFold:
    """A fold of a retraction branch: a local maximum or minimum of F_act."""

    kind: str  # "maximum" | "minimum"
    theta1: float  # [rad]
    actuator_force: float  # [N]
    actuator_length: float  # [m]
    located: bool
    bracket_theta1: tuple  # [rad] Theta1 at the two bracketing branch points
    index_interval: tuple
    z: np.ndarray = field(repr=False, default=None)
    null_vector: np.ndarray = field(repr=False, default=None)
    parameter_value: float = math.nan  # psi_d [rad] or b [m] for family members


@dataclass
class RetractionBranch:
    params: GearParams
    unlock_force: float
    theta1: np.ndarray  # [rad]
    actuator_force: np.ndarray  # [N]
    actuator_length: np.ndarray  # [m]
    z: np.ndarray  # (m, 41) all variables
    folds: list
    metrics: Metrics
    stop_reason: str
    stop_message: str
    n_newton: int
    elapsed_s: float
    theta_start: float
    theta_end: float

    def reached(self, theta_end: float) -> bool:
        """Whether the branch ran to ``theta_end`` [rad] (it stopped at that bound, not short of it)."""
        return self.stop_reason == "state_bound" and abs(self.theta_end - theta_end) < 1e-9


def _branch_options(pr: GearProblem, theta_start, theta_end, ds_max=0.05, max_steps=2000, **kw):
    lo, hi = sorted((theta_end, theta_start))
    return ContinuationOptions(
        ds=min(0.02, ds_max), ds_max=ds_max, u_scale=pr.u_scale(), lam_scale=pr.lam_scale(),
        residual_scale=tuple(1.0 / pr.w), state_bounds=((pr.index("theta1"), lo, hi),),
        max_steps=max_steps, **kw,
    )  # fmt: skip


def _check_range(theta_start, theta_end):
    for name, v in (("from", theta_start), ("to", theta_end)):
        if not math.isfinite(v):
            raise ParameterError(name, f"must be finite, got {v!r}")
    if not (0.0 <= theta_end < theta_start < math.pi / 2):
        raise ParameterError(
            "from/to",
            f"need 0 <= to < from < 90 deg, got from = {math.degrees(theta_start):.6g}, "
            f"to = {math.degrees(theta_end):.6g} deg",
        )


@dataclass(frozen=True)
class BranchRun:
    """What a run continues: the first item of :func:`branch_stream` and :func:`parameter_stream`."""

    problem: GearProblem
    unlock_force: float  # [N], the first stay's
    parameter: str = "F_act"  # the continuation parameter


def resolve_unlock(params: GearParams, unlock, theta_start) -> float:
    """F_unlock [N] of a run: ``"fixed"`` (params.unlock_force), ``"start"`` or a number."""
    if unlock == "fixed":
        return params.unlock_force
    if unlock == "start":
        return start_point_unlock_force(params, theta_start)
    return float(unlock)


def branch_stream(
    params: GearParams | None = None,
    theta_start: float = DEFAULT_START,
    theta_end: float = 0.0,
    unlock="fixed",
    ds_max: float = 0.05,
    max_steps: int = 2000,
    should_stop=None,
):
    """Generator of the engine's items (BranchPoint, FoldPoint, StopInfo) along the retraction.

    Raises ParameterError (before yielding) on bad input; numerical trouble ends in a StopInfo.
    The first item yielded is a :class:`BranchRun` (the GearProblem and the unlock force [N] of the
    run), so callers can map u back to every variable.
    """
    params = params or GearParams()
    _check_range(theta_start, theta_end)
    fu = resolve_unlock(params, unlock, theta_start)
    p_run = params.replace(unlock_force=fu)
    start = solve(p_run, theta_start)
    if not start.converged:
        raise ParameterError("from", f"no equilibrium at the start angle: {start.message}")
    pr = GearProblem(p_run)
    opts = _branch_options(pr, theta_start, theta_end, ds_max, max_steps)
    act = p_run.actuator
    iu = pr.index("theta1")
    towards_retracted = np.zeros(pr.n + 1)  # orients the first tangent: Theta1 decreasing
    towards_retracted[iu] = -1.0

    def length(u, lam):
        return float(actuator_length(u[iu], act.a, act.b, act.psi_d))

    yield BranchRun(pr, fu)
    yield from continuation(
        pr, pr.state_of(start.z), start.actuator_force, opts, tangent=towards_retracted,
        monitors={"actuator_length": length, "theta1": lambda u, lam: float(u[iu])}, should_stop=should_stop,
    )  # fmt: skip


def _gear_fold(pr: GearProblem, f: FoldPoint, bracket) -> GearFold:
    z = pr.z(f.u, f.lam)
    return GearFold(
        f.kind, float(z[IDX["theta1"]]), float(f.lam), float(z[IDX["L_act"]]), bool(f.located),
        bracket, tuple(f.index_interval), z, np.asarray(f.null_vector),
    )  # fmt: skip


def compute_branch(params=None, theta_start=DEFAULT_START, theta_end=0.0, unlock="fixed", ds_max=0.05,
                   max_steps=2000, should_stop=None, on_point=None) -> RetractionBranch:  # fmt: skip
    """Consume :func:`branch_stream` into a :class:`RetractionBranch` (with metrics).

    ``on_point(item)`` is called for every BranchPoint and FoldPoint (progress, streaming)."""
    params = params or GearParams()
    t0 = time.perf_counter()
    it = branch_stream(params, theta_start, theta_end, unlock, ds_max, max_steps, should_stop)
    head = next(it)
    pr, fu = head.problem, head.unlock_force
    zs, folds, stop = [], [], None
    for item in it:
        if isinstance(item, BranchPoint):
            zs.append(pr.z(item.u, item.lam))
        elif isinstance(item, FoldPoint):
            i, j = item.index_interval
            folds.append(_gear_fold(pr, item, (float(zs[i][IDX["theta1"]]), float(zs[j][IDX["theta1"]]))))
        elif isinstance(item, StopInfo):
            stop = item
        if on_point is not None and isinstance(item, (BranchPoint, FoldPoint)):
            on_point(item)
    z = np.array(zs)
    theta, F, L = z[:, IDX["theta1"]], z[:, IDX["F_act"]], z[:, IDX["L_act"]]
    t_end = float(theta[-1])
    maxima = [(f.theta1, f.actuator_force) for f in folds if f.kind == "maximum" and f.located]
    met = metrics_from_curve(pr.params, theta, F, theta_start, t_end, fu, maxima)
    return RetractionBranch(
        pr.params, fu, theta, F, L, z, folds, met, stop.reason.value, stop.message, stop.n_newton_total,
        time.perf_counter() - t0, theta_start, t_end,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Families over an actuator parameter
@dataclass
class FamilyMember:
    value: float  # psi_d [rad] or b [m]
    theta1: np.ndarray
    actuator_force: np.ndarray
    actuator_length: np.ndarray
    folds: list
    metrics: Metrics


@dataclass
class Family:
    vary: str  # "psi_d" | "b"
    members: list
    base: RetractionBranch
    method: str
    elapsed_s: float


def member_params(params: GearParams, vary, value: float) -> GearParams:
    """The gear with ``vary`` ("psi_d" [rad], "b" [m] or a ParameterPath) at ``value``."""
    if isinstance(vary, ParameterPath):
        return vary.gear_at(params, float(value))
    if vary == "psi_d":
        return params.with_actuator(psi_d=float(value))
    if vary == "b":
        return params.with_actuator(b=float(value))
    raise ParameterError("vary", f"must be psi_d or b, got {vary!r}")


@dataclass
class RescaleSamples:
    """Closed-form statics on a branch's angles plus a uniform grid, shared by every design that
    differs only in the actuator (family members, design candidates, explored designs): each
    rescales the required moment exactly (:func:`rescaled_members`)."""

    base: RetractionBranch
    theta: np.ndarray  # descending [rad]
    z: np.ndarray
    required_moment: np.ndarray
    _work: tuple | None = field(default=None, repr=False, compare=False)  # (mechanism, work [J])

    def work(self, params: GearParams) -> float:
        """The actuator work [J] of ``params`` (at the samples' unlock force) over the samples'
        range. It does not depend on the actuator, so designs that differ only in it share one
        integral: computed once per samples and mechanism."""
        mechanism = params.replace(actuator=self.base.params.actuator)
        if self._work is None or self._work[0] != mechanism:
            w = work(params, self.base.theta_start, float(self.theta[-1]), self.base.unlock_force)
            self._work = (mechanism, w)
        return self._work[1]


def rescale_samples(params, theta_start, theta_end, unlock, n_grid=721, base=None) -> RescaleSamples:
    base = base or compute_branch(params, theta_start, theta_end, unlock)
    fu = base.unlock_force
    grid = np.linspace(theta_start, base.theta_end, n_grid)
    theta = np.unique(np.concatenate([base.theta1, grid]))[::-1]
    st = statics(theta, params.replace(unlock_force=fu), fu)
    return RescaleSamples(base, theta, st.z, st.required_moment)


def _member(params, vary, v, smp: RescaleSamples, locate=True) -> FamilyMember:
    return _members(params, vary, [v], smp, locate)[0]


def _fold_brackets(F):
    """Indices i where F (sampled along decreasing Theta1) has an extremum in [i, i + 2]."""
    dF = np.diff(F)
    idx = np.nonzero(np.sign(dF[:-1]) * np.sign(dF[1:]) < 0)[0]
    return [(int(i), "maximum" if dF[i] > 0 else "minimum") for i in idx]


def _fold_measure(p_run, fu, t, a, b, psi, h=1e-20):
    """M_req' lever - M_req lever' at (real) angles ``t`` [rad] (the sign of dF_act/dTheta1 times
    lever^2), by a complex step through the closed-form statics."""
    m = statics(t + 1j * h, p_run, fu).required_moment
    lev = actuator_lever(t + 1j * h, a, b, psi)
    return (m.imag * lev.real - m.real * lev.imag) / h


def _bisect_folds(p_run, fu, lo, hi, a, b, psi, tol=1e-13):
    """Vectorised bisection of dF_act/dTheta1 = 0 on [lo, hi] (any signs at the ends)."""
    glo = _fold_measure(p_run, fu, lo, a, b, psi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        gm = _fold_measure(p_run, fu, mid, a, b, psi)
        left = np.sign(gm) == np.sign(glo)
        lo = np.where(left, mid, lo)
        glo = np.where(left, gm, glo)
        hi = np.where(left, hi, mid)
        if np.max(hi - lo) < tol:
            break
    return 0.5 * (lo + hi)


def _refine_folds(p_run, fu, lo, hi, a, b, psi, tol=1e-13, d=1e-5, max_iter=60):
    """dF_act/dTheta1 = 0 on [lo, hi] for many (bracket, design) pairs at once.

    F_act = M_req(Theta1) / lever(Theta1; a, b, psi) with M_req from the closed-form statics
    (exact solutions of the 39 equations); g = M_req' lever - M_req lever' (complex step through
    them) is solved by safeguarded Newton: g' by a central difference of g (step ``d``, all three
    angles of every pair in one statics evaluation), steps leaving the bracket replaced by
    bisection, the bracket kept by the sign of g. Converged when a step is below ``tol`` (then
    the error is at rounding level). Brackets without a sign change of g (none in practice) keep
    the plain bisection.
    """
    lo, hi = np.array(lo, float), np.array(hi, float)
    a, b, psi = (np.broadcast_to(np.asarray(x, float), lo.shape) for x in (a, b, psi))
    n = lo.size
    if n == 0:
        return 0.5 * (lo + hi)
    g_end = _fold_measure(p_run, fu, np.concatenate([lo, hi]), np.tile(a, 2), np.tile(b, 2), np.tile(psi, 2))
    glo, ghi = g_end[:n], g_end[n:]
    ok = (np.sign(glo) * np.sign(ghi) < 0) & np.isfinite(glo) & np.isfinite(ghi)
    root = np.empty(n)
    if not np.all(ok):
        bad = ~ok
        root[bad] = _bisect_folds(p_run, fu, lo[bad], hi[bad], a[bad], b[bad], psi[bad], tol)
    idx = np.nonzero(ok)[0]
    lo, hi, slo = lo[idx], hi[idx], np.sign(glo[idx])
    a, b, psi = a[idx], b[idx], psi[idx]
    x = 0.5 * (lo + hi)
    off = np.array([-d, 0.0, d])[:, None]
    for _ in range(max_iter):
        if not idx.size:
            break
        m = idx.size
        gg = _fold_measure(p_run, fu, (x + off).ravel(), np.tile(a, 3), np.tile(b, 3), np.tile(psi, 3)).reshape(3, m)
        g, dg = gg[1], (gg[2] - gg[0]) / (2 * d)
        left = np.sign(g) == slo
        lo, hi = np.where(left, x, lo), np.where(left, hi, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = -g / dg
        inside = np.isfinite(step) & (x + step > lo) & (x + step < hi)
        mid = 0.5 * (lo + hi)
        # a step below tol: x is the root to rounding (a step out of the bracket then only says
        # that g(x) is at its rounding level)
        converged = (np.abs(step) < tol) | (g == 0)
        done = converged | (hi - lo < tol)
        xn = np.where(inside, x + step, np.where(converged, x, mid))
        root[idx[done]] = xn[done]
        keep = ~done
        idx, x, lo, hi, slo, a, b, psi = (v[keep] for v in (idx, xn, lo, hi, slo, a, b, psi))
    if idx.size:  # not converged (not seen): finish by bisection
        root[idx] = _bisect_folds(p_run, fu, lo, hi, a, b, psi, tol)
    return root


def _members(params, vary, values, smp: RescaleSamples, locate=True) -> list:
    p_run = params.replace(unlock_force=smp.base.unlock_force)
    pms = [member_params(p_run, vary, v) for v in values]
    return rescaled_members(pms, values, smp, locate)


def rescaled_members(pms, values, smp: RescaleSamples, locate=True) -> list:
    """Family members of designs ``pms`` (GearParams at the samples' unlock force that differ
    from each other only in the actuator geometry; ``values`` their psi_d or b), all at once:
    every design rescales the shared required moment, every fold of every design is located in
    one batch, and the work (independent of the actuator) is integrated once per samples."""
    fu = smp.base.unlock_force
    theta = smp.theta
    if not pms:
        return []
    p_run = pms[0]
    rows = []
    for v, pm in zip(values, pms):
        act = pm.actuator
        F = smp.required_moment / actuator_lever(theta, act.a, act.b, act.psi_d)
        L = actuator_length(theta, act.a, act.b, act.psi_d)
        rows.append((v, pm, F, L, _fold_brackets(F) if locate else []))
    # locate every fold of every member at once
    br = [(k, i, kind) for k, (_, _, _, _, bl) in enumerate(rows) for i, kind in bl]
    if br:
        k_idx = np.array([b_[0] for b_ in br])
        i_idx = np.array([b_[1] for b_ in br])
        acts = [rows[k][1].actuator for k in k_idx]
        a = np.array([x.a for x in acts])
        b = np.array([x.b for x in acts])
        psi = np.array([x.psi_d for x in acts])
        lo, hi = theta[i_idx + 2], theta[i_idx]
        roots = _refine_folds(p_run, fu, lo, hi, a, b, psi)
        st = statics(roots, p_run, fu)
        F_r = st.required_moment / actuator_lever(roots, a, b, psi)
        L_r = actuator_length(roots, a, b, psi)
    folds = [[] for _ in rows]
    for j, (k, i, kind) in enumerate(br):
        z = st.z[j].copy()
        z[IDX["F_act"]], z[IDX["L_act"]] = F_r[j], L_r[j]
        folds[k].append(GearFold(kind, float(roots[j]), float(F_r[j]), float(L_r[j]), True,
                                 (float(theta[i]), float(theta[i + 2])), (i, i + 2), z, None, rows[k][0]))  # fmt: skip
    out = []
    t_start, t_end = smp.base.theta_start, float(theta[-1])
    w = smp.work(p_run)  # the same for every design: integral of M_req dTheta1
    for (v, pm, F, L, _), fl in zip(rows, folds):
        maxima = [(f.theta1, f.actuator_force) for f in fl if f.kind == "maximum"]
        met = metrics_from_curve(pm, theta, F, t_start, t_end, fu, maxima, work_value=w, length=L)
        out.append(FamilyMember(v, theta, F, L, fl, met))
    return out


def family(params=None, vary="psi_d", values=(), theta_start=DEFAULT_START, theta_end=0.0, unlock="fixed",
           method="rescale", n_grid=721, should_stop=None, on_member=None) -> Family:  # fmt: skip
    """Retraction branches for each value of psi_d [rad] or b [m] (see module docstring)."""
    params = params or GearParams()
    values = [float(v) for v in values]
    if not values:
        raise ParameterError("values", "need at least one value")
    if method not in ("rescale", "continue"):
        raise ParameterError("method", f"must be rescale or continue, got {method!r}")
    for v in values:  # validate every member before computing anything
        member_params(params, vary, v)
    t0 = time.perf_counter()
    members = []
    base = None
    smp = None
    if method == "rescale":
        smp = rescale_samples(params, theta_start, theta_end, unlock, n_grid)
        base = smp.base
    if method == "rescale":
        members = _members(params, vary, values, smp)
        for m in members:
            if on_member is not None:
                on_member(m)
    for v in values if method == "continue" else ():
        if should_stop is not None and should_stop():
            break
        br = compute_branch(member_params(params, vary, v), theta_start, theta_end, unlock, should_stop=should_stop)
        base = base or br
        m = FamilyMember(v, br.theta1, br.actuator_force, br.actuator_length, br.folds, br.metrics)
        members.append(m)
        if on_member is not None:
            on_member(m)
    return Family(vary, members, base, method, time.perf_counter() - t0)


# --------------------------------------------------------------------------------------------
# Fold curves in two parameters
@dataclass
class FoldCurve:
    vary: str  # "psi_d", "b" or a ParameterPath's name
    kind_start: str
    psi_d: np.ndarray  # [rad]
    b: np.ndarray  # [m]
    theta1: np.ndarray  # [rad]
    actuator_force: np.ndarray  # [N]
    kind: list  # per point: "maximum" | "minimum"
    cusps: list  # dicts
    end: dict  # where and why it stopped
    n_newton: int
    elapsed_s: float
    mu: np.ndarray = field(default_factory=lambda: np.array([]))  # the varied value per point (SI)


def fold_curve_run(params=None, vary="psi_d", start=None, stop=None, kind="maximum", theta_start=DEFAULT_START,
                   theta_end=0.0, unlock="fixed", ds_max=0.05, max_steps=1000, through_cusp=True,
                   should_stop=None, on_point=None, samples=None, start_fold=None) -> FoldCurve:  # fmt: skip
    """Continue the locus of ``kind`` folds from parameter value ``start`` towards ``stop``.

    ``vary`` = "psi_d" (values in rad), "b" (m) or a :class:`ParameterPath` (its mu). The run starts at the first value, from
    ``start`` towards ``stop`` on a grid, where a fold of that kind exists, and ends at ``stop``,
    where the locus leaves the retraction range (Theta1 = theta_end or theta_start), or at a cusp
    when ``through_cusp`` is False. ``samples`` (from a family) and ``start_fold`` (a located
    GearFold at ``start``) skip the search for the first fold.
    """
    params = params or GearParams()
    path = vary if isinstance(vary, ParameterPath) else None
    if path is None and vary not in ("psi_d", "b"):
        raise ParameterError("vary", f"must be psi_d, b or a ParameterPath, got {vary!r}")
    if kind not in ("maximum", "minimum"):
        raise ParameterError("kind", f"must be maximum or minimum, got {kind!r}")
    _check_range(theta_start, theta_end)
    for name, v in (("from", start), ("to", stop)):
        if v is None or not math.isfinite(float(v)):
            raise ParameterError(name, f"must be a finite value, got {v!r}")
        member_params(params, vary, v)
    if start == stop:
        raise ParameterError("to", "must differ from --from")
    t0 = time.perf_counter()
    fu = resolve_unlock(params, unlock, theta_start)
    p_run = params.replace(unlock_force=fu)
    # first value with a fold of this kind, scanning from start towards stop (closed form), then
    # located on the full model
    found = (float(start), start_fold) if start_fold is not None else None
    for v in np.linspace(start, stop, 60) if found is None and path is not None else ():
        cands = [f for f in compute_branch(member_params(p_run, path, float(v)), theta_start, theta_end, fu).folds
                 if f.kind == kind and f.located]  # fmt: skip
        if cands:
            found = (float(v), cands[0])
            break
    smp = samples if (samples is not None or found or path) else rescale_samples(p_run, theta_start, theta_end, fu)
    for v in np.linspace(start, stop, 60) if found is None and path is None else ():
        m = _member(p_run, vary, float(v), smp, locate=False)
        dF = np.diff(m.actuator_force)
        sign = np.sign(dF[:-1]) * np.sign(dF[1:]) < 0
        want = (dF[:-1] > 0) if kind == "maximum" else (dF[:-1] < 0)
        if np.any(sign & want):
            cands = [f for f in _member(p_run, vary, float(v), smp).folds if f.kind == kind and f.located]
            if cands:
                found = (float(v), cands[0])
                break
    mu_name = vary
    vary_name = path.name if path is not None else vary
    if found is None:
        return FoldCurve(vary_name, kind, np.array([]), np.array([]), np.array([]), np.array([]), [], [],
                         {"reason": "no_fold", "message": f"no {kind} fold for {vary} between the limits"},
                         0, time.perf_counter() - t0)  # fmt: skip
    mu0, f0 = found
    pm0 = member_params(p_run, vary, mu0)
    pr2 = GearProblem(pm0, second=mu_name)
    lo, hi = sorted((start, stop))
    t_lo, t_hi = sorted((theta_start, theta_end))
    iu = pr2.index("theta1")
    opts = ContinuationOptions(
        ds=0.01, ds_max=ds_max, u_scale=pr2.u_scale(), lam_scale=path.scale if path else max(abs(mu0), 0.05),
        residual_scale=tuple(1.0 / pr2.w), state_bounds=((iu, t_lo, t_hi),),
        lam_min=lo, lam_max=hi, max_steps=max_steps,
    )  # fmt: skip
    direction = 1 if stop > start else -1
    n = pr2.n
    psi, bb, th, F, kinds, cusps, mus = [], [], [], [], [], [], []
    end = {}
    n_newton = 0
    stream = fold_curve(pr2, pr2.state_of(f0.z), f0.actuator_force, f0.null_vector, mu0, opts, direction=direction,
                        fold_lam_scale=pr2.lam_scale(), stop_at_cusp=not through_cusp,
                        should_stop=should_stop)  # fmt: skip
    act0 = pm0.actuator
    for item in stream:
        if isinstance(item, BranchPoint):
            x = item.u
            mu = float(item.lam)
            mus.append(mu)
            psi.append(mu if vary == "psi_d" else act0.psi_d)
            bb.append(mu if vary == "b" else act0.b)
            th.append(float(x[iu]))
            F.append(float(x[2 * n]))
            a = item.monitors.get("normal_form_coefficient", math.nan)
            kinds.append("maximum" if a > 0 else "minimum")
            if on_point is not None:
                on_point(item)
        elif isinstance(item, CuspPoint):
            cusps.append({
                "psi_d_deg": math.degrees(item.mu if vary == "psi_d" else act0.psi_d),
                "b": item.mu if vary == "b" else act0.b, "mu": float(item.mu),
                "theta1_deg": math.degrees(float(item.u[iu])), "actuator_force": float(item.lam),
                "located": bool(item.located), "kind_before": item.kind_before, "kind_after": item.kind_after,
            })  # fmt: skip
        elif isinstance(item, StopInfo):
            n_newton = item.n_newton_total
            reason = item.reason.value
            if reason == "state_bound" and th:
                where = "Theta1 = 0 (retracted end)" if abs(th[-1] - t_lo) < 1e-9 else "Theta1 = start angle"
                reason = "left_retraction_range"
                msg = f"the fold locus leaves the retraction range at {where}"
            else:
                msg = item.message
            end = {
                "reason": reason, "message": msg,
                "psi_d_deg": math.degrees(psi[-1]) if psi else None, "b": bb[-1] if bb else None,
                "theta1_deg": math.degrees(th[-1]) if th else None, "actuator_force": F[-1] if F else None,
            }  # fmt: skip
    return FoldCurve(vary_name, kind, np.array(psi), np.array(bb), np.array(th), np.array(F), kinds, cusps, end,
                     n_newton, time.perf_counter() - t0, np.array(mus))  # fmt: skip


# --------------------------------------------------------------------------------------------
def parameter_stream(params: GearParams, name: str, theta1: float, lam_min=-math.inf, lam_max=math.inf,
                     direction=1, ds_max=0.05, max_steps=500, should_stop=None):  # fmt: skip
    """Continuation in any numeric parameter (SI) or F_unlock, with Theta1 fixed and F_act free,
    from the equilibrium at ``theta1``. Yields the engine's items after a :class:`BranchRun`, like
    :func:`branch_stream`."""
    eq = solve(params, theta1)
    if not eq.converged:
        raise ParameterError("theta1", f"no equilibrium to start from: {eq.message}")
    pr = GearProblem(params, parameter=name, fixed_vars=("theta1", "F_unlock"))
    pr.z0[IDX["theta1"]] = theta1
    from mlg_solver.gears.params import PARAM_INDEX, param_vector

    lam0 = float(eq.z[IDX[name]]) if name in IDX else float(param_vector(params)[PARAM_INDEX[name]])
    opts = ContinuationOptions(ds=0.01, ds_max=ds_max, u_scale=pr.u_scale(), lam_scale=pr.lam_scale(),
                               residual_scale=tuple(1.0 / pr.w), lam_min=lam_min, lam_max=lam_max,
                               max_steps=max_steps)  # fmt: skip
    yield BranchRun(pr, params.unlock_force, name)
    yield from continuation(pr, pr.state_of(eq.z), lam0, opts, direction=direction, should_stop=should_stop)


__all__ = [
    "GearFold", "RetractionBranch", "branch_stream", "compute_branch", "Family", "FamilyMember", "family",
    "FoldCurve", "fold_curve_run", "parameter_stream", "EventPoint", "BranchRun", "member_params",
    "RescaleSamples", "rescale_samples", "rescaled_members",
]  # fmt: skip
