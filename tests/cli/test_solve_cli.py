"""The `mlg solve` / `mlg params` command-line contract."""

import json
import math
import os
import subprocess
import sys

import pytest

from mlg_solver.analysis.equilibrium import solve
from mlg_solver.gears.layout import state_names
from mlg_solver.gears.params import GearParams

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def mlg(*args, check_rc=None):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run(
        [sys.executable, "-m", "mlg_solver.cli.main", *args], capture_output=True, text=True, env=env, timeout=120
    )
    if check_rc is not None:
        assert out.returncode == check_rc, (out.returncode, out.stdout, out.stderr)
    return out


def test_solve_json_contract_and_values():
    out = mlg("solve", "--theta1", "40", "--json", check_rc=0)
    d = json.loads(out.stdout)
    for key in ("converged", "mode", "theta1_deg", "actuator_force", "actuator_length", "unlock_force",
                "residual_norm", "iterations", "joints", "states", "message"):  # fmt: skip
        assert key in d
    assert d["converged"] is True and d["mode"] == "theta"
    ref = solve(GearParams(), math.radians(40))
    assert d["actuator_force"] == pytest.approx(ref.actuator_force, rel=1e-12)
    assert list(d["states"]) == list(state_names("theta"))
    assert set(d["joints"]) == set("OABCDE") and all(len(v) == 3 for v in d["joints"].values())
    assert d["residual_norm"] < 1e-12


def test_solve_options_are_applied():
    args = ["--theta1", "30", "--a", "0.3", "--b", "0.5", "--psi-d", "20", "--unlock-force", "1000",
            "--moment", "500", "--set", "m2=150", "--set", "A=0.61878433,1.35897094,0.25376302", "--json"]  # fmt: skip
    d = json.loads(mlg("solve", *args, check_rc=0).stdout)
    p = GearParams(moment=500).replace(m2=150, unlock_force=1000).with_actuator(a=0.3, b=0.5, psi_d=math.radians(20))
    assert d["actuator_force"] == pytest.approx(solve(p, math.radians(30)).actuator_force, rel=1e-12)
    assert d["unlock_force"] == 1000


def test_force_mode_and_start_point_cli():
    f = solve(GearParams(), math.radians(55)).actuator_force
    d = json.loads(mlg("solve", "--theta1", "50", "--force", repr(f), "--json", check_rc=0).stdout)
    assert d["mode"] == "force" and d["theta1_deg"] == pytest.approx(55, abs=1e-8)
    assert d["other_theta1_deg"] == []  # listed only when asked
    d = json.loads(mlg("solve", "--theta1", "50", "--force", repr(f), "--other-roots", "--json", check_rc=0).stdout)
    eq = solve(GearParams(), math.radians(50), mode="force", actuator_force=f, other_roots=True)
    assert d["theta1_deg"] == pytest.approx(55, abs=1e-8) and len(eq.other_theta1) >= 1
    assert d["other_theta1_deg"] == pytest.approx([math.degrees(t) for t in eq.other_theta1], abs=1e-12)
    d = json.loads(mlg("solve", "--theta1", "89.5", "--start-point", "--json", check_rc=0).stdout)
    assert d["mode"] == "start_point" and d["actuator_force"] == 0 and d["unlock_force"] > 0


def test_exit_status_1_on_singular_point():
    out = mlg("solve", "--theta1", "90", "--json", check_rc=1)
    d = json.loads(out.stdout)
    assert d["converged"] is False and d["actuator_force"] is None and "dead point" in d["message"]
    assert "dead point" in out.stderr


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--theta1", "40", "--psi-d", "95"], "psi_d"),
        (["--theta1", "40", "--set", "m3=-1"], "m3"),
        (["--theta1", "40", "--set", "L1=nan"], "L1"),
        (["--theta1", "89", "--set", "L2=0.7"], "sidestay"),
        (["--theta1", "40", "--set", "nonsense=1"], "nonsense"),
        (["--theta1", "abc"], "theta1"),
        (["--theta1", "40", "--force", "1", "--start-point"], "not allowed"),
        ([], "theta1"),
    ],
)
def test_exit_status_2_on_bad_input(args, needle):
    out = mlg("solve", *args, check_rc=2)
    assert needle in out.stderr


def test_params_lists_names_units_and_modes():
    d = json.loads(mlg("params", "--json", check_rc=0).stdout)
    names = {r["name"]: r for r in d["parameters"]}
    for n in ("m1", "m2", "m3", "m4", "m5", "m_wheel", "L1", "L2", "L3", "L4", "L5", "A", "B", "E", "psi_d_deg"):
        assert n in names and names[n]["unit"]
    assert names["m1"]["default"] == "2300" and names["psi_d_deg"]["unit"] == "deg"
    assert d["modes"]["theta"]["states"] == list(state_names("theta"))
    text = mlg("params", check_rc=0).stdout
    assert "Mode start_point" in text and "F_unlock [N]" in text


def test_solve_does_not_import_ros_or_rerun():
    code = (
        "import sys, mlg_solver.cli.main as c; rc = c.main(['solve', '--theta1', '30', '--json']); "
        "bad = [m for m in ('rclpy', 'rerun', 'matplotlib', 'scipy') if m in sys.modules]; "
        "print('BAD', bad, file=sys.stderr); sys.exit(3 if bad else rc)"
    )
    env = dict(os.environ, PYTHONPATH=ROOT)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 0, out.stderr
