"""Static cross-check: mlg's equilibrium against Exudyn's static solution of the same gear.

At n strut angles over [0, 89] deg mlg solves the gear (:func:`mlg_solver.analysis.equilibrium.solve`,
drag left out). Exudyn gets the actuator length of each of mlg's solutions as the distance of its
actuator constraint and solves the statics itself (Newton on its own coordinates, stepping from
the reference configuration up and down the range, at most ``max_step`` of strut angle per solve);
the Lagrange multiplier of the constraint is its actuator force. Compared: the actuator force,
relative to the force scale (m1/2 + m_wheel) g L1 / (b sin psi_d), every joint position
(O, A, B, C, D, E of each stay, on every body that carries it) [m], and the stays' reactions on
the strut at B and E (mlg's G1;3 and G1;5, Y and Z) relative to the gear's weight.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from mlg_solver.analysis.equilibrium import solve
from mlg_solver.crosscheck.model import REFERENCE_THETA, ExudynGear, without_drag
from mlg_solver.gears.kinematics import actuator_length
from mlg_solver.gears.params import GearParams, ParameterError

THETA_MAX = math.radians(89.0)  # away from the deployed dead point
MAX_STEP = math.radians(2.0)  # largest change of strut angle per Exudyn static solve


@dataclass(frozen=True)
class StaticPoint:
    theta1: float  # [rad]
    force_mlg: float  # [N]
    force_exudyn: float  # [N]
    force_rel: float  # |difference| / force scale
    position_m: float  # largest joint position difference [m]
    reaction_rel: float  # largest difference of the strut reactions at B and E (Y, Z) / gear weight


@dataclass(frozen=True)
class StaticCheck:
    """The static comparison; ``ok`` False with ``message`` if either side failed to solve."""

    n: int
    points: tuple
    worst_force_rel: float
    worst_force_theta1: float  # [rad]
    worst_position_m: float
    worst_position_theta1: float  # [rad]
    worst_reaction_rel: float  # strut reactions at B and E (Y, Z), over the gear's weight
    force_scale: float  # [N]
    elapsed_mlg_s: float
    elapsed_exudyn_s: float
    ok: bool
    message: str
    drag_left_out: bool  # the gear file had drag; both sides solved without it


def force_scale(params: GearParams) -> float:
    """(m1/2 + m_wheel) g L1 / (b sin psi_d) [N]."""
    act = params.actuator
    return params.gravity_moment_peak / (act.b * math.sin(act.psi_d))


def static_settings(exu, tol: float = 1e-13):
    """Exudyn settings for a static solve at full load, quiet, tight Newton."""
    ss = exu.SimulationSettings()
    st = ss.staticSolver
    st.numberOfLoadSteps = 1
    st.useLoadFactor = False
    st.adaptiveStep = False  # loads are not ramped, so a smaller step would solve the same problem
    st.computeLoadsJacobian = True  # the unlock force turns with link 4
    st.newton.relativeTolerance = tol
    st.newton.absoluteTolerance = tol
    st.newton.maxIterations = 50
    st.verboseMode = 0
    ss.solution.file.write = False  # Exudyn would write solution/coordinatesSolution.txt in the working directory
    ss.show.computationTime = False
    ss.show.statistics = False
    return ss


def solve_static_at(gear: ExudynGear, settings, length: float, theta: float) -> None:
    """Exudyn's static equilibrium at actuator length ``length`` (strut angle ``theta`` expected),
    from the current state; the result becomes the start of the next solve. Raises exudyn's
    SolverError naming the angle and length if Newton fails (Exudyn's console report is muted)."""
    exu = gear.exu
    gear.set_actuator_length(length)
    printing, exu.config.printToConsole = exu.config.printToConsole, False
    try:
        gear.mbs.SolveStatic(settings, updateInitialValues=True)
    except exu.SolverError as exc:
        raise exu.SolverError(f"no static solution at Theta1 = {math.degrees(theta):.4g} deg "
                              f"(actuator length {length:.6g} m): {exc}") from None  # fmt: skip
    finally:
        exu.config.printToConsole = printing


def march(gear: ExudynGear, settings, thetas, lengths, start_theta: float, max_step: float = MAX_STEP) -> list:
    """From the current state (at strut angle ``start_theta``), solve at each (theta, length) in
    order, inserting intermediate actuator lengths so that no solve moves the strut more than
    ``max_step``; returns (F_act, joint positions, strut reactions) per target."""
    act = gear.params.actuator
    out = []
    prev = start_theta
    for th, length in zip(thetas, lengths):
        steps = max(1, math.ceil(abs(th - prev) / max_step))
        for j in range(1, steps):
            mid = prev + (th - prev) * j / steps
            solve_static_at(gear, settings, float(actuator_length(mid, act.a, act.b, act.psi_d)), mid)
        solve_static_at(gear, settings, length, th)
        out.append((gear.actuator_force("static"), gear.joint_positions(), gear.strut_reactions()))
        prev = th
    return out


def static_check(params: GearParams, n: int = 50, theta_max: float = THETA_MAX, max_step: float = MAX_STEP,
                 theta_ref: float = REFERENCE_THETA) -> StaticCheck:  # fmt: skip
    """Compare mlg and Exudyn at ``n`` strut angles evenly over [0, theta_max]."""
    if not (isinstance(n, int) and n >= 2):
        raise ParameterError("n", f"must be an integer >= 2, got {n!r}")
    p = without_drag(params)
    thetas = np.linspace(0.0, theta_max, n)
    scale = force_scale(p)

    def failed(message, t_mlg=math.nan, t_exu=math.nan):
        return StaticCheck(n, (), math.nan, math.nan, math.nan, math.nan, math.nan, scale, t_mlg, t_exu, False, message,
                           params.flow_speed != 0.0)  # fmt: skip

    t0 = time.perf_counter()
    eqs = [solve(p, float(th)) for th in thetas]
    mlg_joints = [eq.stay_joints() for eq in eqs]
    t_mlg = time.perf_counter() - t0
    bad = [(th, eq) for th, eq in zip(thetas, eqs) if not eq.converged]
    if bad:
        th, eq = bad[0]
        why = f"{eq.reason.value}: {eq.message}"
        return failed(f"mlg did not solve at Theta1 = {math.degrees(th):.4g} deg: {why}", t_mlg)

    exu_import_start = time.perf_counter()
    gear = ExudynGear(p, theta_ref)
    exu = gear.exu
    settings = static_settings(exu)
    ref_state = gear.coordinates
    lengths = [eq.actuator_length for eq in eqs]
    up = [i for i in range(n) if thetas[i] >= theta_ref]
    down = [i for i in reversed(range(n)) if thetas[i] < theta_ref]
    results: dict[int, tuple] = {}
    try:
        for order in (up, down):
            gear.set_initial(*ref_state)
            swept = march(gear, settings, thetas[order], [lengths[i] for i in order], theta_ref, max_step)
            results.update(zip(order, swept))
    except exu.SolverError as exc:
        return failed(f"Exudyn's static solver failed: {exc}", t_mlg, time.perf_counter() - exu_import_start)
    t_exu = time.perf_counter() - exu_import_start

    points = []
    for i, (th, eq) in enumerate(zip(thetas, eqs)):
        F_exu, joints, reactions = results[i]
        dpos = max(
            float(np.max(np.abs(x - mlg_joints[i][k][name])))
            for k, stay in enumerate(joints) for name, xs in stay.items() for x in xs
        )  # fmt: skip
        v = eq.variables()
        dreac = max(
            abs(float(reactions[k][joint][c]) - v[f"{eq.layout.stay_prefix(k)}G1_{link}{axis}"])
            for k in range(p.n_stays) for joint, link in (("B", 3), ("E", 5)) for c, axis in ((1, "Y"), (2, "Z"))
        )  # fmt: skip
        points.append(StaticPoint(float(th), eq.actuator_force, F_exu, abs(F_exu - eq.actuator_force) / scale, dpos,
                                  dreac / p.force_scale))  # fmt: skip
    wf = max(points, key=lambda q: q.force_rel)
    wp = max(points, key=lambda q: q.position_m)
    wr = max(q.reaction_rel for q in points)
    return StaticCheck(n, tuple(points), wf.force_rel, wf.theta1, wp.position_m, wp.theta1, wr, scale, t_mlg, t_exu,
                       True, "converged", params.flow_speed != 0.0)  # fmt: skip
