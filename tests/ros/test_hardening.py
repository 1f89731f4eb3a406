"""The ROS service hardened, one test per finding of an independent tester (issue 10, "Why"):

* no peer can change the nodes' parameters (bag directory, limits, tolerances, the served gear);
  bad start values are refused with a reason; bag paths stay inside the bag directory;
* absurd inputs (m2..m5 or gravity of 1e200) are refused with the bound, never ``success`` with an
  infinite residual; a load factor of 10 g is accepted; request sizes are bounded;
* 16 clients with 8 requests in flight lose no response; feedback and points are reliable;
* a slow request does not hold up a fast one; MODE_FORCE follows the CLI's rule;
* a family goal too large is rejected before acceptance and results do not repeat the points;
* the nodes bind UDP on 127.0.0.1 only (the shipped Fast DDS profile);
* a seeded fuzz of 2,000 hostile requests straight into the service callback.

(After SIGINT/SIGTERM the client learns the goal's outcome: tests/ros/test_signals.py.)
"""

from __future__ import annotations

import math
import random
import socket
import struct
import threading
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mlg_msgs")

from _ros_helpers import (  # noqa: E402
    NodeProcess, mlg_json, ros2_run_executable, ros_subprocess_env, run_goal, send_goal, wait_for,
    wait_future,
)  # fmt: skip
from action_msgs.msg import GoalStatus  # noqa: E402
from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from mlg_msgs.action import Sweep  # noqa: E402
from mlg_ros.client.fuzz import hostile_request  # noqa: E402
from mlg_msgs.msg import Sidestay  # noqa: E402
from mlg_msgs.srv import SolveEquilibrium  # noqa: E402
from mlg_ros import config as ros_config  # noqa: E402
from mlg_ros.messages import bounds, convert  # noqa: E402
from mlg_ros.nodes import compute, solver_node, sweep_node  # noqa: E402
from mlg_ros.nodes.solver_node import SERVICE_QOS, SolverNode  # noqa: E402
from mlg_ros.nodes.sweep_node import SweepNode, bag_path_inside  # noqa: E402

TIMEOUT = 30.0
Req = SolveEquilibrium.Request


# --- parameters ------------------------------------------------------------------------------------
def test_no_peer_can_change_the_nodes_parameters(capsys, inproc, solve_client):
    """A peer's SetParameters (bag directory, limits, tolerance, the served gear) is refused."""
    from rclpy.parameter_client import AsyncParameterClient

    ref = mlg_json(capsys, "solve", "--theta1", "40")
    attempts = {
        inproc.sweep: [("bag_directory", "/"), ("bag_directory", "../.."), ("family.max_members", 100_000),
                       ("continuation.max_steps", 1_000_000), ("gear.m_wheel", 2000.0), ("record", False)],
        inproc.solver: [("newton.tolerance", 1.0), ("gear.m_wheel", 2000.0), ("newton.max_iterations", 1)],
    }  # fmt: skip
    for node, changes in attempts.items():
        before = node.config
        peer = AsyncParameterClient(inproc.client, node.get_fully_qualified_name())
        assert peer.wait_for_services(timeout_sec=TIMEOUT)
        for name, value in changes:
            response = wait_future(peer.set_parameters([Parameter(name, value=value)]), TIMEOUT, "set_parameters")
            (result,) = response.results
            assert not result.successful and "read-only" in result.reason, (name, result.reason)
            assert node.describe_parameter(name).read_only
        assert node.config is before  # the node's configuration object was never rebuilt
    response = solve_client(Req(theta1=math.radians(40)))
    assert response.success and response.state.actuator_force == pytest.approx(ref["actuator_force"], rel=1e-12)


def test_bad_start_values_are_refused_with_the_reason(ros_context, tmp_path):
    with pytest.raises(InvalidParameterValueException, match=r"newton.tolerance|1e-06"):
        SolverNode(context=ros_context, node_name="bad_tol", parameter_overrides=[Parameter("newton.tolerance", value=1.0)])
    with pytest.raises(InvalidParameterValueException, match="gear.m_wheel"):
        SolverNode(context=ros_context, node_name="bad_mass", parameter_overrides=[Parameter("gear.m_wheel", value=1e200)])
    with pytest.raises(ValueError, match="gear.l3"):  # within the range, but no gear has a negative length
        SolverNode(context=ros_context, node_name="bad_gear", parameter_overrides=[Parameter("gear.l3", value=-1.0)])
    with pytest.raises(ValueError, match="bag_directory"):
        SweepNode(context=ros_context, node_name="bad_bags", parameter_overrides=[Parameter("bag_directory", value=" ")])
    root = tmp_path / "bags"
    assert bag_path_inside(str(root), "20261216T000000.000000Z_branch").parent == root.resolve()
    for run_id in ("../escape", "/etc", "a/../../b", ".."):
        with pytest.raises(ValueError, match="not directly inside bag_directory"):
            bag_path_inside(str(root), run_id)


def test_the_shipped_params_file_has_every_parameter_and_is_loaded(ros_context, tmp_path):
    text = ros_config.PARAMS_FILE.read_text()
    assert text == ros_config.params_yaml()  # the shipped file is what the specifications give
    for spec in solver_node.SOLVER_PARAMETERS + sweep_node.SWEEP_PARAMETERS:
        assert f"    {spec.name}: " in text, spec.name
    ns = "/mlg_params_test"
    edited = tmp_path / "mlg.yaml"
    edited.write_text(text.replace("    gear.m_wheel: 400.0", "    gear.m_wheel: 450.0")
                      .replace("    newton.max_iterations: 30", "    newton.max_iterations: 12"))  # fmt: skip
    args = ["--ros-args", "--params-file", str(edited)]
    solver = SolverNode(context=ros_context, namespace=ns, cli_args=args)
    sweep = SweepNode(context=ros_context, namespace=ns, cli_args=args,
                      parameter_overrides=[Parameter("bag_directory", value=str(tmp_path))])  # fmt: skip
    try:
        assert solver.config.gear.m_wheel == 450.0 and solver.config.newton_max_iterations == 12
        assert sweep.config.gear.m_wheel == 450.0 and sweep.config.bag_directory == str(tmp_path.resolve())
    finally:
        solver.destroy_node()
        sweep.destroy_node()
    edited.write_text(text.replace("    newton.tolerance: 1e-10", "    newton.tolerance: 0.5"))
    with pytest.raises(InvalidParameterValueException):
        SolverNode(context=ros_context, namespace=ns, node_name="mlg_solver", cli_args=args)


# --- honest results --------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["m2", "m3", "m4", "m5", "gravity", "m_wheel", "l1", "flow_speed"])
def test_absurd_values_are_refused_with_the_bound(solve_client, name):
    response = solve_client(Req(theta1=0.7, override_names=[name], override_values=[1e200]))
    b = bounds.bound(convert.aliases.ALIASES[name])
    assert not response.success and name in response.message and b.text() in response.message, response.message


def test_ten_g_is_accepted_and_scales_the_gravity_force(capsys, solve_client):
    """Only gravity loads the default gear: F_act is linear in g (virtual work), so 10 g = 10 x."""
    one = solve_client(Req(theta1=0.7))
    g = convert.GearParams().gravity
    ten = solve_client(Req(theta1=0.7, override_names=["gravity"], override_values=[10 * g]))
    assert one.success and ten.success, ten.message
    assert ten.state.actuator_force == pytest.approx(10 * one.state.actuator_force, rel=1e-9)
    assert math.isfinite(ten.state.residual_norm)


def test_request_sizes_are_bounded(solve_client):
    many = solve_client(Req(theta1=0.7, override_names=["m2"] * 100_000, override_values=[1.0] * 100_000))
    assert not many.success and f"at most {bounds.MAX_OVERRIDES}" in many.message and "override_names" in many.message
    long = solve_client(Req(theta1=0.7, override_names=["x" * 10_000], override_values=[1.0]))
    assert not long.success and "override_names[0]" in long.message and str(bounds.MAX_NAME_LENGTH) in long.message
    stays = solve_client(Req(theta1=0.7, sidestays=[Sidestay()] * 50))
    assert not stays.success and "sidestays" in stays.message


def test_success_means_finite_numbers_within_tolerance():
    eq, state = compute.solve_equilibrium(compute.GearParams(), 0.7)
    assert compute.honest_outcome(eq, state) == (True, eq.message)
    nan_state = compute.gear_state(eq.params, eq.z * math.nan, state.state_names, True)
    ok, message = compute.honest_outcome(eq, nan_state)
    assert not ok and "non-finite" in message


# --- no starvation, nothing lost -------------------------------------------------------------------
def test_slow_requests_do_not_hold_up_fast_ones(inproc, solve_client, monkeypatch):
    """Six MODE_FORCE requests held inside the solver (its slow pool full, four more queued behind
    it): a MODE_THETA request sent after them is answered while they are all still pending."""
    real = compute.solve_equilibrium
    release = threading.Event()
    entered = threading.Semaphore(0)

    def solve(params, theta1, *, mode="theta", **kw):
        if mode == "force":
            entered.release()
            assert release.wait(TIMEOUT)
        return real(params, theta1, mode=mode, **kw)

    monkeypatch.setattr(compute, "solve_equilibrium", solve)
    client = inproc.solve_client
    slow = [client.call_async(Req(mode=Req.MODE_FORCE, theta1=1.0, actuator_force=2e5)) for _ in range(6)]
    try:
        for _ in range(inproc.solver.config.slow_workers):
            assert entered.acquire(timeout=TIMEOUT), "the slow requests never started"
        fast = wait_future(client.call_async(Req(theta1=0.7)), TIMEOUT, "the fast response behind the slow ones")
        assert fast.success and not any(f.done() for f in slow)
    finally:
        release.set()
    assert all(wait_future(f, TIMEOUT, "a slow response").success for f in slow)


def test_force_mode_follows_the_cli_rule_and_lists_other_roots_on_request(capsys, solve_client):
    ref = mlg_json(capsys, "solve", "--theta1", "60", "--force", "200000", "--other-roots")
    plain = solve_client(Req(mode=Req.MODE_FORCE, theta1=math.radians(60), actuator_force=2e5))
    assert plain.success and math.degrees(plain.state.theta1) == pytest.approx(ref["theta1_deg"], abs=1e-10)
    assert list(plain.other_theta1) == [] and "other equilibria" not in plain.message
    asked = solve_client(Req(mode=Req.MODE_FORCE, theta1=math.radians(60), actuator_force=2e5, other_roots=True))
    assert [math.degrees(t) for t in asked.other_theta1] == pytest.approx(ref["other_theta1_deg"], abs=1e-10)
    assert len(asked.other_theta1) == 2


def test_sixteen_clients_with_eight_in_flight_lose_no_response(inproc):
    import rclpy

    from _ros_helpers import Spinner

    clients_node = rclpy.create_node("mlg_test_load", namespace=inproc.ns, context=inproc.context)
    clients = [clients_node.create_client(SolveEquilibrium, f"{inproc.ns}/solve_equilibrium", qos_profile=SERVICE_QOS)
               for _ in range(16)]  # fmt: skip
    spinner = Spinner(inproc.context, [clients_node], threads=2)
    per_client, window = 24, 8
    done = {k: [] for k in range(16)}
    lock = threading.Lock()
    try:
        for c in clients:
            assert c.wait_for_service(timeout_sec=TIMEOUT)
        sent = {k: 0 for k in range(16)}

        def send(k):
            i = sent[k]
            if i >= per_client:
                return
            sent[k] = i + 1
            theta = math.radians(5 + 80 * ((k * per_client + i) * 0.6180339887 % 1.0))
            clients[k].call_async(Req(theta1=theta)).add_done_callback(lambda f, k=k: finished(k, f))

        def finished(k, future):
            with lock:
                done[k].append(future.result())
                send(k)

        with lock:
            for k in range(16):
                for _ in range(window):
                    send(k)
        wait_for(lambda: sum(len(v) for v in done.values()) == 16 * per_client, 60.0, "every response")
    finally:
        spinner.close()
    responses = [r for v in done.values() for r in v]
    assert len(responses) == 16 * per_client and all(r.success for r in responses)


def test_feedback_and_points_are_reliable(inproc, sweep_client):
    live = inproc.received["points"]
    wait_for(lambda: inproc.sweep.points_publisher.get_subscription_count() >= 1, TIMEOUT, "the subscriber")
    n0 = len(live)
    status, result, feedback = run_goal(sweep_client, Sweep.Goal())
    assert status == GoalStatus.STATUS_SUCCEEDED and result.n_points > 50
    # one feedback per point, each received, in order (plus the phase and branch messages); the
    # result and the feedback come on different channels: feedback may still be arriving
    def per_point():
        return [fb.points_done for fb in list(feedback) if fb.phase == "continuation"]

    wait_for(lambda: len(per_point()) >= result.n_points, TIMEOUT, "every point's feedback")
    per_point = per_point()
    assert per_point == list(range(1, result.n_points + 1))
    wait_for(lambda: len(live) >= n0 + result.n_points, TIMEOUT, "every point on the topic")
    mine = [p for p in live[n0:] if p.run_id == result.summaries[0].run_id]
    assert [p.index for p in mine] == list(range(result.n_points))


def test_goal_size_is_bounded_before_acceptance_and_results_do_not_repeat_points(inproc, sweep_client):
    config = inproc.sweep.config
    members = config.max_points // config.max_steps + 1  # one member too many (926 were accepted before)
    step = 0.001
    too_big = Sweep.Goal(kind=Sweep.Goal.KIND_FAMILY_B, parameter_from=0.2, parameter_to=0.2 + step * (members - 1),
                         parameter_step=step)  # fmt: skip
    assert compute.SweepSpec("family_b", parameter_from=too_big.parameter_from, parameter_to=too_big.parameter_to,
                             parameter_step=step).branches_total() == members  # fmt: skip
    assert not send_goal(sweep_client, too_big).accepted
    assert not send_goal(sweep_client, Sweep.Goal(result_points=sweep_node.MAX_RESULT_POINTS + 1)).accepted
    # by default a result carries summaries and folds, not the points (on the topic and in the bag)
    status, result, _ = run_goal(sweep_client, Sweep.Goal(theta1_from=1.2, theta1_to=0.6))
    assert status == GoalStatus.STATUS_SUCCEEDED and len(result.points) == 0 and result.n_points > 10
    assert result.summaries[0].n_points == result.n_points and result.bag_path
    status, capped, _ = run_goal(sweep_client, Sweep.Goal(theta1_from=1.2, theta1_to=0.6, result_points=5))
    assert [p.index for p in capped.points] == [0, 1, 2, 3, 4] and capped.n_points == result.n_points


# --- network ---------------------------------------------------------------------------------------
def _udp_addresses(pid) -> list[str]:
    """Local addresses of the UDP and TCP sockets the process ``pid`` holds (from /proc)."""
    fd_dir = Path(f"/proc/{pid}/fd")
    inodes = set()
    for fd in fd_dir.iterdir():
        try:
            target = fd.readlink().as_posix()
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table in ("udp", "udp6", "tcp", "tcp6"):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                ip = fields[1].split(":")[0]
                out.append(socket.inet_ntoa(struct.pack("<I", int(ip, 16))) if len(ip) == 8 else ip)
    return out


def test_nodes_bind_udp_on_loopback_only(inproc, ros_domain, tmp_path):
    mine = _udp_addresses("self")  # this process: both nodes and the clients, with the shipped profile
    assert mine and set(mine) == {"127.0.0.1"}, mine
    env = ros_subprocess_env(ros_domain, tmp_path / "ros_log")
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(ros_config.LOOPBACK_PROFILE)
    proc = NodeProcess([ros2_run_executable("mlg_ros", "solver_node"), "--ros-args", "-r", f"__ns:={inproc.ns}/net"],
                       env, tmp_path, tmp_path / "solver.log")  # fmt: skip
    try:
        client = inproc.client.create_client(SolveEquilibrium, f"{inproc.ns}/net/solve_equilibrium")
        assert client.wait_for_service(timeout_sec=TIMEOUT), proc.log()
        addresses = _udp_addresses(proc.pid)
        assert addresses and set(addresses) == {"127.0.0.1"}, addresses
    finally:
        proc.stop()  # (a clean exit on SIGINT is tested in test_signals.py)


def test_loopback_flag_selects_the_profile(monkeypatch):
    for name in ("FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.delenv(name, raising=False)
    argv = ros_config.take_loopback_flag(["sweep_node", "--loopback", "--ros-args", "-p", "record:=false"])
    assert argv == ["sweep_node", "--ros-args", "-p", "record:=false"]
    import os

    assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(ros_config.LOOPBACK_PROFILE)
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"


# --- fuzz ------------------------------------------------------------------------------------------
def test_fuzz_2000_hostile_requests_in_process(inproc):
    """Straight into the service callback (no DDS): every response is a result with a reason, a
    success is a finite converged state, and the node answers the reference request afterwards."""
    solver = inproc.solver
    rng = random.Random(20261216)
    reference = solver.answer(Req(theta1=0.7), SolveEquilibrium.Response())
    failures = 0
    for _ in range(2000):
        response = solver.answer(hostile_request(rng), SolveEquilibrium.Response())
        assert isinstance(response.message, str) and response.message
        if response.success:
            s = response.state
            numbers = [s.theta1, s.actuator_force, s.actuator_length, s.unlock_force, s.residual_norm,
                       *s.state_values, *(getattr(q, c) for q in s.joints for c in "xyz")]  # fmt: skip
            assert s.converged and all(math.isfinite(x) for x in numbers), response.message
            assert s.residual_norm < 1e-3  # SI 2-norm of the residuals at a converged point
        else:
            failures += 1
            assert ": " in response.message and "internal error" not in response.message, response.message
    assert failures > 1200  # mostly hostile
    again = solver.answer(Req(theta1=0.7), SolveEquilibrium.Response())
    assert again.success and again.state.actuator_force == reference.state.actuator_force
