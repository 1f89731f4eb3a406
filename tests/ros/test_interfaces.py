"""Tests of the mlg_msgs interface package (msg_defs/), as installed into the environment.

Skipped as a whole when rclpy or mlg_msgs cannot be imported (scripts/bootstrap.sh installs
both). The colcon build test is marked ``slow`` (about a minute on 2 cores) and is skipped when
colcon is not installed (``scripts/bootstrap.sh --with-colcon``).
"""

import array
import json
import os
import random
import sys
from pathlib import Path

import pytest

# Catch wrong field types in every message built while these tests run. The flag is read when a
# message module is first imported, so the messages below also pass check_fields=True.
os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

rclpy = pytest.importorskip("rclpy")
mlg_msgs = pytest.importorskip("mlg_msgs")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from mlg_msgs.action import Sweep  # noqa: E402
from mlg_msgs.msg import (  # noqa: E402
    ActuatorGeometry,
    BranchPoint,
    BranchSummary,
    Fold,
    GearParameters,
    GearState,
    Sidestay,
)
from mlg_msgs.srv import SolveEquilibrium  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
MSG_DEFS = REPO / "msg_defs"

MESSAGES = ["ActuatorGeometry", "Sidestay", "GearParameters", "GearState", "BranchPoint", "Fold", "BranchSummary"]
SERVICES = ["SolveEquilibrium"]
ACTIONS = ["Sweep"]

POINT = "geometry_msgs/Point"
D = "double"

# The interface contract: field names, in order, and their types.
EXPECTED_FIELDS = {
    ActuatorGeometry: {"a": D, "b": D, "psi_d": D},
    Sidestay: {
        "hardpoint_a": POINT,
        "hardpoint_b": POINT,
        "hardpoint_e": POINT,
        **{f"l{i}": D for i in range(2, 6)},
        **{f"m{i}": D for i in range(2, 6)},
        "other_lock_knee": "boolean",
        "unlock_force": D,
    },
    GearParameters: {
        **{f"l{i}": D for i in range(1, 6)},
        **{f"m{i}": D for i in range(1, 6)},
        "m_wheel": D,
        "hardpoint_a": POINT,
        "hardpoint_b": POINT,
        "hardpoint_e": POINT,
        "actuator": "mlg_msgs/ActuatorGeometry",
        "unlock_force": D,
        "moment": D,
        "cd_strut": D,
        "cd_wheel": D,
        "strut_diameter": D,
        "wheel_radius": D,
        "flow_angle": D,
        "flow_speed": D,
        "air_density": D,
        "gravity": D,
        "other_lock_knee": "boolean",
        "sidestays": "sequence<mlg_msgs/Sidestay>",
    },
    GearState: {
        "theta1": D,
        **{f"joint_{j}": POINT for j in "oabcde"},
        **{f"theta{i}": D for i in range(2, 6)},
        "sidestay_normal": "geometry_msgs/Vector3",
        "actuator_force": D,
        "actuator_length": D,
        "unlock_force": D,
        "joint_names": "sequence<string>",
        "joints": "sequence<geometry_msgs/Point>",
        "state_names": "sequence<string>",
        "state_values": "sequence<double>",
        "residual_norm": D,
        "converged": "boolean",
    },
    BranchPoint: {
        "stamp": "builtin_interfaces/Time",
        "run_id": "string",
        "index": "uint32",
        "parameter_name": "string",
        "parameter_value": D,
        "theta1": D,
        "actuator_force": D,
        "actuator_length": D,
        "unlock_force": D,
        "state": "mlg_msgs/GearState",
    },
    Fold: {
        "kind": "uint8",
        "run_id": "string",
        "parameter_name": "string",
        "parameter_value": D,
        "theta1": D,
        "actuator_force": D,
        "actuator_length": D,
        "theta1_lo": D,
        "theta1_hi": D,
        "index_lo": "uint32",
        "index_hi": "uint32",
        "located": "boolean",
    },
    BranchSummary: {
        "run_id": "string",
        "parameter_name": "string",
        "parameter_value": D,
        "peak_force": D,
        "peak_kind": "uint8",
        "peak_theta1": D,
        "efficiency": D,
        "stroke": D,
        "work": D,
        "theta1_start": D,
        "theta1_end": D,
        "actuator_length_min": D,
        "actuator_length_max": D,
        "n_points": "uint32",
        "n_folds": "uint32",
        "stop_reason": "string",
        "gear_toml": "string",
    },
    SolveEquilibrium.Request: {
        "mode": "uint8",
        "theta1": D,
        "actuator_force": D,
        "unlock_force": D,
        "actuator": "mlg_msgs/ActuatorGeometry",
        "override_names": "sequence<string>",
        "override_values": "sequence<double>",
        "other_lock_knee": "boolean",
        "gear_toml": "string",
        "sidestays": "sequence<mlg_msgs/Sidestay>",
        "other_roots": "boolean",
    },
    SolveEquilibrium.Response: {
        "success": "boolean",
        "message": "string",
        "state": "mlg_msgs/GearState",
        "parameters": "mlg_msgs/GearParameters",
        "other_theta1": "sequence<double>",
    },
    Sweep.Goal: {
        "kind": "uint8",
        "actuator": "mlg_msgs/ActuatorGeometry",
        "override_names": "sequence<string>",
        "override_values": "sequence<double>",
        "other_lock_knee": "boolean",
        "gear_toml": "string",
        "sidestays": "sequence<mlg_msgs/Sidestay>",
        "theta1_from": D,
        "theta1_to": D,
        "unlock_mode": "uint8",
        "unlock_force": D,
        "parameter_from": D,
        "parameter_to": D,
        "parameter_step": D,
        "fold_parameter": "uint8",
        "fold_kind": "uint8",
        "result_points": "uint32",
    },
    Sweep.Result: {
        "success": "boolean",
        "message": "string",
        "points": "sequence<mlg_msgs/BranchPoint>",
        "n_points": "uint32",
        "folds": "sequence<mlg_msgs/Fold>",
        "summaries": "sequence<mlg_msgs/BranchSummary>",
        "bag_path": "string",
        "parameters": "mlg_msgs/GearParameters",
        "interrupted": "boolean",
    },
    Sweep.Feedback: {
        "points_done": "uint32",
        "branches_done": "uint32",
        "branches_total": "uint32",
        "current_theta1": D,
        "current_parameter": D,
        "phase": "string",
    },
}

EXPECTED_CONSTANTS = {
    Fold: {"KIND_MAXIMUM": 1, "KIND_MINIMUM": 2},
    BranchSummary: {"PEAK_FOLD_MAXIMUM": 1, "PEAK_RETRACTED_HOLD": 2, "PEAK_START": 3},
    SolveEquilibrium.Request: {"MODE_THETA": 0, "MODE_FORCE": 1, "MODE_START_POINT": 2},
    Sweep.Goal: {
        "KIND_BRANCH": 0,
        "KIND_FAMILY_PSI_D": 1,
        "KIND_FAMILY_B": 2,
        "KIND_FOLD_CURVE": 3,
        "UNLOCK_FIXED": 0,
        "UNLOCK_FROM_START_POINT": 1,
        "FOLD_PARAMETER_PSI_D": 1,
        "FOLD_PARAMETER_B": 2,
        "FOLD_KIND_MAXIMUM": 1,
        "FOLD_KIND_MINIMUM": 2,
    },
}


def _constants(msg_type):
    """The UPPER-case constants rosidl generated on a message class."""
    return {name: getattr(msg_type, name) for name in dir(msg_type) if name.isupper() and name != "SLOT_TYPES"}


def _prefix_of(module):
    """Install prefix holding a module installed as <prefix>/lib/pythonX.Y/site-packages/<pkg>."""
    return Path(module.__file__).resolve().parents[4]


def _sample_state():
    state = GearState(check_fields=True)
    state.theta1 = 1.2
    for i, name in enumerate("oabcde"):
        point = getattr(state, f"joint_{name}")
        point.x, point.y, point.z = 0.1 * i, -0.2 * i, 0.3 * i
    state.theta2, state.theta3, state.theta4, state.theta5 = 0.5, -1.5, 2.5, -3.5
    state.sidestay_normal.x, state.sidestay_normal.y, state.sidestay_normal.z = 0.6, 0.0, 0.8
    state.actuator_force = 2.3e5
    state.actuator_length = 0.61
    state.unlock_force = -12.5
    state.state_names = [f"x{i}" for i in range(39)]
    state.state_values = [0.25 * i - 3.0 for i in range(39)]
    state.residual_norm = 1.5e-11
    state.converged = True
    return state


def test_all_interfaces_import_and_construct():
    for msg_type in EXPECTED_FIELDS:
        msg = msg_type(check_fields=True)
        assert type(msg) is msg_type
    assert SolveEquilibrium.Request and SolveEquilibrium.Response
    assert Sweep.Goal and Sweep.Result and Sweep.Feedback
    # Action plumbing types are generated too (used by rclpy.action).
    assert Sweep.Impl.SendGoalService and Sweep.Impl.GetResultService and Sweep.Impl.FeedbackMessage


@pytest.mark.parametrize("msg_type", list(EXPECTED_FIELDS), ids=lambda t: t.__name__)
def test_fields_and_types(msg_type):
    assert msg_type.get_fields_and_field_types() == EXPECTED_FIELDS[msg_type]


@pytest.mark.parametrize("msg_type", list(EXPECTED_FIELDS), ids=lambda t: t.__name__)
def test_constants(msg_type):
    assert _constants(msg_type) == EXPECTED_CONSTANTS.get(msg_type, {})


def test_constant_values_agree_across_interfaces():
    assert Sweep.Goal.FOLD_KIND_MAXIMUM == Fold.KIND_MAXIMUM
    assert Sweep.Goal.FOLD_KIND_MINIMUM == Fold.KIND_MINIMUM


def test_defaults_are_the_zero_means_default_convention():
    request = SolveEquilibrium.Request(check_fields=True)
    assert request.mode == SolveEquilibrium.Request.MODE_THETA
    assert (request.actuator.a, request.actuator.b, request.actuator.psi_d) == (0.0, 0.0, 0.0)
    assert list(request.override_names) == [] and list(request.override_values) == []
    goal = Sweep.Goal(check_fields=True)
    assert goal.kind == Sweep.Goal.KIND_BRANCH and goal.unlock_mode == Sweep.Goal.UNLOCK_FIXED
    assert (goal.theta1_from, goal.theta1_to) == (0.0, 0.0)


def test_check_fields_rejects_wrong_types():
    state = GearState(check_fields=True)
    with pytest.raises(AssertionError):
        state.theta1 = "1.0"
    with pytest.raises(AssertionError):
        state.theta1 = 1  # an int is not a float64
    with pytest.raises(AssertionError):
        state.state_names = [1, 2]
    with pytest.raises(AssertionError):
        state.state_values = [1, 2]
    fold = Fold(check_fields=True)
    with pytest.raises(AssertionError):
        fold.kind = 256  # out of uint8 range
    with pytest.raises(AssertionError):
        GearState(check_fields=True, theta_1=1.0)  # misspelt field name
    state.state_values = [1.0, 2.0]
    assert isinstance(state.state_values, array.array) and state.state_values.typecode == "d"


def test_gear_state_serialization_round_trip():
    state = _sample_state()
    data = serialize_message(state)
    assert isinstance(data, bytes) and len(data) > 39 * 8
    back = deserialize_message(data, GearState)
    assert back == state
    assert back.joint_e.z == pytest.approx(1.5)
    assert list(back.state_names) == [f"x{i}" for i in range(39)]
    assert back.state_values[38] == 0.25 * 38 - 3.0
    assert back.converged is True


def test_nested_messages_serialization_round_trip():
    point = BranchPoint(check_fields=True, run_id="psi_d-0", index=7, parameter_name="psi_d",
                        parameter_value=0.1, theta1=1.0, actuator_force=1.0e5, state=_sample_state())
    point.stamp.sec, point.stamp.nanosec = 1_700_000_000, 500
    fold = Fold(check_fields=True, kind=Fold.KIND_MINIMUM, theta1_lo=1.5, theta1_hi=1.6,
                index_lo=3, index_hi=4, located=True)
    summary = BranchSummary(check_fields=True, peak_force=2.3e5, peak_kind=BranchSummary.PEAK_FOLD_MAXIMUM,
                            n_points=120, n_folds=2, stop_reason="reached theta1_to")
    result = Sweep.Result(check_fields=True, success=True, message="ok", points=[point, point],
                          folds=[fold], summaries=[summary], bag_path="bags/run.mcap")
    result.parameters.hardpoint_a.y = 1.35897094
    result.parameters.actuator.psi_d = 0.10471975511965977
    back = deserialize_message(serialize_message(result), Sweep.Result)
    assert back == result
    assert back.points[1].state.state_values[1] == -2.75
    assert back.folds[0].kind == Fold.KIND_MINIMUM
    assert back.parameters.actuator.psi_d == 0.10471975511965977


def test_installed_interface_files():
    share = _prefix_of(mlg_msgs) / "share" / "mlg_msgs"
    assert (share / "package.xml").is_file()
    index = _prefix_of(mlg_msgs) / "share" / "ament_index" / "resource_index"
    assert (index / "packages" / "mlg_msgs").is_file()
    for folder, names, ext in (("msg", MESSAGES, "msg"), ("srv", SERVICES, "srv"), ("action", ACTIONS, "action")):
        for name in names:
            text = share / folder / f"{name}.{ext}"
            assert text.is_file(), text
            source = MSG_DEFS / folder / f"{name}.{ext}"
            if source.is_file():  # installed text is the source's: the venv is not stale
                assert text.read_text() == source.read_text(), f"{text} differs from {source}: rerun bootstrap"
            description = json.loads((share / folder / f"{name}.json").read_text())
            hashes = {h["type_name"]: h["hash_string"] for h in description["type_hashes"]}
            own = f"mlg_msgs/{folder}/{name}"
            assert hashes[own].startswith("RIHS01_") and len(hashes[own]) == len("RIHS01_") + 64
            assert description["type_description_msg"]["type_description"]["type_name"] == own


def _ros_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv("ROS_LOCALHOST_ONLY", raising=False)
    if not os.environ.get("ROS_LOG_DIR"):
        monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))


def test_solve_equilibrium_service_round_trip(monkeypatch, tmp_path):
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    _ros_environment(monkeypatch, tmp_path)
    context = Context()
    rclpy.init(context=context, domain_id=random.randint(0, 101))
    nodes = []
    executor = None
    try:
        server = rclpy.create_node("mlg_test_solve_server", context=context)
        client_node = rclpy.create_node("mlg_test_solve_client", context=context)
        nodes = [server, client_node]

        def solve(request, response):
            response.success = True
            response.message = f"mode {request.mode}"
            response.state.theta1 = request.theta1
            response.state.actuator_force = 2.0 * request.actuator_force
            response.state.state_names = list(request.override_names)
            response.state.state_values = [2.0 * v for v in request.override_values]
            response.parameters.actuator = request.actuator
            return response

        server.create_service(SolveEquilibrium, "solve_equilibrium", solve)
        client = client_node.create_client(SolveEquilibrium, "solve_equilibrium")
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        assert client.wait_for_service(timeout_sec=15.0), "service not discovered"

        request = SolveEquilibrium.Request(check_fields=True)
        request.mode = SolveEquilibrium.Request.MODE_FORCE
        request.theta1 = 1.3
        request.actuator_force = 1.5e5
        request.actuator = ActuatorGeometry(check_fields=True, a=0.29, b=0.29, psi_d=0.1047)
        request.override_names = ["m_wheel", "hardpoint_a.y"]
        request.override_values = [450.0, 1.36]
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=15.0)
        assert future.done(), "no response within the timeout"
        response = future.result()
        assert response.success and response.message == "mode 1"
        assert response.state.theta1 == 1.3 and response.state.actuator_force == 3.0e5
        assert list(response.state.state_names) == ["m_wheel", "hardpoint_a.y"]
        assert list(response.state.state_values) == [900.0, 2.72]
        assert response.parameters.actuator.psi_d == 0.1047
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        context.try_shutdown()


def test_sweep_action_round_trip(monkeypatch, tmp_path):
    from rclpy.action import ActionClient, ActionServer
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    _ros_environment(monkeypatch, tmp_path)
    context = Context()
    rclpy.init(context=context, domain_id=random.randint(0, 101))
    nodes = []
    executor = None
    try:
        server_node = rclpy.create_node("mlg_test_sweep_server", context=context)
        client_node = rclpy.create_node("mlg_test_sweep_client", context=context)
        nodes = [server_node, client_node]

        def execute(goal_handle):
            goal = goal_handle.request
            feedback = Sweep.Feedback(points_done=1, branches_total=1, current_theta1=goal.theta1_from,
                                      phase="continuation")
            goal_handle.publish_feedback(feedback)
            goal_handle.succeed()
            point = BranchPoint(index=0, theta1=goal.theta1_from, actuator_force=1.0e5)
            fold = Fold(kind=Fold.KIND_MAXIMUM, theta1=1.0, located=True)
            return Sweep.Result(success=True, message=f"kind {goal.kind}", points=[point], folds=[fold])

        action_server = ActionServer(server_node, Sweep, "sweep", execute)
        action_client = ActionClient(client_node, Sweep, "sweep")
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        assert action_client.wait_for_server(timeout_sec=15.0), "action server not discovered"

        feedbacks = []
        goal = Sweep.Goal(check_fields=True, kind=Sweep.Goal.KIND_FAMILY_PSI_D, theta1_from=1.56, theta1_to=0.0,
                          parameter_from=0.0175, parameter_to=0.873, parameter_step=0.0175)
        send = action_client.send_goal_async(goal, feedback_callback=lambda msg: feedbacks.append(msg.feedback))
        executor.spin_until_future_complete(send, timeout_sec=15.0)
        assert send.done() and send.result().accepted
        result_future = send.result().get_result_async()
        executor.spin_until_future_complete(result_future, timeout_sec=15.0)
        assert result_future.done(), "no result within the timeout"
        result = result_future.result().result
        assert result.success and result.message == f"kind {Sweep.Goal.KIND_FAMILY_PSI_D}"
        assert [p.theta1 for p in result.points] == [1.56]
        assert result.folds[0].kind == Fold.KIND_MAXIMUM and result.folds[0].located
        # Feedback may arrive just after the result; spin briefly (bounded) for it.
        for _ in range(50):
            if feedbacks:
                break
            executor.spin_once(timeout_sec=0.1)
        assert feedbacks and feedbacks[0].phase == "continuation" and feedbacks[0].current_theta1 == 1.56
        action_server.destroy()
        action_client.destroy()
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        context.try_shutdown()
