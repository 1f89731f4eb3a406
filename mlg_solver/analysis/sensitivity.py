"""Exact sensitivities of a retraction's metrics to the gear's parameters (actuator, hardpoints, ...).

The peak force is the largest of its candidates: the force at the start angle, the retracted
hold (Theta1 at the end of the range) and every interior maximum fold. Each candidate's
derivative is the partial derivative of F_act at fixed Theta1:

* at an end the angle is fixed by the range;
* at a fold dF_act/dTheta1 = 0, so the fold's angle moves but, to first order, not its force
  (the envelope theorem): d F_fold / dp = dF_act/dp at (Theta1_fold, fixed).

At fixed Theta1 (and fixed unlock forces) the other 39 variables y solve R(y, p) = 0, so
dy/dp = -R_y^{-1} R_p and dF_act/dp = -w^T R_p with the adjoint R_y^T w = e_F: one solve per
point gives the derivative with respect to every parameter, from the generated exact R_y and R_p
(:class:`~mlg_solver.gears.model.GearModel`).

The peak is not differentiable where two candidates tie (the peak moves from an interior fold to
the retracted hold, say): there its one-sided derivatives are reported, d/dp+ = the largest of
the tied candidates' derivatives and d/dp- = the smallest.

The work W = -integral of M_req dTheta1 (M_req = F_act b sin psi) does not depend on the
actuator; for other parameters dW/dp = -integral of b sin(psi) dF_act/dp dTheta1 on the
quadrature of :func:`~mlg_solver.analysis.metrics.work`. The stroke L_act(start) - L_act(end)
depends only on the actuator (complex-step derivatives of the closed-form length).
Efficiency = W / (F_peak stroke), so d ln(eta) = d ln W - d ln F_peak - d ln(stroke).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mlg_solver.analysis.metrics import PeakKind, work_rule
from mlg_solver.gears.kinematics import actuator_length, actuator_lever
from mlg_solver.gears.layout import THETA, layout_for
from mlg_solver.gears.model import GearModel
from mlg_solver.gears.params import GearParams, ParameterError
from mlg_solver.gears.statics import statics

ACTUATOR_NAMES = ("a", "b", "psi_d")
HARDPOINT_NAMES = ("A_X", "A_Y", "A_Z", "B_x", "B_s", "B_p", "E_x", "E_s", "E_p")
TIE_TOL = 1e-9  # candidates within this fraction of the peak tie: one-sided derivatives


def design_names(params: GearParams) -> tuple[str, ...]:
    """The actuator's and every stay's hardpoint coordinates, in layout names (``stay2.A_X``)."""
    layout = layout_for(params.n_stays)
    return ACTUATOR_NAMES + tuple(layout.stay_prefix(k) + n for k in range(params.n_stays) for n in HARDPOINT_NAMES)


def check_names(params: GearParams, names) -> tuple[str, ...]:
    """``names`` as a tuple of the gear's numeric parameter names; ParameterError for unknown ones."""
    layout = layout_for(params.n_stays)
    names = tuple(names)
    for n in names:
        if n not in layout.param_index:
            raise ParameterError("names", f"unknown parameter {n!r}; known: {', '.join(layout.param_names)}")
    return names


def force_partials(params: GearParams, z, names) -> np.ndarray:
    """dF_act/dp at fixed Theta1 and unlock forces, shape (n_points, len(names)), at equilibria
    ``z`` (n_points, n_variables) of ``params`` (adjoint of the generated Jacobian)."""
    model = GearModel(params)
    layout = model.layout
    names = check_names(params, names)
    cols = layout.unknown_indices(THETA)
    i_f = cols.index(layout.index["F_act"])
    pidx = [layout.param_index[n] for n in names]
    z = np.atleast_2d(np.asarray(z, float))
    jy = np.empty((len(z), len(cols), len(cols)))
    jp = np.empty((len(z), len(cols), len(pidx)))
    for i, zi in enumerate(z):
        _, jz, jpar = model.jacobian(zi)
        jy[i] = jz[:, cols].T  # transposed: the adjoint system
        jp[i] = jpar[:, pidx]
    e = np.zeros((len(z), len(cols), 1))
    e[:, i_f, 0] = 1.0
    w = np.linalg.solve(jy, e)[..., 0]
    return -np.einsum("nr,nrk->nk", w, jp)


def _actuator_partials(fn, theta, params: GearParams, names, h=1e-30) -> np.ndarray:
    """d fn(theta, a, b, psi_d)/dp (complex step), shape (len(theta), len(names)); 0 for
    parameters other than the actuator's."""
    act = params.actuator
    theta = np.atleast_1d(np.asarray(theta, float))
    out = np.zeros((theta.size, len(names)))
    for j, n in enumerate(names):
        if n in ACTUATOR_NAMES:
            q = {"a": act.a, "b": act.b, "psi_d": act.psi_d}
            q[n] = q[n] + 1j * h
            out[:, j] = np.imag(fn(theta, q["a"], q["b"], q["psi_d"])) / h
    return out


def length_partials(params: GearParams, theta, names) -> np.ndarray:
    """dL_act/dp at angles ``theta`` [rad], shape (len(theta), len(names))."""
    return _actuator_partials(actuator_length, theta, params, names)


def work_partials(params: GearParams, theta_start, theta_end, unlock_force, names) -> np.ndarray:
    """dW/dp [J per unit of p] of the work from ``theta_start`` to ``theta_end`` at fixed unlock
    force; exactly 0 for the actuator's parameters."""
    names = check_names(params, names)
    out = np.zeros(len(names))
    others = [j for j, n in enumerate(names) if n not in ACTUATOR_NAMES]
    if not others:
        return out
    t, weights = work_rule(params, theta_start, theta_end)
    p_run = params.replace(unlock_force=unlock_force)
    z = statics(t, p_run, unlock_force).z
    act = params.actuator
    lever = actuator_lever(t, act.a, act.b, act.psi_d)
    dF = force_partials(p_run, z, [names[j] for j in others])
    out[others] = -(weights @ (lever[:, None] * dF))
    return out


@dataclass(frozen=True)
class Candidate:
    """A candidate for the peak force and its exact derivative."""

    kind: PeakKind
    theta1: float  # [rad]
    force: float  # [N]
    gradient: np.ndarray  # dF/dp [N per unit of p], in the order of the names


@dataclass(frozen=True)
class Sensitivity:
    """Derivatives of a retraction's metrics with respect to ``names`` (SI units per unit of p).

    ``peak_right`` / ``peak_left`` are the one-sided derivatives d/dp+ and d/dp- of the peak
    force; they differ only where candidates tie (``differentiable`` False), else both equal the
    derivative. The efficiency's one-sided derivatives follow from the peak's."""

    names: tuple
    peak_force: float  # [N]
    peak_kind: PeakKind
    peak_theta1: float  # [rad]
    differentiable: bool
    active: tuple  # kinds of the candidates that tie at the peak
    peak_right: np.ndarray
    peak_left: np.ndarray
    efficiency_right: np.ndarray
    efficiency_left: np.ndarray
    stroke: np.ndarray
    work: np.ndarray
    candidates: tuple  # every Candidate

    @property
    def peak(self) -> np.ndarray:
        """The derivative of the peak force (NaN where it has none: see the one-sided ones)."""
        return np.where(self.differentiable, self.peak_right, np.nan)

    def as_dict(self) -> dict:
        """JSON-ready: per name the derivatives (angles per rad)."""
        keys = ("peak_right", "peak_left", "efficiency_right", "efficiency_left", "stroke", "work")
        return {
            "peak_force": self.peak_force, "peak_kind": str(self.peak_kind),
            "peak_theta1_deg": math.degrees(self.peak_theta1), "differentiable": self.differentiable,
            "active": [str(k) for k in self.active],
            "d_peak_force": {n: (float(r) if self.differentiable else None) for n, r in zip(self.names, self.peak_right)},
            **{k: dict(zip(self.names, map(float, getattr(self, k)))) for k in keys},
            "candidates": [{"kind": str(c.kind), "theta1_deg": math.degrees(c.theta1), "force": c.force,
                            "gradient": dict(zip(self.names, map(float, c.gradient)))} for c in self.candidates],
        }  # fmt: skip


def peak_candidates(branch) -> list[tuple[PeakKind, float, float, np.ndarray]]:
    """(kind, Theta1, F_act, z) of a RetractionBranch's peak candidates: start, retracted hold and
    every located maximum fold."""
    out = [(PeakKind.START, float(branch.theta1[0]), float(branch.actuator_force[0]), branch.z[0]),
           (PeakKind.RETRACTED_HOLD, float(branch.theta1[-1]), float(branch.actuator_force[-1]), branch.z[-1])]  # fmt: skip
    out += [(PeakKind.FOLD_MAXIMUM, f.theta1, f.actuator_force, f.z) for f in branch.folds
            if f.kind == "maximum" and f.located]  # fmt: skip
    return out


def sensitivity(params: GearParams, candidates, theta_start, theta_end, unlock_force, work_value, names,
                tie_tol: float = TIE_TOL) -> Sensitivity:  # fmt: skip
    """Sensitivities from peak ``candidates`` ((kind, Theta1, F_act, z) of equilibria of ``params``
    at unlock force ``unlock_force`` [N]) over the range ``theta_start`` -> ``theta_end`` [rad]."""
    names = check_names(params, names)
    p_run = params.replace(unlock_force=unlock_force)
    grads = force_partials(p_run, np.array([c[3] for c in candidates]), names)
    cands = tuple(Candidate(k, t, f, g) for (k, t, f, _), g in zip(candidates, grads))
    top = max(cands, key=lambda c: c.force)
    active = [c for c in cands if c.force >= top.force - tie_tol * abs(top.force)]
    g = np.array([c.gradient for c in active])
    right, left = g.max(axis=0), g.min(axis=0)
    dl = length_partials(params, [theta_start, theta_end], names)
    act = params.actuator
    stroke = float(actuator_length(theta_start, act.a, act.b, act.psi_d) - actuator_length(theta_end, act.a, act.b, act.psi_d))
    d_stroke = dl[0] - dl[1]
    d_work = work_partials(params, theta_start, theta_end, unlock_force, names)
    eta = work_value / (top.force * stroke)

    def d_eta(d_peak):
        return eta * (d_work / work_value - d_peak / top.force - d_stroke / stroke)

    # eta falls as the peak rises: its right derivative uses the peak's right derivative
    return Sensitivity(names, top.force, top.kind, top.theta1, len(active) == 1, tuple(c.kind for c in active),
                       right, left, d_eta(right), d_eta(left), d_stroke, d_work, cands)  # fmt: skip


def branch_sensitivity(branch, names=None, tie_tol: float = TIE_TOL) -> Sensitivity:
    """:func:`sensitivity` of a :class:`~mlg_solver.analysis.retraction.RetractionBranch` (at its
    unlock force); ``names`` default: :func:`design_names`."""
    names = design_names(branch.params) if names is None else names
    return sensitivity(branch.params, peak_candidates(branch), branch.theta_start, branch.theta_end,
                       branch.unlock_force, branch.metrics.work, names, tie_tol)  # fmt: skip


__all__ = [
    "ACTUATOR_NAMES", "HARDPOINT_NAMES", "Candidate", "Sensitivity", "branch_sensitivity", "design_names",
    "force_partials", "length_partials", "peak_candidates", "sensitivity", "work_partials",
]  # fmt: skip
