"""The gear's equations (one and several stays): generated derivatives, virtual work, closed forms,
kinematics."""

import math

import numpy as np
import pytest

from mlg_solver.analysis.equilibrium import solve
from mlg_solver.gears.geometric import geometric_force, min_retracted_length_psi_d, sin_psi, strut_wheel_force
from mlg_solver.gears.kinematics import P, actuator_length, assembly_report, kinematics
from mlg_solver.gears.layout import layout_for
from mlg_solver.gears.model import GearModel, residual
from mlg_solver.gears.params import DEFAULT_B, GearParams, Sidestay, hardpoint_A_rule, param_vector
from mlg_solver.gears.statics import equilibrium_batch, statics

from gears.virtual_work import drag_moment_from_forces, virtual_work_force

RNG = np.random.default_rng(20261214)


def random_params(rng, n_stays=1):
    """A random but assembling gear of ``n_stays`` stays (see random_stay), with random strut,
    actuator and loads, so the mechanism closes on [0, 90)."""
    return GearParams(
        L1=rng.uniform(2.5, 3.2), m1=rng.uniform(1000, 3000), m_wheel=rng.uniform(100, 600),
        stays=tuple(random_stay(rng) for _ in range(n_stays)),
        moment=rng.uniform(-2e4, 2e4), flow_speed=rng.uniform(0, 80), flow_angle=rng.uniform(-1, 1),
    ).with_actuator(a=rng.uniform(0.2, 0.6), b=rng.uniform(0.2, 1.0), psi_d=math.radians(rng.uniform(2, 60)))  # fmt: skip


def random_stay(rng):
    """A random assembling stay: hardpoints B and E (E possibly off the line OB), A by the
    straight-stay rule (cone angle phi in 55..75 deg), all mirrored in X half of the time (a fore or
    an aft stay), random masses and unlock force."""
    B = (rng.uniform(-0.02, 0.02), rng.uniform(1.55, 1.75), rng.uniform(-0.2, -0.12))
    E = (rng.uniform(-0.03, 0.03), rng.uniform(0.3, 0.36), rng.uniform(-0.05, 0.0))
    L = dict(L2=0.777, L3=1.17, L4=0.419, L5=0.628)
    A = hardpoint_A_rule(B, E, L["L2"], L["L3"], L["L4"], L["L5"], math.radians(rng.uniform(55, 75)))
    if rng.uniform() < 0.5:
        A, B, E = ((-x, y, z) for x, y, z in (A, B, E))
    stay = Sidestay(
        A=A, B=B, E=E, m2=rng.uniform(50, 300), m3=rng.uniform(50, 200), m4=rng.uniform(0, 20),
        m5=rng.uniform(0, 20), unlock_force=rng.uniform(-5e3, 5e3), **L,
    )  # fmt: skip
    report = assembly_report(P.of(GearParams(stays=(stay,))))
    if report["sidestay"] or [r for r in report["lockstay"] if r[0] < math.radians(89.9)]:
        return random_stay(rng)  # closes only on part of the range: draw again
    return stay


def force_scale(params):
    act = params.actuator
    return params.gravity_moment_peak / (act.b * math.sin(act.psi_d))




@pytest.mark.parametrize("seed, n_stays", [(0, 1), (1, 1), (2, 1), (3, 2), (4, 2)])
def test_generated_jacobian_matches_finite_differences(seed, n_stays):
    """dR/dz of the generated code against central differences of the numpy residual (another
    back end of the same equations), off the solution too."""
    rng = np.random.default_rng(seed)
    params = GearParams() if seed == 0 else random_params(rng, n_stays)
    L = layout_for(n_stays)
    model = GearModel(params)
    z = statics(np.array([rng.uniform(0.1, 1.45)]), params).z[0]
    nv = L.n_variables
    is_force = np.array([n.split(".")[-1][0] in "FG" for n in L.variable_names])
    z = z + rng.normal(size=nv) * np.where(is_force, 1e3, 1e-2)  # off-solution too
    r, J, _ = model.jacobian(z)
    assert J.shape == (L.n_equations, nv)
    np.testing.assert_allclose(r, residual(z, model.pvec, L), rtol=1e-12, atol=1e-9)
    Jfd = np.empty_like(J)
    for k in range(nv):
        h = 1e-6 * max(1.0, abs(z[k]))
        zp, zm = z.copy(), z.copy()
        zp[k] += h
        zm[k] -= h
        Jfd[:, k] = (residual(zp, model.pvec, L) - residual(zm, model.pvec, L)) / (2 * h)
    scale = np.abs(J).max(axis=1, keepdims=True) + 1e-12
    assert np.max(np.abs(J - Jfd) / scale) < 1e-6


@pytest.mark.parametrize("n_stays", [1, 2])
def test_parameter_derivatives_match_finite_differences(n_stays):
    params = random_params(np.random.default_rng(7), n_stays)
    L = layout_for(n_stays)
    model = GearModel(params)
    z = statics(np.array([0.8]), params).z[0]
    _, _, D = model.jacobian(z)
    assert D.shape == (L.n_equations, len(L.param_names))
    base = param_vector(params)
    for j, name in enumerate(L.param_names):
        h = 1e-6 * max(1.0, abs(base[j]))
        vp, vm = base.copy(), base.copy()
        vp[j] += h
        vm[j] -= h
        fd = (residual(z, vp, L) - residual(z, vm, L)) / (2 * h)
        tol = 1e-5 * (np.abs(D[:, j]).max() + np.abs(fd).max() + 1e-9)
        assert np.max(np.abs(D[:, j] - fd)) < tol, name


@pytest.mark.parametrize("n_stays", [1, 2])
def test_second_derivatives_match_finite_differences_of_the_jacobian(n_stays):
    rng = np.random.default_rng(11)
    params = random_params(rng, n_stays)
    model = GearModel(params)
    z = statics(np.array([0.6]), params).z[0]
    w = rng.normal(size=len(z))
    wp = np.zeros(len(model.pvec))
    wp[model.layout.param_index["psi_d"]] = 0.3
    hz, hp = model.second(z, w, wp=wp)
    h = 1e-6
    _, jzp, jpp = model.jacobian(z + h * w, model.pvec + h * wp)
    _, jzm, jpm = model.jacobian(z - h * w, model.pvec - h * wp)
    for exact, fd in ((hz, (jzp - jzm) / (2 * h)), (hp, (jpp - jpm) / (2 * h))):
        scale = np.abs(exact).max() + np.abs(fd).max()
        assert np.max(np.abs(exact - fd)) < 1e-6 * scale


def test_casadi_virtual_machine_equals_the_compiled_code():
    from mlg_solver.gears.compiled import CompiledGear

    params = random_params(np.random.default_rng(3), 2)
    z = statics(np.array([0.9]), params).z[0] + 1e-3
    pv = param_vector(params)
    c, vm = CompiledGear(2, "c"), CompiledGear(2, "casadi")
    for a, b in zip(c.jacobian(z, pv), vm.jacobian(z, pv)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-9)


def test_virtual_work_identity_at_many_random_points():
    """F_act from the equations of 1 and 2 stays equals the virtual-work force (gravity of every
    link, every stay's unlock force, moment, drag) to 1e-9 of the force scale."""
    worst = 0.0
    n = 0
    for i in range(40):
        params = random_params(RNG, 1 + i % 2)
        for theta in RNG.uniform(math.radians(2), math.radians(88), size=5):
            eq = solve(params, theta)
            assert eq.converged, eq.message
            f_vw, _ = virtual_work_force(params, theta)
            worst = max(worst, abs(eq.actuator_force - f_vw) / force_scale(params))
            n += 1
    assert n == 200
    assert worst < 1e-9


def test_virtual_work_identity_default_gear_dense():
    params = GearParams()
    th = np.radians(np.linspace(0, 89.5, 300))
    res = equilibrium_batch(params, th)
    f_vw = np.array([virtual_work_force(params, t)[0] for t in th])
    assert np.max(np.abs(res.actuator_force - f_vw)) / force_scale(params) < 1e-9
    assert np.all(res.residual_norm < 1e-12)


def test_drag_moment_equals_moment_of_drag_forces_and_sign():
    params = GearParams(flow_speed=70.0, flow_angle=0.2)
    from mlg_solver.gears.equations import numpy_ops, strut_terms

    q = dict(zip(layout_for(1).param_names, param_vector(params)))
    for theta in (0.1, 0.7, 1.4):
        M_D = strut_terms(numpy_ops(), np.array(theta), q.__getitem__).M_D
        assert M_D == pytest.approx(drag_moment_from_forces(params, theta), rel=1e-12)
    # flow along +Y (alpha = 0) aids retraction: a positive U_inf lowers the force needed
    still = solve(GearParams(), math.radians(60)).actuator_force
    windy = solve(GearParams(flow_speed=60.0), math.radians(60)).actuator_force
    assert windy < still


def test_strut_and_wheel_closed_form():
    params = GearParams().replace(m2=0, m3=0, m4=0, m5=0)
    th = np.radians(np.linspace(0, 89.5, 91))
    res = equilibrium_batch(params, th)
    np.testing.assert_allclose(res.actuator_force, strut_wheel_force(params, th), rtol=1e-12, atol=1e-9)
    # dL_act/dTheta1 = b sin(psi) with sin(psi) from Eq. 26 (complex step on the length)
    act = params.actuator
    h = 1e-20
    dL = actuator_length(th + 1j * h, act.a, act.b, act.psi_d).imag / h
    np.testing.assert_allclose(dL, act.b * sin_psi(th, act.a, act.b, act.psi_d), rtol=1e-13)
    # at Theta1 = 90 deg the actuator meets the strut at psi_d
    assert sin_psi(math.pi / 2, act.a, act.b, act.psi_d) == pytest.approx(math.sin(act.psi_d), rel=1e-13)


def test_geometric_model_corrected_eq27():
    a = b = 0.29
    psi = math.radians(6)
    th = np.radians([10.0, 45.0, 80.0])
    c = (a + b) * math.tan(psi)
    # Eq. 26 written out, Eq. 27 corrected: F_g = cos / (b sin psi)
    s = math.hypot(a, c) * np.sin(th + math.atan(a / c)) / np.sqrt(
        b**2 + a**2 + c**2 - 2 * b * math.hypot(a, c) * np.cos(th + math.atan(a / c))
    )
    np.testing.assert_allclose(geometric_force(th, a, b, psi), np.cos(th) / (b * s), rtol=1e-13)


def test_minimum_retracted_actuator_length():
    params = GearParams()
    a, b = params.actuator.a, params.actuator.b
    psi = np.radians(np.linspace(5, 50, 9001))
    L0 = np.array([solve(params.with_actuator(psi_d=float(x)), 0.0).actuator_length for x in psi[::500]])
    Ldense = actuator_length(0.0, a, b, psi)
    np.testing.assert_allclose(L0, Ldense[::500], rtol=1e-13)
    best = psi[np.argmin(Ldense)]
    # docs/model.md: L_act(0)^2 = a^2 + b^2 - 2ab cos(pi/2 - psi_d) ... is least at tan psi_d = b / (a + b)
    closed = math.atan(b / (a + b))
    assert best == pytest.approx(closed, abs=np.radians(0.006))  # the dense scan's grid step is 0.005 deg
    assert min_retracted_length_psi_d(a, b) == pytest.approx(closed, abs=1e-12)


def test_kinematics_closes_every_link():
    params = GearParams()
    k = kinematics(np.radians(np.linspace(0, 90, 181)), P.of(params))
    J = k.joints
    dist = lambda u, v: np.linalg.norm(u - v, axis=-1)  # noqa: E731
    for (p1, p2), L in (
        (("A", "C"), params.L2), (("C", "B"), params.L3), (("D", "C"), params.L4), (("D", "E"), params.L5),
    ):  # fmt: skip
        np.testing.assert_allclose(dist(J[p1], J[p2]), L, rtol=1e-9)
    # all of links 2-5 in the sidestay plane through A, B, E
    n = k.frame.n
    for name in "ABCDE":
        np.testing.assert_allclose(np.sum((J[name] - J["A"]) * n, axis=-1), 0, atol=1e-12)
    # strut attachments move on circles about the X axis
    np.testing.assert_allclose(np.linalg.norm(J["B"][:, 1:], axis=-1), np.linalg.norm(DEFAULT_B[1:]), rtol=1e-12)
    # plane vertical when deployed (normal horizontal), normal turned > 90 deg when retracted
    assert abs(n[-1, 2]) < 0.05
    assert np.degrees(np.arccos(np.clip(np.sum(n[0] * n[-1]), -1, 1))) > 90


@pytest.mark.parametrize("n_stays", [1, 2])
def test_sparse_jacobians_equal_the_dense_one(n_stays):
    """The compiled corrector's generated jacs (R, dR/dz, dR/dp nonzeros) and jacz (R, dR/dz),
    scattered by their patterns, equal the dense jac at random points; the patterns hold every
    nonzero of the dense matrices."""
    from mlg_solver.gears.compiled import compiled_gear

    cg = compiled_gear(n_stays)
    if cg.backend != "c":
        pytest.skip("no C compiler")
    L = layout_for(n_stays)
    rng = np.random.default_rng(n_stays)
    (zcol, zrow), (pcol, prow) = cg.jacs_pattern

    def dense(col, row, val, shape):
        out = np.zeros(shape)
        for j in range(shape[1]):
            out[row[col[j]:col[j + 1]], j] = val[col[j]:col[j + 1]]
        return out

    for _ in range(3):
        z, p = rng.normal(size=L.n_variables), 1.0 + rng.random(len(L.param_names))
        r, jz, jp = cg.jacobian(z, p)
        cg._jacs()
        rs, jzs, jps = (np.array(o) for o in cg._jacs.outputs)
        cg._jacz()
        rz, jzz = (np.array(o) for o in cg._jacz.outputs)
        assert np.array_equal(rs, r) and np.array_equal(rz, r)
        assert np.array_equal(dense(zcol, zrow, jzs, jz.shape), jz)
        assert np.array_equal(dense(zcol, zrow, jzz, jz.shape), jz)
        assert np.array_equal(dense(pcol, prow, jps, jp.shape), jp)
