"""The actuator work of a retraction: the Gauss rule of mlg against independent integrals."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from mlg_solver.analysis.metrics import DEFAULT_START, WORK_ORDER, WORK_PANELS, required_moment, work
from mlg_solver.gears.gearfile import load_gear
from mlg_solver.gears.kinematics import actuator_length
from mlg_solver.gears.layout import IDX
from mlg_solver.gears.params import GearParams
from mlg_solver.gears.statics import statics

DUAL = load_gear("gears/dual_sidestay.toml")
GEARS = {
    "paper": GearParams(),
    "unlock, moment and drag": GearParams().replace(unlock_force=4000.0, moment=1.5e4, flow_speed=80.0,
                                                    flow_angle=math.radians(12.0)),  # fmt: skip
    "dual-sidestay": DUAL,
    "dual, 2.5 g": DUAL.replace(gravity=2.5 * 9.81),
}


@pytest.mark.parametrize("name", GEARS)
def test_work_equals_adaptive_quadrature_of_the_required_moment(name):
    """W = -int_start^end M_req dTheta1 by scipy's adaptive quad (its own nodes) to 1e-11."""
    p = GEARS[name]
    t0, t1 = DEFAULT_START, math.radians(2.0)

    def m(t):
        return float(required_moment(p, np.array([t]))[0])

    ref, err = quad(m, t1, t0, epsabs=0.0, epsrel=1e-13, limit=200)
    assert work(p, t0, t1) == pytest.approx(ref, rel=1e-11, abs=1e-11 * abs(ref) + 10 * err)


@pytest.mark.parametrize("name", ["paper", "dual-sidestay"])
def test_work_is_the_area_under_the_force_stroke_curve(name):
    """W = int F_act dL_act over the stroke: a dense trapezoid on the closed-form (L_act, F_act)
    curve (second order, 40,001 angles) agrees to 1e-7."""
    p = GEARS[name]
    theta = np.linspace(DEFAULT_START, 0.0, 40001)
    act = p.actuator
    force = statics(theta, p, p.unlock_force).z[:, IDX["F_act"]]
    length = actuator_length(theta, act.a, act.b, act.psi_d)
    area = -float(np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(length)))  # L_act falls as the gear retracts
    assert work(p, DEFAULT_START, 0.0) == pytest.approx(area, rel=1e-7)


@pytest.mark.parametrize("name", GEARS)
def test_the_rule_is_converged(name):
    """Twice the panels and twice the order change the work by less than 1e-13 of it."""
    p = GEARS[name]
    w = work(p, DEFAULT_START, 0.0)
    assert work(p, DEFAULT_START, 0.0, panels=2 * WORK_PANELS, order=2 * WORK_ORDER) == pytest.approx(w, rel=1e-13)
