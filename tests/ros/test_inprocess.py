"""solver_node and sweep_node in one process (a private context, executors in a thread).

The service returns the numbers of ``mlg solve``, the action the branch of ``mlg branch`` (and the
fold curve of ``mlg fold-curve``); a live subscriber sees every point; feedback arrives;
cancellation stops a sweep and leaves a valid bag that decodes to the points the action returned;
bad requests and goals get messages naming the field and never stop the nodes.
"""

from __future__ import annotations

import math
import random

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mlg_msgs")

from _ros_helpers import (  # noqa: E402
    assert_close, assert_same_equilibrium, mcap_ros2_messages, mlg_json, rosbags_messages, run_goal,
    same_point, send_goal, wait_for, wait_future,
)
from action_msgs.msg import GoalStatus  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from mlg_msgs.action import Sweep  # noqa: E402
from mlg_ros.client.fuzz import hostile_request  # noqa: E402
from mlg_msgs.msg import ActuatorGeometry, Fold  # noqa: E402
from mlg_msgs.srv import SolveEquilibrium  # noqa: E402
from mlg_ros.bags.layout import resolve_bag  # noqa: E402
from mlg_ros.nodes import compute  # noqa: E402
from mlg_solver.analysis.equilibrium import unlock_no_work_angle  # noqa: E402
from mlg_solver.gears.params import GearParams  # noqa: E402

TIMEOUT = 30.0
ALL_POINTS = 10000  # goal.result_points: the result carries every point of these goals
Req = SolveEquilibrium.Request


@pytest.fixture(scope="module")
def live(inproc):
    """What the subscriber to the sweep node's three topics received, discovered before any goal."""
    for pub in (inproc.sweep.points_publisher, inproc.sweep.folds_publisher, inproc.sweep.summary_publisher):
        wait_for(lambda pub=pub: pub.get_subscription_count() >= 1, TIMEOUT, f"a subscriber on {pub.topic_name}")
    return inproc.received


# --- service -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "cli_args, request_fields",
    [
        (["--theta1", "40"], dict(theta1=math.radians(40))),
        (["--theta1", "60", "--force", "200000"],
         dict(mode=Req.MODE_FORCE, theta1=math.radians(60), actuator_force=2e5)),
        (["--theta1", "89.5", "--start-point"], dict(mode=Req.MODE_START_POINT, theta1=math.radians(89.5))),
        (["--theta1", "30", "--psi-d", "20", "--b", "0.4", "--unlock-force", "1500", "--set", "m_wheel=450",
          "--set", "A=0.62,1.36,0.25", "--set", "flow_speed=60"],
         dict(theta1=math.radians(30), unlock_force=1500.0, actuator=ActuatorGeometry(b=0.4, psi_d=math.radians(20)),
              override_names=["m_wheel", "hardpoint_a.x", "hardpoint_a.y", "hardpoint_a.z", "flow_speed"],
              override_values=[450.0, 0.62, 1.36, 0.25, 60.0])),
        (["--theta1", "90"], dict(theta1=math.pi / 2)),  # at the dead point: success false, force NaN
    ],
    ids=["theta", "force", "start_point", "overrides", "dead_point"],
)  # fmt: skip
def test_service_returns_the_numbers_of_mlg_solve(capsys, solve_client, cli_args, request_fields):
    ref = mlg_json(capsys, "solve", *cli_args)
    response = solve_client(Req(**request_fields))
    assert_same_equilibrium(response, ref)
    assert response.message and (response.success or ref["reason"] in response.message)
    assert response.parameters.l1 == 2.9
    if "actuator" in request_fields:
        assert response.parameters.actuator.b == 0.4 and response.parameters.m_wheel == 450.0


def test_parameters_are_declared_read_only_and_used(capsys, inproc, solve_client):
    solver = inproc.solver
    assert solver.get_parameter("gear.l1").value == 2.9
    assert solver.get_parameter("gear.hardpoint_a").value == pytest.approx([0.61878433, 1.35897094, 0.25376302])
    assert "[m]" in solver.describe_parameter("gear.l1").description
    assert solver.get_parameter("newton.tolerance").value == 1e-10
    for name, value in (("gear.l1", 3.0), ("gear.hardpoint_a", [0.6, 1.3, 0.2]), ("newton.max_iterations", 5)):
        result = solver.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and "read-only" in result.reason and name in result.reason
    assert solver.config.gear.L1 == 2.9
    assert_same_equilibrium(solve_client(Req(theta1=math.radians(40))), mlg_json(capsys, "solve", "--theta1", "40"))
    sweep = inproc.sweep
    assert sweep.get_parameter("bag_directory").value == str(inproc.bags)
    assert sweep.config.bag_directory == str(inproc.bags.resolve())
    assert not sweep.set_parameters([Parameter("max_concurrent_goals", value=1)])[0].successful


EXPECTED_FAILURES = [
    (dict(theta1=math.nan), "theta1"),
    (dict(theta1=math.inf), "theta1"),
    (dict(theta1=-1e308), "theta1"),
    (dict(theta1=2.0), "theta1"),
    (dict(mode=3, theta1=0.5), "mode"),
    (dict(mode=Req.MODE_FORCE, theta1=0.5, actuator_force=math.nan), "actuator_force"),
    (dict(mode=Req.MODE_FORCE, theta1=0.5, actuator_force=1e12), "no equilibrium"),
    (dict(theta1=0.5, unlock_force=math.inf), "unlock_force"),
    (dict(theta1=0.5, actuator=ActuatorGeometry(psi_d=-0.2)), "actuator.psi_d"),
    (dict(theta1=0.5, actuator=ActuatorGeometry(a=math.nan)), "actuator.a"),
    (dict(theta1=0.5, override_names=["l3"], override_values=[0.0]), "l3"),
    (dict(theta1=0.5, override_names=["m2"], override_values=[-5.0]), "m2"),
    (dict(theta1=0.5, override_names=["l4"], override_values=[1e300]), "lockstay"),
    (dict(theta1=0.5, override_names=["hardpoint_a.y"], override_values=[50.0]), "sidestay"),
    (dict(theta1=0.5, override_names=["gravity"], override_values=[0.0]), "gravity"),
    (dict(theta1=0.5, override_names=["moment"], override_values=[math.nan]), "override_values[0] (moment)"),
    (dict(theta1=0.5, override_names=["psi_d"], override_values=[0.1]), "override_names[0]"),
    (dict(theta1=0.5, override_names=["l1"], override_values=[]), "override_values"),
    (dict(mode=Req.MODE_START_POINT, theta1=0.5, override_names=["moment"], override_values=[10.0]), "moment"),
    (dict(mode=Req.MODE_START_POINT, theta1=unlock_no_work_angle(GearParams())), "unlock_no_work"),
]


def test_bad_requests_get_messages_and_the_node_keeps_serving(capsys, inproc, solve_client):
    ref = mlg_json(capsys, "solve", "--theta1", "40")
    for fields, expected in EXPECTED_FAILURES:
        response = solve_client(Req(**fields))
        assert not response.success, (fields, response.message)
        assert expected in response.message, (fields, response.message)
    rng = random.Random(20261214)
    failures = 0
    for _ in range(150):
        response = solve_client(hostile_request(rng))
        assert isinstance(response.message, str) and response.message
        if not response.success:
            failures += 1
            assert ": " in response.message  # "<reason or field>: <why>"
        else:
            assert response.state.converged and math.isfinite(response.state.theta1)
    assert failures > 100  # the fuzz is mostly invalid input
    assert inproc.solver.context.ok()
    assert_same_equilibrium(solve_client(Req(theta1=math.radians(40))), ref)


# --- action --------------------------------------------------------------------------------------
def test_branch_sweep_is_mlg_branch_streamed_and_recorded(capsys, inproc, live, sweep_client):
    ref = mlg_json(capsys, "branch")
    n_live = len(live["points"])
    status, result, feedback = run_goal(sweep_client, Sweep.Goal(result_points=ALL_POINTS))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    pts = result.points
    assert result.n_points == len(pts)
    assert len(pts) == ref["n_points"] == len(ref["points"])
    for p, r in zip(pts, ref["points"]):
        assert_close(r["theta1_deg"], math.degrees(p.theta1))
        assert_close(r["actuator_force"], p.actuator_force)
        assert_close(r["actuator_length"], p.actuator_length)
    assert [p.index for p in pts] == list(range(len(pts)))
    assert len(result.folds) == len(ref["folds"])
    for f, r in zip(result.folds, ref["folds"]):
        assert f.kind == {"maximum": Fold.KIND_MAXIMUM, "minimum": Fold.KIND_MINIMUM}[r["kind"]]
        assert_close(r["actuator_force"], f.actuator_force)
        assert_close(r["theta1_deg"], math.degrees(f.theta1))
    (summary,) = result.summaries
    assert_close(ref["metrics"]["peak_force"], summary.peak_force)
    assert_close(ref["metrics"]["efficiency"], summary.efficiency)
    assert_close(ref["metrics"]["work"], summary.work)
    assert summary.n_points == len(pts) and summary.n_folds == len(result.folds)
    assert all(len(p.state.state_values) == 39 and p.state.converged for p in pts)
    # the live subscriber received every point, in order (reliable, keep last 1000)
    wait_for(lambda: len(live["points"]) >= n_live + len(pts), TIMEOUT, "every point on the topic")
    got = live["points"][n_live:]
    assert len(got) == len(pts) and all(same_point(a, b) for a, b in zip(got, pts))
    wait_for(lambda: any(s.run_id == summary.run_id for s in live["summaries"]), TIMEOUT, "the summary on the topic")
    assert feedback and feedback[-1].points_done <= len(pts)
    done = [fb.points_done for fb in feedback]
    assert done == sorted(done) and any(fb.phase == "continuation" for fb in feedback)
    # the bag: both readers decode the points the action returned; metadata names the parameters
    assert result.bag_path.startswith(str(inproc.bags)) and result.bag_path.endswith("_branch")  # the run directory
    mcap = resolve_bag(result.bag_path).mcap
    for decoded in (mcap_ros2_messages(mcap), rosbags_messages(result.bag_path)):
        bag_points = [m for t, m, _ in decoded if t == inproc.points_topic]
        assert len(bag_points) == len(pts) and all(same_point(a, b) for a, b in zip(bag_points, pts))
        assert len([m for t, m, _ in decoded if t == inproc.folds_topic]) == len(result.folds)
    with open(mcap, "rb") as f:
        metadata = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    run = metadata["mlg_run"]
    assert run["kind"] == "branch" and run["run_id"] == summary.run_id and run["gear.l1"] == "2.9"
    assert float(run["gear.actuator.psi_d"]) == pytest.approx(math.radians(6)) and "parameters_json" in run
    # the resolved gear, in the canonical names of gear files, is the gear the run used
    from mlg_solver.gears.gearfile import gear_from_toml_text
    from mlg_solver.gears.params import GearParams

    assert gear_from_toml_text(run["gear_toml"]) == GearParams()
    assert "serialized_metadata" in metadata["rosbag2"]


def test_family_and_fold_curve_sweeps(capsys, inproc, sweep_client):
    goal = Sweep.Goal(kind=Sweep.Goal.KIND_FAMILY_PSI_D, parameter_from=math.radians(5), parameter_to=math.radians(10),
                      parameter_step=math.radians(5), result_points=ALL_POINTS)  # two members  # fmt: skip
    status, result, feedback = run_goal(sweep_client, goal)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    assert [s.parameter_value for s in result.summaries] == pytest.approx([math.radians(v) for v in (5, 10)])
    run_id = result.summaries[0].run_id.rsplit("/", 1)[0]
    assert [s.run_id for s in result.summaries] == [f"{run_id}/{k}" for k in range(2)]
    assert feedback[-1].branches_total == 2
    member = [p for p in result.points if p.run_id == f"{run_id}/1"]
    ref = mlg_json(capsys, "branch", "--psi-d", "10")
    assert [p.actuator_force for p in member] == pytest.approx([r["actuator_force"] for r in ref["points"]], rel=1e-12)

    goal = Sweep.Goal(kind=Sweep.Goal.KIND_FOLD_CURVE, parameter_from=math.radians(6), parameter_to=math.radians(40),
                      fold_parameter=Sweep.Goal.FOLD_PARAMETER_PSI_D, fold_kind=Sweep.Goal.FOLD_KIND_MAXIMUM,
                      result_points=ALL_POINTS)  # fmt: skip
    status, result, _ = run_goal(sweep_client, goal)
    ref = mlg_json(capsys, "fold-curve", "--vary", "psi_d", "--from", "6", "--to", "40")
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    assert len(result.points) == ref["n_points"]
    for p, r in zip(result.points, ref["points"]):
        assert p.parameter_name == "psi_d"
        assert_close(r["psi_d_deg"], math.degrees(p.parameter_value))
        assert_close(r["theta1_deg"], math.degrees(p.theta1))
        assert_close(r["actuator_force"], p.actuator_force)
    assert ref["end"]["message"] in result.message and len(result.summaries) == 1


def test_cancel_stops_the_sweep_and_leaves_a_valid_bag(inproc, live, sweep_client):
    goal = Sweep.Goal(kind=Sweep.Goal.KIND_FAMILY_PSI_D, parameter_from=math.radians(1), parameter_to=math.radians(60),
                      parameter_step=math.radians(1), result_points=ALL_POINTS)  # 60 branches: longer than the test  # fmt: skip
    n_live = len(live["points"])
    handle = send_goal(sweep_client, goal)
    assert handle.accepted
    wait_for(lambda: len(live["points"]) >= n_live + 20, TIMEOUT, "20 points of the long sweep")
    cancel = wait_future(handle.cancel_goal_async(), TIMEOUT, "the cancel response")
    assert len(cancel.goals_canceling) == 1
    response = wait_future(handle.get_result_async(), TIMEOUT, "the result after cancelling")
    result = response.result
    assert response.status == GoalStatus.STATUS_CANCELED and not result.success
    # the live count may include late points of an earlier goal: the result has some, not all, of 60 branches
    assert "cancelled" in result.message and 1 <= len(result.points) < 60 * 100
    with open(resolve_bag(result.bag_path).mcap, "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary().statistics.message_count >= len(result.points)  # footer and index written
    bag_points = [m for t, m, _ in mcap_ros2_messages(resolve_bag(result.bag_path).mcap) if t == inproc.points_topic]
    assert len(bag_points) == len(result.points) and all(same_point(a, b) for a, b in zip(bag_points, result.points))


def test_an_exception_in_a_run_aborts_it_and_closes_the_bag(inproc, sweep_client, monkeypatch):
    real = compute.run_sweep

    def failing(spec, emit, should_stop):
        seen = []

        def emit_then_fail(event):
            emit(event)
            if isinstance(event, compute.SweepPoint):
                seen.append(event)
                if len(seen) == 12:
                    raise RuntimeError("boom")

        return real(spec, emit_then_fail, should_stop)

    monkeypatch.setattr(compute, "run_sweep", failing)
    status, result, _ = run_goal(sweep_client, Sweep.Goal(result_points=ALL_POINTS))
    assert status == GoalStatus.STATUS_ABORTED and not result.success
    assert result.message == "internal error (RuntimeError): boom" and len(result.points) == 12
    with open(resolve_bag(result.bag_path).mcap, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == 12  # closed, with its footer
    monkeypatch.undo()
    status, result, _ = run_goal(sweep_client, Sweep.Goal(theta1_from=1.2, theta1_to=1.0))
    assert status == GoalStatus.STATUS_SUCCEEDED


def test_bad_goals_are_aborted_with_the_field_and_busy_goals_rejected(inproc, sweep_client):
    bad = Sweep.Goal(kind=Sweep.Goal.KIND_FAMILY_PSI_D, parameter_from=0.1, parameter_to=2.0, parameter_step=0.1)
    status, result, _ = run_goal(sweep_client, bad)
    assert status == GoalStatus.STATUS_ABORTED and not result.success
    assert result.message.startswith("bad goal: parameter_to") and not result.bag_path
    bad = Sweep.Goal(override_names=["l2"], override_values=[-1.0])
    status, result, _ = run_goal(sweep_client, bad)
    assert status == GoalStatus.STATUS_ABORTED and "l2" in result.message
    sweep = inproc.sweep
    assert sweep.config.max_concurrent_goals == 2
    long = Sweep.Goal(kind=Sweep.Goal.KIND_FAMILY_B, parameter_from=0.2, parameter_to=1.0, parameter_step=0.01)
    running = [send_goal(sweep_client, long) for _ in range(2)]
    assert all(h.accepted for h in running)
    wait_for(lambda: sweep.active_runs() >= 2, TIMEOUT, "two goals to run")
    assert not send_goal(sweep_client, Sweep.Goal()).accepted  # a third one while two run
    for handle in running:
        wait_future(handle.cancel_goal_async(), TIMEOUT, "the cancel response")
        assert wait_future(handle.get_result_async(), TIMEOUT, "the result").status == GoalStatus.STATUS_CANCELED
    status, result, _ = run_goal(sweep_client, Sweep.Goal(theta1_from=1.2, theta1_to=1.0))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success
