"""Exact sensitivities of the peak force, efficiency, stroke and work against central finite
differences of whole continuation branches, and the one-sided derivatives where the peak moves
from an interior fold to the retracted hold."""

import math

import numpy as np
import pytest

from mlg_solver.analysis.metrics import PeakKind
from mlg_solver.analysis.retraction import compute_branch
from mlg_solver.analysis.sensitivity import branch_sensitivity, design_names, force_partials, peak_candidates
from mlg_solver.gears.layout import layout_for
from mlg_solver.gears.params import GearParams, ParameterError, param_vector, params_from_vector
from mlg_solver.gears.statics import statics

NAMES = ("a", "b", "psi_d", "A_X", "A_Y", "B_s", "E_p")


def _shifted(p, name, h):
    vec = param_vector(p)
    vec[layout_for(p.n_stays).param_index[name]] += h
    return params_from_vector(p, vec)


def _step(p, name):
    return 1e-5 * max(abs(param_vector(p)[layout_for(p.n_stays).param_index[name]]), 0.1)


def test_force_partials_equal_complex_step_of_the_closed_form():
    """The adjoint of the generated Jacobian against the complex step through the closed-form
    statics (an independent path) at fixed Theta1, every design name of a two-stay gear."""
    from mlg_solver.gears.gearfile import load_gear

    p = load_gear("gears/dual_sidestay.toml").with_actuator(psi_d=math.radians(20))
    names = design_names(p)
    assert "stay2.A_Y" in names
    theta = np.radians([5.0, 30.0, 70.0])
    dF = force_partials(p, statics(theta, p).z, names)
    layout = layout_for(p.n_stays)
    vec0 = param_vector(p)
    for j, n in enumerate(names):
        vec = vec0.astype(complex)
        vec[layout.param_index[n]] += 1e-30j
        cs = statics(theta, p, vec=vec).z[:, layout.index["F_act"]].imag / 1e-30
        np.testing.assert_allclose(dF[:, j], cs, rtol=1e-8, atol=1e-8 * np.abs(dF).max())


@pytest.mark.parametrize("psi_deg, flow_speed, kind", [
    (6.0, 0.0, PeakKind.FOLD_MAXIMUM), (40.0, 0.0, PeakKind.RETRACTED_HOLD),
    (6.0, 60.0, PeakKind.START),  # drag against the retraction: the start value is the peak
])  # fmt: skip
def test_sensitivities_equal_central_differences_of_whole_branches(psi_deg, flow_speed, kind):
    p = GearParams(flow_speed=flow_speed, flow_angle=math.pi).with_actuator(psi_d=math.radians(psi_deg))
    s = branch_sensitivity(compute_branch(p), NAMES)
    assert s.peak_kind == kind and s.differentiable
    for j, n in enumerate(NAMES):
        h = _step(p, n)
        up, dn = compute_branch(_shifted(p, n, h)).metrics, compute_branch(_shifted(p, n, -h)).metrics
        for got, key in ((s.peak[j], "peak_force"), (s.efficiency_right[j], "efficiency"), (s.stroke[j], "stroke"),
                         (s.work[j], "work")):  # fmt: skip
            fd = (getattr(up, key) - getattr(dn, key)) / (2 * h)
            assert got == pytest.approx(fd, rel=1e-6, abs=1e-11 * abs(getattr(up, key)) / h), (n, key)
    assert np.all(s.work[:3] == 0.0) and np.all(s.stroke[3:] == 0.0)  # the work ignores the actuator


def _candidate(branch, kind):
    """The largest candidate of this kind (kind, theta, force, z)."""
    return max((c for c in peak_candidates(branch) if c[0] == kind), key=lambda c: c[2])


def test_one_sided_derivatives_where_the_peak_moves_from_the_fold_to_the_hold():
    """psi_d = 6 deg: as b grows the interior maximum falls below the retracted hold (near b = 0.76
    m). b* is found by Newton on F_fold - F_hold with the exact derivatives; there the peak has
    one-sided derivatives, each the derivative of the candidate that is the peak on that side,
    checked against central differences of each candidate's whole branches."""
    p = GearParams()
    b = 0.76
    for _ in range(20):
        br = compute_branch(p.with_actuator(b=b))
        s = branch_sensitivity(br, ("b",))
        fold = max((c for c in s.candidates if c.kind == PeakKind.FOLD_MAXIMUM), key=lambda c: c.force)
        hold = next(c for c in s.candidates if c.kind == PeakKind.RETRACTED_HOLD)
        step = (fold.force - hold.force) / (fold.gradient[0] - hold.gradient[0])
        b -= step
        if abs(step) < 1e-13:
            break
    assert 0.74 < b < 0.78 and abs(fold.force - hold.force) < 1e-8 * hold.force
    at = branch_sensitivity(compute_branch(p.with_actuator(b=b)), ("b",), tie_tol=1e-8)
    assert not at.differentiable and set(at.active) == {PeakKind.FOLD_MAXIMUM, PeakKind.RETRACTED_HOLD}
    assert np.isnan(at.peak[0]) and at.peak_right[0] > at.peak_left[0]
    h = 1e-5 * b
    lo, hi = compute_branch(p.with_actuator(b=b - h)), compute_branch(p.with_actuator(b=b + h))
    assert lo.metrics.peak_kind == PeakKind.FOLD_MAXIMUM and hi.metrics.peak_kind == PeakKind.RETRACTED_HOLD
    d_fold = (_candidate(hi, PeakKind.FOLD_MAXIMUM)[2] - _candidate(lo, PeakKind.FOLD_MAXIMUM)[2]) / (2 * h)
    d_hold = (_candidate(hi, PeakKind.RETRACTED_HOLD)[2] - _candidate(lo, PeakKind.RETRACTED_HOLD)[2]) / (2 * h)
    # the hold is the peak for b > b* (it falls more slowly): right derivative; the fold's is the left
    assert at.peak_right[0] == pytest.approx(d_hold, rel=1e-6)
    assert at.peak_left[0] == pytest.approx(d_fold, rel=1e-6)
    # and the one-sided differences of the peak itself
    assert (hi.metrics.peak_force - at.peak_force) / h == pytest.approx(at.peak_right[0], rel=1e-4)
    assert (at.peak_force - lo.metrics.peak_force) / h == pytest.approx(at.peak_left[0], rel=1e-4)
    # the efficiency's one-sided derivatives follow: eta falls as the peak rises
    assert at.efficiency_right[0] < at.efficiency_left[0]
    d = at.as_dict()
    assert d["d_peak_force"]["b"] is None and d["peak_right"]["b"] == at.peak_right[0]


def test_unknown_parameter_is_rejected_by_name():
    br = compute_branch(GearParams())
    with pytest.raises(ParameterError, match="unknown parameter 'Q_Z'"):
        branch_sensitivity(br, ("b", "Q_Z"))
