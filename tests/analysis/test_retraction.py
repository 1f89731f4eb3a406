"""Continuation on the gear: retraction branches, folds, families, fold curves."""

import math

import numpy as np
import pytest

from mlg_solver.numerics.continuation import BranchPoint, FoldPoint, StopInfo, locate_fold
from mlg_solver.analysis.equilibrium import solve
from mlg_solver.gears.kinematics import P
from mlg_solver.gears.layout import IDX
from mlg_solver.analysis.metrics import scan
from mlg_solver.gears.model import residual, row_scale
from mlg_solver.gears.params import GearParams, ParameterError, param_vector
from mlg_solver.analysis.problem import GearProblem
from mlg_solver.analysis.retraction import BranchRun, branch_stream, compute_branch, family, fold_curve_run, parameter_stream

from gears.virtual_work import virtual_work_fold, virtual_work_holding_unlock_force


@pytest.fixture(scope="module")
def default_branch():
    return compute_branch(GearParams())


@pytest.fixture(scope="module")
def dense_scan():
    return scan(GearParams(), n=4001)


def test_branch_reaches_retracted_state_through_both_folds(default_branch):
    br = default_branch
    assert br.stop_reason == "state_bound"
    assert br.theta1[0] == pytest.approx(math.radians(89.5)) and br.theta1[-1] == 0.0
    kinds = [f.kind for f in br.folds]
    assert kinds == ["minimum", "maximum"] and all(f.located for f in br.folds)
    # continuity: no jumps between consecutive points (in Theta1, F_act, and every state)
    assert np.max(np.abs(np.diff(np.degrees(br.theta1)))) < 5.0
    assert np.max(np.abs(np.diff(br.actuator_force))) < 0.05 * np.max(br.actuator_force)
    assert np.max(np.abs(np.diff(br.z[:, IDX["theta5"]]))) < 0.3  # unwrapped through +-180 deg
    # every point solves the 39 equations
    r = np.abs(residual(br.z, param_vector(br.params)) * row_scale(br.params)).max(axis=1)
    assert r.max() < 1e-9


def test_folds_agree_with_independent_dense_scan(default_branch, dense_scan):
    *_, extrema, _ = dense_scan
    scan_ex = {k: (t, f) for k, t, f in extrema}
    for fold in default_branch.folds:
        t, f = scan_ex[fold.kind]
        assert fold.actuator_force == pytest.approx(f, rel=1e-10)
        assert fold.theta1 == pytest.approx(t, abs=1e-6)  # golden section resolves Theta1 to ~sqrt(eps)
    # and the maximum with the fold of the virtual-work force (brentq on its slope): no model equations
    fmax = next(f for f in default_branch.folds if f.kind == "maximum")
    t_vw, f_vw = virtual_work_fold(GearParams(), math.radians(30), math.radians(60))
    assert fmax.theta1 == pytest.approx(t_vw, abs=1e-6)
    assert fmax.actuator_force == pytest.approx(f_vw, rel=1e-9)


def test_branch_point_forces_equal_single_solves(default_branch):
    br = default_branch
    for k in (1, len(br.theta1) // 3, 2 * len(br.theta1) // 3):
        eq = solve(GearParams(), float(br.theta1[k]))
        assert eq.actuator_force == pytest.approx(br.actuator_force[k], rel=1e-9)


def test_metrics_of_the_branch(default_branch, dense_scan):
    m = default_branch.metrics
    ms = dense_scan[-1]
    assert m.peak_kind == "fold_maximum"
    assert m.peak_force == pytest.approx(ms.peak_force, rel=1e-10)
    assert m.efficiency == pytest.approx(ms.efficiency, rel=1e-9)
    assert m.stroke == pytest.approx(ms.stroke, rel=1e-12)
    # the work equals the potential-energy change here (conservative: F_unlock = 0, no drag, M = 0)
    from mlg_solver.gears.kinematics import kinematics

    p = GearParams()
    P_ = P.of(p)
    g = p.gravity

    def V(t):
        k = kinematics(np.array(t), P_)
        return -g * (p.m1 * k.cg[1][2] + p.m_wheel * k.cg["wheel"][2] + p.m2 * k.cg[2][2] + p.m3 * k.cg[3][2]
                     + p.m4 * k.cg[4][2] + p.m5 * k.cg[5][2])  # fmt: skip

    assert m.work == pytest.approx(float(V(0.0) - V(math.radians(89.5))), rel=1e-9)


def test_unlock_held_at_start_point_starts_at_zero_force():
    br = compute_branch(GearParams(), unlock="start")
    assert abs(br.actuator_force[0]) < 1e-6
    # the unlock force that makes the virtual-work F_act vanish at the start (89.5 deg)
    assert br.unlock_force == pytest.approx(virtual_work_holding_unlock_force(GearParams(), math.radians(89.5)),
                                            rel=1e-9)  # fmt: skip
    assert [f.kind for f in br.folds] == ["maximum"]


def test_stop_reasons_are_reported():
    br = compute_branch(GearParams(), max_steps=5)
    assert br.stop_reason == "max_steps" and len(br.theta1) == 6
    calls = []
    br = compute_branch(GearParams(), should_stop=lambda: len(calls) > 3, on_point=calls.append)
    assert br.stop_reason == "cancelled"
    with pytest.raises(ParameterError, match="from/to"):
        compute_branch(GearParams(), theta_start=math.radians(95))
    with pytest.raises(ParameterError, match="from/to"):
        compute_branch(GearParams(), theta_start=0.2, theta_end=0.5)


def test_stream_yields_points_folds_and_stop_in_order():
    items = list(branch_stream(GearParams()))
    assert isinstance(items[0], BranchRun) and isinstance(items[-1], StopInfo)
    kinds = [type(x).__name__ for x in items[1:]]
    assert kinds.count("FoldPoint") == 2 and kinds[0] == "BranchPoint"
    # each fold follows the point that closes its bracket
    pts = [x for x in items[1:] if isinstance(x, BranchPoint)]
    for i, x in enumerate(items):
        if isinstance(x, FoldPoint):
            assert isinstance(items[i - 1], BranchPoint) and items[i - 1].index == x.index_interval[1]
    assert all("actuator_length" in p.monitors for p in pts)


def test_family_rescale_equals_continuation_per_member():
    values = np.radians([4.0, 40.0])  # with and without an interior maximum
    fast = family(GearParams(), "psi_d", values)
    slow = family(GearParams(), "psi_d", values, method="continue")
    for a, b in zip(fast.members, slow.members):
        assert a.metrics.peak_force == pytest.approx(b.metrics.peak_force, rel=1e-9)
        assert a.metrics.efficiency == pytest.approx(b.metrics.efficiency, rel=1e-9)
        assert [f.kind for f in a.folds] == [f.kind for f in b.folds]
        for fa, fb in zip(a.folds, b.folds):
            assert fa.actuator_force == pytest.approx(fb.actuator_force, rel=1e-10)
            assert fa.theta1 == pytest.approx(fb.theta1, abs=1e-8)


def test_family_fold_equals_extended_system_fold():
    fam = family(GearParams(), "b", [0.4])
    fold = next(f for f in fam.members[0].folds if f.kind == "maximum")
    pm = GearParams().with_actuator(b=0.4)
    pr = GearProblem(pm)
    loc = locate_fold(pr, pr.state_of(fold.z), fold.actuator_force, u_scale=pr.u_scale(),
                      lam_scale=pr.lam_scale(), residual_scale=1.0 / pr.w)  # fmt: skip
    assert loc.converged and loc.kind == "maximum"
    assert loc.lam == pytest.approx(fold.actuator_force, rel=1e-10)
    assert loc.u[pr.index("theta1")] == pytest.approx(fold.theta1, abs=1e-8)


@pytest.fixture(scope="module")
def max_locus_down():
    return fold_curve_run(GearParams(), "psi_d", math.radians(6), math.radians(1), "maximum")


def test_cusp_between_one_and_two_degrees(max_locus_down):
    fc = max_locus_down
    assert len(fc.cusps) == 1
    c = fc.cusps[0]
    assert 1.0 < c["psi_d_deg"] < 2.0 and c["located"]
    assert (c["kind_before"], c["kind_after"]) == ("maximum", "minimum")
    # after the cusp the locus is the minimum locus, which at psi_d = 6 deg is the branch's minimum
    assert fc.end["reason"] == "param_bound" and fc.end["psi_d_deg"] == pytest.approx(6.0)
    t_min, _ = virtual_work_fold(GearParams(), math.radians(80), math.radians(89.4))  # brentq on dF/dTheta1
    assert fc.end["theta1_deg"] == pytest.approx(math.degrees(t_min), abs=1e-6)


def test_point_on_fold_curve_is_fold_of_branch(max_locus_down):
    fc = max_locus_down
    k = len(fc.theta1) // 4  # on the maximum part, before the cusp
    assert fc.kind[k] == "maximum"
    psi = float(fc.psi_d[k])
    br = compute_branch(GearParams().with_actuator(psi_d=psi))
    fmax = [f for f in br.folds if f.kind == "maximum"]
    assert any(abs(f.actuator_force - fc.actuator_force[k]) < 1e-7 * f.actuator_force
               and abs(f.theta1 - fc.theta1[k]) < 1e-6 for f in fmax)  # fmt: skip


def test_maximum_locus_leaves_at_retracted_end_before_min_length_angle():
    fc = fold_curve_run(GearParams(), "psi_d", math.radians(6), math.radians(60), "maximum")
    assert fc.end["reason"] == "left_retraction_range"
    assert fc.end["theta1_deg"] == pytest.approx(0.0, abs=1e-9)
    act = GearParams().actuator
    # docs/model.md: a little before the minimum-length angle
    assert 20.0 < fc.end["psi_d_deg"] < math.degrees(math.atan(act.b / (act.a + act.b)))


def test_continuation_in_another_parameter():
    items = list(parameter_stream(GearParams(), "m2", math.radians(50), lam_min=100.0, lam_max=400.0, max_steps=200))
    pr = items[0].problem
    pts = [x for x in items if isinstance(x, BranchPoint)]
    assert isinstance(items[-1], StopInfo) and items[-1].reason.value == "param_bound"
    assert pts[-1].lam == pytest.approx(400.0)
    for pt in pts[:: max(1, len(pts) // 4)]:
        eq = solve(GearParams().replace(m2=float(pt.lam)), math.radians(50))
        assert pr.z(pt.u, pt.lam)[IDX["F_act"]] == pytest.approx(eq.actuator_force, rel=1e-9)
