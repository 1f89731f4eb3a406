"""The compiled corrector (mlg_solver/gears/corrector.c) against the engine's Python corrector:
the same branch point for point, the same folds, and failures reported as failures."""

import math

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


def test_no_branch_corrector_for_fold_curves():
    assert GearProblem(GearParams(), second="psi_d").native_corrector() is None


def test_native_fold_curve_equals_python_fold_curve(monkeypatch):
    """The maxima locus psi_d 6 -> 60 deg through its two cusps, native against Python."""
    from mlg_solver.analysis.retraction import fold_curve_run

    p = GearParams()
    f0 = next(f for f in compute_branch(p).folds if f.kind == "maximum")

    def run():
        return fold_curve_run(p, "psi_d", math.radians(6), math.radians(60), "maximum", start_fold=f0)

    assert GearProblem(p, second="psi_d").native_fold_corrector(np.ones(39)) is not None
    native = run()
    with monkeypatch.context() as m:
        m.setattr(problem_mod.GearProblem, "native_fold_corrector", lambda self, w: None)
        python = run()
    assert len(native.theta1) == len(python.theta1) and native.kind == python.kind
    assert np.allclose(native.theta1, python.theta1, rtol=0, atol=1e-9)
    assert np.allclose(native.psi_d, python.psi_d, rtol=0, atol=1e-9)
    assert np.allclose(native.actuator_force, python.actuator_force, rtol=1e-10, atol=0)
    assert [c["psi_d_deg"] for c in native.cusps] == pytest.approx([c["psi_d_deg"] for c in python.cusps], abs=1e-8)
