"""The dual-sidestay gear through the ROS side (issue 9): interfaces, nodes, ``mlg call --gear``, bags.

Cross-process: ``mlg call solve --gear gears/dual_sidestay.toml`` against solver_node in its own
process gives the actuator force of ``mlg solve --gear``. In-process: a dual-stay sweep's bag
decodes with both MCAP readers and its points carry stay 2's joints; one-stay requests give what
they gave before; bad gears (unparsable gear_toml, 9 stays, a 1 MB string) get success = false
naming the field, and the node keeps serving.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mlg_msgs")
pytest.importorskip("mcap_ros2")
pytest.importorskip("rosbags")

from _ros_helpers import (  # noqa: E402
    NodeProcess, assert_same_equilibrium, mcap_ros2_messages, mlg_json, ros2_run_executable,
    ros_subprocess_env, rosbags_messages, run_goal, same_point, wait_for,
)  # fmt: skip
from action_msgs.msg import GoalStatus  # noqa: E402
from mcap.reader import make_reader  # noqa: E402

from mlg_msgs.action import Sweep  # noqa: E402
from mlg_msgs.srv import SolveEquilibrium  # noqa: E402
from mlg_ros.bags.layout import resolve_bag  # noqa: E402
from mlg_ros.messages import convert  # noqa: E402
from mlg_ros.nodes import compute  # noqa: E402
from mlg_solver.gears.gearfile import gear_from_toml_text, gear_to_toml, load_gear  # noqa: E402
from mlg_solver.gears.params import GearParams  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
DUAL = REPO / "gears" / "dual_sidestay.toml"
TIMEOUT = 30.0
Req = SolveEquilibrium.Request


def _joints(state) -> dict:
    return {n: (p.x, p.y, p.z) for n, p in zip(state.joint_names, state.joints)}


# --- cross-process: mlg call solve --gear ----------------------------------------------------------
@pytest.fixture(scope="module")
def solver_process(ros_domain, ros_namespace, tmp_path_factory):
    work = tmp_path_factory.mktemp("dual_node")
    env = ros_subprocess_env(ros_domain, work / "ros_log")
    exe = ros2_run_executable("mlg_ros", "solver_node")
    proc = NodeProcess([exe, "--ros-args", "-r", f"__ns:={ros_namespace}"], env, work, work / "solver_node.log")
    try:
        yield env, ros_namespace, proc
    finally:
        code = proc.stop()
    assert code == 0, proc.log()[-2000:]


def test_mlg_call_solve_gear_equals_mlg_solve_gear(capsys, solver_process):
    env, ns, proc = solver_process
    args = ["--gear", str(DUAL), "--theta1", "40", "--json"]
    run = subprocess.run([str(Path(sys.prefix) / "bin" / "mlg"), "call", "solve", *args, "--timeout", str(TIMEOUT),
                          "--service", f"{ns}/solve_equilibrium"], env=env, capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr + proc.log()[-2000:]
    out = json.loads(run.stdout)
    ref = mlg_json(capsys, "solve", *args[:-1])
    assert out["success"], out["message"]
    assert out["state"]["actuator_force"] == pytest.approx(ref["actuator_force"], rel=1e-9)
    names = out["state"]["joint_names"]
    joints = {n: (p["x"], p["y"], p["z"]) for n, p in zip(names, out["state"]["joints"])}
    for k, stay in enumerate(ref["stays"]):
        for j, xyz in stay["joints"].items():
            name = j if k == 0 or j == "O" else f"stay{k + 1}.{j}"
            assert joints[name] == pytest.approx(xyz, rel=1e-9, abs=1e-12), name
    assert len(out["parameters"]["sidestays"]) == 1
    assert out["parameters"]["sidestays"][0]["hardpoint_a"]["x"] == pytest.approx(-0.61878433)
    assert out["state"]["state_names"] == ref["state_names"]


# --- in-process ----------------------------------------------------------------------------------
def test_gear_toml_and_sidestays_requests_solve_the_dual_gear(solve_client):
    dual = load_gear(DUAL)
    eq, ref = compute.solve_equilibrium(dual, math.radians(40))
    by_toml = solve_client(Req(theta1=math.radians(40), gear_toml=DUAL.read_text()))
    assert by_toml.success, by_toml.message
    assert by_toml.state.actuator_force == pytest.approx(ref.actuator_force, rel=1e-12)
    assert list(by_toml.state.state_names) == list(eq.states())
    assert "stay2.F3_24y" in by_toml.state.state_names
    joints = _joints(by_toml.state)
    for k, stay in enumerate(eq.stay_joints()):
        for j, xyz in stay.items():
            name = j if k == 0 or j == "O" else f"stay{k + 1}.{j}"
            assert joints[name] == pytest.approx(tuple(xyz), rel=1e-12, abs=1e-15), name
    # the node's one-stay default gear plus stay 2 as a Sidestay message: the same gear
    by_list = solve_client(Req(theta1=math.radians(40), sidestays=[convert.sidestay_msg(dual.stays[1])]))
    assert by_list.success and by_list.state.actuator_force == pytest.approx(ref.actuator_force, rel=1e-12)
    # overrides apply on top of the sent gear, stay names included
    changed = dual.with_stay(1, L3=1.2)
    _, ref2 = compute.solve_equilibrium(changed, math.radians(40))
    over = solve_client(Req(theta1=math.radians(40), gear_toml=DUAL.read_text(), override_names=["stay2.l3"],
                            override_values=[1.2]))  # fmt: skip
    assert over.success and over.state.actuator_force == pytest.approx(ref2.actuator_force, rel=1e-12)
    assert over.parameters.sidestays[0].l3 == 1.2


def test_one_stay_requests_are_unchanged(capsys, solve_client):
    ref = mlg_json(capsys, "solve", "--theta1", "40")
    old = solve_client(Req(theta1=math.radians(40)))
    assert_same_equilibrium(old, ref)
    assert list(old.state.joint_names) == ["O", "A", "B", "C", "D", "E"]
    assert _joints(old.state)["C"] == (old.state.joint_c.x, old.state.joint_c.y, old.state.joint_c.z)
    assert list(old.parameters.sidestays) == []
    same = solve_client(Req(theta1=math.radians(40), gear_toml=gear_to_toml(GearParams())))
    assert_same_equilibrium(same, ref)


def _nine_stays() -> str:
    text = DUAL.read_text()
    stay = text[text.index("[[sidestay]]  # stay 2"):]
    return text + "".join("\n" + stay for _ in range(7))


def test_bad_gears_are_rejected_naming_the_field_and_the_node_keeps_serving(solve_client, sweep_client):
    assert gear_from_toml_text(_nine_stays()).n_stays == 9
    cases = [
        (dict(gear_toml="[[sidestay]\nA = [0, 1"), "gear_toml"),
        (dict(gear_toml=_nine_stays()), "gear_toml"),
        (dict(gear_toml="#" * 1_000_000), "gear_toml"),
        (dict(sidestays=[convert.sidestay_msg(GearParams().stays[0])] * 8), "sidestays"),
    ]
    for fields, name in cases:
        bad = solve_client(Req(theta1=math.radians(40), **fields))
        assert not bad.success and name in bad.message, (fields.keys(), bad.message)
    assert "at most 8" in solve_client(Req(theta1=0.7, gear_toml=_nine_stays())).message
    assert "65536" in solve_client(Req(theta1=0.7, gear_toml="#" * 1_000_000)).message
    status, result, _ = run_goal(sweep_client, Sweep.Goal(theta1_from=1.2, theta1_to=1.1, gear_toml="x = ["))
    assert status == GoalStatus.STATUS_ABORTED and not result.success and "gear_toml" in result.message
    good = solve_client(Req(theta1=math.radians(40), gear_toml=DUAL.read_text()))
    assert good.success, good.message


def test_dual_stay_sweep_bag_decodes_with_both_readers_and_carries_stay_2(inproc, sweep_client):
    dual = load_gear(DUAL)
    goal = convert.sweep_goal(compute.SweepSpec("branch", params=dual, theta1_from=1.2, theta1_to=1.0),
                              send_gear=True)  # fmt: skip
    assert goal.gear_toml and list(goal.override_names) == []
    goal.result_points = 10000  # every point in the result too
    status, result, _ = run_goal(sweep_client, goal)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    assert len(result.points) > 3 and len(result.parameters.sidestays) == 1
    for p in result.points:
        joints = _joints(p.state)
        assert {"stay2.A", "stay2.B", "stay2.C", "stay2.D", "stay2.E"} <= set(joints)
        # the mirror gear: stay 2's knee is stay 1's mirrored in X
        assert joints["stay2.C"] == pytest.approx((-joints["C"][0], joints["C"][1], joints["C"][2]), abs=1e-9)
        assert "stay2.theta3" in p.state.state_names
    summary = result.summaries[0]
    assert gear_from_toml_text(summary.gear_toml) == dual

    path = resolve_bag(result.bag_path).mcap  # bag_path: the run directory
    wait_for(lambda: Path(path).is_file(), TIMEOUT, "the bag")
    points_topic = inproc.points_topic
    for decoded in (mcap_ros2_messages(path), rosbags_messages(result.bag_path)):
        points = [m for t, m, _ in decoded if t == points_topic]
        assert len(points) == len(result.points)
        assert all(same_point(a, b) for a, b in zip(points, result.points))
        for a, b in zip(points, result.points):
            assert list(a.state.joint_names) == list(b.state.joint_names)
            assert [(q.x, q.y, q.z) for q in a.state.joints] == [(q.x, q.y, q.z) for q in b.state.joints]
        summaries = [m for t, m, _ in decoded if t.endswith("/summary")]
        assert len(summaries) == 1 and summaries[0].gear_toml == summary.gear_toml
    with open(path, "rb") as f:
        meta = {r.name: r.metadata for r in make_reader(f).iter_metadata()}
    assert gear_from_toml_text(meta["mlg_run"]["gear_toml"]) == dual


def test_dual_stay_family_and_fold_curve_sweeps_equal_the_library(sweep_client):
    from mlg_solver.analysis.retraction import family, fold_curve_run

    dual = load_gear(DUAL)
    psi = [math.radians(6), math.radians(10)]
    spec = compute.SweepSpec("family_psi_d", params=dual, parameter_from=psi[0], parameter_to=psi[1],
                             parameter_step=psi[1] - psi[0])  # fmt: skip
    goal = convert.sweep_goal(spec, send_gear=True)
    goal.result_points = 10000
    status, result, _ = run_goal(sweep_client, goal)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    assert len(result.summaries) == 2 and all(len(s.gear_toml) > 0 for s in result.summaries)
    by_continuation = family(dual, "psi_d", psi, method="continue")  # one continuation per member, as the node
    by_rescaling = family(dual, "psi_d", psi)  # the exact rescaling of one branch: an independent route
    for k, (summary, member, scaled) in enumerate(zip(result.summaries, by_continuation.members,
                                                      by_rescaling.members)):  # fmt: skip
        assert gear_from_toml_text(summary.gear_toml).n_stays == 2
        points = [p for p in result.points if p.run_id == summary.run_id]
        assert [p.theta1 for p in points] == pytest.approx(list(member.theta1), rel=1e-12, abs=1e-15)
        assert [p.actuator_force for p in points] == pytest.approx(list(member.actuator_force), rel=1e-12)
        for name in ("peak_force", "peak_theta1", "efficiency", "stroke", "work"):
            assert getattr(summary, name) == pytest.approx(getattr(member.metrics, name), rel=1e-12), (k, name)
            assert getattr(summary, name) == pytest.approx(getattr(scaled.metrics, name), rel=1e-6), (k, name)

    spec = compute.SweepSpec("fold_curve", params=dual, parameter_from=math.radians(6), parameter_to=math.radians(40),
                             fold_parameter="psi_d", fold_kind="maximum")  # fmt: skip
    goal = convert.sweep_goal(spec, send_gear=True)
    goal.result_points = 10000
    status, result, _ = run_goal(sweep_client, goal)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    ref = fold_curve_run(dual, "psi_d", math.radians(6), math.radians(40), "maximum", max_steps=spec.max_steps)
    assert len(result.points) == len(ref.theta1) > 10
    assert [p.parameter_value for p in result.points] == pytest.approx(list(ref.psi_d), rel=1e-12)
    assert [p.theta1 for p in result.points] == pytest.approx(list(ref.theta1), rel=1e-12, abs=1e-15)
    assert [p.actuator_force for p in result.points] == pytest.approx(list(ref.actuator_force), rel=1e-12)
    assert ref.end["message"] in result.message
    assert all("stay2.C" in p.state.joint_names for p in result.points)
