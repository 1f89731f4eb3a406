"""Gear parameters: default hardpoints, state layout, overrides and bad input naming the field."""

import math

import numpy as np
import pytest

from mlg_solver.gears.layout import MODES, VARIABLE_NAMES, state_names
from mlg_solver.gears.params import (
    DEFAULT_A,
    DEFAULT_B,
    DEFAULT_E,
    GearParams,
    ParameterError,
    apply_overrides,
    hardpoint_A_rule,
    hardpoint_from_paper,
    turn_onto_line,
    PAPER_L13,
    PAPER_L15,
    PAPER_OMEGA1,
    PAPER_OMEGA2,
)


def test_default_hardpoints_follow_the_documented_rules():
    B = hardpoint_from_paper(2.90, PAPER_L13, PAPER_OMEGA1)
    np.testing.assert_allclose(B, DEFAULT_B, atol=1e-7)
    E = turn_onto_line(hardpoint_from_paper(2.90, PAPER_L15, PAPER_OMEGA2), DEFAULT_B)
    np.testing.assert_allclose(E, DEFAULT_E, atol=1e-7)
    A = hardpoint_A_rule(DEFAULT_B, DEFAULT_E, 0.777, 1.17, 0.419, 0.628)
    np.testing.assert_allclose(A, DEFAULT_A, atol=1e-7)
    # the default E lies on the line OB (the paper's assumption)
    assert abs(DEFAULT_B[1] * DEFAULT_E[2] - DEFAULT_B[2] * DEFAULT_E[1]) < 1e-8


def test_state_names_and_order():
    assert len(VARIABLE_NAMES) == 41
    for name in ("theta", "force", "start_point", "branch"):
        assert len(state_names(name)) == 39
    assert state_names("theta")[-1] == "F_act" and "theta1" not in state_names("theta")
    assert state_names("force")[3] == "theta1" and "F_act" not in state_names("force")
    assert MODES["start_point"].unknowns()[30] == "F_unlock"


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(L3=-1.0), "L3"),
        (dict(L1=0.0), "L1"),
        (dict(m2=-5.0), "m2"),
        (dict(m1=float("nan")), "m1"),
        (dict(A=(0.6, float("inf"), 0.2)), "A[1]"),
        (dict(B=(0.0, 1.0)), "B"),
        (dict(gravity=0.0), "gravity"),
        (dict(E=DEFAULT_B), "E"),
    ],
)
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ParameterError) as exc:
        GearParams().replace(**kwargs)
    assert exc.value.field == field
    assert field.split("[")[0] in str(exc.value)


@pytest.mark.parametrize("deg", [0.0, -3.0, 90.0, 120.0, float("nan")])
def test_psi_d_range(deg):
    with pytest.raises(ParameterError) as exc:
        GearParams().with_actuator(psi_d=math.radians(deg))
    assert exc.value.field == "psi_d" and "(0, 90) deg" in str(exc.value) or "finite" in str(exc.value)


def test_overrides():
    p = apply_overrides(GearParams(), {"m1": "2000", "psi_d_deg": "30", "A": "0.6,1.3,0.25", "b": 0.5})
    assert p.m1 == 2000 and p.actuator.psi_d == pytest.approx(math.radians(30)) and p.A == (0.6, 1.3, 0.25)
    assert p.actuator.b == 0.5
    with pytest.raises(ParameterError) as exc:
        apply_overrides(GearParams(), {"bogus": 1})
    assert exc.value.field == "bogus"
    with pytest.raises(ParameterError) as exc:
        apply_overrides(GearParams(), {"m3": "abc"})
    assert exc.value.field == "m3"
    q = apply_overrides(GearParams(), {"l13": PAPER_L13, "Omega1_deg": math.degrees(PAPER_OMEGA1)})
    np.testing.assert_allclose(q.B, DEFAULT_B, atol=1e-7)


@pytest.mark.parametrize("where, name", [("gear", "I1"), ("stay", "I3")])
def test_inertias_are_optional_and_checked(where, name):
    """I1 .. I5 default to 0 (the slender rod); a negative or non-finite value names the field."""
    from mlg_solver.gears.params import ParameterError, Sidestay

    make = (lambda v: GearParams(**{name: v})) if where == "gear" else (lambda v: Sidestay(**{name: v}))
    assert getattr(make(0.0), name) == 0.0 and getattr(make(12.5), name) == 12.5
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ParameterError, match=name):
            make(bad)
