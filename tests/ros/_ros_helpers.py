"""Helpers of the ROS tests: environments, node processes, bounded waits, bag readers.

No fixed sleeps: every wait polls a condition with a deadline (``wait_for``) or waits on an event
with a timeout.
"""

from __future__ import annotations

import io
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def wait_for(predicate, timeout: float, what: str, interval: float = 0.005):
    """Poll ``predicate()`` until it is truthy (returns its value) or fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(interval)


def wait_future(future, timeout: float, what: str):
    """The result of an rclpy future that an executor in another thread completes."""
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(timeout) or future.done(), f"timed out after {timeout:g} s waiting for {what}"
    return future.result()


def ros_subprocess_env(domain: int, log_dir: Path, **extra) -> dict:
    """Environment of a node process: this venv, Fast DDS on the loopback interface only (the
    shipped profile), the test's domain."""
    from mlg_ros.config import loopback_environment

    env = loopback_environment()
    env.update(
        ROS_DOMAIN_ID=str(domain),
        ROS_LOG_DIR=str(log_dir),
        ROS_PYTHON_CHECK_FIELDS="1",
        AMENT_PREFIX_PATH=sys.prefix,
        PYTHONUNBUFFERED="1",
    )
    env.update({k: str(v) for k, v in extra.items()})
    return env


def ros2_run_executable(package: str, executable: str) -> Path:
    """What ``ros2 run PACKAGE EXECUTABLE`` runs: <get_package_prefix(PACKAGE)>/lib/PACKAGE/EXECUTABLE,
    with AMENT_PREFIX_PATH = this environment's prefix (as ros2run does it, without ros2cli)."""
    from ament_index_python.packages import get_package_prefix

    old = os.environ.get("AMENT_PREFIX_PATH")
    os.environ["AMENT_PREFIX_PATH"] = sys.prefix
    try:
        prefix = Path(get_package_prefix(package))
    finally:
        if old is None:
            os.environ.pop("AMENT_PREFIX_PATH", None)
        else:
            os.environ["AMENT_PREFIX_PATH"] = old
    path = prefix / "lib" / package / executable
    assert path.is_file() and os.access(path, os.X_OK), f"{path} is not an executable file"
    return path


class NodeProcess:
    """A node started as its own process; stopped by PID (SIGINT, then SIGKILL if it hangs)."""

    def __init__(self, command, env, cwd, log_path: Path):
        self.log_path = Path(log_path)
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen([str(c) for c in command], env=env, cwd=str(cwd), stdout=self._log,
                                     stderr=subprocess.STDOUT)  # fmt: skip

    @property
    def pid(self) -> int:
        return self.proc.pid

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return f"[exit status {self.proc.returncode}]\n" + self.log_path.read_text(errors="replace")

    def signal(self, sig) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)

    def wait(self, timeout: float) -> int:
        return self.proc.wait(timeout=timeout)

    def stop(self, timeout: float = 20.0) -> int | None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self._log.close()
        return self.proc.returncode


# --- in-process ROS entities ----------------------------------------------------------------------
class Spinner:
    """An executor spinning ``nodes`` in a background thread, torn down in order: stop the loop,
    join the thread, shut the executor down, destroy the nodes. ``threads`` > 1: a
    MultiThreadedExecutor (the sweep node's action needs one), else a SingleThreadedExecutor
    (callbacks run in the spin thread, so none is in flight once it is joined)."""

    def __init__(self, context, nodes, threads: int = 1):
        from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

        self.nodes = list(nodes)
        self.executor = (MultiThreadedExecutor(num_threads=threads, context=context) if threads > 1
                         else SingleThreadedExecutor(context=context))  # fmt: skip
        for node in self.nodes:
            self.executor.add_node(node)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, name="test-spin", daemon=True)
        self.thread.start()

    def _spin(self):
        while not self._stop.is_set() and self.executor.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        for node in self.nodes:
            stop = getattr(node, "stop_runs", None)
            if stop is not None:
                stop(timeout=30.0)
        self._stop.set()
        self.thread.join(timeout=10.0)
        self.executor.shutdown(timeout_sec=10.0)
        for node in self.nodes:
            node.destroy_node()


class Clients:
    """The client side of a test: a node with a service client, an action client and
    subscribers (their messages collected in ``received``), for nodes in namespace ``ns``."""


def add_client_entities(env, node, ns: str = ""):
    from mlg_msgs.msg import BranchPoint, BranchSummary, Fold
    from mlg_msgs.srv import SolveEquilibrium
    from mlg_ros.client.client import sweep_action_client
    from mlg_ros.nodes.solver_node import SERVICE_QOS
    from mlg_ros.nodes.sweep_node import EVENTS_QOS, POINTS_QOS

    env.ns = ns
    env.points_topic = f"{ns}/mlg_sweep/branch_points"
    env.folds_topic = f"{ns}/mlg_sweep/folds"
    env.solve_client = node.create_client(SolveEquilibrium, f"{ns}/solve_equilibrium", qos_profile=SERVICE_QOS)
    env.action_client = sweep_action_client(node, f"{ns}/sweep")
    env.received = {"points": [], "folds": [], "summaries": [], "point_times": []}

    def on_point(msg):
        env.received["point_times"].append(time.monotonic())
        env.received["points"].append(msg)

    node.create_subscription(BranchPoint, f"{ns}/mlg_sweep/branch_points", on_point, POINTS_QOS)
    node.create_subscription(Fold, f"{ns}/mlg_sweep/folds", env.received["folds"].append, EVENTS_QOS)
    node.create_subscription(BranchSummary, f"{ns}/mlg_sweep/summary", env.received["summaries"].append, EVENTS_QOS)
    return env



# --- bag readers --------------------------------------------------------------------------------
def mcap_ros2_messages(path) -> list:
    """(topic, decoded message, log_time_ns) of every message, by mcap-ros2-support."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(channel.topic, msg, message.log_time) for _, channel, message, msg in reader.iter_decoded_messages()]


def rosbags_messages(path) -> list:
    """(topic, decoded message, timestamp) of every message, by rosbags (types from the bag)."""
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([Path(path)]) as reader:
        for connection, timestamp, raw in reader.messages():
            out.append((connection.topic, reader.deserialize(raw, connection.msgtype), timestamp))
    return out


def stream_recover(data: bytes) -> tuple[list, list, str | None]:
    """Messages (channel topic, raw data) the ``mcap`` streaming reader recovers from possibly
    truncated file bytes, the metadata records it saw, and the error that ended the stream."""
    from mcap.records import Channel, Message, Metadata
    from mcap.stream_reader import StreamReader

    channels, messages, metadata, error = {}, [], [], None
    try:
        for record in StreamReader(io.BytesIO(data), skip_magic=False).records:
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                messages.append((channels.get(record.channel_id), record.data))
            elif isinstance(record, Metadata):
                metadata.append(record)
    except Exception as exc:  # noqa: BLE001 - the truncated tail
        error = f"{type(exc).__name__}: {exc}"
    return messages, metadata, error


def point_key(msg) -> tuple:
    return (msg.run_id, int(msg.index))


def same_point(a, b, rel=1e-12) -> bool:
    """Two BranchPoint-like messages (any decoder) hold the same numbers."""

    def close(x, y):
        return (math.isnan(x) and math.isnan(y)) or abs(x - y) <= rel * max(1.0, abs(x), abs(y))

    scalars = ["theta1", "actuator_force", "actuator_length", "unlock_force", "parameter_value"]
    if not all(close(getattr(a, s), getattr(b, s)) for s in scalars):
        return False
    if (a.run_id, int(a.index), a.parameter_name) != (b.run_id, int(b.index), b.parameter_name):
        return False
    if (a.stamp.sec, a.stamp.nanosec) != (b.stamp.sec, b.stamp.nanosec):
        return False
    sa, sb = a.state, b.state
    for j in "oabcde":
        pa, pb = getattr(sa, f"joint_{j}"), getattr(sb, f"joint_{j}")
        if not all(close(getattr(pa, c), getattr(pb, c)) for c in "xyz"):
            return False
    if not all(close(getattr(sa.sidestay_normal, c), getattr(sb.sidestay_normal, c)) for c in "xyz"):
        return False
    if not all(close(getattr(sa, f"theta{i}"), getattr(sb, f"theta{i}")) for i in range(1, 6)):
        return False
    if list(sa.state_names) != list(sb.state_names):
        return False
    return all(close(float(x), float(y)) for x, y in zip(sa.state_values, sb.state_values)) and \
        len(sa.state_values) == len(sb.state_values)  # fmt: skip


# --- action calls ---------------------------------------------------------------------------------
def send_goal(client, goal, feedback=None, timeout: float = 30.0):
    """The goal handle of a Sweep goal (accepted or not). Single shot: for goals that must run once
    (a long sweep, its bag); idempotent requests retry through ``call_retrying``/``ensure_matched``."""
    return wait_future(client.send_goal_async(goal, feedback_callback=feedback), timeout, "the goal response")


def run_goal(client, goal, timeout: float = 120.0, send_timeout: float = 30.0):
    """(status, result, feedback list) of a goal run to its end."""
    feedback = []
    handle = send_goal(client, goal, lambda m: feedback.append(m.feedback), timeout=send_timeout)
    assert handle.accepted, "goal rejected"
    response = wait_future(handle.get_result_async(), timeout, "the sweep result")
    return response.status, response.result, feedback


def _left(deadline, at_most: float) -> float:
    return max(0.1, min(at_most, deadline - time.monotonic()))


def call_retrying(client, request, timeout: float = 30.0, attempt: float = 5.0, what: str = "the response"):
    """The response of an idempotent service call: a request or response the middleware drops (rmw's
    "failed to send response (timeout)") is sent again after ``attempt`` s, within ``timeout`` s in all."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return wait_future(client.call_async(request), _left(deadline, attempt), what)
        except AssertionError:
            if time.monotonic() >= deadline:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what} (retried)") from None


def ensure_matched(client, received: list, goal, timeout: float = 30.0, attempt: float = 5.0):
    """Run short probe goals until one of their points reaches ``received`` (the subscriber's
    list): then the publisher in the other process has matched the subscription and every point
    of the next goals arrives. Returns the probe points received.

    Each attempt waits at most ``attempt`` s for the goal response and for the result (a probe is a
    few points), then sends the probe again: a dropped goal response, a rejected goal (the server
    still running a probe whose response was lost) or a lost result costs one attempt, not the whole
    ``timeout``."""
    deadline = time.monotonic() + timeout
    while True:
        n = len(received)
        try:
            run_goal(client, goal, timeout=_left(deadline, attempt), send_timeout=_left(deadline, attempt))
        except AssertionError:
            pass  # dropped response, rejected goal or lost result: check the points, then try again
        try:
            wait_for(lambda: len(received) > n, _left(deadline, 2.0), "probe points")
            return received[n:]
        except AssertionError:
            if time.monotonic() >= deadline:
                raise AssertionError(f"no probe point reached the subscriber within {timeout:g} s") from None


# --- reference numbers ----------------------------------------------------------------------------
def mlg_json(capsys, *args):
    """Run the `mlg` command in this process and parse its JSON output."""
    from mlg_solver.cli import main as mlg_cli

    capsys.readouterr()
    mlg_cli.main([*args, "--json"])
    return json.loads(capsys.readouterr().out)


def assert_close(a, b, rel=1e-12):
    assert (a is None and (b is None or math.isnan(b))) or a == pytest.approx(b, rel=rel, abs=1e-300), (a, b)


def assert_same_equilibrium(response, ref):
    assert response.success == ref["converged"], response.message
    s = response.state
    assert_close(ref["theta1_deg"], math.degrees(s.theta1))
    for key in ("actuator_force", "actuator_length", "unlock_force"):
        assert_close(ref[key], getattr(s, key))
    for name, xyz in ref["joints"].items():
        p = getattr(s, f"joint_{name.lower()}")
        assert [p.x, p.y, p.z] == pytest.approx(xyz, rel=1e-12, abs=1e-15), (name, p, xyz)
    assert list(s.state_names) == ref["state_names"]
    for name, value in zip(s.state_names, s.state_values):
        assert_close(ref["states"][name], value)


