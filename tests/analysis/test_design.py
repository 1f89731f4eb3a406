"""`optimise`: the epigraph problem against a brute-force grid, its gradients against finite
differences, its optimum against an independent continuation branch, and the Pareto front."""

import math

import numpy as np
import pytest

from mlg_solver.analysis.design import DesignEvaluator, DesignSpec, batch_peaks, grid_search, optimise, pareto
from mlg_solver.analysis.retraction import compute_branch
from mlg_solver.gears.gearfile import LoadCase
from mlg_solver.gears.kinematics import actuator_length
from mlg_solver.gears.params import GearParams, ParameterError

SPEC = DesignSpec(variables=("b", "psi_d"))


@pytest.fixture(scope="module")
def paper_problem():
    """The paper's (b, psi_d) problem under the default limits: (evaluator, optimum, grid best)."""
    ev = DesignEvaluator(GearParams(), SPEC)
    return ev, optimise(GearParams(), SPEC, evaluator=ev), grid_search(GearParams(), SPEC, evaluator=ev)


def test_optimum_at_or_below_the_grid_best(paper_problem):
    """Grid: b in 1 % L1 steps over 10-35 % L1, psi_d in 0.5 deg steps over 1-60 deg, refined twice
    around the best cell; every cell's peak has its folds located."""
    _, res, grid = paper_problem
    assert res.success
    assert grid.step_b == pytest.approx(0.029) and grid.step_psi_d == pytest.approx(math.radians(0.5))
    assert grid.n_designs > 26 * 119
    assert res.optimum.peak_force <= grid.peak_force * 1.001
    assert res.optimum.peak_force > 0.99 * grid.peak_force  # the grid is fine enough to be close
    assert res.optimum.peak_force < 0.6 * res.baseline.peak_force  # the paper's default is far from it


def test_optimum_holds_on_an_independent_branch(paper_problem):
    """The optimum's metrics from the continuation of the full model (not the rescaled closed form),
    and every limit met: stroke and fit active, efficiency not."""
    _, res, _ = paper_problem
    opt = res.optimum
    br = compute_branch(opt.params)
    assert br.metrics.peak_force == pytest.approx(opt.peak_force, rel=1e-7)
    assert br.metrics.peak_kind == opt.peak_kind
    act = opt.params.actuator
    stroke = actuator_length(SPEC.theta_start, act.a, act.b, act.psi_d) - actuator_length(0.0, act.a, act.b, act.psi_d)
    retracted = actuator_length(0.0, act.a, act.b, act.psi_d)
    assert stroke <= SPEC.stroke_max * (1 + 1e-9) and retracted - stroke >= SPEC.dead_length * (1 - 1e-9)
    assert br.metrics.efficiency >= SPEC.efficiency_min
    active = {c.name for c in res.constraints if c.active}
    assert active == {"stroke", "retracted_length - stroke"}


def test_no_feasible_neighbour_is_better(paper_problem):
    """Local optimality without trusting the optimiser: 400 random designs within 2 % of the optimum
    (peaks with folds located), every feasible one has a peak at least the optimum's."""
    ev, res, _ = paper_problem
    x = np.array([res.optimum.values[v] for v in SPEC.variables])
    rng = np.random.default_rng(1)
    xs = x * (1 + 0.02 * rng.uniform(-1, 1, size=(400, 2)))
    peaks, ok = batch_peaks(ev, xs)
    assert ok.sum() > 20
    assert peaks[ok].min() >= res.optimum.peak_force * (1 - 1e-7)


def test_constraint_gradients_equal_central_differences():
    """The epigraph constraints' exact gradients (envelope theorem, adjoint) against central
    differences, with a hardpoint variable and two load cases (drag, load factor)."""
    p = GearParams()
    spec = DesignSpec(variables=("a", "b", "psi_d", "B_s"), bounds={"B_s": (1.60, 1.70)})
    cases = (LoadCase(name="1 g"), LoadCase(name="2 g drag", load_factor=2.0, flow_speed=40.0, flow_angle=math.pi))
    ev = DesignEvaluator(p, spec, cases)
    x_of, cons, jac = ev.problem(2e5)
    y = np.array([0.4, 0.3, 0.3, 0.6, 1.2])
    jy = jac(y)
    fd = np.empty_like(jy)
    for j in range(len(y)):
        h = 1e-6
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        fd[:, j] = (cons(yp) - cons(ym)) / (2 * h)
    force_rows = slice(0, 2 * 3 * len(cases))  # candidates and efficiency rows
    np.testing.assert_allclose(jy[force_rows], fd[force_rows], rtol=1e-6, atol=1e-7 * np.abs(jy[force_rows]).max())
    np.testing.assert_allclose(jy[-5:-1], fd[-5:-1], rtol=1e-6, atol=1e-9)  # stroke, fit, c box
    np.testing.assert_allclose(jy[-1], fd[-1], rtol=1e-3, atol=1e-6)  # assembly margin (forward differences)


def test_pareto_front_falls_with_stroke_and_dominates_the_paper_design():
    ref = compute_branch(GearParams()).metrics
    front = pareto(spec=SPEC, stroke_values=[ref.stroke, 0.4])
    assert front.reference.peak_force == pytest.approx(ref.peak_force, rel=1e-7)
    assert np.all(front.success) and np.all(front.stroke <= front.stroke_max * (1 + 1e-9))
    assert np.all(np.diff(front.peak_force) < 0)
    # the paper's design is feasible at its own stroke: the optimum there is at most its peak
    assert front.peak_force[0] <= ref.peak_force * (1 + 1e-9)


@pytest.mark.parametrize("kw, field", [
    ({"variables": ("b", "b")}, "variables"), ({"variables": ("A_Y",)}, "A_Y"),
    ({"bounds": {"b": (0.5, 0.4)}}, "b"), ({"bounds": {"psi_d": (0.0, 0.5)}}, "psi_d"),
    ({"stroke_max": 0.0}, "stroke_max"), ({"efficiency_min": 1.0}, "efficiency_min"),
    ({"variables": ("b",), "bounds": {"a": (0.1, 0.2)}}, "a"),
])  # fmt: skip
def test_bad_spec_names_the_field(kw, field):
    with pytest.raises(ParameterError) as exc:
        DesignSpec(**kw)
    assert exc.value.field == field


def test_unknown_variable_is_rejected():
    with pytest.raises(ParameterError, match="unknown design variable"):
        DesignEvaluator(GearParams(), DesignSpec(variables=("b", "Q_Y"), bounds={"Q_Y": (0, 1)}))
