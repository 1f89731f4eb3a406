"""Fixtures of the visualisation tests: a private rerun config (nothing written outside the test
directory, analytics off), and sweeps recorded to MCAP with the real recorder
(mlg_ros.bags.recorder.BagRecorder) driven without a ROS graph, as the sweep node drives it."""

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

RERUN = Path(sys.executable).with_name("rerun")
TOPICS = ("/mlg_sweep/branch_points", "/mlg_sweep/folds", "/mlg_sweep/summary")


@pytest.fixture(scope="session", autouse=True)
def private_rerun_home(tmp_path_factory):
    """XDG_* in a temporary directory and `rerun analytics disable` there (rerun writes its
    analytics config and data under XDG_CONFIG_HOME / XDG_DATA_HOME)."""
    home = tmp_path_factory.mktemp("xdg")
    old = {k: os.environ.get(k) for k in ("XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME")}
    for k in old:
        os.environ[k] = str(home / k.lower())
    if RERUN.exists():
        subprocess.run([str(RERUN), "analytics", "disable"], check=True, capture_output=True, timeout=60)
    yield home
    for k, v in old.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def record_sweep(spec, path, chunk_size=4096, run_id="20261214T000000.000000Z_test"):
    """Run ``spec`` (mlg_ros.nodes.compute.SweepSpec) and record it as the sweep node does
    (mlg_ros.replay.samples.record_sweep: the three topics, the run ids, the mlg_run metadata;
    closed). ``path``: the MCAP file to write (``d/x.mcap``: the bag is the run directory ``d/x/``
    holding ``x.mcap``); returns the MCAP file's path."""
    pytest.importorskip("rclpy")
    pytest.importorskip("mlg_msgs")
    from mlg_ros.replay.samples import record_sweep as record

    return record(spec, Path(path).with_suffix(""), chunk_size, run_id)


@pytest.fixture(scope="session")
def bags(tmp_path_factory):
    """A retraction branch (psi_d = 6 deg), a psi_d family (6, 18, 30, 42 deg) and a fold curve."""
    from mlg_ros.nodes import compute

    d = tmp_path_factory.mktemp("bags")
    out = {
        "branch": record_sweep(compute.SweepSpec(kind="branch"), d / "branch.mcap"),
        "family": record_sweep(compute.SweepSpec(kind="family_psi_d", parameter_from=math.radians(6),
                                                 parameter_to=math.radians(42), parameter_step=math.radians(12)),
                               d / "family.mcap", chunk_size=16384),  # fmt: skip
        "fold_curve": record_sweep(compute.SweepSpec(kind="fold_curve", parameter_from=math.radians(6),
                                                     parameter_to=math.radians(50), fold_parameter="psi_d"),
                                   d / "fold_curve.mcap"),  # fmt: skip
    }
    return out


@pytest.fixture(scope="session")
def branch():
    """The solver's retraction branch that the recorded branch bag holds (the sweep's defaults)."""
    from mlg_solver.analysis.retraction import compute_branch

    return compute_branch()


def cut(src, dst, fraction=None, size=None):
    """Copy the first part of ``src`` (a run killed mid-write)."""
    data = Path(src).read_bytes()
    n = int(len(data) * fraction) if size is None else size
    Path(dst).write_bytes(data[:n])
    return Path(dst)


@pytest.fixture()
def rerun_cli():
    if not RERUN.exists() and shutil.which("rerun") is None:
        pytest.skip("rerun CLI not installed")
    return str(RERUN)
