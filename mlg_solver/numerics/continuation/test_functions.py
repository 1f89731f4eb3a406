"""Test functions and the location of special points: sign changes, second derivatives, the
extended fold system and `locate_fold`, the normal-form coefficient and the fold kind, null
vectors.

Without the problem's jvp_derivative / jacobian_derivative, second derivatives are central
differences of `jacobian` / `dparam` along the null vector, which is two Jacobian evaluations,
not n, because d(Jv)/du = d/deps J(u + eps v) by the symmetry of second derivatives. These
matrices only enter Newton matrices, never residuals, so they change the convergence rate, not
the accuracy of a located fold.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgesv as _gesv
from scipy.linalg.lapack import dgetrf as _getrf
from scipy.linalg.lapack import dgetrs as _getrs

from .options import _scaled_vector
from .problems import ContinuationProblem
from .results import FoldKind, FoldLocation

_EPS = float(np.finfo(float).eps)
_FD_REL = _EPS ** (1.0 / 3.0)  # central-difference step relative to the variable's size


def _crossed(g0: float, g1: float) -> bool:
    return g0 * g1 < 0.0 or (g1 == 0.0 and g0 != 0.0)


def _fd_step(u: np.ndarray, v: np.ndarray, typ: np.ndarray) -> float:
    """Step h so that h |v_i| <= eps^(1/3) max(|u_i|, typ_i) for every component."""
    ratio = float(np.max(np.abs(v) / np.maximum(np.abs(u), typ)))
    return _FD_REL / ratio if ratio > 0.0 else _FD_REL


class _OneParam:
    """Callables of a problem at fixed extra arguments (nothing, or mu of a two-parameter one)."""

    __slots__ = ("dpar", "jac", "jacd", "jvd", "jvp", "n", "res")

    def __init__(self, problem, n: int, mu: float | None = None):
        self.n = n
        jvp = getattr(problem, "jvp_derivative", None)
        jacd = getattr(problem, "jacobian_derivative", None)
        jvd = getattr(problem, "jv_derivatives", None)
        if mu is None:
            self.res = problem.residual
            self.jac = problem.jacobian
            self.dpar = problem.dparam
            self.jvp = jvp
            self.jacd = jacd
            self.jvd = jvd
        else:
            self.jvd = None if jvd is None else (lambda u, lam, v: jvd(u, lam, mu, v)[:2])
            self.res = lambda u, lam: problem.residual(u, lam, mu)
            self.jac = lambda u, lam: problem.jacobian(u, lam, mu)
            self.dpar = lambda u, lam: problem.dparam(u, lam, mu)
            self.jvp = None if jvp is None else (
                lambda u, lam, v, w, wlam: jvp(u, lam, mu, v, w, wlam, 0.0))
            self.jacd = None if jacd is None else (
                lambda u, lam, w, wlam: jacd(u, lam, mu, w, wlam, 0.0))

    def first(self, u, lam):
        n = self.n
        return (np.asarray(self.jac(u, lam), dtype=float).reshape(n, n),
                np.asarray(self.dpar(u, lam), dtype=float).reshape(n))

    def second(self, u, lam, v, typ):
        """B = d(J v)/du (n, n), C = d(J v)/dlam (n,), d2R/du2[v, v] (n,), and the FD step."""
        n = self.n
        h = _fd_step(u, v, typ)
        if self.jvd is not None:
            b, c = self.jvd(u, lam, v)
            b = np.asarray(b, dtype=float).reshape(n, n)
            return b, np.asarray(c, dtype=float).reshape(n), b @ v, h
        if self.jacd is not None:
            b = np.asarray(self.jacd(u, lam, v, 0.0), dtype=float).reshape(n, n)
            c = np.asarray(self.jacd(u, lam, np.zeros(n), 1.0), dtype=float).reshape(n, n) @ v
            return b, c, b @ v, h
        up = u + h * v
        um = u - h * v
        b = (np.asarray(self.jac(up, lam), dtype=float).reshape(n, n)
             - np.asarray(self.jac(um, lam), dtype=float).reshape(n, n)) / (2.0 * h)
        if self.jvp is not None:
            c = np.asarray(self.jvp(u, lam, v, np.zeros(n), 1.0), dtype=float).reshape(n)
            d2 = np.asarray(self.jvp(u, lam, v, v, 0.0), dtype=float).reshape(n)
        else:
            c = (np.asarray(self.dpar(up, lam), dtype=float).reshape(n)
                 - np.asarray(self.dpar(um, lam), dtype=float).reshape(n)) / (2.0 * h)
            d2 = b @ v
        return b, c, d2, h


def _fold_jacobian(jac, rl, b, c_lam, c) -> np.ndarray:
    """[[J, 0, R_lam], [(Jv)_u, J, (Jv)_lam], [0, c^T, 0]]."""
    n = jac.shape[0]
    m = np.zeros((2 * n + 1, 2 * n + 1), order="F")
    m[:n, :n] = jac
    m[:n, 2 * n] = rl
    m[n:2 * n, :n] = b
    m[n:2 * n, n:2 * n] = jac
    m[n:2 * n, 2 * n] = c_lam
    m[2 * n, n:2 * n] = c
    return m


def _fold_step(jac, rl, b, c_lam, c, g) -> np.ndarray | None:
    """The Newton step dx = -[[J, 0, R_lam], [(Jv)_u, J, (Jv)_lam], [0, c^T, 0]]^-1 g of the
    fold system by block elimination with the (n + 1) LU of A = [[J, R_lam], [c^T, 0]]
    (nonsingular at a regular fold, where J is not): (du, dlam) = p0 + s p1 with s = c . du, then
    (dv, beta) = q0 + s q1 with beta, the R_lam multiplier of the second block row, zero. Four
    solves of n + 1 instead of the (2n + 1) LU; None where A is singular, where beta does not
    depend on s (a degenerate fold) or where the step does not solve the full system to 1e-9
    componentwise (A ill-conditioned): the caller then solves the full matrix."""
    n = jac.shape[0]
    a = np.empty((n + 1, n + 1), order="F")
    a[:n, :n] = jac
    a[:n, n] = rl
    a[n, :n] = c
    a[n, n] = 0.0
    lu, piv, info = _getrf(a, overwrite_a=True)
    if info != 0:
        return None
    f = np.zeros((n + 1, 2), order="F")
    f[:n, 0] = -g[:n]
    f[n, 1] = 1.0
    p, info = _getrs(lu, piv, f)
    if info != 0:
        return None
    h = np.zeros((n + 1, 2), order="F")
    h[:n] = -(b @ p[:n] + np.outer(c_lam, p[n]))
    h[:n, 0] -= g[n:2 * n]
    h[n, 0] = -g[2 * n]
    q, info = _getrs(lu, piv, h)
    if info != 0 or not abs(q[n, 1]) > 1e-12 * (abs(q[n, 0]) + np.max(np.abs(q[:n, 1]))):
        return None
    s = -q[n, 0] / q[n, 1]
    du, dv, dl = p[:n, 0] + s * p[:n, 1], q[:n, 0] + s * q[:n, 1], p[n, 0] + s * p[n, 1]
    # A can be ill-conditioned where the full matrix is not (far from a fold): check the step on
    # the full system, three products of n x n, and let the caller solve that where it fails
    r1, r2 = jac @ du + rl * dl, b @ du + jac @ dv + c_lam * dl
    size = (np.abs(jac) @ np.abs(du) + np.abs(rl) * abs(dl), np.abs(b) @ np.abs(du) + np.abs(jac) @ np.abs(dv)
            + np.abs(c_lam) * abs(dl))  # fmt: skip
    err = max(float(np.max(np.abs(r1 + g[:n]) / (size[0] + np.abs(g[:n]) + 1e-300))),
              float(np.max(np.abs(r2 + g[n:2 * n]) / (size[1] + np.abs(g[n:2 * n]) + 1e-300))))  # fmt: skip
    if not err <= 1e-9:
        return None
    return np.concatenate([du, dv, [dl]])


def _normal_form(jac, rl, c, d2vv) -> float:
    """a = w . d2R[v, v] with J^T w = 0, w . R_lam = 1 (bordered with c, c . v = 1)."""
    n = jac.shape[0]
    m = np.empty((n + 1, n + 1), order="F")
    m[:n, :n] = jac.T
    m[:n, n] = c
    m[n, :n] = rl
    m[n, n] = 0.0
    rhs = np.zeros(n + 1)
    rhs[n] = 1.0
    sol, info = _solve(m, rhs)
    if info != 0:
        return math.nan
    return float(sol[:n] @ d2vv)


def _solve(m: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, int]:
    """(m^-1 rhs, info) by LAPACK gesv (info != 0: singular); m is overwritten when it is in
    Fortran order. np.linalg.solve's algorithm without its per-call overhead."""
    _lu, _piv, sol, info = _gesv(m, rhs, overwrite_a=True)
    return sol, info


def _kind(a: float) -> FoldKind | None:
    if a > 0.0:
        return FoldKind.MAXIMUM
    if a < 0.0:
        return FoldKind.MINIMUM
    return None


def _null_vector(jac: np.ndarray, s_u: np.ndarray, rinv: np.ndarray | None) -> np.ndarray:
    """Right singular vector of the smallest singular value of the scaled J, unit scaled norm."""
    m = jac * s_u
    if rinv is not None:
        m = m * rinv[:, None]
    return np.linalg.svd(m)[2][-1] * s_u


def locate_fold(problem: ContinuationProblem, u: np.ndarray, lam: float,
                v: np.ndarray | None = None, *, u_scale=None, lam_scale: float = 1.0,
                residual_scale=None, tol: float = 1e-10, newton_tol: float = 1e-10,
                max_iter: int = 30) -> FoldLocation:
    """Newton on [R(u, lam) = 0; J(u, lam) v = 0; c . v - 1 = 0] in (u, v, lam) from a guess.

    v is the null-vector guess (default: smallest right singular vector of the scaled J); c is
    fixed to v / u_scale**2 after scaling v to unit scaled norm. Converged when the Newton step
    is below `tol` relative (lam: to max(|lam|, lam_scale); u_i: to max(|u_i|, u_scale_i)) and
    the scaled residual is below `newton_tol`. Never raises on numerical failure.
    """
    u = np.array(u, dtype=float).ravel()
    n = u.size
    lam = float(lam)
    s_u = _scaled_vector(u_scale, n, "u_scale")
    rinv = None if residual_scale is None else 1.0 / _scaled_vector(residual_scale, n,
                                                                     "residual_scale")
    fns = _OneParam(problem, n)
    jac, rl = fns.first(u, lam)
    if v is None:
        v = _null_vector(jac, s_u, rinv)
    v = np.array(v, dtype=float).ravel()
    norm_v = math.sqrt(float(np.sum((v / s_u) ** 2)))
    if v.shape != (n,) or not norm_v > 0.0 or not math.isfinite(norm_v):
        raise ValueError(f"null-vector guess must be a nonzero finite vector of length {n}")
    v = v / norm_v
    c = v / s_u**2
    x = np.concatenate([u, v, [lam]])
    iterations = 0
    converged = False
    message = f"no convergence in {max_iter} iterations"
    with np.errstate(all="ignore"):
        for it in range(max_iter):
            uu, vv, ll = x[:n], x[n:2 * n], float(x[2 * n])
            if it > 0:
                jac, rl = fns.first(uu, ll)
            r = np.asarray(fns.res(uu, ll), dtype=float).reshape(n)
            b, c_lam, _d2, _h = fns.second(uu, ll, vv, s_u)
            g = np.concatenate([r, jac @ vv, [c @ vv - 1.0]])
            dx = _fold_step(jac, rl, b, c_lam, c, g)
            info = 0
            if dx is None:
                dx, info = _solve(_fold_jacobian(jac, rl, b, c_lam, c), -g)
            if info != 0:
                message = "singular extended Jacobian (degenerate fold?)"
                break
            if not np.all(np.isfinite(dx)):
                message = "non-finite Newton step"
                break
            x = x + dx
            iterations += 1
            small_u = float(np.max(np.abs(dx[:n]) / np.maximum(np.abs(x[:n]), s_u)))
            small_lam = abs(dx[2 * n]) / max(abs(x[2 * n]), lam_scale)
            if max(small_u, small_lam) <= tol:
                converged = True
                break
        uu, vv, ll = x[:n], x[n:2 * n], float(x[2 * n])
        r = np.asarray(fns.res(uu, ll), dtype=float).reshape(n)
        rs = r if rinv is None else r * rinv
        rnorm = float(np.max(np.abs(rs)))
        if not math.isfinite(rnorm):
            converged = False
            message = "non-finite residual"
        elif converged and rnorm > newton_tol:
            converged = False
            message = f"Newton step converged but residual {rnorm:.3g} > newton_tol"
        if converged:
            message = f"converged in {iterations} iterations"
        vv = vv / math.sqrt(float(np.sum((vv / s_u) ** 2)))
        a = math.nan
        if math.isfinite(rnorm):
            jac, rl = fns.first(uu, ll)
            a = _normal_form(jac, rl, c, fns.second(uu, ll, vv, s_u)[2])
    uu = uu.copy()
    uu.flags.writeable = False
    vv.flags.writeable = False
    return FoldLocation(converged, uu, ll, vv, iterations, rnorm, a, _kind(a), message)
