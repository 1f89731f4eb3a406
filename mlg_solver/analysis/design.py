"""Actuator placement by optimisation: the smallest enveloping peak force under the designer's limits.

Variables: the actuator's (a, b, psi_d) and optionally hardpoint coordinates (``A_Y``,
``stay2.B_s``, ...), each in a box. The peak force of a design under a load case is the largest of
its candidates (start, retracted hold, the largest interior maximum fold), and the enveloping peak
the largest over the cases; the problem is posed in epigraph form,

    minimise t  subject to  F_kc(x) <= t             for every case k and candidate c,
                            stroke(x) <= S_max,
                            L_act(retracted) >= stroke + dead length   (the actuator fits),
                            W_k >= eta_min F_kc stroke  (efficiency W / (F_peak stroke) >= eta_min),
                            c_lo <= (a + b) tan(psi_d) <= c_hi           (Q in its box; P and Q's
                            a by the variable bounds), every stay assembles over the range,

and solved by SLSQP (scipy) with the exact gradients of :mod:`~mlg_solver.analysis.sensitivity`
(the envelope theorem at folds, partials at the ends), from the baseline and from the best few
designs of a coarse grid. Designs that differ only in the actuator share each case's closed-form
required moment (the exact rescaling of :mod:`~mlg_solver.analysis.retraction`); a hardpoint
variable recomputes it (closed-form statics) at each new design. When the largest interior
maximum does not exist, its candidate is the larger end value (a redundant constraint).

:func:`grid_search` is the brute-force check on the paper's (b, psi_d) problem, :func:`pareto`
the front of peak force against stroke by the epsilon-constraint method, continued in S_max.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
from scipy.optimize import minimize

from mlg_solver.analysis.cases import DEFAULT_CASE
from mlg_solver.analysis.metrics import DEFAULT_START, PeakKind
from mlg_solver.analysis.retraction import rescaled_members, RescaleSamples, rescale_samples
from mlg_solver.analysis.sensitivity import ACTUATOR_NAMES, force_partials, length_partials, work_partials
from mlg_solver.analysis.sizing import ActuatorSizing, SizingInputs, size_actuator
from mlg_solver.gears.kinematics import actuator_length
from mlg_solver.gears.layout import layout_for
from mlg_solver.gears.params import GearParams, ParameterError, param_vector, params_from_vector
from mlg_solver.gears.statics import statics

PAPER_L1 = 2.90
# Defaults, stated in the docs and in every result (SI; psi_d in rad)
DEFAULT_STROKE_MAX = 0.40  # [m]
DEFAULT_DEAD_LENGTH = 0.10  # [m] closed length of the actuator beyond its stroke (end fittings, gland, piston)
DEFAULT_EFFICIENCY_MIN = 0.70  # [1]
DEFAULT_BOUNDS = {
    "a": (0.10, 0.60),  # [m] Q's vertical offset above O
    "b": (0.10 * PAPER_L1, 0.35 * PAPER_L1),  # [m] P along the strut: the paper's range, 10 % to 35 % of L1
    "psi_d": (math.radians(1.0), math.radians(60.0)),  # [rad]
}
DEFAULT_C_BOUNDS = (0.0, 1.5)  # [m] Q's horizontal offset c = (a + b) tan(psi_d)
ACTIVE_TOL = 1e-6  # a constraint is active when its slack is below this fraction of its scale


@dataclass(frozen=True)
class DesignSpec:
    """What to optimise and the limits (SI units, psi_d in rad). ``bounds`` maps every variable to
    (lo, hi); actuator variables default to :data:`DEFAULT_BOUNDS`, hardpoints need a box."""

    variables: tuple = ("a", "b", "psi_d")
    bounds: dict = field(default_factory=dict)
    stroke_max: float = DEFAULT_STROKE_MAX
    dead_length: float = DEFAULT_DEAD_LENGTH
    efficiency_min: float = DEFAULT_EFFICIENCY_MIN
    c_bounds: tuple = DEFAULT_C_BOUNDS
    theta_start: float = DEFAULT_START
    theta_end: float = 0.0

    def __post_init__(self):
        if not self.variables or len(set(self.variables)) != len(self.variables):
            raise ParameterError("variables", f"need distinct names, got {self.variables!r}")
        bounds = {}
        for v in self.variables:
            if v in self.bounds:
                lo, hi = (float(x) for x in self.bounds[v])
            elif v in DEFAULT_BOUNDS:
                lo, hi = DEFAULT_BOUNDS[v]
            else:
                raise ParameterError(v, "a hardpoint variable needs a box: give its bounds LO:HI")
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ParameterError(v, f"bounds must be finite with lo < hi, got ({lo!r}, {hi!r})")
            if v == "psi_d" and not (0 < lo and hi < math.pi / 2):
                raise ParameterError("psi_d", "bounds must lie in (0, 90) deg")
            if v in ("a", "b") and not lo > 0:
                raise ParameterError(v, f"lower bound must be > 0 m, got {lo!r}")
            bounds[v] = (lo, hi)
        extra = set(self.bounds) - set(self.variables)
        if extra:
            raise ParameterError(sorted(extra)[0], "has bounds but is not a design variable")
        object.__setattr__(self, "bounds", bounds)
        for name in ("stroke_max", "dead_length"):
            if not getattr(self, name) > 0:
                raise ParameterError(name, f"must be > 0 m, got {getattr(self, name)!r}")
        if not 0 <= self.efficiency_min < 1:
            raise ParameterError("efficiency_min", f"must be in [0, 1), got {self.efficiency_min!r}")
        lo, hi = self.c_bounds
        if not lo < hi:
            raise ParameterError("c_bounds", f"need lo < hi, got {self.c_bounds!r}")

    def check(self, params: GearParams):
        layout = layout_for(params.n_stays)
        for v in self.variables:
            if v not in layout.param_index:
                raise ParameterError(v, "unknown design variable; use a, b, psi_d or a hardpoint such as A_Y, stay2.B_s")

    def as_dict(self) -> dict:
        """The limits, JSON-ready (angles in deg)."""
        return {
            "variables": list(self.variables),
            "bounds": {(v + "_deg" if v == "psi_d" else v): [math.degrees(x) if v == "psi_d" else x for x in b]
                       for v, b in self.bounds.items()},
            "stroke_max": self.stroke_max, "dead_length": self.dead_length, "efficiency_min": self.efficiency_min,
            "c_bounds": list(self.c_bounds),
            "range_deg": [math.degrees(self.theta_start), math.degrees(self.theta_end)],
        }  # fmt: skip


@dataclass(frozen=True)
class DesignPoint:
    """One design's enveloping metrics (those of the case with the largest peak)."""

    params: GearParams
    values: dict  # design variable -> value (SI)
    peak_force: float  # [N]
    peak_kind: PeakKind
    peak_theta1: float  # [rad]
    stroke: float  # [m]
    efficiency: float  # [1]
    work: float  # [J]
    case: str  # the enveloping case
    retracted_length: float  # [m] L_act at the end of the range
    peak_compression: float  # [N] largest -F_act over the cases (>= 0)
    case_peaks: dict  # case name -> peak force [N]

    def as_dict(self) -> dict:
        act = self.params.actuator
        return {
            "a": act.a, "b": act.b, "psi_d_deg": math.degrees(act.psi_d), "peak_force": self.peak_force,
            "peak_kind": str(self.peak_kind), "peak_theta1_deg": math.degrees(self.peak_theta1),
            "stroke": self.stroke, "efficiency": self.efficiency, "work": self.work,
        }  # fmt: skip


@dataclass(frozen=True)
class ConstraintState:
    name: str
    value: float  # the constrained quantity (SI)
    bound: float
    sense: str  # "<=" | ">="
    active: bool


@dataclass(frozen=True)
class DesignResult:
    success: bool
    message: str
    optimum: DesignPoint
    baseline: DesignPoint
    constraints: tuple  # ConstraintState
    spec: DesignSpec
    iterations: int
    n_evaluations: int
    elapsed_s: float
    sizing: ActuatorSizing
    grid_best: object = None  # GridResult when asked


@dataclass
class _CaseData:
    name: str
    unlock_force: float
    samples: RescaleSamples  # the case's required moment on its angles (hardpoints of the baseline)
    gear: GearParams  # the baseline gear under the case, at its unlock force


class DesignEvaluator:
    """Metrics, constraints and their exact gradients of designs x (values of ``spec.variables``)."""

    def __init__(self, params: GearParams, spec: DesignSpec, cases=()):
        spec.check(params)
        self.params, self.spec = params, spec
        self.cases = tuple(cases) or (DEFAULT_CASE,)
        self.layout = layout_for(params.n_stays)
        self.vec = param_vector(params)
        self.idx = [self.layout.param_index[v] for v in spec.variables]
        self.hardpoints = any(v not in ACTUATOR_NAMES for v in spec.variables)
        self.data = []
        for c in self.cases:
            pc = c.apply(params)
            smp = rescale_samples(pc, spec.theta_start, spec.theta_end, "fixed")
            base = smp.base
            if not base.reached(spec.theta_end):
                raise ParameterError("cases", f"{c.name}: the retraction branch stops at Theta1 = "
                                     f"{math.degrees(base.theta_end):.4g} deg ({base.stop_message}); a design needs "
                                     "the whole range")  # fmt: skip
            self.data.append(_CaseData(c.name, smp.base.unlock_force, smp, pc.replace(unlock_force=smp.base.unlock_force)))
        self.lo = np.array([spec.bounds[v][0] for v in spec.variables])
        self.hi = np.array([spec.bounds[v][1] for v in spec.variables])
        self.n_evaluations = 0
        self._cache: dict = {}

    # -- designs -------------------------------------------------------------------------------
    def x_of(self, params: GearParams) -> np.ndarray:
        return param_vector(params)[self.idx]

    def params_at(self, x) -> GearParams:
        if not self.hardpoints:
            return self.params.with_actuator(**dict(zip(self.spec.variables, map(float, x))))
        vec = self.vec.copy()
        vec[self.idx] = x
        return params_from_vector(self.params, vec)

    def case_params(self, d: _CaseData, case, x) -> GearParams:
        """The design ``x`` under a case: only the actuator replaced when only it varies."""
        if not self.hardpoints:
            return d.gear.with_actuator(**dict(zip(self.spec.variables, map(float, x))))
        return case.apply(self.params_at(x)).replace(unlock_force=d.unlock_force)

    def _case_samples(self, d: _CaseData, pc: GearParams):
        if not self.hardpoints:
            return d.samples, None
        st = statics(d.samples.theta, pc.replace(unlock_force=d.unlock_force), d.unlock_force)
        return RescaleSamples(d.samples.base, d.samples.theta, st.z, st.required_moment), st

    def evaluate(self, x, gradients=True) -> dict:
        """Per case: candidates (kind, Theta1, F) and their gradients, work and its gradient; the
        stroke, retracted length and c with gradients; the assembly margin (hardpoints). The last
        design is cached; its gradients are computed when first asked for."""
        x = np.clip(np.asarray(x, float), self.lo, self.hi)
        if self._cache.get("key") != x.tobytes():
            self.n_evaluations += 1
            self._cache = {"key": x.tobytes(), "values": self._values(x)}
        out = self._cache["values"]
        if gradients and "d_stroke" not in out:
            self._add_gradients(out)
        return out

    def _values(self, x) -> dict:
        pm = self.params_at(x)
        sp = self.spec
        out = {"params": pm, "x": x, "cases": []}
        margin = math.inf
        for d, case in zip(self.data, self.cases):
            pc = self.case_params(d, case, x)
            smp, st = self._case_samples(d, pc)
            if st is not None:
                margin = min(margin, _assembly_margin(st))
            mem = rescaled_members([pc], [0.0], smp)[0]
            F = mem.actuator_force
            ends = [(PeakKind.START, sp.theta_start, float(F[0])), (PeakKind.RETRACTED_HOLD, float(smp.theta[-1]), float(F[-1]))]
            maxima = [(PeakKind.FOLD_MAXIMUM, f.theta1, f.actuator_force) for f in mem.folds if f.kind == "maximum"]
            fold = max(maxima, key=lambda c: c[2]) if maxima else max(ends, key=lambda c: c[2])
            low = min([float(F.min())] + [f.actuator_force for f in mem.folds])
            out["cases"].append({"name": d.name, "gear": pc, "unlock_force": d.unlock_force, "candidates": ends + [fold],
                                 "work": mem.metrics.work, "metrics": mem.metrics, "compression": max(0.0, -low)})  # fmt: skip
        act = pm.actuator
        l_s, l_e = (float(actuator_length(t, act.a, act.b, act.psi_d)) for t in (sp.theta_start, sp.theta_end))
        out.update(stroke=l_s - l_e, retracted_length=l_e, c=act.c, margin=margin)
        return out

    def _add_gradients(self, out: dict):
        sp, names = self.spec, self.spec.variables
        for cd in out["cases"]:
            pc, fu = cd["gear"], cd["unlock_force"]
            z = statics(np.array([c[1] for c in cd["candidates"]]), pc, fu).z
            cd["d_candidates"] = force_partials(pc, z, names)
            cd["d_work"] = (work_partials(pc, sp.theta_start, sp.theta_end, fu, names)
                            if self.hardpoints else np.zeros(len(names)))  # fmt: skip
        dl = length_partials(out["params"], [sp.theta_start, sp.theta_end], names)
        d_c = _c_partials(out["params"].actuator, names)
        out.update(d_stroke=dl[0] - dl[1], d_retracted_length=dl[1], d_c=d_c)
        if self.hardpoints:
            out["d_margin"] = self._margin_gradient(out["x"], out["margin"])

    def set_stroke_max(self, stroke_max: float):
        """Change S_max (the samples stay valid: they do not depend on the limits)."""
        self.spec = replace(self.spec, stroke_max=float(stroke_max))
        self._cache = {}

    def _margin_gradient(self, x, margin, h=1e-7):
        """Forward differences of the assembly margin (closed-form kinematics only)."""
        g = np.zeros(len(x))
        for j in range(len(x)):
            if self.spec.variables[j] in ACTUATOR_NAMES:
                continue
            xp = x.copy()
            xp[j] += h * max(1.0, abs(x[j]))
            pm = self.params_at(xp)
            m = min(_assembly_margin(statics(d.samples.theta, c.apply(pm), d.unlock_force))
                    for d, c in zip(self.data, self.cases))  # fmt: skip
            g[j] = (m - margin) / (xp[j] - x[j])
        return g

    def point(self, x) -> DesignPoint:
        e = self.evaluate(x, gradients=False)
        peaks = [max(cd["candidates"], key=lambda c: c[2]) for cd in e["cases"]]
        k = int(np.argmax([p[2] for p in peaks]))
        met = e["cases"][k]["metrics"]
        return DesignPoint(
            e["params"], dict(zip(self.spec.variables, map(float, e["x"]))), met.peak_force, met.peak_kind,
            met.peak_theta1, e["stroke"], met.efficiency, met.work, e["cases"][k]["name"], e["retracted_length"],
            max(cd["compression"] for cd in e["cases"]), {cd["name"]: cd["metrics"].peak_force for cd in e["cases"]},
        )  # fmt: skip

    def constraint_states(self, x) -> tuple:
        e = self.evaluate(x, gradients=False)
        sp = self.spec
        eff = min(cd["work"] / (max(c[2] for c in cd["candidates"]) * e["stroke"]) for cd in e["cases"])
        rows = [("stroke", e["stroke"], sp.stroke_max, "<=", sp.stroke_max),
                ("retracted_length - stroke", e["retracted_length"] - e["stroke"], sp.dead_length, ">=", sp.dead_length),
                ("efficiency", eff, sp.efficiency_min, ">=", 1.0),
                ("c_min", e["c"], sp.c_bounds[0], ">=", 1.0), ("c_max", e["c"], sp.c_bounds[1], "<=", 1.0)]  # fmt: skip
        for v, xv, lo, hi in zip(sp.variables, e["x"], self.lo, self.hi):
            conv = math.degrees if v == "psi_d" else float
            name = v + "_deg" if v == "psi_d" else v
            rows += [(f"{name}_min", conv(xv), conv(lo), ">=", hi - lo), (f"{name}_max", conv(xv), conv(hi), "<=", hi - lo)]
        if self.hardpoints:
            rows.append(("assembly_margin", e["margin"], 0.0, ">=", 1.0))
        out = []
        for name, val, bound, sense, scale in rows:
            slack = (bound - val) if sense == "<=" else (val - bound)
            if name.startswith("psi_d"):
                slack = math.radians(slack)
            out.append(ConstraintState(name, float(val), float(bound), sense, bool(slack <= ACTIVE_TOL * scale)))
        return tuple(out)

    # -- the epigraph problem in scaled variables y = ((x - lo) / (hi - lo), t / F_ref) ----------
    def problem(self, f_ref: float):
        sp = self.spec
        w = self.hi - self.lo
        n = len(w)

        def x_of(y):
            return self.lo + w * y[:n]

        def cons(y):
            e = self.evaluate(x_of(y), gradients=False)
            t = y[n] * f_ref
            g = []
            for cd in e["cases"]:
                for c in cd["candidates"]:
                    g.append((t - c[2]) / f_ref)
                    g.append((cd["work"] - sp.efficiency_min * c[2] * e["stroke"]) / (f_ref * sp.stroke_max))
            g += [(sp.stroke_max - e["stroke"]) / sp.stroke_max,
                  (e["retracted_length"] - e["stroke"] - sp.dead_length) / sp.stroke_max,
                  e["c"] - sp.c_bounds[0], sp.c_bounds[1] - e["c"]]  # fmt: skip
            if self.hardpoints:
                g.append(e["margin"])
            return np.array(g)

        def jac(y):
            e = self.evaluate(x_of(y))
            rows = []
            for cd in e["cases"]:
                for c, dc in zip(cd["candidates"], cd["d_candidates"]):
                    rows.append(np.append(-dc * w / f_ref, 1.0))
                    d_eff = cd["d_work"] - sp.efficiency_min * (dc * e["stroke"] + c[2] * e["d_stroke"])
                    rows.append(np.append(d_eff * w / (f_ref * sp.stroke_max), 0.0))
            rows += [np.append(-e["d_stroke"] * w / sp.stroke_max, 0.0),
                     np.append((e["d_retracted_length"] - e["d_stroke"]) * w / sp.stroke_max, 0.0),
                     np.append(e["d_c"] * w, 0.0), np.append(-e["d_c"] * w, 0.0)]  # fmt: skip
            if self.hardpoints:
                rows.append(np.append(e["d_margin"] * w, 0.0))
            return np.array(rows)

        return x_of, cons, jac

    def peak(self, x) -> float:
        e = self.evaluate(x, gradients=False)
        return max(c[2] for cd in e["cases"] for c in cd["candidates"])

    def feasible(self, x, tol=1e-9) -> bool:
        e = self.evaluate(x, gradients=False)
        sp = self.spec
        eff = min(cd["work"] / (max(c[2] for c in cd["candidates"]) * e["stroke"]) for cd in e["cases"])
        ok = (e["stroke"] <= sp.stroke_max * (1 + tol) and e["retracted_length"] - e["stroke"] >= sp.dead_length - tol
              and eff >= sp.efficiency_min - tol and sp.c_bounds[0] - tol <= e["c"] <= sp.c_bounds[1] + tol)  # fmt: skip
        return bool(ok and (not self.hardpoints or e["margin"] >= -tol))


def _assembly_margin(st) -> float:
    """The smallest h^2 [m^2] of every stay's two circle intersections over the angles (< 0: some
    stay cannot close somewhere in the range)."""
    return float(min(min(np.min(k.sidestay_h2), np.min(k.lockstay_h2)) for k in st.kins))


def _c_partials(act, names) -> np.ndarray:
    """d c / dp of Q's horizontal offset c = (a + b) tan(psi_d)."""
    t = math.tan(act.psi_d)
    d = {"a": t, "b": t, "psi_d": (act.a + act.b) / math.cos(act.psi_d) ** 2}
    return np.array([d.get(n, 0.0) for n in names])


@dataclass(frozen=True)
class DesignIteration:
    """One SLSQP iteration, as reported to ``optimise``'s ``on_iteration``."""

    iteration: int  # iterations done, over every start
    start: int  # 0: the baseline (or x0); then the coarse grid's best cells
    starts_total: int
    values: dict  # design variable -> current value (SI)
    peak_force: float  # [N] enveloping peak at the current iterate


def _slsqp(ev: DesignEvaluator, x0, f_ref, max_iter=100, tol=1e-10, callback=None):
    """SLSQP from ``x0``; ``callback(x)`` after every iteration (it may raise StopIteration: scipy
    then ends the run with that iterate)."""
    x_of, cons, jac = ev.problem(f_ref)
    n = len(x0)
    y0 = np.append((np.asarray(x0) - ev.lo) / (ev.hi - ev.lo), ev.peak(x0) / f_ref)
    obj = np.zeros(n + 1)
    obj[n] = 1.0
    res = minimize(lambda y: y[n], y0, jac=lambda y: obj, method="SLSQP",
                   bounds=[(0.0, 1.0)] * n + [(None, None)],
                   constraints=[{"type": "ineq", "fun": cons, "jac": jac}],
                   options={"maxiter": max_iter, "ftol": tol},
                   callback=None if callback is None else (lambda y: callback(x_of(np.clip(y, 0, None)))))  # fmt: skip
    return x_of(np.clip(res.x, 0, None)), res


def _coarse_starts(ev: DesignEvaluator, n_per_axis=7, keep=3) -> list:
    """The best ``keep`` feasible designs of a coarse grid over the box (actuator variables only)."""
    if ev.hardpoints:
        return []
    axes = [np.linspace(lo, hi, n_per_axis) for lo, hi in zip(ev.lo, ev.hi)]
    xs = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    peaks, ok = batch_peaks(ev, xs)
    order = [i for i in np.argsort(peaks) if ok[i]]
    return [xs[i] for i in order[:keep]]


def batch_peaks(ev: DesignEvaluator, xs) -> tuple[np.ndarray, np.ndarray]:
    """(enveloping peak [N], feasible) of many actuator designs at once (the shared rescaling)."""
    sp = ev.spec
    if ev.hardpoints:
        raise ParameterError("variables", "batch evaluation is for actuator variables only")
    peak = np.full(len(xs), -np.inf)
    eff = np.full(len(xs), np.inf)
    for d, case in zip(ev.data, ev.cases):
        pcs = [ev.case_params(d, case, x) for x in xs]
        for i, m in enumerate(rescaled_members(pcs, list(range(len(pcs))), d.samples)):
            peak[i] = max(peak[i], m.metrics.peak_force)
            eff[i] = min(eff[i], m.metrics.efficiency)
    ok = np.ones(len(xs), bool)
    for i, pc in enumerate(pcs):
        act = pc.actuator
        l_s, l_e = (float(actuator_length(t, act.a, act.b, act.psi_d)) for t in (sp.theta_start, sp.theta_end))
        s = l_s - l_e
        ok[i] = (s <= sp.stroke_max and l_e - s >= sp.dead_length and eff[i] >= sp.efficiency_min
                 and sp.c_bounds[0] <= act.c <= sp.c_bounds[1])  # fmt: skip
    return peak, ok


def optimise(params: GearParams | None = None, spec: DesignSpec | None = None, cases=(),
             sizing: SizingInputs = SizingInputs(), evaluator: DesignEvaluator | None = None,
             x0=None, multistart: bool = True, max_iter: int = 100,
             on_iteration: Callable[[DesignIteration], None] | None = None,
             should_stop: Callable[[], bool] | None = None) -> DesignResult:  # fmt: skip
    """Minimise the enveloping peak force (see the module docstring). The baseline is ``params``'
    own design (or ``x0``); the result holds both, every constraint and whether it is active.

    ``max_iter``: SLSQP iterations per start. ``on_iteration`` is called after every iteration
    with a :class:`DesignIteration` (its peak is one more evaluation of the iterate; the iterates
    are those of a run without it). ``should_stop`` is polled after every iteration and before
    every start; once it returns True the run ends with ``success = False``, a message that says
    so, and the best feasible design found so far (else the last iterate)."""
    t0 = time.perf_counter()
    params = params or GearParams()
    spec = spec or DesignSpec()
    ev = evaluator or DesignEvaluator(params, spec, cases)
    x_base = ev.x_of(params)
    starts = [np.clip(x_base if x0 is None else np.asarray(x0, float), ev.lo, ev.hi)]
    if multistart:
        starts += _coarse_starts(ev)
    f_ref = ev.peak(x_base)
    best, best_res, iters, stopped = None, None, 0, False
    x, res = starts[0], None
    for k, xs in enumerate(starts):
        if should_stop is not None and should_stop():
            stopped = True
            break
        done = iters

        def callback(xk, k=k, done=done):
            nonlocal iters
            iters += 1
            if on_iteration is not None:
                on_iteration(DesignIteration(iters, k, len(starts), dict(zip(spec.variables, map(float, xk))),
                                             ev.peak(xk)))  # fmt: skip
            if should_stop is not None and should_stop():
                raise StopIteration

        x, res = _slsqp(ev, xs, f_ref, max_iter, callback=callback if on_iteration or should_stop else None)
        iters = done + int(res.nit)
        if ev.feasible(x, 1e-7) and (best is None or ev.peak(x) < ev.peak(best)):
            best, best_res = x, res
        if res.status == 99:  # the callback raised StopIteration
            stopped = True
            break
    if stopped:
        success = False
        message = f"stopped after {iters} iterations ({len(starts)} start(s) planned)"
        message += "; the best feasible design so far" if best is not None else "; no feasible design yet: the last iterate"
        best = x if best is None else best
    elif best is None:
        best, best_res = x, res
        success, message = False, f"no feasible design found: {res.message}"
    else:
        success, message = True, str(best_res.message)
    opt, base = ev.point(best), ev.point(x_base)
    sz = size_actuator(opt.peak_force if opt.peak_force > 0 else 0.0, opt.peak_compression, opt.stroke, sizing)
    return DesignResult(success, message, opt, base, ev.constraint_states(best), spec, iters, ev.n_evaluations,
                        time.perf_counter() - t0, sz)  # fmt: skip


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GridResult:
    """The best feasible cell of a brute-force grid over (b, psi_d), refined around it."""

    b: float  # [m]
    psi_d: float  # [rad]
    peak_force: float  # [N]
    n_designs: int
    step_b: float  # [m] of the first grid
    step_psi_d: float  # [rad] of the first grid
    elapsed_s: float

    def as_dict(self) -> dict:
        return {"b": self.b, "psi_d_deg": math.degrees(self.psi_d), "peak_force": self.peak_force,
                "n_designs": self.n_designs, "step_b": self.step_b, "step_psi_d_deg": math.degrees(self.step_psi_d),
                "elapsed_s": self.elapsed_s}  # fmt: skip


def grid_search(params: GearParams | None = None, spec: DesignSpec | None = None, cases=(), step_b=None,
                step_psi_d=math.radians(0.5), refinements=2, n_refine=21,
                evaluator: DesignEvaluator | None = None) -> GridResult:  # fmt: skip
    """Every (b, psi_d) on a grid (default steps 1 % of L1 and 0.5 deg) over the box, a fixed,
    under the same constraints; then ``refinements`` times a ``n_refine`` x ``n_refine`` grid over
    the cells around the best one."""
    t0 = time.perf_counter()
    params = params or GearParams()
    spec = spec or DesignSpec(variables=("b", "psi_d"))
    if tuple(spec.variables) != ("b", "psi_d"):
        raise ParameterError("variables", "the grid search is over (b, psi_d)")
    ev = evaluator or DesignEvaluator(params, spec, cases)
    step_b = 0.01 * params.L1 if step_b is None else step_b
    (b_lo, b_hi), (p_lo, p_hi) = spec.bounds["b"], spec.bounds["psi_d"]
    bs = np.arange(b_lo, b_hi + 1e-12, step_b)
    ps = np.arange(p_lo, p_hi + 1e-12, step_psi_d)
    n_total = 0
    best = None
    hb, hp = step_b, step_psi_d
    for level in range(refinements + 1):
        xs = np.stack(np.meshgrid(bs, ps, indexing="ij"), axis=-1).reshape(-1, 2)
        peaks, ok = batch_peaks(ev, xs)
        n_total += len(xs)
        if not ok.any():
            break
        i = int(np.argmin(np.where(ok, peaks, np.inf)))
        if best is None or peaks[i] <= best[2]:
            best = (float(xs[i, 0]), float(xs[i, 1]), float(peaks[i]))
        bs = np.linspace(max(b_lo, best[0] - hb), min(b_hi, best[0] + hb), n_refine)
        ps = np.linspace(max(p_lo, best[1] - hp), min(p_hi, best[1] + hp), n_refine)
        hb, hp = 2 * hb / (n_refine - 1), 2 * hp / (n_refine - 1)
    if best is None:
        return GridResult(math.nan, math.nan, math.nan, n_total, step_b, step_psi_d, time.perf_counter() - t0)
    return GridResult(best[0], best[1], best[2], n_total, step_b, step_psi_d, time.perf_counter() - t0)


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParetoFront:
    """Peak force against stroke by the epsilon-constraint method (S_max swept, warm-started)."""

    stroke_max: np.ndarray  # [m] the bounds
    stroke: np.ndarray  # [m] at each optimum
    peak_force: np.ndarray  # [N]
    success: np.ndarray
    points: tuple  # DesignPoint per bound
    reference: DesignPoint  # the gear's own design (the paper's default)
    elapsed_s: float


def pareto(params: GearParams | None = None, spec: DesignSpec | None = None, cases=(), stroke_values=None,
           n: int = 15, evaluator: DesignEvaluator | None = None) -> ParetoFront:  # fmt: skip
    """Optimise for each S_max in ``stroke_values`` (default ``n`` values from 0.95 of the gear's
    own stroke to spec.stroke_max, and the gear's own stroke), each from the previous optimum
    (continuation in the bound). ``evaluator``: one of the same gear, spec and cases to reuse (its
    branches); its S_max is restored at the end."""
    t0 = time.perf_counter()
    params = params or GearParams()
    spec = spec or DesignSpec()
    ev = evaluator or DesignEvaluator(params, spec, cases)
    ref = ev.point(ev.x_of(params))
    if stroke_values is None:
        stroke_values = np.append(np.linspace(0.95 * ref.stroke, spec.stroke_max, n), ref.stroke)
    values = np.unique(np.asarray(stroke_values, float))
    rows = []
    x = None
    for s in sorted(values, reverse=True):  # from the loosest bound down, each from the last optimum
        ev.set_stroke_max(s)
        res = optimise(params, ev.spec, cases, evaluator=ev, x0=x, multistart=x is None)
        x = np.array([res.optimum.values[v] for v in spec.variables])
        rows.append((float(s), res.optimum, res.success))
    ev.set_stroke_max(spec.stroke_max)
    rows.reverse()
    return ParetoFront(np.array([r[0] for r in rows]), np.array([r[1].stroke for r in rows]),
                       np.array([r[1].peak_force for r in rows]), np.array([r[2] for r in rows]),
                       tuple(r[1] for r in rows), ref, time.perf_counter() - t0)  # fmt: skip


__all__ = [
    "DEFAULT_BOUNDS", "DEFAULT_C_BOUNDS", "DEFAULT_DEAD_LENGTH", "DEFAULT_EFFICIENCY_MIN", "DEFAULT_STROKE_MAX",
    "ConstraintState", "DesignEvaluator", "DesignIteration", "DesignPoint", "DesignResult", "DesignSpec", "GridResult", "ParetoFront",
    "batch_peaks", "grid_search", "optimise", "pareto",
]  # fmt: skip
