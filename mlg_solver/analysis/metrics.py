"""Retraction metrics (docs/model.md, 'Metrics'): peak force and its kind, efficiency, stroke, work.

The work under the F-versus-L_act curve is computed exactly (to quadrature rounding), not from a
polyline: since F_act dL_act = F_act (b sin psi) dTheta1 = M_req(Theta1) dTheta1, it is the
integral of the closed-form required moment, done by composite Gauss-Legendre quadrature.
Efficiency (Currey) = work / (F_max * stroke), stroke = L_act(start) - L_act(end).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import Enum
from functools import lru_cache

import numpy as np

from mlg_solver.gears.kinematics import actuator_length, actuator_lever
from mlg_solver.gears.params import GearParams
from mlg_solver.gears.statics import statics

class PeakKind(str, Enum):
    """Where the peak actuator force of a retraction is. A str: equal to, hashed, formatted and
    serialised as its value."""

    FOLD_MAXIMUM = "fold_maximum"  # an interior local maximum of F_act (a fold of the branch)
    RETRACTED_HOLD = "retracted_hold"  # the force to hold the retracted state (end of range)
    START = "start"  # the value at the start angle (dead-point dominated)

    def __str__(self) -> str:
        return self.value

    __format__ = str.__format__


PEAK_FOLD_MAXIMUM, PEAK_RETRACTED_HOLD, PEAK_START = PeakKind.FOLD_MAXIMUM, PeakKind.RETRACTED_HOLD, PeakKind.START

DEFAULT_START = math.radians(89.5)


def required_moment(params: GearParams, theta, unlock_force=None):
    """Moment about X [N m] the actuator must supply: F_act * b sin(psi) (closed form)."""
    fu = params.unlock_force if unlock_force is None else unlock_force
    return statics(np.asarray(theta, float), params, fu).required_moment


def start_point_unlock_force(params: GearParams, theta_start=DEFAULT_START) -> float:
    """F_unlock that holds the gear at ``theta_start`` with F_act = M = 0 (paper Sec. 2.4)."""
    st = statics(np.array([theta_start]), params.replace(moment=0.0), start_point=True)
    return float(st.z[0, 31])


WORK_PANELS, WORK_ORDER = 16, 16  # the composite Gauss-Legendre rule of the work (and of its derivatives):
# 256 nodes per smooth piece, converged to rounding (tests/analysis/test_metrics.py)


def work(params: GearParams, theta_start, theta_end, unlock_force=None, panels=WORK_PANELS,
         order=WORK_ORDER) -> float:  # fmt: skip
    """Actuator work [J] from theta_start to theta_end: integral of F dL = integral of M_req dTheta.

    Positive when the actuator does work on the gear (retraction from a larger angle).
    """
    nodes, weights = work_rule(params, theta_start, theta_end, panels, order)
    # dL = lever dTheta and L decreases as Theta1 falls: W = -int_{start}^{end} M dTheta
    return float(-np.dot(weights, required_moment(params, nodes, unlock_force)))


def work_rule(params: GearParams, theta_start, theta_end, panels=WORK_PANELS, order=WORK_ORDER):
    """The quadrature of :func:`work` (and of its derivatives): flat nodes [rad] and weights such
    that int_start^end f dTheta = sum(weights * f(nodes)). Composite Gauss-Legendre on each piece
    where the required moment is smooth: the drag moment's V_n |V_n| has a jump in its second
    derivative where V_n = U sin(alpha - Theta1) changes sign, so the range is split there."""
    a, b = float(theta_start), float(theta_end)
    lo, hi = sorted((a, b))
    kinks = []
    if params.flow_speed > 0:
        k = math.ceil((lo - params.flow_angle) / math.pi)
        while params.flow_angle + k * math.pi < hi:
            if params.flow_angle + k * math.pi > lo:
                kinks.append(params.flow_angle + k * math.pi)
            k += 1
    edges = [a, *sorted(kinks, reverse=a > b), b]
    pieces = [_graded_rule(s, e, panels, order) for s, e in zip(edges[:-1], edges[1:])]
    return np.concatenate([p[0] for p in pieces]), np.concatenate([p[1] for p in pieces])


@lru_cache(maxsize=64)
def _graded_rule(theta_start, theta_end, panels, order):
    """Composite Gauss-Legendre from theta_start to theta_end (signed weights), panels graded
    towards the start, where the dead point makes the curve steep: flat nodes and weights."""
    x, w = np.polynomial.legendre.leggauss(order)
    s = np.linspace(0.0, 1.0, panels + 1) ** 2  # dense near s = 0 (the start)
    edges = theta_start + (theta_end - theta_start) * s
    a, b = edges[:-1, None], edges[1:, None]
    nodes = (0.5 * (a + b) + 0.5 * (b - a) * x).ravel()
    weights = (0.5 * (b - a) * w).ravel()
    for arr in (nodes, weights):
        arr.flags.writeable = False
    return nodes, weights


@dataclass(frozen=True)
class Metrics:
    peak_force: float  # [N]
    peak_kind: PeakKind
    peak_theta1: float  # [rad]
    efficiency: float  # [1]
    stroke: float  # [m]
    work: float  # [J]
    theta1_start: float  # [rad]
    theta1_end: float  # [rad]
    min_length: float  # [m]
    max_length: float  # [m]
    unlock_force: float  # [N] used along the branch

    def as_dict(self, degrees=True) -> dict:
        d = asdict(self)
        if degrees:
            for k in ("peak_theta1", "theta1_start", "theta1_end"):
                d[k + "_deg"] = math.degrees(d.pop(k))
        return d


def metrics_from_curve(params, theta, force, theta_start, theta_end, unlock_force, interior_max=None,
                       work_value=None, length=None):  # fmt: skip
    """Metrics from a sampled branch (theta, force) plus an optional located interior maximum
    (theta, force). The work is exact (quadrature), the peak the largest of endpoints and folds.

    ``work_value``: the work [J] when already known, e.g. :func:`work` of another design with the
    same sidestay, angles and unlock force (it does not depend on the actuator geometry);
    ``length``: the actuator length at ``theta`` when already known."""
    act = params.actuator
    L = actuator_length(np.asarray(theta), act.a, act.b, act.psi_d) if length is None else np.asarray(length)
    cands = [(float(force[0]), PEAK_START, float(theta[0])), (float(force[-1]), PEAK_RETRACTED_HOLD, float(theta[-1]))]
    if interior_max is not None:
        for t, f in interior_max:
            cands.append((float(f), PEAK_FOLD_MAXIMUM, float(t)))
    fmax, kind, tmax = max(cands, key=lambda c: c[0])
    l0 = float(actuator_length(theta_start, act.a, act.b, act.psi_d))
    l1 = float(actuator_length(theta_end, act.a, act.b, act.psi_d))
    stroke = l0 - l1
    w = work(params, theta_start, theta_end, unlock_force) if work_value is None else float(work_value)
    eff = w / (fmax * stroke) if fmax > 0 and stroke != 0 else math.nan
    return Metrics(fmax, kind, tmax, eff, stroke, w, theta_start, theta_end, float(L.min()), float(L.max()), unlock_force)


def _refine_extremum(params, fu, t_lo, t_hi, sign, tol=1e-12):
    """Golden-section search for an extremum of F_act(Theta1) (sign=+1 max, -1 min) on [t_lo, t_hi]."""
    act = params.actuator

    def f(t):
        m = statics(np.array([t]), params, fu).required_moment[0]
        return sign * m / actuator_lever(t, act.a, act.b, act.psi_d)

    g = (math.sqrt(5) - 1) / 2
    a, b = t_lo, t_hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    t = 0.5 * (a + b)
    return t, sign * f(t)


def scan(params: GearParams, theta_start=DEFAULT_START, theta_end=0.0, n=2001, unlock="fixed"):
    """Dense scan of the retraction in Theta1 (closed form at each angle, checked residuals).

    ``unlock``: ``"fixed"`` uses ``params.unlock_force``; ``"start"`` holds F_unlock at its
    start-point value (the paper's curves, which start at F_act = 0). Interior extrema of F_act
    are refined by golden-section search. Returns (theta, force, length, extrema, Metrics).
    """
    fu = start_point_unlock_force(params, theta_start) if unlock == "start" else params.unlock_force
    theta = np.linspace(theta_start, theta_end, n)
    st = statics(theta, params, fu)
    act = params.actuator
    F = st.required_moment / actuator_lever(theta, act.a, act.b, act.psi_d)
    L = actuator_length(theta, act.a, act.b, act.psi_d)
    dF = np.diff(F)
    extrema = []
    for i in np.nonzero(np.sign(dF[:-1]) * np.sign(dF[1:]) < 0)[0]:
        # F along decreasing theta: a maximum of F has dF > 0 then < 0
        sign = 1 if dF[i] > 0 else -1
        t_lo, t_hi = sorted((theta[i], theta[i + 2]))
        t, f = _refine_extremum(params, fu, t_lo, t_hi, sign)
        extrema.append(("maximum" if sign > 0 else "minimum", t, f))
    maxima = [(t, f) for k, t, f in extrema if k == "maximum"]
    met = metrics_from_curve(params, theta, F, theta_start, theta_end, fu, maxima)
    return theta, F, L, extrema, met
