"""`mlg crosscheck`: the JSON contract, bad input, and a clear message without Exudyn."""

import json
import math
import sys

import pytest

from mlg_solver.cli.main import main


def test_static_json_contract(capsys):
    pytest.importorskip("exudyn", reason="the cross-check needs Exudyn: pip install 'mlg[crosscheck]'")
    assert main(["crosscheck", "--n", "4", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n"] == 4 and len(d["points"]) == 4
    assert d["worst_force_rel"] < 1e-6 and d["worst_position_m"] < 1e-9 and d["goals"]["met"] is True
    assert set(d["elapsed_s"]) == {"mlg", "exudyn"} and all(v > 0 for v in d["elapsed_s"].values())
    assert d["constraints"]["dof"] == 1 and d["constraints"]["redundant"] == 0
    assert d["force_scale"] == pytest.approx(1550 * 9.81 * 2.9 / (0.29 * math.sin(math.radians(6))))
    assert d["drag_left_out"] is False


def test_bad_n_is_bad_input(capsys):
    pytest.importorskip("exudyn", reason="the cross-check needs Exudyn: pip install 'mlg[crosscheck]'")
    assert main(["crosscheck", "--n", "1"]) == 2
    assert "n: must be an integer >= 2" in capsys.readouterr().err


def test_bad_times_is_bad_input(capsys):
    assert main(["crosscheck", "--dynamic", "--times", "1,x"]) == 2
    assert "times:" in capsys.readouterr().err


def test_without_exudyn_the_command_says_how_to_install(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "exudyn", None)  # import exudyn raises ImportError
    monkeypatch.setitem(sys.modules, "exudyn.utilities", None)
    assert main(["crosscheck", "--n", "3"]) == 1
    err = capsys.readouterr().err
    assert "pip install" in err and "exudyn" in err


def test_the_core_and_the_cli_do_not_import_exudyn():
    """Exudyn is a dependency of the cross-check only: building the whole CLI (every registered
    command, this one included) and importing the analysis loads no exudyn."""
    import subprocess

    code = (
        "import sys\n"
        "from mlg_solver.cli.main import build_parser\n"
        "build_parser()\n"
        "import mlg_solver.analysis.study, mlg_solver.analysis.retraction, mlg_solver.crosscheck.cli\n"
        "assert 'mlg_solver.crosscheck.cli' in sys.modules\n"
        "print('exudyn' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
