"""sweep_node's ``design`` action (mlg_msgs/action/Design), in-process: the optimum is
``optimise()``'s on the same gear and problem, feedback arrives after every SLSQP iteration, a
cancelled goal says so, bad bounds are refused naming the field, too many variables are rejected,
load cases come from the goal's gear_toml, and the optimum's branch is on the topic and in the bag,
equal to ``compute_branch`` of the optimum gear; ``mlg call design`` prints ``mlg design --json``'s
numbers under its keys; ``design.max_seconds`` stops a long optimisation with the best design so
far (its branch still recorded); a node shutting down aborts a running design with ``interrupted``.
"""

from __future__ import annotations

import contextlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mlg_msgs")

from _ros_helpers import Spinner, mlg_json, run_goal, send_goal, wait_for, wait_future  # noqa: E402
from action_msgs.msg import GoalStatus  # noqa: E402

from mlg_msgs.action import Design  # noqa: E402
from mlg_msgs.msg import BranchPoint  # noqa: E402
from mlg_ros.bags.reader import read_bag  # noqa: E402
from mlg_ros.messages import convert  # noqa: E402
from mlg_ros.nodes.compute import DesignRequest  # noqa: E402
from mlg_solver.analysis.design import DesignSpec, optimise  # noqa: E402
from mlg_solver.analysis.retraction import compute_branch  # noqa: E402
from mlg_solver.gears.gearfile import gear_from_toml_text, read_gear_file  # noqa: E402
from mlg_solver.gears.params import GearParams  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
TIMEOUT = 60.0
SPEC = DesignSpec(variables=("b", "psi_d"))  # the paper's (b, psi_d) problem, default limits


@contextlib.contextmanager
def _own_node(ros_context, ns: str, bags: Path, on_point=None, **parameters):
    """A sweep_node in namespace ``ns`` (its action its own) with ``parameters``, spinning with a
    client node (``on_point``: a subscriber to its points); yields (node, design action client)."""
    import rclpy
    from rclpy.parameter import Parameter

    from mlg_ros.client.client import design_action_client
    from mlg_ros.nodes.sweep_node import POINTS_QOS, SweepNode

    overrides = [Parameter("bag_directory", value=str(bags))] + [Parameter(k, value=v) for k, v in parameters.items()]
    node = SweepNode(context=ros_context, namespace=ns, parameter_overrides=overrides)
    client = rclpy.create_node("mlg_test_design_own", namespace=ns, context=ros_context)
    action = design_action_client(client, f"{ns}/design")
    if on_point is not None:
        client.create_subscription(BranchPoint, f"{ns}/mlg_sweep/branch_points", on_point, POINTS_QOS)
    spinner = Spinner(ros_context, [node, client], threads=6)
    try:
        assert action.wait_for_server(timeout_sec=30.0), "design action server not discovered"
        yield node, action
    finally:
        spinner.close()


LONG = DesignRequest(GearParams(), DesignSpec(), multistart=True)  # three variables, four starts: seconds


@pytest.fixture(scope="module")
def design_env(ros_context, ros_namespace, tmp_path_factory):
    """sweep_node (design.max_variables = 3) and a client node (design action client, points
    subscriber) in this process."""
    points = []
    with _own_node(ros_context, ros_namespace, tmp_path_factory.mktemp("design_bags"), points.append,
                   **{"design.max_variables": 3}) as (node, action):  # fmt: skip
        yield {"node": node, "action": action, "points": points}


def _goal(request: DesignRequest, **fields) -> Design.Goal:
    goal = convert.design_goal(request)
    for name, value in fields.items():
        setattr(goal, name, value)
    return goal


def test_the_optimum_is_optimise_with_feedback_per_iteration_and_its_branch_in_the_bag(design_env):
    params = GearParams()
    ref = optimise(params, SPEC, multistart=False)
    assert ref.success, ref.message
    status, result, feedback = run_goal(design_env["action"], _goal(DesignRequest(params, SPEC)), TIMEOUT)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    opt = result.optimum
    assert opt.peak_force == pytest.approx(ref.optimum.peak_force, rel=1e-9)
    assert (opt.b, opt.psi_d) == pytest.approx((ref.optimum.values["b"], ref.optimum.values["psi_d"]), rel=1e-9)
    assert result.baseline.peak_force == pytest.approx(ref.baseline.peak_force, rel=1e-12)
    assert list(opt.variable_names) == ["b", "psi_d"] and opt.case_name == ref.optimum.case
    assert result.iterations == ref.iterations
    assert [c.name for c in result.constraints] == [c.name for c in ref.constraints]
    assert [c.active for c in result.constraints] == [c.active for c in ref.constraints]
    assert result.bore == pytest.approx(ref.sizing.bore, rel=1e-9) and result.rod == pytest.approx(ref.sizing.rod, rel=1e-9)

    # one feedback message per SLSQP iteration, in order, each with the iterate's enveloping peak
    iterations = [f for f in feedback if f.phase == "optimising"]
    assert [f.iteration for f in iterations] == list(range(1, result.iterations + 1))
    last = iterations[-1]
    assert last.peak_force == pytest.approx(opt.peak_force, rel=1e-6)
    assert list(last.variable_names) == ["b", "psi_d"]
    assert [f for f in feedback if f.phase.startswith("branch of the optimum")], "no feedback for the branch"

    # the optimum's branch: published, recorded, and the library's branch of the optimum gear
    gear = params.with_actuator(b=opt.b, psi_d=opt.psi_d)
    assert gear_from_toml_text(result.branch.gear_toml).with_actuator(b=opt.b, psi_d=opt.psi_d) == gear
    branch = compute_branch(gear)
    assert result.n_points == len(branch.theta1) and result.branch.n_points == len(branch.theta1)
    assert result.branch.peak_force == pytest.approx(branch.metrics.peak_force, rel=1e-12)
    rec = read_bag(result.bag_path)
    assert rec.complete and len(rec.branches) == 1
    recorded = rec.branches[0]
    assert np.allclose(recorded.theta1, branch.theta1, rtol=1e-12, atol=0)
    assert np.allclose(recorded.actuator_force, branch.actuator_force, rtol=1e-12, atol=1e-9)
    assert rec.metadata["mlg_run"]["kind"] == "design" and "design_json" in rec.metadata["mlg_run"]
    run_id = Path(result.bag_path).name
    wait_for(lambda: sum(p.run_id == run_id for p in design_env["points"]) == result.n_points, TIMEOUT,
             "the branch's points on the topic")  # fmt: skip


def test_cancel_stops_the_design_with_a_result_that_says_so(design_env):
    seen = []
    handle = send_goal(design_env["action"], _goal(LONG), lambda m: seen.append(m.feedback))
    assert handle.accepted
    wait_for(lambda: len(seen) >= 2, TIMEOUT, "two iterations")
    wait_future(handle.cancel_goal_async(), TIMEOUT, "the cancel response")
    response = wait_future(handle.get_result_async(), TIMEOUT, "the result after cancelling")
    result = response.result
    assert response.status == GoalStatus.STATUS_CANCELED and not result.success
    assert result.message.startswith("cancelled: stopped after") and not result.bag_path
    assert 2 <= result.iterations < 4 * 100 and result.optimum.peak_force > 0
    assert not result.interrupted


def test_bad_bounds_are_refused_naming_the_field_and_too_many_variables_rejected(design_env):
    action = design_env["action"]
    request = DesignRequest(GearParams(), SPEC)
    cases = [
        (dict(lower_bounds=[0.9, math.nan], upper_bounds=[0.5, math.nan]), "lower_bounds[0], upper_bounds[0] (b)"),
        (dict(lower_bounds=[math.nan, 0.1], upper_bounds=[math.nan, 2.0]), "(psi_d)"),
        (dict(lower_bounds=[0.3]), "lower_bounds: has 1 entries"),
        (dict(stroke_max=-0.1), "stroke_max"),
        (dict(efficiency_min=1.5), "efficiency_min"),
        (dict(variables=["b", "A_Y"], lower_bounds=[], upper_bounds=[]), "variables[1] (A_Y)"),
    ]
    for fields, name in cases:
        status, result, _ = run_goal(action, _goal(request, **fields), TIMEOUT)
        assert status == GoalStatus.STATUS_ABORTED and not result.success, fields
        assert result.message.startswith("bad goal: ") and name in result.message, (fields, result.message)
        assert not result.bag_path
    too_many = _goal(request, variables=["a", "b", "psi_d", "A_Y"], lower_bounds=[], upper_bounds=[])
    assert not send_goal(action, too_many).accepted  # design.max_variables = 3 in this module


def test_load_cases_come_from_the_gear_toml(design_env):
    path = REPO / "gears" / "cases_example.toml"
    gear = read_gear_file(path)
    ref = optimise(gear.params, SPEC, gear.cases, multistart=False)
    goal = convert.design_goal(DesignRequest(gear.params, SPEC), gear.params, gear_toml=path.read_text())
    status, result, _ = run_goal(design_env["action"], goal, TIMEOUT)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    assert result.optimum.peak_force == pytest.approx(ref.optimum.peak_force, rel=1e-9)
    assert result.optimum.case_name == ref.optimum.case != "the gear's loads"
    # the branch is the optimum's under its enveloping case
    case = next(c for c in gear.cases if c.name == ref.optimum.case)
    expected = case.apply(ref.optimum.params)
    sent = gear_from_toml_text(result.branch.gear_toml)  # psi_d in degrees in the file: within an ulp
    assert sent.with_actuator(**_actuator(expected)) == expected
    assert tuple(_actuator(sent).values()) == pytest.approx(tuple(_actuator(expected).values()), rel=1e-14)
    assert result.parameters.gravity == expected.gravity and result.parameters.actuator.psi_d == expected.actuator.psi_d


def _actuator(gear) -> dict:
    act = gear.actuator
    return {"a": act.a, "b": act.b, "psi_d": act.psi_d}


def test_mlg_call_design_prints_the_numbers_of_mlg_design(capsys, design_env, ros_domain, ros_namespace,
                                                           monkeypatch):  # fmt: skip
    from mlg_solver.cli import main as mlg_cli

    ref = mlg_json(capsys, "design", "--vary", "b,psi_d")  # multi-start, as --multistart asks the node
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_domain))  # the client's own context: this module's domain
    code = mlg_cli.main(["call", "design", "--vary", "b,psi_d", "--multistart", "--action", f"{ros_namespace}/design",
                         "--timeout", str(TIMEOUT), "--json"])  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["success"] and out["status"] == "succeeded", out["message"]
    for key in ("optimum", "baseline"):
        assert set(out[key]) == set(ref[key])
        assert out[key]["peak_kind"] == ref[key]["peak_kind"]
        for name, value in ref[key].items():
            if name != "peak_kind":
                assert out[key][name] == pytest.approx(value, rel=1e-9, abs=1e-12), (key, name)
    assert out["iterations"] == ref["iterations"] and out["elapsed_s"] > 0
    assert [(c["name"], c["sense"], c["active"]) for c in out["constraints"]] == \
        [(c["name"], c["sense"], c["active"]) for c in ref["constraints"]]  # fmt: skip
    assert [c["value"] for c in out["constraints"]] == pytest.approx([c["value"] for c in ref["constraints"]], rel=1e-9)
    assert out["sizing"]["bore"] == pytest.approx(ref["sizing"]["bore"], rel=1e-9)
    assert out["n_points"] == out["branch"]["n_points"] > 0 and out["bag_path"]




def test_design_max_seconds_stops_the_optimisation_with_the_best_design_so_far(ros_context, ros_namespace,
                                                                               tmp_path):  # fmt: skip
    # LONG under the five load cases of cases_example.toml takes about 3.3 s of optimisation here
    # (LONG alone 0.9 s): the smallest cap the node accepts, 1 s, stops it with room to spare
    path = REPO / "gears" / "cases_example.toml"
    gear = read_gear_file(path)
    goal = convert.design_goal(DesignRequest(gear.params, LONG.spec, multistart=True), gear.params,
                               gear_toml=path.read_text())  # fmt: skip
    with _own_node(ros_context, f"{ros_namespace}_capped", tmp_path, **{"design.max_seconds": 1.0}) as (_, action):
        status, result, _ = run_goal(action, goal, TIMEOUT)
    assert status == GoalStatus.STATUS_ABORTED and not result.success
    assert result.message.startswith("design.max_seconds = 1 s reached: stopped after"), result.message
    assert result.elapsed_s < 3.0 and result.iterations < 4 * 100
    assert result.bag_path and result.n_points == result.branch.n_points > 0  # the best so far: its branch


def test_shutdown_aborts_a_running_design_with_interrupted(ros_context, ros_namespace, tmp_path):
    with _own_node(ros_context, f"{ros_namespace}_stopped", tmp_path) as (node, action):
        seen = []
        handle = send_goal(action, _goal(LONG), lambda m: seen.append(m.feedback))
        assert handle.accepted
        wait_for(lambda: len(seen) >= 2, TIMEOUT, "two iterations")
        node._stopping.set()  # what SIGINT / SIGTERM do first (spin_until_signalled)
        response = wait_future(handle.get_result_async(), TIMEOUT, "the result after the shutdown")
        assert node.stop_runs(timeout=TIMEOUT)
    result = response.result
    assert response.status == GoalStatus.STATUS_ABORTED and result.interrupted and not result.success
    assert result.message.startswith("aborted: node shutting down; cancelled: stopped after"), result.message
