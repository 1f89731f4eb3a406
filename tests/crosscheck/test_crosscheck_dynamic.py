"""The retraction in time in Exudyn: a closed form for the strut alone, the 1/T^2 law, the figure."""

import math

import numpy as np
import pytest

pytest.importorskip("exudyn", reason="the cross-check needs Exudyn: pip install 'mlg[crosscheck]'")

from scipy.optimize import brentq  # noqa: E402

from mlg_solver.analysis.metrics import DEFAULT_START  # noqa: E402
from mlg_solver.crosscheck.dynamic import START_UP, simulate, smooth_step, validity  # noqa: E402
from mlg_solver.gears.kinematics import actuator_length, actuator_lever  # noqa: E402
from mlg_solver.gears.params import GearParams, ParameterError  # noqa: E402


def test_smooth_step_starts_and_stops_at_rest():
    u = np.array([0.0, 1.0])
    h = 1e-5
    assert list(smooth_step(u)) == [0.0, 1.0]
    d1 = (smooth_step(u + h) - smooth_step(u - h)) / (2 * h)
    d2 = (smooth_step(u + h) - 2 * smooth_step(u) + smooth_step(u - h)) / h**2
    assert np.allclose(d1, 0, atol=1e-9) and np.allclose(d2, 0, atol=1e-4)


def test_strut_and_wheel_only_closed_form():
    """m2..m5 = 0: I_O Theta1'' = M_g - F b sin(psi), I_O = m1 L1^2 / 3 + m_wheel L1^2, with
    Theta1(t) from inverting the prescribed actuator length (brentq) and Theta1'' by central
    differences: independent of Exudyn and of mlg's force system."""
    p = GearParams().replace(m2=0.0, m3=0.0, m4=0.0, m5=0.0)
    T, act = 2.0, p.actuator
    r = simulate(p, T, steps=1000)
    assert r.ok, r.message
    L0, L1 = actuator_length(DEFAULT_START, act.a, act.b, act.psi_d), actuator_length(0.0, act.a, act.b, act.psi_d)

    def theta(t):
        L = L0 + (L1 - L0) * smooth_step(t / T)
        return brentq(lambda th: actuator_length(th, act.a, act.b, act.psi_d) - L, -0.1, math.pi / 2, xtol=1e-15)

    I_O = p.m1 * p.L1**2 / 3 + p.m_wheel * p.L1**2
    h = 1e-4 * T
    idx = range(START_UP, len(r.time) - 1, 20)  # past the integrator's start-up
    for i in idx:
        t = r.time[i]
        th = theta(t)
        assert r.theta1[i] == pytest.approx(th, abs=1e-9)
        acc = (theta(t + h) - 2 * th + theta(t - h)) / h**2
        closed = (p.gravity_moment_peak * math.cos(th) - I_O * acc) / actuator_lever(th, act.a, act.b, act.psi_d)
        assert abs(r.force_dynamic[i] - closed) < 3e-3 * r.peak_force  # second order: 8e-4 at 1000 steps
    # inertia matters at this speed: the closed form is far from the quasi-static force
    assert r.max_rel > 1.0


def test_difference_scales_as_one_over_T_squared():
    """The motion is prescribed (no degree of freedom left), so dynamic - quasi-static = D(s)/T^2
    at the same point of the stroke; it starts from the static force (at rest, no acceleration)."""
    a, b = (simulate(GearParams(), T, steps=300) for T in (4.0, 8.0))
    assert a.ok and b.ok
    np.testing.assert_allclose(a.theta1, b.theta1, atol=1e-10)
    da = (a.force_dynamic - a.force_quasi_static) * a.T**2
    db = (b.force_dynamic - b.force_quasi_static) * b.T**2
    assert np.max(np.abs(da - db)) < 1e-6 * np.max(np.abs(da))
    assert a.max_rel == pytest.approx(4 * b.max_rel, rel=1e-6)
    assert abs(a.force_dynamic[0] - a.force_quasi_static[0]) < 1e-8 * a.peak_force


def test_validity_thresholds_and_figure(tmp_path):
    from mlg_solver.figures.validity import validity_figure

    v = validity(GearParams(), times=(5.0, 10.0), steps=100)
    assert v.ok
    for x, t in v.thresholds:  # d(T) = C / T^2 reaches x at T = sqrt(C / x)
        assert v.coefficient / t**2 == pytest.approx(x, rel=1e-12)
    assert v.coefficient == pytest.approx(v.runs[0].max_rel * 25.0, rel=1e-6)
    path = tmp_path / "fig_validity.png"
    fig = validity_figure(v, str(path))
    assert path.stat().st_size > 10_000 and len(fig.axes) == 2


def test_bad_times_and_steps_name_the_field():
    with pytest.raises(ParameterError, match="^times:"):
        simulate(GearParams(), -1.0)
    with pytest.raises(ParameterError, match="^steps:"):
        validity(GearParams(), times=(1.0,), steps=3)
