"""The predictor-corrector engine: `continuation` (the generator), `_stream`, `collect` and
`run_continuation`."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping

import numpy as np
from scipy.linalg.lapack import dgetrf as _getrf
from scipy.linalg.lapack import dgetrs as _getrs

from .options import ContinuationOptions, _is_real, _scaled_vector
from .problems import ContinuationProblem
from .results import (
    Branch,
    BranchPoint,
    CuspPoint,
    EventPoint,
    FoldKind,
    FoldPoint,
    Item,
    StopInfo,
    StopReason,
)
from .test_functions import _EPS, _crossed, _OneParam, locate_fold

Monitor = Callable[[np.ndarray, float], float]
Event = tuple[Callable[[np.ndarray, float], float], float, bool]


class _Corrected:
    """A converged point with the matrices evaluated at it (None: not built, the problem has a
    bordered_solve)."""

    __slots__ = ("iterations", "jac", "rl", "rnorm", "tangent", "x")

    def __init__(self, x, jac, rl, iterations, rnorm):
        self.x = x
        self.jac = jac
        self.rl = rl
        self.iterations = iterations
        self.rnorm = rnorm
        self.tangent = None


class _Stop:
    __slots__ = ("event", "message", "reason")

    def __init__(self, reason, message, event=None):
        self.reason = reason
        self.message = message
        self.event = event


def _freeze(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.flags.writeable = False


class _Engine:
    """Predictor, corrector, step control and location of special points for one branch."""

    def __init__(self, problem, n: int, options: ContinuationOptions):
        self.problem = problem
        self.n = n
        self.opt = options
        scale = np.empty(n + 1)
        scale[:n] = _scaled_vector(options.u_scale, n, "ContinuationOptions.u_scale")
        scale[n] = options.lam_scale
        self.scale = scale
        self.weight = 1.0 / scale**2
        self.rinv = (None if options.residual_scale is None else
                     1.0 / _scaled_vector(options.residual_scale, n,
                                          "ContinuationOptions.residual_scale"))
        self.n_newton = 0
        self._fns = _OneParam(problem, n)
        # optional structured solver of [[jacobian, dparam], [row]] z = rhs (None: dense LU)
        self._bsolve = getattr(problem, "bordered_solve", None)
        # optional evaluate-once first(u, lam) -> (R, dR/du, dR/dlam), used without a bsolve
        self._first = None if self._bsolve is not None else getattr(problem, "first", None)
        # optional compiled corrector: Newton and the tangent of a step in one call
        make_native = getattr(problem, "native_corrector", None)
        self._native = make_native() if make_native is not None else None
        self._rinv_or_ones = np.ones(n) if self.rinv is None else self.rinv
        self._rbuf = np.empty(n)
        # Fortran order: LAPACK factors the matrix in place, without a copy or a transpose.
        self._mat = np.empty((n + 1, n + 1), order="F")
        self._rhs = np.empty(n + 1)
        # Bounds as rows of a table: component index, value, side (+1 upper, -1 lower), message.
        idx, val, side, what = [], [], [], []
        if math.isfinite(options.lam_min):
            idx.append(n), val.append(options.lam_min), side.append(-1.0)
            what.append((StopReason.PARAM_BOUND, "lower parameter bound lam_min"))
        if math.isfinite(options.lam_max):
            idx.append(n), val.append(options.lam_max), side.append(1.0)
            what.append((StopReason.PARAM_BOUND, "upper parameter bound lam_max"))
        for k, lower, upper in options.state_bounds:
            if k >= n:
                raise ValueError(f"ContinuationOptions.state_bounds: index {k} out of range for "
                                 f"n = {n}")
            for bound, sgn, word in ((lower, -1.0, "lower"), (upper, 1.0, "upper")):
                if bound is not None:
                    idx.append(k), val.append(bound), side.append(sgn)
                    what.append((StopReason.STATE_BOUND, f"{word} bound of u[{k}]"))
        self.b_idx = np.array(idx, dtype=int)
        self.b_val = np.array(val, dtype=float)
        self.b_side = np.array(side, dtype=float)
        self.b_what = what

    # -- linear algebra ---------------------------------------------------------------------------

    def solve(self, mat: np.ndarray, vec: np.ndarray) -> np.ndarray | None:
        """mat^-1 vec by LU with partial pivoting (LAPACK getrf/getrs, as np.linalg.solve but
        without its per-call overhead); mat (Fortran order) is overwritten. None if singular."""
        lu, piv, info = _getrf(mat, overwrite_a=True)
        if info != 0:
            return None
        x, info = _getrs(lu, piv, vec)
        return x if info == 0 else None

    def rnorm(self, r: np.ndarray) -> float:
        if self.rinv is not None:
            r = np.multiply(r, self.rinv, out=self._rbuf)
        else:
            r = np.abs(r, out=self._rbuf)
        return float(np.abs(r, out=r).max())

    def dist(self, a: np.ndarray, b: np.ndarray) -> float:
        d = a - b
        return math.sqrt(float(d @ (self.weight * d)))

    def correct(self, x, row, rhs: float, max_iter: int, max_dist: float | None = None):
        """Newton on [R(x) = 0; row . x = rhs] from x. Returns a _Corrected or None."""
        n = self.n
        tol = self.opt.newton_tol
        ctol = tol * (1.0 + abs(rhs))
        res = self._fns.res
        start = x
        vec = self._rhs
        bsolve = self._bsolve
        first = self._first
        with np.errstate(all="ignore"):
            for it in range(max_iter + 1):
                u = x[:n]
                lam = float(x[n])
                if first is not None:
                    r, jac, rl = first(u, lam)
                    jac = np.asarray(jac, dtype=float).reshape(n, n)
                    rl = np.asarray(rl, dtype=float).reshape(n)
                r = np.asarray(r if first is not None else res(u, lam), dtype=float).reshape(n)
                rn = self.rnorm(r)
                if not math.isfinite(rn):
                    return None
                # with a structured solver the matrices are built only where it declines
                if first is None:
                    jac, rl = (None, None) if bsolve is not None else self._fns.first(u, lam)
                cres = float(row @ x) - rhs
                if rn <= tol and abs(cres) <= ctol:
                    if max_dist is not None and self.dist(x, start) > max_dist:
                        return None
                    return _Corrected(x, jac, rl, it, rn)
                if it == max_iter:
                    return None
                vec[:n] = r
                vec[n] = cres
                dx = self.bordered(x, jac, rl, row, vec)
                if dx is None:
                    return None
                x = x - dx
                self.n_newton += 1
        return None

    def bordered(self, x, jac, rl, row, vec) -> np.ndarray | None:
        """[[J, R_lam], [row]]^-1 vec at x: the problem's bordered_solve where it has one and
        it succeeds, else LU of the full matrix (jac, rl built here when None). None if
        singular. vec is not modified."""
        n = self.n
        u = x[:n]
        lam = float(x[n])
        if self._bsolve is not None:
            z = self._bsolve(u, lam, row, vec)
            if z is not None:
                return z
        if jac is None:
            jac, rl = self._fns.first(u, lam)
        mat = self._mat
        mat[:n, :n] = jac
        mat[:n, n] = rl
        mat[n] = row
        return self.solve(mat, vec)

    def tangent(self, c: _Corrected, border) -> np.ndarray | None:
        """Unit (scaled) solution of [J R_lam; border] t = [0; 1] at c: oriented so
        border . t > 0."""
        vec = self._rhs
        vec[:] = 0.0
        vec[self.n] = 1.0
        z = self.bordered(c.x, c.jac, c.rl, border, vec)
        if z is None:
            return None
        norm = math.sqrt(float(z @ (self.weight * z)))
        if not (norm > 0.0 and math.isfinite(norm)):
            return None
        return z / norm

    def start_tangent(self, c: _Corrected, direction: int, tangent) -> np.ndarray:
        """Null vector of [J R_lam], oriented by `tangent` or by sign(dlam): the solution of the
        matrix bordered with that reference (one LU), or where that fails the scaled SVD's."""
        n = self.n
        if c.jac is None:
            c.jac, c.rl = self._fns.first(c.x[:n], float(c.x[n]))
        if tangent is not None:
            ref = tangent * self.weight
        else:
            ref = np.zeros(n + 1)
            ref[n] = float(direction)
        vec = self._rhs
        vec[:] = 0.0
        vec[n] = 1.0
        z = self.bordered(c.x, c.jac, c.rl, ref, vec)
        if z is not None and np.all(np.isfinite(z)):
            norm = math.sqrt(float(z @ (self.weight * z)))
            if norm > 0.0 and math.isfinite(norm):
                return z / norm  # ref . z = 1 > 0: oriented
        m = np.empty((n, n + 1))
        m[:, :n] = c.jac * self.scale[:n]
        m[:, n] = c.rl * self.scale[n]
        if self.rinv is not None:
            m *= self.rinv[:, None]
        t = np.linalg.svd(m)[2][-1] * self.scale
        ref = tangent * self.weight if tangent is not None else None
        sgn = float(t @ ref) if ref is not None else t[n] * direction
        return -t if sgn < 0.0 else t

    # -- steps ------------------------------------------------------------------------------------

    def step(self, x0, t0, row, ds: float) -> _Corrected | None:
        """Tangent predictor, arclength corrector, turn-angle test."""
        o = self.opt
        rhs = float(row @ x0) + ds
        if self._native is not None:
            x = x0 + ds * t0
            status, iterations, rn = self._native.correct(
                x, row, rhs, self._rinv_or_ones, o.newton_tol, o.newton_tol * (1.0 + abs(rhs)),
                o.newton_max_iter, ds, self.weight)  # fmt: skip
            if status != 0:
                return None
            self.n_newton += iterations
            c = _Corrected(x, None, None, iterations, rn)
            t1 = self._native.tangent.copy()
        else:
            c = self.correct(x0 + ds * t0, row, rhs, o.newton_max_iter, max_dist=ds)
            if c is None:
                return None
            t1 = self.tangent(c, row)
            if t1 is None:
                return None
        cos = min(1.0, max(-1.0, float(t1 @ row)))
        if math.acos(cos) > o.max_turn_angle and ds > o.ds_min:
            return None
        c.tangent = t1
        return c

    def outside(self, x) -> _Stop | None:
        if self.b_idx.size:
            bad = np.flatnonzero(self.b_side * (x[self.b_idx] - self.b_val) > 0.0)
            if bad.size:
                j = int(bad[0])
                reason, what = self.b_what[j]
                return _Stop(reason, f"start point violates the {what} = {self.b_val[j]!r} "
                                     f"(value {x[self.b_idx[j]]!r})")
        return None

    def event_values(self, x, events) -> dict[str, float]:
        n = self.n
        u = x[:n]
        lam = float(x[n])
        return {name: float(fn(u, lam)) - target for name, (fn, target, _s) in events.items()}

    def monitor_values(self, x, monitors) -> dict[str, float]:
        n = self.n
        u = x[:n]
        lam = float(x[n])
        return {name: float(fn(u, lam)) for name, fn in monitors.items()}

    def stop_point(self, x0, row, trial: _Corrected, g0, g1, events):
        """The first stop (bound or stopping event) inside the step x0 -> trial, located.

        Returns (end, stop, g_end, located_event) with end = trial when nothing stops, end = None
        when x0 itself lies on a bound the branch leaves, or None when a location failed.
        """
        x1 = trial.x
        best_f = math.inf
        best = None
        if self.b_idx.size:
            v0 = self.b_side * (x0[self.b_idx] - self.b_val)
            v1 = self.b_side * (x1[self.b_idx] - self.b_val)
            for j in np.flatnonzero(v1 > 0.0):
                f = float(-v0[j] / (v1[j] - v0[j]))
                if f < best_f:
                    best_f, best = f, ("bound", int(j))
        for name, (_fn, _target, stop) in events.items():
            if stop and _crossed(g0[name], g1[name]):
                f = g0[name] / (g0[name] - g1[name])
                if f < best_f:
                    best_f, best = f, ("event", name)
        if best is None:
            return trial, None, g1, None
        n = self.n
        o = self.opt
        if best[0] == "bound":
            j = best[1]
            reason, what = self.b_what[j]
            k = int(self.b_idx[j])
            value = float(self.b_val[j])
            stop = _Stop(reason, f"reached the {what} = {value!r}")
            if best_f <= 0.0:
                return None, stop, g0, None
            e = np.zeros(n + 1)
            e[k] = 1.0
            c = self.correct(x0 + best_f * (x1 - x0), e, value, o.locate_max_iter)
            if c is None or self.dist(c.x, x0) > 2.0 * self.dist(x1, x0):
                return None
            c.x[k] = value
            c.tangent = self.tangent(c, row)
            if c.tangent is None:
                return None
            return c, stop, self.event_values(c.x, events), None
        name = best[1]
        fn, target, _stop = events[name]
        found = self.locate_on_arc(fn, target, x0, row, trial, g0[name], g1[name])
        if found is None or not found[2]:
            return None
        c, g, _located = found
        c.tangent = self.tangent(c, row)
        if c.tangent is None:
            return None
        stop = _Stop(StopReason.EVENT, f"event '{name}' reached its target {target!r}", name)
        g_end = self.event_values(c.x, events)
        g_end[name] = g
        return c, stop, g_end, c

    def locate_on_arc(self, fn, target, x0, row, end: _Corrected, g0, g1):
        """Illinois regula falsi on the arclength s from x0 for g(x(s)) = fn - target = 0.

        Returns (corrected point, g, located) or None if no corrector converged.
        """
        n = self.n
        o = self.opt
        base = float(row @ x0)
        x1 = end.x
        s1 = float(row @ x1) - base
        if g1 == 0.0:
            return end, 0.0, True
        tol = o.event_tol * max(1.0, abs(target))
        a, ga, xa = 0.0, g0, x0
        b, gb, xb = s1, g1, x1
        side = 0
        best = None
        for _ in range(o.locate_max_iter):
            s = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
            if not min(a, b) < s < max(a, b):
                s = 0.5 * (a + b)
            guess = xa + ((s - a) / (b - a)) * (xb - xa)
            c = self.correct(guess, row, base + s, o.newton_max_iter)
            if c is None:
                break
            g = float(fn(c.x[:n], float(c.x[n]))) - target
            best = (c, g)
            narrow = abs(b - a) <= 64.0 * _EPS * max(abs(s1), 1e-300)
            if abs(g) <= tol or g == 0.0:
                return c, g, True
            if narrow:
                return c, g, abs(g) <= 1e-6 * max(abs(g0), abs(g1))
            if (g > 0.0) == (gb > 0.0):
                b, gb, xb = s, g, c.x
                if side == 1:
                    ga *= 0.5
                side = 1
            else:
                a, ga, xa = s, g, c.x
                if side == -1:
                    gb *= 0.5
                side = -1
        if best is None:
            return None
        return best[0], best[1], False

    # -- special points ---------------------------------------------------------------------------

    def fold_point(self, x0, t0, rn0, i0, x1, t1, rn1, i1) -> FoldPoint:
        n = self.n
        o = self.opt
        kind = FoldKind.MAXIMUM if t0[n] > 0.0 else FoldKind.MINIMUM
        near_x, near_t, near_rn = (x0, t0, rn0) if abs(t0[n]) <= abs(t1[n]) else (x1, t1, rn1)
        v = near_t[:n] / math.sqrt(float(np.sum((near_t[:n] / self.scale[:n]) ** 2)))
        interval = (float(x0[n]), float(x1[n]))
        if o.locate_folds:
            loc = locate_fold(self.problem, near_x[:n], float(near_x[n]), v,
                              u_scale=self.scale[:n], lam_scale=o.lam_scale,
                              residual_scale=o.residual_scale, tol=o.fold_tol,
                              newton_tol=o.newton_tol, max_iter=o.locate_max_iter)
            self.n_newton += loc.iterations
            xf = np.append(loc.u, loc.lam)
            if loc.converged and self.dist(xf, 0.5 * (x0 + x1)) <= self.dist(x1, x0) + 1e-12:
                return FoldPoint(kind, loc.u, loc.lam, True, loc.residual_norm, interval,
                                 (i0, i1), loc.v, loc.normal_form_coefficient, loc.iterations)
        v.flags.writeable = False
        return FoldPoint(kind, near_x[:n], float(near_x[n]), False, near_rn, interval, (i0, i1), v)

    def event_point(self, name, events, x0, row, rn0, i0, end: _Corrected, i1, g0, g1,
                    found=None) -> EventPoint:
        n = self.n
        fn, target, stop = events[name]
        if found is None:
            found = self.locate_on_arc(fn, target, x0, row, end, g0, g1)
        if found is None:
            x, g, rn, located = (x0, g0, rn0, False) if abs(g0) < abs(g1) else (
                end.x, g1, end.rnorm, False)
        else:
            c, g, located = found
            x, rn = c.x, c.rnorm
        _freeze(x)
        return EventPoint(name, x[:n], float(x[n]), g + target, target, 1 if g1 > g0 else -1,
                          located, rn, (float(x0[n]), float(end.x[n])), (i0, i1), stop)


# ------------------------------------------------------------------------------------------------
# The generator


def _check_monitors(monitors) -> dict:
    monitors = dict(monitors or {})
    for name, fn in monitors.items():
        if not callable(fn):
            raise TypeError(f"monitor {name!r} must be callable(u, lam) -> float, got {fn!r}")
    return monitors


def _check_events(events) -> dict:
    out = {}
    for name, spec in dict(events or {}).items():
        try:
            fn, target, stop = spec
        except (TypeError, ValueError):
            raise ValueError(f"event {name!r} must be (callable(u, lam) -> float, target, stop), "
                             f"got {spec!r}") from None
        if not callable(fn) or not _is_real(target) or not math.isfinite(target):
            raise ValueError(f"event {name!r} needs a callable and a finite target, got {spec!r}")
        out[name] = (fn, float(target), bool(stop))
    return out


def continuation(problem: ContinuationProblem, u0, lam0: float,
                 options: ContinuationOptions | None = None, *, direction: int = 1,
                 tangent=None, monitors: Mapping[str, Monitor] | None = None,
                 events: Mapping[str, Event] | None = None,
                 should_stop: Callable[[], bool] | None = None) -> Iterator[Item]:
    """Continue R(u, lam) = 0 from (u0, lam0); a generator of BranchPoint, FoldPoint, EventPoint
    and a final StopInfo.

    The first point is u0 corrected by Newton at fixed lam0. direction = +1 / -1 starts towards
    increasing / decreasing lam; a `tangent` (n + 1 vector, unscaled) overrides it (use it to
    start at a fold). monitors: {name: g(u, lam)}, recorded on every BranchPoint. events:
    {name: (g(u, lam), target, stop)}: each crossing of g = target yields a located EventPoint;
    with stop=True the crossing is the last BranchPoint and the branch ends (EVENT).
    should_stop() is polled before every step (CANCELLED); closing the generator also works.
    Input arrays are not modified.
    """
    options = ContinuationOptions() if options is None else options
    if not isinstance(options, ContinuationOptions):
        raise TypeError(f"options must be ContinuationOptions, got {type(options).__name__}")
    u0 = np.array(u0, dtype=float).ravel()
    n = u0.size
    if n == 0 or not np.all(np.isfinite(u0)):
        raise ValueError("u0 must be a non-empty finite vector")
    if not _is_real(lam0) or not math.isfinite(lam0):
        raise ValueError(f"lam0 must be a finite number, got {lam0!r}")
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    if tangent is not None:
        tangent = np.array(tangent, dtype=float).ravel()
        if tangent.shape != (n + 1,) or not np.all(np.isfinite(tangent)) or not tangent.any():
            raise ValueError(f"tangent must be a nonzero finite vector of length n + 1 = {n + 1}")
    if should_stop is not None and not callable(should_stop):
        raise TypeError(f"should_stop must be callable() -> bool, got {should_stop!r}")
    engine = _Engine(problem, n, options)
    return _stream(engine, np.append(u0, float(lam0)), direction, tangent,
                   _check_monitors(monitors), _check_events(events), should_stop)


def _stream(eng: _Engine, x_start, direction, tangent, monitors, events, should_stop):
    o = eng.opt
    n = eng.n
    count = 0

    def info(reason: StopReason, message: str) -> StopInfo:
        return StopInfo(reason, message, count, eng.n_newton)

    lam0 = float(x_start[n])
    e_lam = np.zeros(n + 1)
    e_lam[n] = 1.0
    start = eng.correct(x_start, e_lam, lam0, o.locate_max_iter)
    if start is None:
        yield info(StopReason.NEWTON_FAILED_AT_START,
                   f"Newton at fixed lam = {lam0!r} did not converge from u0 in "
                   f"{o.locate_max_iter} iterations (tolerance {o.newton_tol!r})")
        return
    x0 = start.x
    x0[n] = lam0
    t0 = eng.start_tangent(start, direction, tangent)
    _freeze(x0, t0)
    yield BranchPoint(0, x0[:n], lam0, t0, 0.0, start.iterations, start.rnorm,
                      eng.monitor_values(x0, monitors))
    count = 1
    stop = eng.outside(x0)
    if stop is not None:
        yield info(stop.reason, stop.message)
        return
    g0 = eng.event_values(x0, events)
    rn0 = start.rnorm
    ds = o.ds
    index = 0
    while True:
        if should_stop is not None and should_stop():
            yield info(StopReason.CANCELLED, f"cancelled by should_stop() after {count} points")
            return
        if index >= o.max_steps:
            yield info(StopReason.MAX_STEPS, f"step budget max_steps = {o.max_steps} used "
                                             f"(last lam = {float(x0[n])!r})")
            return
        row = t0 * eng.weight
        while True:
            trial = eng.step(x0, t0, row, ds)
            found = None
            if trial is not None:
                found = eng.stop_point(x0, row, trial, g0, eng.event_values(trial.x, events),
                                       events)
            if found is not None:
                break
            if ds <= o.ds_min:
                yield info(StopReason.STEP_TOO_SMALL,
                           f"no acceptable step of length ds_min = {o.ds_min!r} from lam = "
                           f"{float(x0[n])!r} (corrector failed or tangent turned more than "
                           f"max_turn_angle = {o.max_turn_angle!r})")
                return
            ds = max(ds * o.step_shrink, o.ds_min)
        end, stop, g1, event_end = found
        if end is None:  # x0 already lies on the bound the branch is leaving
            yield info(stop.reason, stop.message)
            return
        index += 1
        x1, t1 = end.x, end.tangent
        _freeze(x1, t1)
        yield BranchPoint(index, x1[:n], float(x1[n]), t1, float(row @ (x1 - x0)),
                          end.iterations, end.rnorm, eng.monitor_values(x1, monitors))
        count += 1
        if _crossed(t0[n], t1[n]):
            yield eng.fold_point(x0, t0, rn0, index - 1, x1, t1, end.rnorm, index)
        for name in events:
            if (stop is None or name != stop.event) and _crossed(g0[name], g1[name]):
                yield eng.event_point(name, events, x0, row, rn0, index - 1, end, index,
                                      g0[name], g1[name])
        if stop is not None:
            if stop.event is not None:
                yield eng.event_point(stop.event, events, x0, row, rn0, index - 1, end, index,
                                      g0[stop.event], g1[stop.event],
                                      found=(event_end, g1[stop.event], True))
            yield info(stop.reason, stop.message)
            return
        if trial.iterations <= o.easy_iterations:
            ds = min(ds * o.step_growth, o.ds_max)
        x0, t0, g0, rn0 = x1, t1, g1, end.rnorm


# ------------------------------------------------------------------------------------------------
# Collecting a stream


def collect(stream: Iterator[Item], n: int = 0) -> Branch:
    """Consume a stream (of `continuation` or `fold_curve`) into a Branch; n sizes empty arrays."""
    points: list[BranchPoint] = []
    folds: list[FoldPoint] = []
    events: list[EventPoint] = []
    cusps: list[CuspPoint] = []
    stop = None
    for item in stream:
        if isinstance(item, BranchPoint):
            points.append(item)
        elif isinstance(item, FoldPoint):
            folds.append(item)
        elif isinstance(item, EventPoint):
            events.append(item)
        elif isinstance(item, CuspPoint):
            cusps.append(item)
        elif isinstance(item, StopInfo):
            stop = item
    if stop is None:
        raise ValueError("stream ended without StopInfo (was it closed early?)")
    if points:
        u = np.array([p.u for p in points])
        names = points[0].monitors.keys()
        monitors = {k: np.array([p.monitors[k] for p in points]) for k in names}
    else:
        u = np.empty((0, n))
        monitors = {}
    return Branch(
        u=u,
        lam=np.array([p.lam for p in points], dtype=float),
        tangent=np.array([p.tangent for p in points]) if points else np.empty((0, n + 1)),
        newton_iterations=np.array([p.newton_iterations for p in points], dtype=int),
        monitors=monitors, folds=folds, events=events, cusps=cusps, stop=stop,
        n_newton=stop.n_newton_total)


def run_continuation(problem: ContinuationProblem, u0, lam0: float,
                     options: ContinuationOptions | None = None, **kwargs) -> Branch:
    """`continuation(...)` consumed into a Branch (same arguments)."""
    return collect(continuation(problem, u0, lam0, options, **kwargs), np.size(u0))
