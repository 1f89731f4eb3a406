"""mlg explore: design sets, branch sharing, load cases, failed designs, resume, Dask vs serial."""

import math
import os
import urllib.error
import urllib.request

import numpy as np
import pytest

from mlg_solver.analysis.explore import (
    COLUMN_UNITS, DesignSpace, DesignStatus, RunOptions, branch_groups, columns,
    dask_results, design_params, local_cluster, explore, parse_case, parse_vary, read_table, run_group, write_table,
)  # fmt: skip
from mlg_solver.analysis.cases import DEFAULT_CASE, run_case
from mlg_solver.analysis.metrics import DEFAULT_START
from mlg_solver.analysis.retraction import compute_branch
from mlg_solver.cli.main import main
from mlg_solver.gears.gearfile import LoadCase, load_gear, read_gear_file
from mlg_solver.gears.params import DEFAULT_A, GearParams, ParameterError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BASE = GearParams()
# 2 hardpoint values x 2 actuator angles: 2 branches, 4 designs
SPACE = DesignSpace((parse_vary("A_X=0.60:0.62:2"), parse_vary("psi_d_deg=6:20:2")), "grid")


def same(r1, r2):
    """Records equal, NaN equal to NaN."""
    assert r1.keys() == r2.keys()
    for k in r1:
        a, b = r1[k], r2[k]
        if isinstance(a, float) and math.isnan(a):
            assert isinstance(b, float) and math.isnan(b), k
        else:
            assert a == b, (k, a, b)


@pytest.fixture(scope="module")
def serial_table(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("explore") / "serial.parquet")
    cases = [DEFAULT_CASE, parse_case("n2:load_factor=2")]
    summary = explore(BASE, SPACE, cases, out)
    return summary, read_table(out)


def test_grid_and_groups_share_branches_of_actuator_only_variants():
    space = DesignSpace((parse_vary("B_s=1.62:1.66:3"), parse_vary("b=0.25:0.35:4"), parse_vary("a=0.28:0.3:2")))
    designs = space.designs()
    assert len(designs) == 24 and [d.id for d in designs] == list(range(24))
    groups = branch_groups(space.names, designs, [DEFAULT_CASE, LoadCase("n2", load_factor=2.0)])
    assert len(groups) == 2 * 3 and all(len(g.designs) == 8 for g in groups)
    assert {g.branch for g in groups} == {(("B_s", v),) for v in np.linspace(1.62, 1.66, 3).tolist()}
    # a row does not depend on which other designs share its branch
    g = groups[0]
    alone = run_group(BASE, space.names, type(g)(g.case, g.branch, g.designs[-1:]))
    assert alone[0] == run_group(BASE, space.names, g)[-1]


def test_latin_hypercube_strata_and_seed():
    space = DesignSpace((parse_vary("b=0.2:0.4"), parse_vary("A_Y=1.3:1.4")), "lhs", n=50, seed=7)
    x = np.array([d.values for d in space.designs()])
    for j, (lo, hi) in enumerate(((0.2, 0.4), (1.3, 1.4))):
        strata = np.floor((x[:, j] - lo) / (hi - lo) * 50).astype(int)
        assert sorted(strata) == list(range(50))  # one design in each of the 50 strata of every axis
    assert space.designs() == DesignSpace(space.ranges, "lhs", n=50, seed=7).designs()
    assert space.designs() != DesignSpace(space.ranges, "lhs", n=50, seed=8).designs()


def test_hardpoint_coordinates_and_stay_prefix():
    p = design_params(BASE, {"A_X": 0.6, "A_Z": 0.3, "b": 0.31})
    assert p.A == (0.6, DEFAULT_A[1], 0.3) and p.actuator.b == 0.31
    dual = load_gear(os.path.join(ROOT, "gears", "dual_sidestay.toml"))
    q = design_params(dual, {"stay2.B_s": 1.5, "stay1.E_p": -0.04})
    assert q.stays[1].B == (dual.stays[1].B[0], 1.5, dual.stays[1].B[2]) and q.stays[0].E[2] == -0.04
    assert q.stays[0].B == dual.stays[0].B


def test_rows_equal_each_designs_own_continuation_branch(serial_table):
    """The shared-branch rescaling gives the metrics of a branch continued for that very design."""
    summary, rows = serial_table
    assert summary.n_branches == 2 * 2 and summary.n_computed == 8
    for r in (r for r in rows if r["case"] == DEFAULT_CASE.name):
        assert r["status"] == "ok" and r["reason"] == ""
        br = compute_branch(design_params(BASE, {"A_X": r["A_X"], "psi_d_deg": r["psi_d_deg"]}))
        m = br.metrics
        assert r["peak_force"] == pytest.approx(m.peak_force, rel=1e-9)
        assert r["peak_kind"] == m.peak_kind
        assert r["stroke"] == pytest.approx(m.stroke, rel=1e-12)
        assert r["work"] == pytest.approx(m.work, rel=1e-9)
        assert r["efficiency"] == pytest.approx(m.efficiency, rel=1e-9)
        fmax = next(f for f in br.folds if f.kind == "maximum")
        fmin = next(f for f in br.folds if f.kind == "minimum")
        assert r["fold_max_force"] == pytest.approx(fmax.actuator_force, rel=1e-9)
        assert r["fold_max_theta1_deg"] == pytest.approx(math.degrees(fmax.theta1), abs=1e-6)
        assert r["fold_min_force"] == pytest.approx(fmin.actuator_force, rel=1e-9)
        assert r["fold_min_theta1_deg"] == pytest.approx(math.degrees(fmin.theta1), abs=1e-6)
        assert r["n_folds"] == 2 and r["theta1_end_deg"] == 0.0


def test_load_factor_scales_every_force_and_the_work(serial_table):
    """With no drag, moment or unlock force every load is a weight: n g scales forces and work by n."""
    _, rows = serial_table
    by = {(r["design"], r["case"]): r for r in rows}
    for d in range(4):
        r1, r2 = by[(d, DEFAULT_CASE.name)], by[(d, "n2")]
        for k in ("peak_force", "work", "fold_max_force", "fold_min_force"):
            assert r2[k] == pytest.approx(2 * r1[k], rel=1e-9), k
        for k in ("efficiency", "stroke", "fold_max_theta1_deg", "fold_min_theta1_deg", "peak_theta1_deg"):
            assert r2[k] == pytest.approx(r1[k], rel=1e-8, abs=1e-8), k


def test_moment_case_changes_the_work_by_moment_times_angle(tmp_path):
    """A pure moment M (aiding retraction) lowers the required moment by M at every angle, so the
    work over [0, 89.5] deg falls by exactly M * 89.5 deg."""
    space = DesignSpace((parse_vary("b=0.28:0.3:2"),))
    out = str(tmp_path / "m.csv")
    M = 2.0e4
    calls = []
    explore(BASE, space, [DEFAULT_CASE, parse_case(f"m:moment={M}"), parse_case("u:flow_speed=60,flow_angle_deg=10")],
            out, chunk=1, on_rows=lambda n, todo: calls.append((n, todo)))  # fmt: skip
    assert calls == [(0, 6), (2, 6), (2, 6), (2, 6)]  # progress: the start, then each branch group (one per case)
    by = {(r["design"], r["case"]): r for r in read_table(out)}
    for d in range(2):
        assert by[(d, "m")]["work"] == pytest.approx(by[(d, DEFAULT_CASE.name)]["work"] - M * DEFAULT_START, rel=1e-9)
        assert by[(d, "m")]["stroke"] == by[(d, DEFAULT_CASE.name)]["stroke"]
        assert by[(d, "u")]["work"] != by[(d, DEFAULT_CASE.name)]["work"]  # the drag changes the loads
    assert parse_case("x:load_factor=2.5,flow_angle_deg=10").apply(BASE).gravity == 2.5 * BASE.gravity
    assert parse_case("x:flow_angle_deg=10").apply(BASE).flow_angle == math.radians(10)
    assert parse_case("up: direction=extension").direction == "extension"


def test_a_design_that_cannot_assemble_is_a_row_with_the_reason(tmp_path):
    out = str(tmp_path / "f.csv")
    s = explore(BASE, DesignSpace((parse_vary("A_X=0.6:1.6:2"),)), [], out)
    ok, bad = read_table(out)
    assert s.status_counts == {"ok": 1, "failed": 1}
    assert ok["status"] == DesignStatus.OK and bad["status"] == DesignStatus.FAILED
    assert bad["reason"].startswith("sidestay: the sidestay cannot close") and math.isnan(bad["peak_force"])


def test_resume_skips_rows_already_there_and_completes_an_interrupted_run(tmp_path, serial_table):
    _, full = serial_table
    cases = [DEFAULT_CASE, parse_case("n2:load_factor=2")]
    cols = columns(SPACE.names)
    out = str(tmp_path / "part.csv")
    write_table(out, full[:3], cols)
    s = explore(BASE, SPACE, cases, out)
    assert (s.n_skipped, s.n_computed, s.n_rows) == (3, 5, 8)
    for a, b in zip(read_table(out), full):  # CSV round-trips every float exactly
        same(a, b)

    out2 = str(tmp_path / "interrupted.parquet")

    def interrupted(base, names, work, opts):  # the first task finishes, then the run is killed
        from mlg_solver.analysis.explore import serial_results

        yield next(serial_results(base, names, work, opts))
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        explore(BASE, SPACE, cases, out2, interrupted, chunk=1)
    first = read_table(out2)
    assert 0 < len(first) < 8
    s = explore(BASE, SPACE, cases, out2)
    assert s.n_skipped == len(first) and s.n_computed == 8 - len(first)
    for a, b in zip(read_table(out2), full):
        same(a, b)


def test_localcluster_gives_the_serial_rows(tmp_path, serial_table):
    _, full = serial_table
    out = str(tmp_path / "dask.parquet")
    s = explore(BASE, SPACE, [DEFAULT_CASE, parse_case("n2:load_factor=2")], out,
                lambda *a: dask_results(*a, workers=2), chunk=1)  # fmt: skip
    assert s.n_computed == 8
    rows = read_table(out)
    assert len(rows) == len(full)
    for a, b in zip(rows, full):
        same(a, b)


def test_the_local_cluster_runs_with_the_quiet_configuration():
    """LOCAL_CLUSTER_CONFIG takes effect in the worker processes (handed over by the nanny) and the
    scheduler: no profiler callback, the event-loop tick every second, and the scheduler's HTTP
    server on 127.0.0.1 answers /health only."""
    import dask
    from distributed import Client

    def state(dask_scheduler=None, dask_worker=None):
        server = dask_scheduler or dask_worker
        return "profile" in server.periodic_callbacks, server.periodic_callbacks["tick"].callback_time

    with local_cluster(2) as cluster, Client(cluster) as client:
        assert list(client.run(state).values()) == [(False, 1000.0)] * 2
        assert client.run_on_scheduler(state) == (False, 1000.0)
        host, port = next(iter(cluster.scheduler.services["dashboard"]._sockets.values())).getsockname()[:2]
        assert host == "127.0.0.1"
        base = f"http://127.0.0.1:{port}"
        assert urllib.request.urlopen(base + "/health", timeout=5).status == 200
        for page in ("/info/main/workers.html", "/metrics", "/status"):
            with pytest.raises(urllib.error.HTTPError, match="404"):
                urllib.request.urlopen(base + page, timeout=5)
    assert dask.config.get("distributed.worker.profile.enabled") is True  # this process's own is untouched


def test_bad_input_names_the_field(tmp_path):
    with pytest.raises(ParameterError, match="psi_d"):
        explore(BASE, DesignSpace((parse_vary("psi_d_deg=10:95:2"),)), [], str(tmp_path / "x.csv"))
    with pytest.raises(ParameterError, match="^Q: unknown parameter.*A_X"):
        explore(BASE, DesignSpace((parse_vary("Q=1:2:2"),)), [], str(tmp_path / "x.csv"))
    with pytest.raises(ParameterError, match="^b: needs finite LO < HI"):
        parse_vary("b=0.3:0.2:2")
    with pytest.raises(ParameterError, match="^b: a grid needs N"):
        DesignSpace((parse_vary("b=0.2:0.3"),))
    with pytest.raises(ParameterError, match=r"^case c\.wind: unknown key; allowed: load_factor"):
        parse_case("c:wind=3")
    with pytest.raises(ParameterError, match=r"^case c\.load_factor: must be > 0"):
        parse_case("c:load_factor=0")
    with pytest.raises(ParameterError, match=r"^case c\.flow_speed: must be a number"):
        parse_case("c:flow_speed=fast")
    with pytest.raises(ParameterError, match="^out: must end in"):
        explore(BASE, SPACE, [], str(tmp_path / "x.txt"))
    assert set(COLUMN_UNITS) >= {"peak_force", "stroke", "work"} and COLUMN_UNITS["peak_force"] == "N"


def test_cli_writes_the_table_and_rejects_bad_ranges(tmp_path, capsys):
    out = str(tmp_path / "cli.csv")
    argv = ["explore", "--vary", "b=0.28:0.3:2", "--case", "1g:", "--case", "2g:load_factor=2", "--out", out, "--quiet",
            "--json"]  # fmt: skip
    assert main(argv) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert (d["rows"], d["computed"], d["branches"], d["status"]) == (4, 4, 2, {"ok": 4})
    assert main(argv) == 0  # resumed: nothing left to do
    d = json.loads(capsys.readouterr().out)
    assert (d["skipped"], d["computed"]) == (4, 0)
    assert main(["explore", "--vary", "psi_d_deg=1:95:2", "--out", out, "--json"]) == 2
    assert json.loads(capsys.readouterr().out)["field"] == "psi_d"
    assert RunOptions().theta_start == DEFAULT_START


def test_every_column_is_documented_with_its_unit():
    doc = open(os.path.join(ROOT, "docs", "explore.md")).read()
    for name, unit in COLUMN_UNITS.items():
        if name != "values":
            assert f"| `{name}` | {unit} |" in doc, name


def _certificates(d):
    """A CA and one certificate for 127.0.0.1 signed by it (openssl), as PEM files in ``d``."""
    import subprocess

    def run(*a):
        subprocess.run(["openssl", *a], check=True, capture_output=True, cwd=d)

    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-keyout", "ca-key.pem", "-out", "ca.pem",
        "-subj", "/CN=mlg test CA")  # fmt: skip
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "key.pem", "-out", "req.pem", "-subj", "/CN=127.0.0.1")
    (d / "ext.cnf").write_text("subjectAltName=IP:127.0.0.1\n")
    run("x509", "-req", "-in", "req.pem", "-CA", "ca.pem", "-CAkey", "ca-key.pem", "-CAcreateserial", "-days", "1",
        "-out", "cert.pem", "-extfile", "ext.cnf")  # fmt: skip
    return str(d / "ca.pem"), str(d / "cert.pem"), str(d / "key.pem")


@pytest.mark.skipif(__import__("shutil").which("openssl") is None, reason="needs the openssl command")
def test_tls_scheduler_runs_the_client_with_certificates_and_refuses_one_without(tmp_path, capsys):
    from distributed import Client, LocalCluster
    from distributed.security import Security

    ca, cert, key = _certificates(tmp_path)
    sec = Security(tls_ca_file=ca, tls_scheduler_cert=cert, tls_scheduler_key=key, tls_worker_cert=cert,
                   tls_worker_key=key, tls_client_cert=cert, tls_client_key=key, require_encryption=True)  # fmt: skip
    out = str(tmp_path / "tls.csv")
    with LocalCluster(n_workers=1, threads_per_worker=1, protocol="tls://", host="127.0.0.1", security=sec,
                      dashboard_address=None) as cluster:  # fmt: skip
        addr = cluster.scheduler_address
        assert addr.startswith("tls://127.0.0.1:")
        argv = ["explore", "--vary", "b=0.28:0.3:2", "--out", out, "--scheduler", addr, "--quiet"]
        assert main([*argv, "--tls-ca-file", ca, "--tls-cert", cert, "--tls-key", key]) == 0
        assert [r["status"] for r in read_table(out)] == ["ok", "ok"]
        with pytest.raises(TypeError, match="TLS expects"):  # no certificates: no connection
            Client(addr, timeout="2s")
    assert main(["explore", "--vary", "b=0.28:0.3:2", "--out", out, "--tls-ca-file", ca]) == 2
    assert "--scheduler" in capsys.readouterr().err


def test_cases_of_a_gear_file_give_the_rows_of_mlg_cases(tmp_path, capsys):
    """`mlg explore --gear FILE` runs the file's [[case]] tables; a rescaled design's row equals the
    case's branch continued for that design by the cases module."""
    path = os.path.join(ROOT, "gears", "cases_example.toml")
    cases = read_gear_file(path).cases
    out = str(tmp_path / "cases.csv")
    assert main(["explore", "--gear", path, "--vary", "psi_d_deg=10:20:2", "--out", out, "--quiet", "--json"]) == 0
    rows = read_table(out)
    assert [r["case"] for r in rows] == [c.name for c in cases] * 2
    assert [r["direction"] for r in rows[: len(cases)]] == [c.direction for c in cases]
    assert "extension" in [c.direction for c in cases]
    base = load_gear(path)
    for r, c in zip(rows[len(cases):], cases):  # psi_d = 20 deg: rescaled from the 6 deg branch
        m = run_case(design_params(base, {"psi_d_deg": 20.0}), c).metrics
        assert r["peak_force"] == pytest.approx(m.peak_force, rel=1e-9) and r["peak_kind"] == m.peak_kind
        assert r["work"] == pytest.approx(m.work, rel=1e-9) and r["stroke"] == pytest.approx(m.stroke, rel=1e-12)
