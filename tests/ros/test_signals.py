"""What a sweep node's bag looks like after SIGINT or SIGTERM (closed, valid) and SIGKILL (no footer, but
every point computed more than 0.5 s before the kill is recoverable by mcap's stream reader, and
``mlg bag recover`` makes it a complete bag that rosbags opens).

Each test starts its own sweep_node process (in its own namespace, run as ``ros2 run`` would) and
a long family sweep, and interrupts it while the subscriber in this process watches the points.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mlg_msgs")

from _ros_helpers import (  # noqa: E402
    Clients, NodeProcess, Spinner, add_client_entities, ensure_matched, point_key, ros2_run_executable,
    rosbags_messages, ros_subprocess_env, send_goal, stream_recover, wait_for,
)  # fmt: skip
from mcap.reader import make_reader  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from mlg_msgs.action import Sweep  # noqa: E402
from mlg_msgs.msg import BranchPoint  # noqa: E402

TIMEOUT = 30.0
PROBE = Sweep.Goal(theta1_from=1.2, theta1_to=1.15)
LONG = Sweep.Goal(kind=Sweep.Goal.KIND_FAMILY_B, parameter_from=0.2, parameter_to=1.4, parameter_step=0.005)  # 241


@pytest.fixture
def sweep_process(ros_context, ros_domain, ros_namespace, tmp_path, request):
    """A sweep_node process in namespace <module namespace>/<test name>, with the client side in
    this process."""
    import rclpy

    ns = ros_namespace + "/" + re.sub(r"\W", "_", request.node.name.replace("test_", "", 1)).strip("_")
    extra = getattr(request, "param", {})
    env = ros_subprocess_env(ros_domain, tmp_path / "ros_log", **extra)
    exe = ros2_run_executable("mlg_ros", "sweep_node")
    proc = NodeProcess([exe, "--ros-args", "-r", f"__ns:={ns}"], env, tmp_path, tmp_path / "sweep_node.log")
    clients = Clients()
    clients.proc, clients.work, clients.ns, clients.env = proc, tmp_path, ns, env
    node = rclpy.create_node("mlg_test_signal_client", namespace=ns, context=ros_context)
    add_client_entities(clients, node, ns)
    spinner = Spinner(ros_context, [node])
    try:
        assert clients.action_client.wait_for_server(timeout_sec=TIMEOUT), "sweep_node not discovered:\n" + proc.log()
        ensure_matched(clients.action_client, clients.received["points"], PROBE)
        yield clients
    finally:
        spinner.close()
        proc.stop()


def _long_run_bag(work) -> object:
    """The MCAP file of the long run's bag, bags/<run_id>/<run_id>.mcap."""
    bags = sorted((work / "bags").glob("*_family_b/*_family_b.mcap"))
    assert len(bags) == 1, bags
    return bags[0]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sigint_closes_the_bag(sweep_process, sig):
    received = sweep_process.received["points"]
    n0 = len(received)
    # the goal comes from `mlg call sweep`, which must learn the goal's outcome
    call = subprocess.Popen(
        [str(Path(sys.prefix) / "bin" / "mlg"), "call", "sweep", "--kind", "family-b", "--param-from", "0.2",
         "--param-to", "1.4", "--param-step", "0.005", "--action", f"{sweep_process.ns}/sweep", "--no-points"],
        env=sweep_process.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        wait_for(lambda: len(received) >= n0 + 40 or call.poll() is not None, TIMEOUT, "40 points of the long sweep")
        assert call.poll() is None, call.communicate()
        sweep_process.proc.signal(sig)
        code = sweep_process.proc.wait(timeout=TIMEOUT)
        out, err = call.communicate(timeout=TIMEOUT)
    finally:
        if call.poll() is None:
            call.kill()
            call.wait(timeout=10)
    log = sweep_process.proc.log()
    assert code == 0, log
    assert "node shutting down" in log and "Traceback" not in log, log
    bag = _long_run_bag(sweep_process.work)
    live = received[n0:]
    # the client was told: the goal was aborted because the node shut down, with what was computed
    assert call.returncode == 1, (out, err)
    outcome = json.loads(out)
    assert outcome["status"] == "aborted" and outcome["interrupted"] is True and outcome["success"] is False
    assert "node shutting down" in outcome["message"] and outcome["n_points"] >= len(live) > 0
    with open(bag, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()  # the footer and summary are there: a closed file
        assert summary is not None and summary.statistics.message_count >= len(live)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        bag_points = [deserialize_message(m.data, BranchPoint) for _, ch, m in reader.iter_messages()
                      if ch.topic == f"{sweep_process.ns}/mlg_sweep/branch_points"]  # fmt: skip
    assert set(metadata) == {"mlg_run", "rosbag2", "rosbag2_custom_data"} and metadata["mlg_run"]["kind"] == "family_b"
    assert (bag.parent / "metadata.yaml").is_file()
    keys = [point_key(p) for p in bag_points]
    assert set(point_key(p) for p in live) <= set(keys)  # every point seen live is in the bag
    assert len(bag_points) < 241 * 100  # and the sweep did stop


@pytest.mark.parametrize("sweep_process", [{"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}], indirect=True,
                         ids=["udp"])  # no shared-memory segments left behind by the killed process  # fmt: skip
def test_sigkill_leaves_a_recoverable_bag(sweep_process):
    received = sweep_process.received["points"]
    times = sweep_process.received["point_times"]
    n0 = len(received)
    handle = send_goal(sweep_process.action_client, LONG)
    assert handle.accepted
    wait_for(lambda: len(received) > n0, TIMEOUT, "the first point of the long sweep")
    t_first = times[n0]
    wait_for(lambda: time.monotonic() - t_first > 2.5 and len(received) >= n0 + 50, TIMEOUT, "2.5 s of points")
    t_kill = time.monotonic()
    sweep_process.proc.signal(signal.SIGKILL)
    assert sweep_process.proc.wait(timeout=TIMEOUT) == -signal.SIGKILL
    n_seen = len(received)
    # a point is written to the bag before it is published: every point that reached the subscriber
    # more than 0.5 s (recorder.flush_period) before the kill must be recoverable
    due = {point_key(p) for p, t in zip(received[n0:n_seen], times[n0:n_seen]) if t < t_kill - 0.5}
    assert len(due) >= 20
    bag = _long_run_bag(sweep_process.work)
    data = bag.read_bytes()
    assert not data.endswith(b"\x89MCAP0\r\n") or len(data) < 16  # no footer magic: not closed
    messages, metadata, error = stream_recover(data)
    assert error is not None  # the stream ends in the middle of the file
    assert [m.name for m in metadata] == ["rosbag2", "mlg_run", "rosbag2_custom_data"]
    recovered = {
        point_key(deserialize_message(raw, BranchPoint))
        for topic, raw in messages if topic == f"{sweep_process.ns}/mlg_sweep/branch_points"
    }  # fmt: skip
    missing = due - recovered
    assert not missing, f"{len(missing)} of {len(due)} points computed > 0.5 s before SIGKILL are lost"
    # `mlg bag recover` rewrites it into a complete bag with metadata.yaml, which rosbags opens
    done = subprocess.run([str(Path(sys.prefix) / "bin" / "mlg"), "bag", "recover", str(bag.parent)],
                          env=sweep_process.env, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0 and "recovered" in done.stdout, (done.stdout, done.stderr)
    bag_points = [m for t, m, _ in rosbags_messages(bag.parent) if t == f"{sweep_process.ns}/mlg_sweep/branch_points"]
    assert {point_key(p) for p in bag_points} == recovered
