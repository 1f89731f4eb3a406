"""Fold curves in two parameters: FoldCurveProblem, `fold_curve`, `run_fold_curve`."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping

import numpy as np
from scipy.linalg.lapack import dgetrf as _getrf
from scipy.linalg.lapack import dgetrs as _getrs

from .engine import _check_events, _check_monitors, collect, continuation
from .options import ContinuationOptions, _is_real, _scaled_vector
from .problems import TwoParameterProblem
from .results import Branch, CuspPoint, EventPoint, FoldKind, FoldPoint, Item
from .test_functions import _fold_jacobian, _normal_form, _null_vector, _OneParam

_CUSP_EVENT = "cusp"
_FOLD_MONITORS = ("fold_parameter", "normal_form_coefficient")


def split_fold_state(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(u, v, lam) of a fold-curve state x = (u [n], v [n], lam [1])."""
    n = (x.size - 1) // 2
    return x[:n], x[n:2 * n], float(x[2 * n])


class FoldCurveProblem:
    """The fold system as a ContinuationProblem in x = (u, v, lam) (size 2n + 1), parameter mu:

        G(x; mu) = [R(u, lam, mu); J(u, lam, mu) v; N(v)] = 0,
        jacobian = [[J, 0, R_lam], [(Jv)_u, J, (Jv)_lam], [0, N'(v), 0]],
        dparam   = [R_mu; (Jv)_mu; 0].

    The normalisation is N(v) = c . v - 1 when c is given, else (|v|^2 - 1) / 2 in the scaled
    norm |v|^2 = sum((v / u_scale)**2), N'(v) = v / u_scale**2. fold_curve uses the second: a
    fixed c fails where the null vector has turned orthogonal to c (|v| grows without bound),
    which happens on long fold curves. Second derivatives come from the problem's
    jacobian_derivative / jvp_derivative (with the extra mu arguments) when present, else from
    central differences of jacobian, dparam and dparam2 along v, with a step relative to
    max(|u_i|, u_scale_i). The last evaluation point is cached, so residual, jacobian and dparam
    at one x cost one Jacobian evaluation plus the differences.
    """

    def __init__(self, problem: TwoParameterProblem, c=None, u_scale=None, *,
                 n: int | None = None):
        self.problem = problem
        self.c = None if c is None else np.array(c, dtype=float).ravel()
        if self.c is None and n is None:
            raise ValueError("FoldCurveProblem needs c or n")
        self.n = self.c.size if self.c is not None else int(n)
        self.typ = _scaled_vector(u_scale, self.n, "u_scale")
        self._w = 1.0 / self.typ**2
        self._jvp = getattr(problem, "jvp_derivative", None)
        self._jacd = getattr(problem, "jacobian_derivative", None)
        self._jvd = getattr(problem, "jv_derivatives", None)
        # optional evaluate-once first(u, lam, mu) -> (R, J, R_lam, R_mu) of the problem
        self._pfirst = getattr(problem, "first", None)
        # one cached point (x, mu): what is derived from it is built on first use (None: not yet;
        # _lu is False until factored, None when singular)
        self._key1 = None
        self._lu = False
        self._k = None
        self._f = np.zeros((self.n + 1, 3), order="F")  # right-hand sides of bordered_solve
        self._f[self.n, 1] = 1.0  # fixed: the last row of f is (0, 1, 0)
        self._g = np.zeros((self.n + 1, 3), order="F")  # last row (rhs_2n, 0, 0)
        self._z = np.empty((2 * self.n + 1, 3))
        self._abuf = np.empty((self.n + 1, self.n + 1), order="F")  # A, factored in place
        self._coef = np.ones(3)
        self._first = self._second = None
        self._r = self._rmu = None
        self._a = None
        self._native_nf = None  # ((x bytes, mu), a) of the native corrector's last point

    def native_corrector(self):
        """The problem's compiled fold corrector (``native_fold_corrector(weights)``) for the
        scaled normalisation, or None; its normal-form coefficient at each converged point is
        kept for :meth:`normal_form`."""
        make = getattr(self.problem, "native_fold_corrector", None)
        native = make(self._w) if make is not None and self.c is None else None
        return None if native is None else _NormalFormKept(self, native)

    def _row(self, v: np.ndarray) -> np.ndarray:
        return self.c if self.c is not None else self._w * v

    def _norm_residual(self, v: np.ndarray) -> float:
        if self.c is not None:
            return float(self.c @ v) - 1.0
        return 0.5 * (float(v @ (self._w * v)) - 1.0)

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        n = self.n
        return x[:n], x[n:2 * n], float(x[2 * n])

    def _first_at(self, x, mu):
        """(J, R_lam) at (x, mu), cached; with the problem's first() also R and R_mu. A new
        point drops everything derived from the previous one."""
        key = (x.tobytes(), float(mu))
        if key != self._key1:
            self._second = self._k = self._a = None
            self._lu = False
            n = self.n
            u, lam, mu = x[:n], float(x[2 * n]), float(mu)
            if self._pfirst is not None:
                r, jac, rl, rmu = self._pfirst(u, lam, mu)
                self._r = np.asarray(r, dtype=float).reshape(n)
                self._rmu = np.asarray(rmu, dtype=float).reshape(n)
                self._first = (np.asarray(jac, dtype=float).reshape(n, n),
                               np.asarray(rl, dtype=float).reshape(n))
            else:
                p = self.problem
                self._first = (np.asarray(p.jacobian(u, lam, mu), dtype=float).reshape(n, n),
                               np.asarray(p.dparam(u, lam, mu), dtype=float).reshape(n))
            self._key1 = key
        return self._first

    def _r_mu(self, u, lam, mu):
        """R_mu at the point of the last _first_at (u, lam, mu)."""
        if self._pfirst is not None:
            return self._rmu
        return np.asarray(self.problem.dparam2(u, lam, mu), dtype=float).reshape(self.n)

    def _second_at(self, x, mu):
        """((Jv)_u, (Jv)_lam, (Jv)_mu, d2R[v, v])."""
        self._first_at(x, mu)
        if self._second is None:
            n = self.n
            u, v, lam = self.split(x)
            mu = float(mu)
            if self._jvd is not None:
                b, c_lam, c_mu = self._jvd(u, lam, mu, v)
                b = np.asarray(b, dtype=float).reshape(n, n)
                # d2R[v, v] = B v only when normal_form asks (_d2)
                self._second = (b, np.asarray(c_lam, dtype=float).reshape(n),
                                np.asarray(c_mu, dtype=float).reshape(n), None)
                return self._second
            fns = _OneParam(self.problem, n, mu)
            b, c_lam, d2, h = fns.second(u, lam, v, self.typ)
            p = self.problem
            if self._jacd is not None:
                jmu = np.asarray(self._jacd(u, lam, mu, np.zeros(n), 0.0, 1.0), dtype=float)
                c_mu = jmu.reshape(n, n) @ v
            elif self._jvp is not None:
                c_mu = np.asarray(self._jvp(u, lam, mu, v, np.zeros(n), 0.0, 1.0), dtype=float)
            else:
                c_mu = (np.asarray(p.dparam2(u + h * v, lam, mu), dtype=float)
                        - np.asarray(p.dparam2(u - h * v, lam, mu), dtype=float)) / (2.0 * h)
            self._second = (b, c_lam, c_mu.reshape(n), d2)
        return self._second

    def _d2(self, x, mu):
        """d2R[v, v] at (x, mu)."""
        second = self._second_at(x, mu)
        if second[3] is None:
            second = self._second = second[:3] + (second[0] @ x[self.n:2 * self.n],)
        return second[3]

    def residual(self, x: np.ndarray, mu: float) -> np.ndarray:
        n = self.n
        u, v, lam = self.split(x)
        jac, _rl = self._first_at(x, mu)
        out = np.empty(2 * n + 1)
        out[:n] = (self._r if self._pfirst is not None else
                   np.asarray(self.problem.residual(u, lam, mu), dtype=float).reshape(n))
        np.matmul(jac, v, out=out[n:2 * n])
        out[2 * n] = self._norm_residual(v)
        return out

    def jacobian(self, x: np.ndarray, mu: float) -> np.ndarray:
        jac, rl = self._first_at(x, mu)
        b, c_lam, _c_mu, _d2 = self._second_at(x, mu)
        return _fold_jacobian(jac, rl, b, c_lam, self._row(self.split(x)[1]))

    def dparam(self, x: np.ndarray, mu: float) -> np.ndarray:
        u, _v, lam = self.split(x)
        self._first_at(x, mu)
        r_mu = self._r_mu(u, lam, mu)
        return np.concatenate([r_mu, self._second_at(x, mu)[2], [0.0]])

    def _lu_at(self, x, mu):
        """LU (getrf) of A = [[J, R_lam], [N'(v), 0]] at (x, mu), cached; None if singular."""
        jac, rl = self._first_at(x, mu)
        if self._lu is False:
            n = self.n
            a = self._abuf  # the previous point's LU, no longer cached: overwritten
            a[:n, :n] = jac
            a[:n, n] = rl
            if self.c is None:
                np.multiply(self._w, x[n:2 * n], out=a[n, :n])
            else:
                a[n, :n] = self.c
            a[n, n] = 0.0
            lu, piv, info = _getrf(a, overwrite_a=True)
            self._lu = None if info != 0 else (lu, piv)
        return self._lu

    def bordered_solve(self, x: np.ndarray, mu: float, row: np.ndarray,
                       rhs: np.ndarray) -> np.ndarray | None:
        """[[jacobian, dparam], [row]]^-1 rhs by block elimination with the (n + 1) LU of
        A = [[J, R_lam], [N'(v), 0]] (nonsingular on a fold curve away from degenerate folds):
        two solves with A of three columns each and a 2 x 2 system in (N'(v) . du, dmu), instead
        of the (2n + 2) LU. None where A is singular or the 2 x 2 system is ill-conditioned (the
        engine then solves the full matrix)."""
        n = self.n
        fac = self._lu_at(x, mu)
        if fac is None:
            return None
        lu, piv = fac
        k, c_mu = self._k_at(x, mu)
        # (du, dlam) = p0 + s p1 + dmu p2, s = N'(v) . du; f's last row is fixed (0, 1, 0)
        f = self._f
        f[:n, 0] = rhs[:n]
        np.negative(self._r_mu(x[:n], float(x[2 * n]), float(mu)), out=f[:n, 2])
        p, info = _getrs(lu, piv, f)
        if info != 0:
            return None
        # (dv, beta) = q0 + s q1 + dmu q2, where beta (the R_lam multiplier) must vanish
        g = self._g
        gn = g[:n]
        np.matmul(k, p, out=gn)
        np.negative(gn, out=gn)
        gn[:, 0] += rhs[n:2 * n]
        gn[:, 2] -= c_mu
        g[n, 0] = rhs[2 * n]  # the rest of g's last row stays 0
        q, info = _getrs(lu, piv, g)
        if info != 0:
            return None
        z = self._z
        z[:n] = p[:n]
        z[n:2 * n] = q[:n]
        z[2 * n] = p[n]
        e0, e1, e2 = (row[:2 * n + 1] @ z).tolist()
        # [[beta_s, beta_mu], [row_s, row_mu]] (s, dmu) = (-beta_0, rhs_last - row_0)
        q0, m11, m12 = q[n].tolist()
        m21, m22 = e1, e2 + float(row[2 * n + 1])
        det = m11 * m22 - m12 * m21
        if not (abs(det) > 1e-10 * (abs(m11 * m22) + abs(m12 * m21))) or not math.isfinite(det):
            return None
        r1 = -q0
        r2 = float(rhs[2 * n + 1]) - e0
        s = (r1 * m22 - m12 * r2) / det
        dmu = (m11 * r2 - m21 * r1) / det
        out = np.empty(2 * n + 2)
        coef = self._coef  # (1, s, dmu)
        coef[1] = s
        coef[2] = dmu
        np.matmul(z, coef, out=out[:2 * n + 1])
        out[2 * n + 1] = dmu
        return out

    def _k_at(self, x, mu):
        """([(Jv)_u, (Jv)_lam] (n, n + 1), (Jv)_mu)."""
        b, c_lam, c_mu, _d2 = self._second_at(x, mu)
        if self._k is None:
            n = self.n
            k = np.empty((n, n + 1))
            k[:, :n] = b
            k[:, n] = c_lam
            self._k = (k, c_mu)
        return self._k

    def normal_form(self, x: np.ndarray, mu: float) -> float:
        """a = w . d2R[v, v] / |v|^2 (scaled), w . R_lam = 1: > 0 on maximum folds of lam."""
        if self._native_nf is not None and self._native_nf[0] == (x.tobytes(), float(mu)):
            return self._native_nf[1]
        self._first_at(x, mu)
        if self._a is None:
            v = self.split(x)[1]
            fac = self._lu_at(x, mu) if self.c is None else None
            if fac is not None:
                # the bordered matrix of _normal_form is A^T: one getrs on A's cached LU
                rhs = np.zeros(self.n + 1)
                rhs[self.n] = 1.0
                sol, info = _getrs(fac[0], fac[1], rhs, trans=1)
                a = float(sol[:self.n] @ self._d2(x, mu)) if info == 0 else math.nan
            else:
                jac, rl = self._first_at(x, mu)
                a = _normal_form(jac, rl, self._w * v, self._d2(x, mu))
            self._a = a / float(v @ (self._w * v))
        return self._a


class _NormalFormKept:
    """A native fold corrector that hands its normal-form coefficient at each converged point to
    the FoldCurveProblem (the engine's monitor then costs nothing there)."""

    def __init__(self, adapter: FoldCurveProblem, native):
        self._adapter = adapter
        self._native = native
        self.tangent = native.tangent

    def correct(self, x, row, rhs, rinv, tol, ctol, max_iter, max_dist, weight):
        out = self._native.correct(x, row, rhs, rinv, tol, ctol, max_iter, max_dist, weight)
        if out[0] == 0:
            m = x.size - 1
            self._adapter._native_nf = ((x[:m].tobytes(), float(x[m])), self._native.normal_form)
        return out


def _expand(value, n: int, last: float, name: str) -> tuple[float, ...] | None:
    """Scale of u (length n) to the fold state (u, v, lam): (s, s, last); 2n + 1 kept."""
    if value is None:
        return None if last == 1.0 else tuple([1.0] * (2 * n) + [last])
    if len(value) == 2 * n + 1:
        return tuple(value)
    if len(value) != n:
        raise ValueError(f"ContinuationOptions.{name} has length {len(value)}; fold curves take "
                         f"n = {n} or 2n + 1 = {2 * n + 1}")
    return tuple(value) * 2 + (last,)


def fold_curve(problem: TwoParameterProblem, u_fold, lam_fold: float, v_fold, mu0: float,
               options: ContinuationOptions | None = None, *, direction: int = 1, tangent=None,
               monitors: Mapping[str, Callable[[np.ndarray, float, float], float]] | None = None,
               events: Mapping[str, tuple] | None = None,
               should_stop: Callable[[], bool] | None = None, fold_lam_scale: float = 1.0,
               stop_at_cusp: bool = False) -> Iterator[Item]:
    """Continue a fold of R(u, lam, mu) = 0 in mu; a generator like `continuation`.

    (u_fold, lam_fold, v_fold) is a guess of the fold at mu0 (v_fold = None: smallest singular
    vector of J); it is corrected at fixed mu0 first. Layout of every yielded BranchPoint:
    u = x = (u [0:n], v [n:2n], lam [2n]), lam = mu, tangent of length 2n + 2; monitors always
    hold 'fold_parameter' (lam) and 'normal_form_coefficient' (a > 0: maximum fold of lam).
    `split_fold_state` unpacks x. v is normalised by |v| = 1 in the scaled norm (see
    FoldCurveProblem); a `tangent` given to orient the start has length 2n + 2. Where a changes
    sign a located CuspPoint is yielded (and the branch stops there if stop_at_cusp). Turning
    points of the curve in mu are not reported: where w . R_lam != 0 they are exactly the points
    where a = 0, i.e. the cusps.

    options apply to the extended problem: lam_min / lam_max bound mu, lam_scale scales mu;
    u_scale / residual_scale of length n are extended to (s, s, fold_lam_scale) / (s, s, 1);
    state_bounds index x, so index k < n bounds u_k and 2n bounds the fold's lam.
    locate_folds is ignored. User monitors and events take (u, lam, mu).
    """
    options = ContinuationOptions() if options is None else options
    u_fold = np.array(u_fold, dtype=float).ravel()
    n = u_fold.size
    if not _is_real(fold_lam_scale) or not fold_lam_scale > 0.0:
        raise ValueError(f"fold_lam_scale must be > 0, got {fold_lam_scale!r}")
    lam_fold = float(lam_fold)
    mu0 = float(mu0)
    u_scale = _expand(options.u_scale, n, float(fold_lam_scale), "u_scale")
    r_scale = _expand(options.residual_scale, n, 1.0, "residual_scale")
    s_u = np.ones(n) if u_scale is None else np.array(u_scale[:n])
    if v_fold is None:
        rinv = None if r_scale is None else 1.0 / np.array(r_scale[:n])
        jac = np.asarray(problem.jacobian(u_fold, lam_fold, mu0), dtype=float).reshape(n, n)
        v_fold = _null_vector(jac, s_u, rinv)
    v = np.array(v_fold, dtype=float).ravel()
    norm_v = math.sqrt(float(np.sum((v / s_u) ** 2))) if v.shape == (n,) else 0.0
    if not (norm_v > 0.0 and math.isfinite(norm_v)):
        raise ValueError(f"v_fold must be a nonzero finite vector of length {n}")
    v = v / norm_v
    adapter = FoldCurveProblem(problem, None, s_u, n=n)

    user_monitors = _check_monitors(monitors)
    user_events = _check_events(events)
    for name in _FOLD_MONITORS:
        if name in user_monitors:
            raise ValueError(f"monitor name {name!r} is reserved on fold curves")
    if _CUSP_EVENT in user_events:
        raise ValueError(f"event name {_CUSP_EVENT!r} is reserved on fold curves")

    def lift(fn):
        return lambda x, mu: fn(x[:n], float(x[2 * n]), mu)

    ext_monitors = {name: lift(fn) for name, fn in user_monitors.items()}
    ext_monitors["fold_parameter"] = lambda x, mu: float(x[2 * n])
    ext_monitors["normal_form_coefficient"] = adapter.normal_form
    ext_events = {name: (lift(fn), target, stop) for name, (fn, target, stop)
                  in user_events.items()}
    ext_events[_CUSP_EVENT] = (adapter.normal_form, 0.0, bool(stop_at_cusp))
    inner = dataclasses.replace(options, u_scale=u_scale, residual_scale=r_scale,
                                locate_folds=False)
    stream = continuation(adapter, np.concatenate([u_fold, v, [lam_fold]]), mu0, inner,
                          direction=direction, tangent=tangent, monitors=ext_monitors,
                          events=ext_events, should_stop=should_stop)
    return _fold_curve_stream(stream, n)


def _fold_curve_stream(stream, n: int):
    for item in stream:
        if isinstance(item, FoldPoint):
            continue
        if isinstance(item, EventPoint) and item.name == _CUSP_EVENT:
            x = item.u
            before, after = ((FoldKind.MAXIMUM, FoldKind.MINIMUM) if item.crossing < 0 else
                             (FoldKind.MINIMUM, FoldKind.MAXIMUM))
            yield CuspPoint(x[:n], x[n:2 * n], float(x[2 * n]), item.lam, item.value,
                            item.located, item.residual_norm, item.interval, item.index_interval,
                            before, after)
            continue
        yield item


def run_fold_curve(problem: TwoParameterProblem, u_fold, lam_fold: float, v_fold, mu0: float,
                   options: ContinuationOptions | None = None, **kwargs) -> Branch:
    """`fold_curve(...)` consumed into a Branch (u: (m, 2n + 1) fold states, lam: mu)."""
    n = np.size(u_fold)
    return collect(fold_curve(problem, u_fold, lam_fold, v_fold, mu0, options, **kwargs),
                   2 * n + 1)
