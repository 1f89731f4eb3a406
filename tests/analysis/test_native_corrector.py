"""The compiled corrector (mlg_solver/gears/corrector.c) against the engine's Python corrector:
the same branch point for point, the same folds, and failures reported as failures."""

import numpy as np
import pytest

import mlg_solver.analysis.problem as problem_mod
from mlg_solver.analysis.problem import GearProblem
from mlg_solver.analysis.retraction import compute_branch
from mlg_solver.gears.gearfile import load_gear
from mlg_solver.gears.params import GearParams


def _branches(params, monkeypatch):
    native = compute_branch(params)
    with monkeypatch.context() as m:
        m.setattr(problem_mod.GearProblem, "native_corrector", lambda self: None)
        python = compute_branch(params)
    return native, python


@pytest.mark.parametrize("gear", ["paper", "dual"])
def test_native_branch_equals_python_branch(gear, monkeypatch):
    params = GearParams() if gear == "paper" else load_gear("gears/dual_sidestay.toml")
    assert GearProblem(params).native_corrector() is not None
    native, python = _branches(params, monkeypatch)
    assert len(native.theta1) == len(python.theta1)
    scale = params.force_scale
    assert np.allclose(native.theta1, python.theta1, rtol=0, atol=1e-9)
    assert np.allclose(native.actuator_force, python.actuator_force, rtol=0, atol=1e-9 * scale)
    assert [f.kind for f in native.folds] == [f.kind for f in python.folds]
    for a, b in zip(native.folds, python.folds):
        assert a.theta1 == pytest.approx(b.theta1, abs=1e-10)
        assert a.actuator_force == pytest.approx(b.actuator_force, rel=1e-10)


def test_native_corrector_reports_failure_and_leaves_x():
    pr = GearProblem(GearParams())
    native = pr.native_corrector()
    n = pr.n
    x = np.full(n + 1, np.nan)  # a predictor the equations cannot evaluate
    row = np.zeros(n + 1)
    row[n] = 1.0
    status, _it, _rn = native.correct(x, row, 0.0, np.ones(n), 1e-10, 1e-10, 10, 1.0, np.ones(n + 1))
    assert status != 0 and np.isnan(x).all()


def test_no_native_corrector_for_fold_curves():
    assert GearProblem(GearParams(), second="psi_d").native_corrector() is None
