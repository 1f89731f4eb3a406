"""The `mlg cases` / `mlg design` command-line contract (in process, through the entry points)."""

import json
import math

import pytest

from mlg_solver.analysis.retraction import compute_branch
from mlg_solver.cli.main import main
from mlg_solver.gears.gearfile import read_gear_file
from mlg_solver.gears.params import GearParams

OPTIMUM_KEYS = {"a", "b", "psi_d_deg", "peak_force", "peak_kind", "peak_theta1_deg", "stroke", "efficiency", "work"}


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cases_json(capsys):
    code, out, err = _run(capsys, "cases", "gears/cases_example.toml", "--json")
    assert code == 0, err
    d = json.loads(out)
    names = [c.name for c in read_gear_file("gears/cases_example.toml").cases]
    assert [c["name"] for c in d["cases"]] == names
    for c in d["cases"]:
        assert {"peak_force", "peak_kind", "peak_theta1_deg", "efficiency", "stroke", "work"} <= set(c)
    # the enveloping case has the largest peak; the 1 g still-air case is the plain branch
    peaks = {c["name"]: c["peak_force"] for c in d["cases"]}
    assert d["enveloping_case"] == max(peaks, key=peaks.get)
    assert peaks["1 g, at rest"] == pytest.approx(compute_branch(GearParams()).metrics.peak_force, rel=1e-12)
    sz = d["sizing"]
    assert sz["pressure"] == 20.7e6 and sz["peak_tension"] == max(peaks.values())
    assert sz["pressure"] * math.pi / 4 * sz["bore_for_tension"] ** 2 * (1 - sz["rod_ratio"] ** 2) == pytest.approx(
        sz["peak_tension"], rel=1e-12)


def test_cases_sensitivities(capsys, tmp_path):
    """At rest the forces are linear in g: the 2 g case's derivatives are twice the 1 g case's."""
    code, out, err = _run(capsys, "cases", "gears/cases_example.toml", "--sensitivities", "--json")
    assert code == 0, err
    by = {c["name"]: c["sensitivity"] for c in json.loads(out)["cases"]}
    one, two = by["1 g, at rest"], by["2 g, at rest"]
    assert set(one["d_peak_force"]) == {"a", "b", "psi_d", "A_X", "A_Y", "A_Z", "B_x", "B_s", "B_p", "E_x", "E_s", "E_p"}
    for name, v in one["d_peak_force"].items():
        assert two["d_peak_force"][name] == pytest.approx(2 * v, rel=1e-9, abs=1e-9 * abs(v))
    assert by["1 g, V_LO"]["peak_kind"] == "start"
    one_case = tmp_path / "one.toml"
    one_case.write_text('[[case]]\nname = "n 3"\nload_factor = 3\n')
    code, out, _ = _run(capsys, "cases", str(one_case), "--sensitivities")
    assert code == 0 and "d(peak force)/d(design)" in out and "E_p" in out


def test_cases_text_and_bad_file(capsys, tmp_path):
    code, out, _ = _run(capsys, "cases", "gears/cases_example.toml", "--rod-ratio", "0.6")
    assert code == 0 and "enveloping case:" in out and "rod/bore 0.6" in out
    bad = tmp_path / "bad.toml"
    bad.write_text('[[case]]\nname = "x"\nload_factor = -2\n')
    code, _, err = _run(capsys, "cases", str(bad))
    assert code == 2 and "bad.toml:3: case[1].load_factor: must be > 0" in err
    code, _, err = _run(capsys, "cases", "gears/cases_example.toml", "--rod-ratio", "1.5")
    assert code == 2 and "rod_ratio" in err


def test_design_json_contract(capsys):
    code, out, err = _run(capsys, "design", "--vary", "b,psi_d", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert set(d["optimum"]) == OPTIMUM_KEYS and set(d["baseline"]) == OPTIMUM_KEYS
    assert {"constraints", "iterations", "elapsed_s", "defaults", "sizing"} <= set(d)
    assert d["baseline"]["psi_d_deg"] == pytest.approx(6.0) and d["baseline"]["b"] == 0.29
    assert d["optimum"]["peak_force"] < d["baseline"]["peak_force"]
    assert d["defaults"]["stroke_max"] == 0.4 and d["defaults"]["bounds"]["psi_d_deg"] == pytest.approx([1.0, 60.0])
    by = {c["name"]: c for c in d["constraints"]}
    assert by["stroke"]["active"] and by["stroke"]["value"] <= 0.4 * (1 + 1e-9)
    assert not by["efficiency"]["active"] and by["efficiency"]["value"] >= 0.7
    assert "grid_best" not in d
    # the optimum's design, continued on the full model, has the reported peak
    opt = d["optimum"]
    br = compute_branch(GearParams().with_actuator(b=opt["b"], psi_d=math.radians(opt["psi_d_deg"])))
    assert br.metrics.peak_force == pytest.approx(opt["peak_force"], rel=1e-7)


def test_design_pareto_plot(capsys, tmp_path):
    png = tmp_path / "front.png"
    code, out, err = _run(capsys, "design", "--vary", "b,psi_d", "--pareto", "--pareto-n", "2", "--plot", str(png))
    assert code == 0, err
    assert png.stat().st_size > 10_000 and (tmp_path / "front.csv").exists()
    assert "Pareto front" in out and "peak force [kN]" in out


@pytest.mark.parametrize("argv, field", [
    (("--vary", "b,psi_d,A_Y"), "A_Y"), (("--bound", "b=0.5"), "b"), (("--stroke-max", "-1"), "stroke_max"),
    (("--plot", "x.png"), "plot"), (("--grid",), "grid"), (("--vary", "b,Q"), "Q"),
])  # fmt: skip
def test_design_bad_input_names_the_field(capsys, argv, field):
    code, out, err = _run(capsys, "design", *argv, "--json")
    assert code == 2
    assert json.loads(out)["field"] == field, err
