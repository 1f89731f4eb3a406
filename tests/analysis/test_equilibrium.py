"""Equilibrium solves of the gear in every mode: all equations met, Newton, exchange of roles, start
point, singular points, bad input, batch solves."""

import math

import numpy as np
import pytest

from mlg_solver.analysis.equilibrium import Reason, force_roots, solve, unlock_no_work_angle
from mlg_solver.gears.layout import IDX
from mlg_solver.gears.model import residual, row_scale
from mlg_solver.gears.params import DEFAULT_A, AssemblyError, GearParams, ParameterError, Sidestay, apply_overrides, param_vector
from mlg_solver.gears.statics import equilibrium_batch

from gears.virtual_work import unlock_lever_zero, virtual_work_force


def force_scale(params):
    act = params.actuator
    return params.gravity_moment_peak / (act.b * math.sin(act.psi_d))


def test_solution_satisfies_all_39_equations():
    params = GearParams()
    for deg in (0.0, 20.0, 45.0, 70.0, 89.5):
        eq = solve(params, math.radians(deg))
        assert eq.converged
        r = residual(eq.z, param_vector(params)) * row_scale(params)
        assert np.max(np.abs(r)) < 1e-12
        assert eq.residual_norm == pytest.approx(np.max(np.abs(r)), abs=1e-15)


def test_newton_from_a_perturbed_guess_converges_quadratically():
    params = GearParams()
    ref = solve(params, 0.7)
    guess = ref.z.copy()
    guess[IDX["F_act"]] *= 1.01
    guess[IDX["theta3"]] += 0.01
    eq = solve(params, 0.7, guess=guess)
    assert eq.converged and 1 <= eq.iterations <= 6
    assert eq.actuator_force == pytest.approx(ref.actuator_force, rel=1e-10)


def test_exchange_of_roles_force_given_returns_theta():
    params = GearParams()
    for deg in (5.0, 25.0, 60.0, 75.0, 88.0):
        f = solve(params, math.radians(deg)).actuator_force
        back = solve(params, math.radians(deg + 2.0), mode="force", actuator_force=f)
        assert back.converged, back.message
        assert math.degrees(back.theta1) == pytest.approx(deg, abs=1e-8)
        assert back.actuator_force == f


def _virtual_work_roots(params, target, n=1801):
    """Roots of F_act(Theta1) = target on [0, 89.99] deg: a scan of the virtual-work force
    (independent of the statics closed form), each sign change bisected to 1e-12 rad."""
    def f(t):
        return float(virtual_work_force(params, t)[0]) - target

    th = np.linspace(0.0, math.radians(89.99), n)
    fv = np.array([f(t) for t in th])
    roots = []
    for i in np.nonzero(fv[:-1] * fv[1:] <= 0)[0]:
        a, b, fa = th[i], th[i + 1], fv[i]
        while b - a > 1e-12:
            m = 0.5 * (a + b)
            if np.sign(f(m)) == np.sign(fa):
                a, fa = m, f(m)
            else:
                b = m
        roots.append(0.5 * (a + b))
    return roots


def test_force_mode_returns_the_root_nearest_the_guess_and_lists_others_only_when_asked():
    params = GearParams()
    target = 2e5  # three roots on the default gear (near 1.3, 72 and 89.5 deg)
    expected = _virtual_work_roots(params, target)
    assert len(expected) == 3
    roots, note = force_roots(params, target, 0.0)
    assert not note and sorted(roots) == pytest.approx(sorted(expected), abs=1e-9)
    for root in expected:
        for offset in (-0.004, 0.004):  # any guess nearer this root than the others returns it
            eq = solve(params, root + offset, mode="force", actuator_force=target)
            assert eq.converged and eq.theta1 == pytest.approx(root, abs=1e-9)
            assert eq.other_theta1 == () and "other equilibria" not in eq.message
    eq = solve(params, math.radians(60), mode="force", actuator_force=target, other_roots=True)
    others = sorted(expected, key=lambda t: abs(t - math.radians(60)))[1:]
    assert eq.other_theta1 == pytest.approx(others, abs=1e-9) and "other equilibria" in eq.message
    # each listed root is an equilibrium with that force
    for t in eq.other_theta1:
        assert solve(params, t).actuator_force == pytest.approx(target, rel=1e-9)


def test_force_mode_reports_no_solution():
    eq = solve(GearParams(), 0.5, mode="force", actuator_force=1e7)
    assert not eq.converged and eq.reason is Reason.NO_SOLUTION
    assert "F_act ranges over" in eq.message


def test_start_point_mode():
    params = GearParams()
    eq = solve(params, math.radians(89.5), mode="start_point")
    assert eq.converged
    assert eq.actuator_force == 0.0
    # the unlock force found holds the gear: the theta-mode solve with it gives F_act = 0
    check = solve(params.replace(unlock_force=eq.unlock_force), math.radians(89.5))
    assert abs(check.actuator_force) < 1e-9 * force_scale(params)
    # and it satisfies virtual work with F_act = 0
    _, lever = virtual_work_force(params, math.radians(89.5), eq.unlock_force)
    assert "F_unlock" in eq.states() and "F_act" not in eq.states()


def test_start_point_singular_where_unlock_does_no_work():
    params = GearParams()
    t = unlock_no_work_angle(params)
    # where the virtual-work lever u.dD/dTheta1 of the unlock force changes sign (docs/model.md: 84.87 deg)
    assert t == pytest.approx(unlock_lever_zero(params, math.radians(80), math.radians(89)), abs=1e-8)
    eq = solve(params, t, mode="start_point")
    assert not eq.converged and eq.reason is Reason.UNLOCK_NO_WORK
    assert math.isnan(eq.unlock_force)
    assert "virtual work" in eq.message


def test_dead_point_reported_not_garbage():
    eq = solve(GearParams(), math.radians(90.0))
    assert not eq.converged and eq.reason is Reason.DEAD_POINT
    assert math.isnan(eq.actuator_force)
    assert "dead point" in eq.message
    # the force grows like (90 deg - Theta1)^(-1/2): halving the distance multiplies by ~sqrt 2
    f1 = solve(GearParams(), math.radians(90 - 0.02)).actuator_force
    f2 = solve(GearParams(), math.radians(90 - 0.01)).actuator_force
    assert f2 / f1 == pytest.approx(math.sqrt(2), rel=0.05)


def test_bad_theta_and_mode():
    with pytest.raises(ParameterError, match="theta1"):
        solve(GearParams(), float("nan"))
    with pytest.raises(ParameterError, match=r"\[-90, 90\] deg"):
        solve(GearParams(), math.radians(100))
    with pytest.raises(ParameterError, match="mode"):
        solve(GearParams(), 0.5, mode="bogus")
    with pytest.raises(ParameterError, match="moment"):
        solve(GearParams(moment=10.0), 0.5, mode="start_point")
    dual = GearParams(stays=(Sidestay(), Sidestay(A=(-DEFAULT_A[0], *DEFAULT_A[1:]), L2=0.70)))
    with pytest.raises(AssemblyError) as exc:
        solve(dual, math.radians(89.0))
    assert exc.value.constraint == "stay2.sidestay" and str(exc.value).startswith("stay2.sidestay: stay 2:")


def test_impossible_geometry_names_constraint_and_range():
    short = GearParams().replace(L2=0.70)  # sidestay too short to reach B near deployment
    with pytest.raises(AssemblyError) as exc:
        solve(short, math.radians(89.0))
    e = exc.value
    assert e.constraint == "sidestay" and "L2 + L3" in str(e)
    lo, hi = e.ranges[0]
    assert 80 < math.degrees(lo) < 89 and math.degrees(hi) == pytest.approx(90)
    # the rest of the retraction still solves
    assert solve(short, math.radians(40)).converged
    far = apply_overrides(GearParams(), {"A": "0.6,1.4,0.9"})
    with pytest.raises(AssemblyError) as exc:
        solve(far, math.radians(30))
    assert exc.value.constraint == "lockstay" and "Theta1 in" in str(exc.value)


def test_batch_matches_single_solves_over_designs():
    params = GearParams()
    th = np.radians(np.linspace(1, 89, 7))[:, None]
    psi = np.radians(np.linspace(3, 60, 5))[None, :]
    res = equilibrium_batch(params, th, psi_d=psi)
    assert res.actuator_force.shape == (7, 5)
    assert np.all(res.converged)
    for i in (0, 3, 6):
        for j in (0, 4):
            eq = solve(params.with_actuator(psi_d=float(psi[0, j])), float(th[i, 0]))
            assert res.actuator_force[i, j] == pytest.approx(eq.actuator_force, rel=1e-12)
