"""The gear in Exudyn, statically: its constraint count, a closed form, and mlg's equilibrium."""

import math

import numpy as np
import pytest

pytest.importorskip("exudyn", reason="the cross-check needs Exudyn: pip install 'mlg[crosscheck]'")

from mlg_solver.crosscheck.model import ExudynGear, degrees_of_freedom  # noqa: E402
from mlg_solver.crosscheck.static import force_scale, march, static_check, static_settings  # noqa: E402
from mlg_solver.gears.gearfile import load_gear  # noqa: E402
from mlg_solver.gears.kinematics import actuator_length, actuator_lever  # noqa: E402
from mlg_solver.gears.params import GearParams, ParameterError  # noqa: E402

from gears.test_model import random_params  # noqa: E402

FORCE_GOAL, POSITION_GOAL = 1e-6, 1e-9


@pytest.mark.parametrize("n_stays", [1, 2])
def test_one_degree_of_freedom_no_redundant_constraint(n_stays):
    """6 (1 + 4 s) coordinates, 5 + 24 s joint constraints; Exudyn's rank test agrees: one degree
    of freedom with the actuator free, none with it, and no redundant constraint."""
    params = GearParams() if n_stays == 1 else load_gear("gears/dual_sidestay.toml")
    c = degrees_of_freedom(ExudynGear(params))
    assert (c.bodies, c.coordinates, c.joint_constraints) == (1 + 4 * n_stays, 6 + 24 * n_stays, 5 + 24 * n_stays)
    assert (c.dof_by_count, c.dof_numerical, c.redundant_numerical) == (1, 1, 0)
    assert (c.dof_with_actuator, c.redundant_with_actuator) == (0, 0)


def test_strut_and_wheel_only_closed_form():
    """m2..m5 = 0: Exudyn's multiplier is (m1/2 + m_wheel) g L1 cos Theta1 / (b sin psi), tension
    positive (the closed form of docs/model.md, independent of mlg's force system)."""
    params = GearParams().replace(m2=0.0, m3=0.0, m4=0.0, m5=0.0)
    r = static_check(params, n=6)
    act = params.actuator
    for q in r.points:
        closed = params.gravity_moment_peak * math.cos(q.theta1) / actuator_lever(q.theta1, act.a, act.b, act.psi_d)
        assert q.force_exudyn == pytest.approx(closed, rel=1e-10, abs=1e-9 * r.force_scale)


def test_paper_gear_meets_the_goals():
    r = static_check(GearParams(), n=8)
    assert r.ok, r.message
    assert len(r.points) == 8 and r.points[0].theta1 == 0.0 and r.points[-1].theta1 == pytest.approx(math.radians(89))
    assert r.force_scale == pytest.approx(1550 * 9.81 * 2.9 / (0.29 * math.sin(math.radians(6))))
    assert r.worst_force_rel < FORCE_GOAL and r.worst_position_m < POSITION_GOAL
    assert r.worst_reaction_rel < 1e-9  # the stay's reactions on the strut at B and E as well
    # the forces compared are the physical ones, not both zero: the retracted hold force is ~150 kN
    assert min(q.force_exudyn for q in r.points) > 1e5


@pytest.mark.parametrize("seed, n_stays", [(5, 1), (3, 2)])
def test_random_gear_with_unlock_force_and_moment(seed, n_stays):
    """A random gear of the model tests (hardpoints off the line OB, unlock forces on every stay, a
    pure moment on the strut; its drag is left out on both sides)."""
    params = random_params(np.random.default_rng(seed), n_stays)
    assert all(s.unlock_force != 0 for s in params.stays) and params.moment != 0 and params.flow_speed > 0
    r = static_check(params, n=5)
    assert r.ok and r.drag_left_out
    assert r.worst_force_rel < FORCE_GOAL and r.worst_position_m < POSITION_GOAL
    assert r.worst_reaction_rel < 1e-9  # each stay's own reactions at B and E, not only their sum


def test_the_check_sees_a_changed_load():
    """An Exudyn model built with a different unlock force than mlg solves differs by far more than
    the goal: the comparison is not blind to the loads."""
    params = random_params(np.random.default_rng(5), 1)
    gear = ExudynGear(params.with_stay(0, unlock_force=params.unlock_force + 1000.0))
    mlg = static_check(params, n=2)
    theta = mlg.points[-1].theta1
    act = params.actuator
    F, *_ = march(gear, static_settings(gear.exu), [theta], [float(actuator_length(theta, act.a, act.b, act.psi_d))],
                 math.radians(45))[0]  # fmt: skip
    assert abs(F - mlg.points[-1].force_mlg) / force_scale(params) > 1e3 * FORCE_GOAL


def test_a_failed_exudyn_solve_is_a_result_with_its_reason():
    """Solves asked to turn the strut 44.5 deg at once (no intermediate steps) do not all converge: the
    check returns ok = False with the angle, not an exception or numbers."""
    r = static_check(GearParams(), n=3, max_step=math.radians(90))
    assert not r.ok and r.points == () and math.isnan(r.worst_force_rel)
    assert "Exudyn's static solver failed" in r.message and "no static solution at Theta1 = " in r.message


def test_bad_n_names_the_field():
    with pytest.raises(ParameterError, match="^n: must be an integer >= 2"):
        static_check(GearParams(), n=1)
