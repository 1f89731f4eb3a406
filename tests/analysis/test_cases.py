"""Load cases: parsing ([[case]] tables), what each case changes, the envelope."""

import math

import numpy as np
import pytest

from mlg_solver.analysis.cases import run_case, run_cases
from mlg_solver.analysis.retraction import compute_branch
from mlg_solver.gears.gearfile import GearFileError, LoadCase, gear_file_from_text, read_gear_file
from mlg_solver.gears.kinematics import actuator_lever
from mlg_solver.gears.params import GearParams, ParameterError


def test_example_file_cases():
    gear = read_gear_file("gears/cases_example.toml")
    assert gear.params == GearParams()  # the paper's gear; only cases in the file
    names = [c.name for c in gear.cases]
    assert names[0] == "1 g, at rest" and len(set(names)) == len(names) == 5
    assert {c.load_factor for c in gear.cases} == {1.0, 2.0}
    assert {c.direction for c in gear.cases} == {"retraction", "extension"}


@pytest.mark.parametrize("text, key, line", [
    ('[[case]]\nname = "x"\nload_factor = 0\n', "case[1].load_factor", 3),
    ('[[case]]\nload_factor = 2\n', "case[1].name", 1),
    ('[[case]]\nname = "x"\n[[case]]\nname = "x"\n', "case[2].name", 4),
    ('[[case]]\nname = "x"\nspeed = 3\n', "case[1].speed", 3),
    ('[[case]]\nname = "x"\ndirection = "up"\n', "case[1].direction", 3),
    ('[[case]]\nname = "x"\nflow_speed = -1\n', "case[1].flow_speed", 3),
    ('[case]\nname = "x"\n', "case", 1),
])  # fmt: skip
def test_bad_cases_name_the_key_and_line(text, key, line):
    with pytest.raises(GearFileError) as exc:
        gear_file_from_text(text, "bad.toml")
    assert exc.value.field == key and exc.value.line == line and f"bad.toml:{line}: {key}:" in str(exc.value)


def test_load_factor_scales_every_force_exactly():
    """Without drag, moment or unlock force the required moment is linear in g: the n = 2.5 case
    has 2.5 x the forces and work of the 1 g branch, the same efficiency and stroke."""
    p = GearParams()
    one = compute_branch(p).metrics
    r = run_case(p, LoadCase(name="n", load_factor=2.5))
    assert r.completed
    assert r.metrics.peak_force == pytest.approx(2.5 * one.peak_force, rel=1e-9)
    assert r.metrics.work == pytest.approx(2.5 * one.work, rel=1e-12)
    assert r.metrics.efficiency == pytest.approx(one.efficiency, rel=1e-9)
    assert r.metrics.stroke == one.stroke and r.metrics.peak_kind == one.peak_kind


def test_drag_case_adds_the_drag_moment_over_the_lever():
    """At the start angle the case's force minus the still-air force is M_D / (b sin psi), with
    M_D = rho V |V| (d L1^2 C_Dss + 2 pi r^2 L1 C_Dw) / 4 and V = U sin(alpha - Theta1)."""
    p = GearParams()
    case = LoadCase(name="drag", flow_speed=60.0, flow_angle=math.pi)
    r, still = run_case(p, case), compute_branch(p)
    th = still.theta_start
    v = 60.0 * math.sin(math.pi - th)
    md = p.air_density * v * abs(v) * (p.strut_diameter * p.L1**2 * p.cd_strut
                                       + 2 * math.pi * p.wheel_radius**2 * p.L1 * p.cd_wheel) / 4  # fmt: skip
    lever = float(actuator_lever(th, p.actuator.a, p.actuator.b, p.actuator.psi_d))
    assert md > 0  # alpha = 180 deg: the air blows along -Y, against the retraction: more force
    assert r.branch.actuator_force[0] - still.actuator_force[0] == pytest.approx(md / lever, rel=1e-9)


def test_envelope_and_sizing_over_cases():
    p = GearParams()
    cases = (LoadCase(name="1 g"), LoadCase(name="aiding moment", moment=6e4), LoadCase(name="2 g", load_factor=2.0),
             LoadCase(name="2 g ext", load_factor=2.0, direction="extension"))  # fmt: skip
    res = run_cases(p, cases)
    peaks = [r.metrics.peak_force for r in res.results]
    assert res.envelope == int(np.argmax(peaks)) and res.enveloping.case.name == "2 g"  # the first of the tie
    assert peaks[3] == peaks[2]  # the quasi-static force of an extension is the retraction's
    # a moment larger than gravity's peak (44 kN m) drives the gear: the actuator must hold it back
    assert res.results[1].peak_compression > 0
    assert res.sizing.peak_tension == max(r.peak_tension for r in res.results)
    assert res.sizing.peak_compression == res.results[1].peak_compression
    with pytest.raises(ParameterError, match="unique"):
        run_cases(p, (LoadCase(name="x"), LoadCase(name="x")))


def test_case_inherits_the_gear_loads_it_does_not_set():
    p = GearParams(flow_speed=30.0, moment=100.0)
    q = LoadCase(name="x", load_factor=2.0, moment=5.0).apply(p)
    assert (q.flow_speed, q.moment, q.gravity) == (30.0, 5.0, 2 * p.gravity)
