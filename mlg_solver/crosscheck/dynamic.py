"""Quasi-static validity: the retraction simulated in time in Exudyn against mlg's quasi-static force.

The actuator length is driven along mlg's branch from its length at the start angle (89.5 deg) to
its length at 0 deg in a total time T with a smooth start and stop, L(t) = L0 + (L_end - L0) s(t/T),
s(u) = 10 u^3 - 15 u^4 + 6 u^5 (zero speed and acceleration at both ends). With the length
prescribed the model has no degree of freedom, so the motion is the quasi-static one and the
multiplier of the actuator constraint is the force that also accelerates the bodies. Its
difference from the quasi-static force at the same Theta1 is inertial: speeds scale as 1/T and
accelerations as 1/T^2, so the difference at a given point of the stroke is exactly D(s)/T^2 (also
in the integrator, whose step is a fixed fraction of T). The retraction time above which the
difference stays under a fraction x of the peak quasi-static force is T_x = T sqrt(d(T) / x).

Differences are relative to the peak quasi-static force over the stroke (the forces need not keep
one sign in every gear, so a pointwise ratio could blow up). Implicit generalized-alpha
integration (index-3 constraints, rho_inf = 0), Newton on every step, second order in the step
after a start-up of two steps that the maximum leaves out; drag left out as in the static check.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from mlg_solver.analysis.metrics import DEFAULT_START
from mlg_solver.crosscheck.model import REFERENCE_THETA, ExudynGear, without_drag
from mlg_solver.crosscheck.static import march, static_settings
from mlg_solver.gears.kinematics import actuator_length
from mlg_solver.gears.params import GearParams, ParameterError
from mlg_solver.gears.statics import equilibrium_batch

DEFAULT_TIMES = (1.0, 2.0, 5.0, 10.0, 20.0)  # [s]
THRESHOLDS = (0.01, 0.05, 0.10)
STEPS = 4000  # integration steps per retraction, whatever its duration
START_UP = 3  # samples (the start and the first two steps) left out of the maximum: the index-3
# integrator's multiplier needs two steps to settle (an O(h) error there, 1/STEPS of the force scale)


def smooth_step(u):
    """s(u) = 10 u^3 - 15 u^4 + 6 u^5 on [0, 1]: s, s' and s'' are 0 at u = 0 and 1 except s(1) = 1."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


@dataclass(frozen=True)
class DynamicRun:
    """One retraction in time T. Arrays over the integration steps (start included)."""

    T: float  # [s]
    time: np.ndarray  # [s]
    theta1: np.ndarray  # [rad], Exudyn's strut angle
    force_dynamic: np.ndarray  # [N], Exudyn's actuator force
    force_quasi_static: np.ndarray  # [N], mlg's equilibrium at the same Theta1
    peak_force: float  # [N] largest |quasi-static force| over the stroke
    max_rel: float  # max |dynamic - quasi-static| / peak_force
    theta1_at_max: float  # [rad]
    index_at_max: int  # sample of the largest difference
    elapsed_s: float
    ok: bool
    message: str


@dataclass(frozen=True)
class Validity:
    """Runs over several retraction times and the times above which the difference stays small."""

    runs: tuple  # DynamicRun per T
    coefficient: float  # max_rel T^2 [s^2] (from the longest run; the same for all, see the module)
    thresholds: tuple  # (fraction, T_min [s]) per threshold
    theta_start: float
    theta_end: float
    elapsed_s: float
    ok: bool
    message: str


def dynamic_settings(exu, T: float, steps: int):
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.endTime = T
    ti.numberOfSteps = steps
    ti.newton.relativeTolerance = 1e-12
    ti.newton.absoluteTolerance = 1e-12
    ti.newton.useModifiedNewton = False
    ti.generalizedAlpha.computeInitialAccelerations = True
    # rho_inf = 0: alpha_f = 0, so the multiplier belongs to the step's end time and stays
    # second-order accurate (with alpha_f > 0 it lags by alpha_f h and index-3 noise is undamped)
    ti.generalizedAlpha.spectralRadius = 0.0
    ti.verboseMode = 0
    ss.solution.file.write = False
    ss.show.computationTime = False
    ss.show.statistics = False
    return ss


def simulate(params: GearParams, T: float, theta_start: float = DEFAULT_START, theta_end: float = 0.0,
             steps: int = STEPS) -> DynamicRun:  # fmt: skip
    """The retraction in total time ``T`` [s]; a failed integration is a run with ``ok`` False."""
    if not (math.isfinite(T) and T > 0):
        raise ParameterError("times", f"each retraction time must be > 0 s, got {T!r}")
    t0 = time.perf_counter()
    p = without_drag(params)
    act = p.actuator
    L0, L_end = (float(actuator_length(th, act.a, act.b, act.psi_d)) for th in (theta_start, theta_end))
    gear = ExudynGear(p, REFERENCE_THETA)
    exu, mbs = gear.exu, gear.mbs
    march(gear, static_settings(exu), [theta_start], [L0], REFERENCE_THETA)
    gear.set_initial(*gear.coordinates)
    h = T / steps
    rec_t, rec_th, rec_f = [], [], []

    def pre_step(mbs, t):
        # Exudyn passes the time at the end of the coming step; the state is the previous step's
        rec_t.append(t - h)
        rec_th.append(gear.strut_angle())
        rec_f.append(gear.actuator_force("dynamic"))
        gear.set_actuator_length(L0 + (L_end - L0) * float(smooth_step(t / T)))
        return True

    mbs.SetPreStepUserFunction(pre_step)
    try:
        mbs.SolveDynamic(dynamic_settings(exu, T, steps))
        message, ok = "converged", True
    except exu.SolverError as exc:
        message, ok = f"Exudyn's dynamic solver failed near t = {rec_t[-1] if rec_t else 0.0:.4g} s: {exc}", False
    rec_t.append(T if ok else math.nan)
    rec_th.append(gear.strut_angle())
    rec_f.append(gear.actuator_force("dynamic"))
    t, th, F = (np.array(v) for v in (rec_t, rec_th, rec_f))
    qs = equilibrium_batch(p, th).actuator_force
    peak = float(np.max(np.abs(qs)))
    rel = np.abs(F - qs) / peak
    i = START_UP + int(np.argmax(rel[START_UP:]))
    elapsed = time.perf_counter() - t0
    return DynamicRun(float(T), t, th, F, qs, peak, float(rel[i]), float(th[i]), i, elapsed, ok, message)


def validity(params: GearParams, times=DEFAULT_TIMES, thresholds=THRESHOLDS, steps: int = STEPS,
             theta_start: float = DEFAULT_START, theta_end: float = 0.0) -> Validity:  # fmt: skip
    """Simulate the retraction for every T in ``times`` and derive the threshold times."""
    times = tuple(float(T) for T in times)
    if not times:
        raise ParameterError("times", "give at least one retraction time")
    if not (isinstance(steps, int) and steps >= 10):
        raise ParameterError("steps", f"must be an integer >= 10, got {steps!r}")
    t0 = time.perf_counter()
    runs = tuple(simulate(params, T, theta_start, theta_end, steps) for T in times)
    bad = [r for r in runs if not r.ok]
    longest = max(runs, key=lambda r: r.T)
    coeff = longest.max_rel * longest.T**2
    limits = tuple((x, math.sqrt(coeff / x)) for x in thresholds)
    message = bad[0].message if bad else "converged"
    return Validity(runs, coeff, limits, theta_start, theta_end, time.perf_counter() - t0, not bad, message)
