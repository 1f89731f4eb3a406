"""FoldCurveProblem.bordered_solve (block elimination with the (n + 1) bordered LU) agrees with
the dense (2n + 2) solve, and the engine's use of it leaves fold curves unchanged."""

import math

import numpy as np

from mlg_solver.analysis.problem import GearProblem
from mlg_solver.analysis.retraction import compute_branch
from mlg_solver.gears.params import GearParams
from mlg_solver.numerics.continuation import ContinuationOptions
from mlg_solver.numerics.continuation.engine import _Engine
from mlg_solver.numerics.continuation.fold_curves import FoldCurveProblem, run_fold_curve


def _fold_state():
    p = GearParams()
    fold = [f for f in compute_branch(p).folds if f.kind == "maximum"][0]
    pr = GearProblem(p, second="psi_d")
    u = pr.state_of(fold.z)
    v = np.asarray(fold.null_vector, dtype=float)
    s = np.array(pr.u_scale())
    v = v / math.sqrt(float(np.sum((v / s) ** 2)))
    return pr, fold, u, v, s


def test_bordered_solve_matches_dense():
    pr, fold, u, v, s = _fold_state()
    fp = FoldCurveProblem(pr, None, s, n=pr.n)
    mu = pr.params.actuator.psi_d
    rng = np.random.default_rng(3)
    x = np.concatenate([u, v, [fold.actuator_force]])
    x *= 1.0 + 1e-6 * rng.standard_normal(x.size)
    row = rng.standard_normal(2 * pr.n + 2)
    rhs = rng.standard_normal(2 * pr.n + 2)
    m = np.empty((2 * pr.n + 2, 2 * pr.n + 2))
    m[:-1, :-1] = fp.jacobian(x, mu)
    m[:-1, -1] = fp.dparam(x, mu)
    m[-1] = row
    want = np.linalg.solve(m, rhs)
    got = fp.bordered_solve(x, mu, row, rhs)
    assert got is not None
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))
    assert _Engine(fp, 2 * pr.n + 1, ContinuationOptions())._bsolve is not None
    # normal form by the cached LU equals the generic bordered solve
    a1 = fp.normal_form(x, mu)
    fp2 = FoldCurveProblem(pr, None, s, n=pr.n)
    fp2._lu_at = lambda x, mu: None
    assert math.isclose(a1, fp2.normal_form(x, mu), rel_tol=1e-9)




def test_fold_curve_same_with_dense_solves(monkeypatch):
    pr, fold, u, v, s = _fold_state()
    mu0 = pr.params.actuator.psi_d
    opts = ContinuationOptions(ds=0.01, ds_max=0.05, u_scale=pr.u_scale(), lam_scale=mu0,
                               residual_scale=tuple(1.0 / pr.w), lam_min=mu0,
                               lam_max=math.radians(20), max_steps=40)
    fast = run_fold_curve(pr, u, fold.actuator_force, v, mu0, opts, fold_lam_scale=pr.lam_scale())
    monkeypatch.delattr(FoldCurveProblem, "bordered_solve")
    dense = run_fold_curve(pr, u, fold.actuator_force, v, mu0, opts, fold_lam_scale=pr.lam_scale())
    assert fast.u.shape == dense.u.shape and fast.u.shape[0] > 10
    assert np.allclose(fast.u, dense.u, rtol=1e-8, atol=1e-12)
    assert np.allclose(fast.lam, dense.lam, rtol=1e-10)
    assert np.array_equal(fast.newton_iterations, dense.newton_iterations)


def test_fold_location_step_matches_dense_at_a_fold_of_the_gear_and_away_from_it():
    """locate_fold's Newton step by block elimination (_fold_step) equals the dense (2n + 1)
    solve, at the located maximum (J singular there) and half a degree away from it; with 2 stays too."""
    from mlg_solver.gears.gearfile import load_gear
    from mlg_solver.numerics.continuation.test_functions import _fold_jacobian, _fold_step, _OneParam, _solve

    for params in (GearParams(), load_gear("gears/dual_sidestay.toml")):
        pr = GearProblem(params)
        fold = [f for f in compute_branch(params).folds if f.kind == "maximum"][0]
        u0 = pr.state_of(fold.z)
        s = np.array(pr.u_scale())
        fns = _OneParam(pr, pr.n)
        rng = np.random.default_rng(3)
        for shift in (0.0, math.radians(0.5)):
            u = u0.copy()
            u[pr.index("theta1")] += shift
            jac, rl = fns.first(u, fold.actuator_force)
            v = np.asarray(fold.null_vector, dtype=float)
            c = v / s**2
            b, c_lam, _d2, _h = fns.second(u, fold.actuator_force, v, s)
            g = rng.normal(size=2 * pr.n + 1)
            dense, info = _solve(_fold_jacobian(jac, rl, b, c_lam, c), -g)
            assert info == 0
            block = _fold_step(jac, rl, b, c_lam, c, g)
            scale = np.concatenate([s, s, [pr.lam_scale()]])
            assert np.max(np.abs((block - dense) / scale)) <= 1e-8 * np.max(np.abs(dense / scale))


def test_fold_location_step_declines_where_its_bordered_matrix_is_ill_conditioned():
    """Far from a fold A = [[J, R_lam], [c^T, 0]] can be nearly singular while the fold system is
    not (c . J^-1 R_lam ~ 0): _fold_step then declines (the caller solves the full matrix) rather
    than return a wrong step; where it answers, it equals the dense solve."""
    from mlg_solver.numerics.continuation.test_functions import _fold_jacobian, _fold_step, _solve

    rng = np.random.default_rng(7)
    declined = 0
    for _ in range(50):
        n = 4
        jac = np.eye(n) + 0.1 * rng.normal(size=(n, n))
        rl = rng.normal(size=n)
        w = np.linalg.solve(jac, rl)
        c0 = rng.normal(size=n)
        c = c0 - (c0 @ w - 1e-13) / (w @ w) * w  # c . J^-1 R_lam = 1e-13
        b, c_lam, g = rng.normal(size=(n, n)), rng.normal(size=n), rng.normal(size=2 * n + 1)
        dense, info = _solve(_fold_jacobian(jac, rl, b, c_lam, c), -g)
        assert info == 0 and np.linalg.cond(_fold_jacobian(jac, rl, b, c_lam, c)) < 1e6
        block = _fold_step(jac, rl, b, c_lam, c, g)
        if block is None:
            declined += 1
        else:
            assert np.max(np.abs(block - dense)) <= 1e-6 * np.max(np.abs(dense))
    assert declined > 0
