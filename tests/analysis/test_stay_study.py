"""The dual-stay design study (mlg_solver.analysis.stay_study): the cone of A, the assembly range,
the lock-link axial-force sign changes, the peak force and the folds, each against an independent
computation (per-gear kinematics, Newton equilibria, metrics.scan, continuation)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from mlg_solver.analysis import stay_study as ss
from mlg_solver.analysis.equilibrium import solve
from mlg_solver.analysis.metrics import scan
from mlg_solver.analysis.retraction import compute_branch
from mlg_solver.gears.gearfile import load_gear
from mlg_solver.gears.kinematics import P, kinematics
from mlg_solver.gears.layout import layout_for
from mlg_solver.gears.params import DEFAULT_A, GearParams
from mlg_solver.gears.statics import statics

DEG = math.radians
THETA = np.linspace(0.0, DEG(89.5), 721)


@pytest.fixture(scope="module")
def gear():
    return load_gear("gears/dual_sidestay.toml")


@pytest.fixture(scope="module")
def study(gear):
    return ss.run_stay_study(gear, 2, n_phi=4, n_dense=25, n_theta=721, n_scan=361)


def test_cone_reproduces_default_and_mirror(gear):
    assert np.allclose(ss.stay_A(GearParams(), 1, DEG(65.0)), DEFAULT_A, atol=1e-8)
    mirror = (-DEFAULT_A[0], DEFAULT_A[1], DEFAULT_A[2])
    assert np.allclose(ss.stay_A(gear, 2, DEG(115.0)), mirror, atol=1e-8)
    assert np.allclose(gear.stays[1].A, mirror)
    assert math.degrees(ss.cone_angle(gear, 2)) == pytest.approx(115.0, abs=1e-6)
    assert math.degrees(ss.cone_angle(gear, 1)) == pytest.approx(65.0, abs=1e-6)


def _assembles(gear, phi):
    """Independent: the gear built at phi, its own kinematics over the retraction."""
    g = ss.gear_at(gear, 2, phi)
    k = kinematics(THETA, P.of(g, 1))
    fine = kinematics(np.linspace(0.0, DEG(89.5), 20001), P.of(g, 1))
    return bool(np.all(k.assembles) and np.all(fine.assembles))


def test_assembly_boundaries_agree_with_dense_scan(gear, study):
    assert len(study.boundaries) == 2
    lo, hi = study.phi_range
    assert lo < ss.cone_angle(gear, 2) < hi
    # a dense scan in phi: every angle inside assembles, just outside each boundary does not
    for phi in np.linspace(lo + DEG(0.01), hi - DEG(0.01), 41):
        assert _assembles(gear, phi)
    for b in study.boundaries:
        out = b.phi + (DEG(0.01) if b.side == "upper" else -DEG(0.01))
        inside = b.phi - (DEG(0.01) if b.side == "upper" else -DEG(0.01))
        assert _assembles(gear, inside) and not _assembles(gear, out)
        # the named closure is the one that fails outside
        g = ss.gear_at(gear, 2, out)
        k = kinematics(THETA, P.of(g, 1))
        h2 = k.lockstay_h2 if b.closure.endswith("lockstay") else k.sidestay_h2
        assert np.min(h2) < 0
        assert b.closure.startswith("stay2.")


def _axial_newton(gear, phi, theta):
    """Lock-link axial forces from the Newton equilibrium of the full equations."""
    g = ss.gear_at(gear, 2, phi)
    eq = solve(g, theta)
    assert eq.converged
    return ss.lock_axial(eq.z, layout_for(2), 2)


def _axial_dense(gear, phi, link):
    g = ss.gear_at(gear, 2, phi)
    st = statics(np.linspace(0.0, DEG(89.5), 8001), g)
    return ss.lock_axial(st.z, layout_for(2), 2)[link - 4]


def test_axial_force_matches_newton_equilibria(gear):
    for phi in (DEG(110.0), DEG(140.0), DEG(160.0)):
        g = ss.gear_at(gear, 2, phi)
        for th in (DEG(10.0), DEG(45.0), DEG(80.0)):
            n4, n5 = _axial_newton(gear, phi, th)
            st = statics(np.array([th]), g)
            c4, c5 = ss.lock_axial(st.z, layout_for(2), 2)
            assert n4 == pytest.approx(float(c4[0]), rel=1e-7, abs=1e-6)
            assert n5 == pytest.approx(float(c5[0]), rel=1e-7, abs=1e-6)


def test_axial_tension_sign_convention():
    # a lockstay hanging from its knee D: pull D away from C and E along Y x n (the unlock force)
    # puts links 4 and 5 in tension near deployment (they pull D back)
    p = GearParams().with_stay(0, unlock_force=5e4, m4=0.0, m5=0.0)
    st = statics(np.array([DEG(85.0)]), p)
    n4, n5 = ss.lock_axial(st.z, layout_for(1), 1)
    assert np.sign(n4[0]) == np.sign(n5[0])


def test_sign_change_angles_agree_with_dense_scan(gear, study):
    assert study.sign_changes, "the aft stay's lock-link axial force changes sign somewhere in phi"
    d = DEG(0.02)
    for c in study.sign_changes:
        ext = np.min if c.extreme == "min" else np.max
        a = ext(_axial_dense(gear, c.phi - d, c.link))
        b = ext(_axial_dense(gear, c.phi + d, c.link))
        assert a * b < 0, (math.degrees(c.phi), a, b)
        # at the angle itself the extreme touches zero: the Newton equilibrium there says so
        n = _axial_newton(gear, c.phi, max(c.theta1, DEG(1e-3)))[c.link - 4]
        scale = np.max(np.abs(_axial_dense(gear, c.phi, c.link)))
        assert abs(n) < 2e-3 * scale


def test_peak_force_equals_metrics_scan(gear, study):
    r = study.rows[1]
    _, _, _, _, met = scan(ss.gear_at(gear, 2, r.phi))
    assert r.metrics.peak_force == pytest.approx(met.peak_force, rel=1e-12)
    assert r.metrics.peak_kind == met.peak_kind
    assert r.metrics.efficiency == pytest.approx(met.efficiency, rel=1e-12)
    assert r.metrics.stroke == pytest.approx(met.stroke, rel=1e-12)


def test_fold_locus_points_are_extrema_of_a_dense_scan(gear, study):
    """Points of the continued fold curves against the extrema that metrics.scan finds at their
    phi (closed-form statics on a dense Theta1 grid, extrema refined by golden section)."""
    assert study.fold_curves
    for c in study.fold_curves:
        for i in (1, len(c.phi) // 2, len(c.phi) - 2):
            _, _, _, extrema, _ = scan(ss.gear_at(gear, 2, float(c.phi[i])), n=2001)
            kind, t, f = min(extrema, key=lambda e: abs(e[1] - c.theta1[i]))
            assert kind == c.kind[i]
            assert t == pytest.approx(c.theta1[i], abs=1e-6)
            assert f == pytest.approx(c.actuator_force[i], rel=1e-8)


def test_fold_locus_counts_and_cusps_match_dense_scans(gear, study):
    """At angles between the cusps the number of extrema a dense scan finds equals the number of
    curves crossing that phi; across a cusp it changes by two (a maximum and a minimum)."""
    lo, hi = study.phi_range
    for phi in np.linspace(lo + 0.02 * (hi - lo), hi - 0.02 * (hi - lo), 7):
        if any(abs(phi - c.phi) < 1e-3 for c in study.cusps):
            continue
        _, _, _, extrema, _ = scan(ss.gear_at(gear, 2, float(phi)), n=2001)
        crossings = sum(int(np.sum((c.phi[:-1] - phi) * (c.phi[1:] - phi) <= 0)) for c in study.fold_curves)
        assert crossings == len(extrema)
    for cusp in study.cusps:
        below, above = (len(scan(ss.gear_at(gear, 2, cusp.phi + d), n=4001)[3]) for d in (-DEG(0.3), DEG(0.3)))
        assert abs(below - above) == 2
        assert {cusp.kind_before, cusp.kind_after} == {"maximum", "minimum"}


def test_phi_path_slope_is_the_derivative_of_the_cone(gear):
    path = ss.phi_path(gear, 2)
    for phi in (DEG(104.5), DEG(115.0), DEG(160.0)):
        h = 1e-6
        fd = (path.value(phi + h) - path.value(phi - h)) / (2 * h)
        assert np.allclose(path.slope(phi), fd, rtol=0, atol=1e-8)
        assert np.allclose(path.gear_at(gear, phi).stays[1].A, ss.stay_A(gear, 2, phi), atol=0)


def test_cli_vary_stay_json():
    out = subprocess.run(
        [sys.executable, "-m", "mlg_solver.cli.main", "study", "--gear", "gears/dual_sidestay.toml",
         "--vary-stay", "2", "--quick", "--n-phi", "3", "--json"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["stay"] == 2 and len(d["assembly_boundaries"]) == 2
    assert d["phi_current_deg"] == pytest.approx(115.0, abs=1e-6)
    assert len(d["rows"]) >= 3 and {"peak_force", "peak_kind", "efficiency", "stroke", "axial"} <= set(d["rows"][0])
    bad = subprocess.run(
        [sys.executable, "-m", "mlg_solver.cli.main", "study", "--vary-stay", "3", "--json"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert bad.returncode == 2
def test_gear_problem_along_the_phi_path_has_exact_mu_derivatives(gear):
    """dR/dphi and d(J v)/dphi of GearProblem(second=phi_path) against central differences in phi."""
    from mlg_solver.analysis.problem import GearProblem

    path = ss.phi_path(gear, 2)
    phi = DEG(120.0)
    g = path.gear_at(gear, phi)
    eq = solve(g, DEG(40.0))
    pr = GearProblem(g, second=path)
    u, lam = pr.state_of(eq.z), eq.actuator_force
    v = np.random.default_rng(3).standard_normal(pr.n)
    r, jac, _rl, r_mu = pr.first(u, lam, phi)
    _b, _c_lam, c_mu = pr.jv_derivatives(u, lam, phi, v)
    h = 1e-6
    rp, jp, _, _ = pr.first(u, lam, phi + h)
    rm, jm, _, _ = pr.first(u, lam, phi - h)
    scale = np.abs(r_mu).max()
    assert np.allclose(r_mu, (rp - rm) / (2 * h), rtol=0, atol=1e-6 * scale)
    assert np.allclose(c_mu, (jp @ v - jm @ v) / (2 * h), rtol=0, atol=1e-6 * np.abs(c_mu).max())
