"""The case study's shared evaluations: folds by safeguarded Newton, members in one batch, one work
integral per family, and the family CSV written by one format per member."""

import csv
import io
import math

import numpy as np
import pytest

from mlg_solver.analysis.metrics import DEFAULT_START, metrics_from_curve, work
from mlg_solver.analysis.retraction import (
    _bisect_folds,
    _fold_brackets,
    _fold_measure,
    _members,
    rescaled_members,
    _refine_folds,
    rescale_samples,
)
from mlg_solver.analysis.study import _family_rows
from mlg_solver.gears.kinematics import actuator_lever
from mlg_solver.gears.params import GearParams


@pytest.fixture(scope="module")
def setup():
    p = GearParams()
    base = p.with_actuator(a=0.10 * p.L1, psi_d=math.radians(6.0))
    smp = rescale_samples(base, DEFAULT_START, 0.0, "start")
    return base.replace(unlock_force=smp.base.unlock_force), smp


def _brackets(p_run, smp, designs):
    lo, hi, a, b, psi = [], [], [], [], []
    for act in designs:
        F = smp.required_moment / actuator_lever(smp.theta, act.a, act.b, act.psi_d)
        for i, _ in _fold_brackets(F):
            lo.append(smp.theta[i + 2]), hi.append(smp.theta[i])
            a.append(act.a), b.append(act.b), psi.append(act.psi_d)
    return [np.array(x) for x in (lo, hi, a, b, psi)]


def test_newton_folds_equal_bisection(setup):
    p_run, smp = setup
    designs = [p_run.with_actuator(b=f * p_run.L1, psi_d=math.radians(d)).actuator
               for f in (0.1, 0.25, 0.35) for d in (1, 6, 20, 45, 60)]  # fmt: skip
    lo, hi, a, b, psi = _brackets(p_run, smp, designs)
    assert lo.size >= 5
    fu = smp.base.unlock_force
    newton = _refine_folds(p_run, fu, lo, hi, a, b, psi)
    bisect = _bisect_folds(p_run, fu, lo, hi, a, b, psi)
    assert np.all((newton >= lo) & (newton <= hi))
    np.testing.assert_allclose(newton, bisect, rtol=1e-10, atol=0)


def test_bracket_without_sign_change_keeps_bisection(setup):
    p_run, smp = setup
    fu = smp.base.unlock_force
    act = p_run.actuator
    lo, hi, *_ = _brackets(p_run, smp, [act])
    # a real bracket plus one (well away from any fold) where g keeps its sign
    lo2, hi2 = np.r_[lo[0], 0.30], np.r_[hi[0], 0.31]
    args = (np.full(2, act.a), np.full(2, act.b), np.full(2, act.psi_d))
    g_lo, g_hi = (_fold_measure(p_run, fu, x, *args) for x in (lo2, hi2))
    assert g_lo[0] * g_hi[0] < 0 < g_lo[1] * g_hi[1]
    got = _refine_folds(p_run, fu, lo2, hi2, *args)
    want = _bisect_folds(p_run, fu, lo2, hi2, *args)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=0)
    assert _refine_folds(p_run, fu, np.array([]), np.array([]), [], [], []).size == 0


def test_batched_members_equal_per_family_members(setup):
    p_run, smp = setup
    psi = np.radians([1.0, 6.0, 30.0, 60.0])
    fams = [p_run.with_actuator(b=f * p_run.L1) for f in (0.1, 0.3)]
    per = [m for pb in fams for m in _members(pb, "psi_d", psi, smp)]
    batch = rescaled_members([pb.with_actuator(psi_d=float(v)) for pb in fams for v in psi], list(psi) * 2, smp)
    assert len(per) == len(batch) == 8
    for m1, m2 in zip(per, batch):
        assert m1.value == m2.value
        np.testing.assert_array_equal(m1.actuator_force, m2.actuator_force)
        assert m1.metrics == m2.metrics
        assert [(f.kind, f.theta1, f.actuator_force) for f in m1.folds] == [
            (f.kind, f.theta1, f.actuator_force) for f in m2.folds
        ]


def test_shared_work_equals_each_designs_own(setup):
    """The work is the integral of M_req, which does not depend on the actuator geometry."""
    p_run, smp = setup
    fu = smp.base.unlock_force
    t0, t1 = smp.base.theta_start, float(smp.theta[-1])
    w = work(p_run, t0, t1, fu)
    for f, d in ((0.15, 3.0), (0.35, 55.0)):
        pm = p_run.with_actuator(b=f * p_run.L1, psi_d=math.radians(d))
        assert work(pm, t0, t1, fu) == w
        act = pm.actuator
        F = smp.required_moment / actuator_lever(smp.theta, act.a, act.b, act.psi_d)
        own = metrics_from_curve(pm, smp.theta, F, t0, t1, fu)
        assert metrics_from_curve(pm, smp.theta, F, t0, t1, fu, work_value=w) == own


def test_family_rows_equal_csv_writer(setup):
    p_run, smp = setup
    (m,) = _members(p_run, "psi_d", [math.radians(17.0)], smp)
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    for t, f, ln in zip(m.theta1, m.actuator_force, m.actuator_length):
        w.writerow([f"{math.degrees(m.value):.6g}", f"{math.degrees(t):.8g}", f"{f:.8g}", f"{ln:.8g}"])
    templates = {}
    assert _family_rows(m, templates) == buf.getvalue()
    assert _family_rows(m, templates) == buf.getvalue()  # the cached Theta1 column
