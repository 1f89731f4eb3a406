"""solver_node and sweep_node as their own processes, started the way ``ros2 run`` starts them.

The executables are resolved as ros2run resolves them (ament_index_python ``get_package_prefix``
with AMENT_PREFIX_PATH = this environment's prefix, then ``lib/mlg_ros/<exe>``) and run in a
random ROS_DOMAIN_ID with discovery on localhost; the test talks to them from a private context.
Also the ``mlg call`` command against them.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mlg_msgs")

from _ros_helpers import (  # noqa: E402
    Clients, NodeProcess, Spinner, add_client_entities, assert_close, assert_same_equilibrium, call_retrying,
    ensure_matched, mlg_json, rosbags_messages, ros2_run_executable, ros_subprocess_env, run_goal, same_point,
    send_goal, wait_for, wait_future,
)  # fmt: skip
from action_msgs.msg import GoalStatus  # noqa: E402
from mcap.reader import make_reader  # noqa: E402

from mlg_msgs.action import Sweep  # noqa: E402
from mlg_msgs.msg import ActuatorGeometry  # noqa: E402
from mlg_msgs.srv import SolveEquilibrium  # noqa: E402
from mlg_ros.bags.layout import resolve_bag  # noqa: E402

TIMEOUT = 30.0
PROBE = Sweep.Goal(theta1_from=1.2, theta1_to=1.15)


@pytest.fixture(scope="module")
def remote(ros_context, ros_domain, ros_namespace, tmp_path_factory):
    """Both nodes as processes (cwd: a tmp dir, so bags go to its bags/), and the client side."""
    import rclpy

    work = tmp_path_factory.mktemp("nodes")
    env = ros_subprocess_env(ros_domain, work / "ros_log")
    exes = {name: ros2_run_executable("mlg_ros", name) for name in ("solver_node", "sweep_node")}
    ns_args = ["--ros-args", "-r", f"__ns:={ros_namespace}"]
    procs = {name: NodeProcess([exe, *ns_args], env, work, work / f"{name}.log") for name, exe in exes.items()}
    clients = Clients()
    clients.work, clients.env, clients.exes, clients.procs, clients.domain = work, env, exes, procs, ros_domain
    node = rclpy.create_node("mlg_test_remote_client", namespace=ros_namespace, context=ros_context)
    add_client_entities(clients, node, ros_namespace)
    spinner = Spinner(ros_context, [node])
    try:
        ok = clients.solve_client.wait_for_service(timeout_sec=TIMEOUT)
        assert ok, "solver_node not discovered:\n" + procs["solver_node"].log()
        ok = clients.action_client.wait_for_server(timeout_sec=TIMEOUT)
        assert ok, "sweep_node not discovered:\n" + procs["sweep_node"].log()
        yield clients
    finally:
        spinner.close()
        codes = {name: p.stop() for name, p in procs.items()}
    assert codes == {"solver_node": 0, "sweep_node": 0}, {n: procs[n].log()[-2000:] for n in procs}


def test_executables_resolve_like_ros2_run_and_run(remote):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory, get_resources

    os.environ["AMENT_PREFIX_PATH"] = sys.prefix
    try:
        assert Path(get_package_prefix("mlg_ros")) == Path(sys.prefix)
        assert get_resources("packages")["mlg_ros"] == sys.prefix
        assert (Path(get_package_share_directory("mlg_ros")) / "package.xml").is_file()
    finally:
        os.environ.pop("AMENT_PREFIX_PATH", None)
    for name, exe in remote.exes.items():
        assert exe == Path(sys.prefix) / "lib" / "mlg_ros" / name
        assert remote.procs[name].proc.poll() is None, remote.procs[name].log()
    # the wrapper hands over to the console script: the process is the node itself
    cmdline = Path(f"/proc/{remote.procs['sweep_node'].pid}/cmdline").read_bytes().split(b"\0")
    assert any(part.endswith(b"mlg-sweep-node") for part in cmdline), cmdline


def test_service_across_processes_returns_the_numbers_of_mlg_solve(capsys, remote):
    def call(request):
        return call_retrying(remote.solve_client, request, TIMEOUT)

    ref = mlg_json(capsys, "solve", "--theta1", "40")
    assert_same_equilibrium(call(SolveEquilibrium.Request(theta1=math.radians(40))), ref)
    ref = mlg_json(capsys, "solve", "--theta1", "55", "--psi-d", "30", "--set", "m_wheel=500", "--force", "150000")
    request = SolveEquilibrium.Request(mode=SolveEquilibrium.Request.MODE_FORCE, theta1=math.radians(55),
                                       actuator_force=1.5e5, actuator=ActuatorGeometry(psi_d=math.radians(30)),
                                       override_names=["m_wheel"], override_values=[500.0])  # fmt: skip
    assert_same_equilibrium(call(request), ref)
    bad = call(SolveEquilibrium.Request(theta1=math.nan))
    assert not bad.success and "theta1" in bad.message
    ref = mlg_json(capsys, "solve", "--theta1", "40")
    assert_same_equilibrium(call(SolveEquilibrium.Request(theta1=math.radians(40))), ref)


def test_sweep_across_processes_is_mlg_branch_streamed_and_recorded(capsys, remote):
    received = remote.received["points"]
    ensure_matched(remote.action_client, received, PROBE)
    n0 = len(received)
    status, result, feedback = run_goal(remote.action_client, Sweep.Goal(result_points=10000))
    ref = mlg_json(capsys, "branch")
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    assert len(result.points) == ref["n_points"]
    for p, r in zip(result.points, ref["points"]):
        assert_close(r["theta1_deg"], math.degrees(p.theta1))
        assert_close(r["actuator_force"], p.actuator_force)
    wait_for(lambda: len(received) >= n0 + len(result.points), TIMEOUT, "every point at the live subscriber")
    assert all(same_point(a, b) for a, b in zip(received[n0:], result.points, strict=True))
    assert feedback and max(fb.points_done for fb in feedback) <= len(result.points)
    bag = Path(result.bag_path)  # the run directory bags/<run_id>, absolute: bag_directory is resolved at start
    assert bag.parent == (remote.work / "bags").resolve() and (bag / "metadata.yaml").is_file()
    bag_points = [m for t, m, _ in rosbags_messages(bag) if t == remote.points_topic]
    assert all(same_point(a, b) for a, b in zip(bag_points, result.points, strict=True))


def test_cancel_across_processes(remote):
    received = remote.received["points"]
    ensure_matched(remote.action_client, received, PROBE)
    n0 = len(received)
    goal = Sweep.Goal(kind=Sweep.Goal.KIND_FAMILY_B, parameter_from=0.2, parameter_to=1.2, parameter_step=0.01)
    handle = send_goal(remote.action_client, goal)
    assert handle.accepted
    wait_for(lambda: len(received) >= n0 + 15, TIMEOUT, "15 points of the long sweep")
    wait_future(handle.cancel_goal_async(), TIMEOUT, "the cancel response")
    response = wait_future(handle.get_result_async(), TIMEOUT, "the result after cancelling")
    assert response.status == GoalStatus.STATUS_CANCELED and "cancelled" in response.result.message
    with open(resolve_bag(remote.work / response.result.bag_path).mcap, "rb") as f:
        assert make_reader(f).get_summary().statistics.channel_message_counts  # closed, indexed


def _mlg(args, env, timeout=120):
    return subprocess.run([str(Path(sys.prefix) / "bin" / "mlg"), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)  # fmt: skip


def test_mlg_call_prints_the_service_and_action_results(capsys, remote):
    service = ["--service", f"{remote.ns}/solve_equilibrium"]
    run = _mlg(["call", "solve", "--theta1", "40", "--psi-d", "20", "--set", "m_wheel=450", "--json", *service],
               remote.env)  # fmt: skip
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    ref = mlg_json(capsys, "solve", "--theta1", "40", "--psi-d", "20", "--set", "m_wheel=450")
    assert out["success"] and out["theta1_deg"] == pytest.approx(40.0, abs=1e-12)
    assert out["state"]["actuator_force"] == pytest.approx(ref["actuator_force"], rel=1e-12)
    assert out["state"]["joint_c"]["y"] == pytest.approx(ref["joints"]["C"][1], rel=1e-12)
    assert out["parameters"]["m_wheel"] == 450.0
    assert out["parameters"]["actuator"]["psi_d"] == pytest.approx(math.radians(20))
    run = _mlg(["call", "solve", "--theta1", "90", *service], remote.env)
    assert run.returncode == 1 and "dead_point" in json.loads(run.stdout)["message"]

    run = _mlg(["call", "sweep", "--from", "80", "--to", "60", "--no-points", "--feedback",
                "--action", f"{remote.ns}/sweep"], remote.env)  # fmt: skip
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    ref = mlg_json(capsys, "branch", "--from", "80", "--to", "60")
    assert out["status"] == "succeeded" and out["n_points"] == ref["n_points"]
    assert out["summaries"][0]["peak_force"] == pytest.approx(ref["metrics"]["peak_force"], rel=1e-12)
    assert json.loads(run.stderr.splitlines()[0])["branches_total"] == 1  # a feedback line

    elsewhere = dict(remote.env, ROS_DOMAIN_ID=str((remote.domain + 50) % 102))
    run = _mlg(["call", "solve", "--theta1", "40", "--timeout", "1", *service], elsewhere)
    assert run.returncode == 3 and "not available" in run.stderr
