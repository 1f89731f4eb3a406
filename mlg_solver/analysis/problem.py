"""The gear as a continuation problem for :mod:`mlg_solver.numerics.continuation`.

``GearProblem(params, parameter="F_act")``: u = the unknowns of the branch mode (Theta1 is a
state; 39 for one stay), lam = the continuation parameter (``F_act`` [N], or ``F_unlock`` [N], or
any numeric parameter of the gear's layout in SI units, e.g. ``psi_d`` [rad], ``stay2.L3`` [m]),
optionally a second parameter mu for fold curves (``second="psi_d"`` or ``"b"``, ...). Residual,
Jacobian, parameter derivatives and the second derivatives needed at folds all come from the
generated exact derivatives (:class:`~mlg_solver.gears.model.GearModel`).
"""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mlg_solver.gears.layout import (
    BRANCH,
    IDX,
    STAY_EQUATION_NAMES,
    STAY_FORCE_NAMES,
    STAY_STATE_NAMES,
    layout_for,
)
from mlg_solver.gears.model import GearModel
from mlg_solver.gears.params import PARAM_NAMES, GearParams, ParameterError


@dataclass(frozen=True)
class ParameterPath:
    """A curve mu -> values of named numeric parameters, continued in mu as one parameter (e.g.
    ``stay2.phi``, the cone angle that places a stay's hardpoint A: three coordinates move
    together). ``value(mu)`` / ``slope(mu)`` give the parameters' values and their exact
    derivative in mu (arrays in the order of ``targets``); ``gear_at(params, mu)`` the gear at mu;
    ``scale`` the typical size of mu."""

    name: str
    targets: tuple[str, ...]
    value: Callable[[float], np.ndarray]
    slope: Callable[[float], np.ndarray]
    gear_at: Callable[[GearParams, float], GearParams]
    scale: float = 1.0


class GearProblem:
    """R(u, lam[, mu]) = 0 of the gear, u = the branch-mode unknowns (see layout.BRANCH).

    ``parameter`` / ``second`` name what lam and mu are: a variable (``F_act``, ``F_unlock``) or a
    numeric parameter; ``second`` may also be a :class:`ParameterPath`. The other fixed variables (F_act or F_unlock, and the unlock force of every
    further stay) take their values from ``fixed`` (default: each stay's unlock force, F_act = 0).
    """

    def __init__(
        self,
        params: GearParams,
        parameter: str = "F_act",
        second: str | None = None,
        fixed=None,
        fixed_vars: tuple[str, ...] = BRANCH.fixed,
    ):
        self.layout = L = layout_for(params.n_stays)
        self.path = second if isinstance(second, ParameterPath) else None
        if self.path is not None:
            unknown = [t for t in self.path.targets if t not in L.param_index]
            if unknown:
                raise ParameterError("second", f"path {self.path.name!r} moves unknown parameters {unknown}")
            self._path_cols = np.array([L.param_index[t] for t in self.path.targets])
            self._path_mu = None  # mu of the cached slope
            second = None
        for name in (parameter, second):
            if name is not None and name not in L.index and name not in L.param_index:
                raise ParameterError("parameter", f"unknown continuation parameter {name!r}")
            if name in L.index and name not in fixed_vars:
                raise ParameterError("parameter", f"{name!r} is a state here; fix it to continue in it")
        if len(fixed_vars) != 2 or any(v not in IDX for v in fixed_vars):
            raise ParameterError("fixed_vars", f"need two variable names, got {fixed_vars!r}")
        self.params = params
        self.parameter = parameter
        self.second = second  # a name, or None (also when mu is a path)
        self.model = GearModel(params)
        self.vec = self.model.pvec
        self.z0 = np.zeros(L.n_variables)
        for k, s in enumerate(params.stays):
            self.z0[L.index[L.unlock_names[k]]] = s.unlock_force
        for k, v in (fixed or {}).items():
            self.z0[L.index[k]] = v
        fixed_all = set(fixed_vars) | set(L.unlock_names[1:])
        self.cols = np.array([i for i, n in enumerate(L.variable_names) if n not in fixed_all])
        self.n = len(self.cols)
        self.w = self.model.scale
        self._key = None
        self._val = None
        # where lam / mu go in the generated code's inputs (and their columns in its
        # derivatives): (0, index in z) or (1, index in p), None without mu
        self._slots = tuple(
            None if name is None else
            (0, L.index[name]) if name in L.index else (1, L.param_index[name])
            for name in (parameter, second))

    # -- layout -----------------------------------------------------------------------------
    def z(self, u, lam, mu=None):
        """Every variable at (u, lam, mu) (lam/mu only when they are variables)."""
        z = self.z0.copy()
        z[self.cols] = u
        for name, val in ((self.parameter, lam), (self.second, mu)):
            if name in self.layout.index:
                z[self.layout.index[name]] = val
        return z

    def pvector(self, lam, mu=None):
        vec = self.vec.copy()
        for name, val in ((self.parameter, lam), (self.second, mu)):
            if name in self.layout.param_index:
                vec[self.layout.param_index[name]] = val
        if self.path is not None and mu is not None:
            vec[self._path_cols] = self.path.value(float(mu))
        return vec

    def _slope(self, mu):
        """The path's d(parameters)/dmu at mu (cached for the last mu)."""
        if self._path_mu != mu:
            self._path_slope = np.asarray(self.path.slope(float(mu)), dtype=float)
            self._path_mu = mu
        return self._path_slope

    def index(self, name: str) -> int:
        """Position of a variable in u."""
        return int(np.nonzero(self.cols == self.layout.index[name])[0][0])

    def state_of(self, z) -> np.ndarray:
        return np.asarray(z)[self.cols]

    def _load(self, u, lam, mu):
        """Write (u, lam, mu) into the generated code's input buffers (z, p); the compiled
        instance is shared per thread and topology, so every entry is written, unless its
        ``owner`` token says that this problem wrote the same point last (then nothing is)."""
        cg = self.model.compiled
        token = (self, np.asarray(u, dtype=float).tobytes(), lam, mu)
        if cg.owner == token:
            return cg
        zb, pb, _w = cg.inputs
        zb[:] = self.z0
        zb[self.cols] = u
        pb[:] = self.vec
        s_lam, s_mu = self._slots
        (zb, pb)[s_lam[0]][s_lam[1]] = lam
        if s_mu is not None and mu is not None:
            (zb, pb)[s_mu[0]][s_mu[1]] = mu
        if self.path is not None and mu is not None:
            pb[self._path_cols] = self.path.value(float(mu))
        cg.owner = token
        return cg

    def _cols_of(self, jz, jp, mu=None):
        """(dR/dlam, dR/dmu or None) columns of (dR/dz, dR/dp), copied; along a path dR/dmu is
        dR/dp of its parameters times their slope."""
        h_lam, h_mu = self._slots
        c_lam = (jz, jp)[h_lam[0]][:, h_lam[1]].copy()
        if self.path is not None and mu is not None:
            return c_lam, jp[:, self._path_cols] @ self._slope(mu)
        return c_lam, None if h_mu is None else (jz, jp)[h_mu[0]][:, h_mu[1]].copy()

    def first(self, u, lam, mu=None):
        """(R, dR/du, dR/dlam) at (u, lam), or (R, dR/du, dR/dlam, dR/dmu) at (u, lam, mu): one
        generated call, fresh arrays, no caching (the engine's evaluate-once protocol)."""
        r, jz, jp = self._load(u, lam, mu).jacobian_here()
        c_lam, c_mu = self._cols_of(jz, jp, mu)
        if mu is None:
            return r.copy(), jz[:, self.cols], c_lam
        return r.copy(), jz[:, self.cols], c_lam, c_mu

    def _eval(self, u, lam, mu):
        """(R, dR/du, dR/dlam, dR/dmu or None) at (u, lam, mu), cached for the last point; the
        columns are copied out of the generated code's buffers once."""
        u = np.asarray(u, dtype=float)
        key = (u.tobytes(), float(lam), None if mu is None else float(mu))
        if key != self._key:
            r, jz, jp = self._load(u, lam, mu).jacobian_here()
            self._val = (r.copy(), jz[:, self.cols]) + self._cols_of(jz, jp, mu)
            self._key = key
        return self._val

    # -- the protocol ---------------------------------------------------------------------
    def residual(self, u, lam, mu=None):
        return self._eval(u, lam, mu)[0]

    def jacobian(self, u, lam, mu=None):
        return self._eval(u, lam, mu)[1].copy()

    def dparam(self, u, lam, mu=None):
        return self._eval(u, lam, mu)[2]

    def dparam2(self, u, lam, mu):
        return self._eval(u, lam, mu)[3]

    def _direction(self, w, wlam, wmu):
        wz = np.zeros(self.layout.n_variables)
        wz[self.cols] = w
        wp = np.zeros(len(self.vec))
        for name, val in ((self.parameter, wlam), (self.second, wmu)):
            if name is None or val == 0:
                continue
            if name in self.layout.index:
                wz[self.layout.index[name]] = val
            else:
                wp[self.layout.param_index[name]] = val
        return wz, wp

    def _path_direction(self, wp, mu, wmu):
        if self.path is not None and wmu != 0:
            wp[self._path_cols] += wmu * self._slope(mu)
        return wp

    def jacobian_derivative(self, u, lam, *args):
        """d/deps J(u + eps w, lam + eps wlam[, mu + eps wmu]), exact. Call as (u, lam, w, wlam)
        or (u, lam, mu, w, wlam, wmu)."""
        if len(args) == 2:
            mu, (w, wlam), wmu = None, args, 0.0
        else:
            mu, w, wlam, wmu = args
        wz, wp = self._direction(np.asarray(w, dtype=float), float(wlam), float(wmu))
        wp = self._path_direction(wp, mu, float(wmu))
        hz, _ = self.model.second(self.z(u, lam, mu), wz, self.pvector(lam, mu), wp)
        return hz[:, self.cols]

    def _hcol(self, name, hz, hp):
        if name in self.layout.index:
            return hz[:, self.layout.index[name]]
        return hp[:, self.layout.param_index[name]]

    def jv_derivatives(self, u, lam, *args):
        """(d(J v)/du, d(J v)/dlam[, d(J v)/dmu]) at (u, lam[, mu]), exact, from one directional
        second derivative: d/deps (dR/dz, dR/dp)(z + eps v) holds d(J v)/dz and d(J v)/dp by the
        symmetry of second derivatives. Call as (u, lam, v) or (u, lam, mu, v)."""
        mu, v = (None, args[0]) if len(args) == 1 else args
        cg = self._load(u, lam, mu)
        wb = cg.inputs[2]
        wb.fill(0.0)
        wb[self.cols] = v
        hz, hp = cg.second_here()
        c_lam, c_mu = self._cols_of(hz, hp, mu)
        return (hz[:, self.cols], c_lam) if mu is None else (hz[:, self.cols], c_lam, c_mu)

    def native_corrector(self):
        """The compiled corrector of the engine (gears/corrector.c) for this problem's branch:
        lam a variable or one parameter, no second parameter; None where it does not apply (a
        fold curve, CasADi's virtual machine, no compiler)."""
        from mlg_solver.gears.compiled import NativeCorrector

        s_lam, s_mu = self._slots
        cg = self.model.compiled
        if s_mu is not None or self.path is not None or cg.backend != "c" or self.n != self.layout.n_equations:
            return None
        key = ("branch", tuple(self.cols), s_lam)  # the corrector depends only on the selection
        native = cg.correctors.get(key)
        if native is None:
            try:
                native = cg.correctors[key] = NativeCorrector(cg, self.cols, s_lam[0] == 1, s_lam[1],
                                                              self.block_order())  # fmt: skip
            except (FileNotFoundError, OSError, subprocess.CalledProcessError):
                return None
        return _FixedInputs(self, native)

    def block_order(self):
        """(positions of the unknowns, positions of the rows, blocks) in the bordered matrix
        [[dR/du, dR/dlam], [arclength row]] ordered in blocks: each sidestay's variables and
        equations together (stay 1, stay 2, ...), then the strut's, lam and the arclength row last.
        The stays couple only through the strut, so the blocks factor without filling each other.
        ``blocks``: each stay's [start, end) in that order when every stay has as many unknowns as
        equations (the compiled LU then confines its work to a block), else empty."""
        L = self.layout

        def stay_of(name, pool):
            head, _, bare = name.rpartition(".")
            if bare not in pool:
                return L.n_stays  # the strut's (the border)
            return int(head[4:]) - 1 if head.startswith("stay") else 0

        var_key = [stay_of(L.variable_names[c], _STAY_VARIABLES) for c in self.cols] + [L.n_stays + 1]
        row_key = [stay_of(e, _STAY_EQUATIONS) for e in L.equation_names] + [L.n_stays + 1]
        pc, pr = (np.empty(len(k), dtype=int) for k in (var_key, row_key))
        pc[np.argsort(var_key, kind="stable")] = np.arange(len(var_key))
        pr[np.argsort(row_key, kind="stable")] = np.arange(len(row_key))
        sizes = [var_key.count(s) for s in range(L.n_stays)]
        square = sizes == [row_key.count(s) for s in range(L.n_stays)]
        ends = np.cumsum(sizes)
        blocks = tuple(zip((ends - sizes).tolist(), ends.tolist())) if square else ()
        return pc, pr, blocks

    def native_fold_corrector(self, normalisation_weights):
        """The compiled corrector of fold curves (gears/corrector.c) in (lam, mu), with the
        scaled normalisation of v by ``normalisation_weights``; None where it does not apply
        (mu not given or a path, CasADi's virtual machine, no compiler)."""
        from mlg_solver.gears.compiled import NativeFoldCorrector

        s_lam, s_mu = self._slots
        cg = self.model.compiled
        if s_mu is None or cg.backend != "c" or self.n != self.layout.n_equations:
            return None
        try:
            native = NativeFoldCorrector(cg, self.cols, s_lam, s_mu, normalisation_weights)
        except (FileNotFoundError, OSError, subprocess.CalledProcessError):
            return None
        return _FixedInputs(self, native)

    # -- scales for the engine -----------------------------------------------------------------
    def u_scale(self):
        """Typical sizes: 1 m for positions, 1 rad for angles, the gear weight for forces; a
        sidestay's variables times sqrt(n_stays), so that the scaled arclength of a branch (and
        with it the number of points at the largest step) does not grow with the number of stays."""
        s = []
        per_stay = np.sqrt(self.params.n_stays)
        for c in self.cols:
            name = self.layout.variable_names[c].split(".")[-1]
            if name.startswith("theta"):
                s.append(1.0)
            elif name[0] in "XYZ":
                s.append(self.params.L1 / 2)
            elif name == "L_act":
                s.append(0.5)
            else:
                s.append(_scale_of("F_act", self.params) if name == "F_act" else self.params.force_scale)
            if name in _STAY_VARIABLES:
                s[-1] *= per_stay
        return tuple(s)

    def lam_scale(self):
        return _scale_of(self.parameter, self.params)

    def mu_scale(self):
        return self.path.scale if self.path is not None else _scale_of(self.second, self.params)


class _FixedInputs:
    """A native corrector that writes the problem's fixed values (z0, the parameter vector, zero
    directions) into the generated code's input buffers before a call, unless the buffers' owner
    is still this object: the correctors write only the free entries (u, lam, mu and v at the
    unknowns), so the fixed ones stay from one call to the next."""

    def __init__(self, problem: GearProblem, native):
        self._problem = problem
        self._native = native
        self.tangent = native.tangent

    def correct(self, x, row, rhs, rinv, tol, ctol, max_iter, max_dist, weight):
        cg = self._native.gear
        if cg.owner is not self:
            zb, pb, wb = cg.inputs
            zb[:] = self._problem.z0
            pb[:] = self._problem.vec
            wb.fill(0.0)
            cg._wp.fill(0.0)
        out = self._native.correct(x, row, rhs, rinv, tol, ctol, max_iter, max_dist, weight)
        cg.owner = self
        return out

    @property
    def normal_form(self):
        return self._native.normal_form


_STAY_VARIABLES = frozenset(STAY_STATE_NAMES + STAY_FORCE_NAMES)  # one stay's variable names
_STAY_EQUATIONS = frozenset(STAY_EQUATION_NAMES)  # one stay's equation names


def _scale_of(name, params):
    L = layout_for(params.n_stays)
    if name in L.index and name.startswith("theta"):
        return 1.0
    if name in L.index:
        act = params.actuator
        return params.gravity_moment_peak / max(act.b, 1e-3)
    if name is None:
        return 1.0
    from mlg_solver.gears.params import param_vector

    v = abs(float(param_vector(params)[L.param_index[name]]))
    return max(v, 1e-3)


THETA1_U = int(np.nonzero(np.array(BRANCH.unknown_indices()) == IDX["theta1"])[0][0])
L_ACT_U = int(np.nonzero(np.array(BRANCH.unknown_indices()) == IDX["L_act"])[0][0])

__all__ = ["GearProblem", "ParameterPath", "THETA1_U", "L_ACT_U", "PARAM_NAMES"]
