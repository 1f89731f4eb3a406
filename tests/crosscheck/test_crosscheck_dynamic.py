"""The retraction in time in Exudyn: Lagrange's equation of the one-coordinate gear, the 1/T^2 law, the figure."""

import math

import numpy as np
import pytest

pytest.importorskip("exudyn", reason="the cross-check needs Exudyn: pip install 'mlg[crosscheck]'")

from scipy.optimize import brentq  # noqa: E402

from mlg_solver.analysis.metrics import DEFAULT_START  # noqa: E402
from mlg_solver.crosscheck.dynamic import START_UP, simulate, smooth_step, validity  # noqa: E402
from mlg_solver.gears.kinematics import P, actuator_length, actuator_lever, kinematics  # noqa: E402
from mlg_solver.gears.params import GearParams, ParameterError  # noqa: E402
from mlg_solver.gears.statics import equilibrium_batch  # noqa: E402


def prescribed_theta(params, T):
    """Theta1(t) of the prescribed retraction, by inverting the actuator length (brentq)."""
    act = params.actuator
    L0, L1 = (actuator_length(th, act.a, act.b, act.psi_d) for th in (DEFAULT_START, 0.0))

    def theta(t):
        L = L0 + (L1 - L0) * smooth_step(t / T)
        return brentq(lambda th: actuator_length(th, act.a, act.b, act.psi_d) - L, -0.1, math.pi / 2, xtol=1e-15)

    return theta


def generalized_mass(params, theta, h=1e-20):
    """M(Theta1) with kinetic energy M Theta1'^2 / 2, from mlg's closed-form kinematics (complex
    step): strut and wheel about O, I1 + m1 L1^2 / 4 + m_wheel L1^2; each link
    m |d cg|^2 + I_k |d (end - start)|^2 / L_k^2 per unit d Theta1 (its rate of turn across it),
    with I = m L^2 / 12 (slender rod) where the description gives 0."""
    def across(given, m, length):
        return given if given > 0 else m * length**2 / 12

    M = across(params.I1, params.m1, params.L1) + params.m1 * params.L1**2 / 4 + params.m_wheel * params.L1**2
    for k, stay in enumerate(params.stays):
        kc = kinematics(np.array(theta + 1j * h), P.of(params, k))
        J = {n: np.imag(v) / h for n, v in kc.joints.items()}
        for a, b, i in (("A", "C", 2), ("C", "B", 3), ("D", "C", 4), ("D", "E", 5)):
            m, length = getattr(stay, f"m{i}"), getattr(stay, f"L{i}")
            v_cg, v_rel = 0.5 * (J[a] + J[b]), J[b] - J[a]
            M += m * (v_cg @ v_cg) + across(getattr(stay, f"I{i}"), m, length) * (v_rel @ v_rel) / length**2
    return M


def test_smooth_step_starts_and_stops_at_rest():
    u = np.array([0.0, 1.0])
    h = 1e-5
    assert list(smooth_step(u)) == [0.0, 1.0]
    d1 = (smooth_step(u + h) - smooth_step(u - h)) / (2 * h)
    d2 = (smooth_step(u + h) - 2 * smooth_step(u) + smooth_step(u - h)) / h**2
    assert np.allclose(d1, 0, atol=1e-9) and np.allclose(d2, 0, atol=1e-4)


@pytest.mark.parametrize("inertias", ["slender rods", "given"])
def test_whole_gear_against_lagrange(inertias):
    """The paper's gear, links included: with one coordinate, Lagrange's equation gives
    F = F_qs - (M Theta1'' + M'(Theta1) Theta1'^2 / 2) / (b sin psi), M from mlg's kinematics and the
    links' inertias (slender rods, or the description's I1 .. I5: here three times the rods'),
    F_qs mlg's quasi-static force. Exudyn agrees to its second-order integration error (2.7e-3 of
    the peak at 1000 steps, 7.4e-4 at 2000) while the inertial part is 5.8 times the peak."""
    p, T = GearParams(), 2.0
    if inertias == "given":
        s = p.stays[0]
        p = p.replace(I1=3 * p.m1 * p.L1**2 / 12).with_stay(
            0, **{f"I{i}": 3 * getattr(s, f"m{i}") * getattr(s, f"L{i}") ** 2 / 12 for i in (2, 3, 4, 5)})
    act = p.actuator
    r = simulate(p, T, steps=1000)
    theta = prescribed_theta(p, T)
    h, d = 1e-4 * T, 1e-5
    for i in range(START_UP, len(r.time) - 1, 40):
        t = r.time[i]
        th = theta(t)
        assert r.theta1[i] == pytest.approx(th, abs=1e-9)  # the motion is the prescribed one
        w = (theta(t + h) - theta(t - h)) / (2 * h)
        acc = (theta(t + h) - 2 * th + theta(t - h)) / h**2
        dM = (generalized_mass(p, th + d) - generalized_mass(p, th - d)) / (2 * d)
        F_qs = equilibrium_batch(p, np.array([th])).actuator_force[0]
        F = F_qs - (generalized_mass(p, th) * acc + 0.5 * dM * w**2) / actuator_lever(th, act.a, act.b, act.psi_d)
        assert abs(r.force_dynamic[i] - F) < 4e-3 * r.peak_force
    assert r.max_rel > 5.0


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
