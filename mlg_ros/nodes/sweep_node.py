"""``sweep_node``: the continuation sweeps and the actuator design of mlg as ROS 2 actions,
streamed and recorded.

Node ``mlg_sweep``. Action ``sweep`` (mlg_msgs/action/Sweep): a retraction branch, a family of
branches over psi_d or b, or a fold curve (see :mod:`mlg_ros.nodes.compute`), with feedback after
every point (points done, branches done, current Theta1 and parameter, phase) and cancellation
between continuation steps. Each point, fold and branch summary is also published as it is
computed, on topics relative to the node (``~/`` = ``/mlg_sweep/`` by default):

===================  ============================  =================================================
``~/branch_points``  mlg_msgs/msg/BranchPoint      every point, with the full GearState (reliable,
                                                   volatile, keep last 10000)
``~/folds``          mlg_msgs/msg/Fold             folds found on the branches (reliable,
                                                   transient local, keep last 1000)
``~/summary``        mlg_msgs/msg/BranchSummary    one per branch (reliable, transient local, 1000)
===================  ============================  =================================================

Action ``design`` (mlg_msgs/action/Design): actuator placement by optimisation
(:func:`mlg_solver.analysis.design.optimise` through :func:`mlg_ros.nodes.compute.run_design`),
feedback after every SLSQP iteration, cancellation between iterations; then the optimum's
retraction branch (under its enveloping load case) runs through the same code as a sweep's
branch (:meth:`SweepNode._stream`): on the topics below and in the run's bag
``<bag_directory>/<UTC time>_design/``. Bounded by ``design.max_variables`` (more: rejected),
``design.max_iterations`` (per start) and ``design.max_seconds`` (then the best feasible design
so far, ``success`` false); it counts towards ``max_concurrent_goals`` like a sweep.

The Sweep action's result carries the summaries and folds, and the first ``goal.result_points`` points
(at most :data:`MAX_RESULT_POINTS`; 0 by default): every point is on ``~/branch_points`` and in
the bag, so a result stays small whatever the sweep. A goal is rejected before it is accepted when
its size (branches x ``continuation.max_steps`` points) exceeds ``goal.max_points``. Feedback is
reliable with a depth of :data:`FEEDBACK_QOS_DEPTH` (clients: the same depth on their side).

Every run is recorded to the bag ``<bag_directory>/<run_id>/`` (``<run_id>.mcap`` and rosbag2's
``metadata.yaml``; run_id = UTC start time + kind, e.g. ``20261214T071502.123456Z_branch``) by
:class:`mlg_ros.bags.recorder.BagRecorder` (docs/bags.md): the three topics, an ``mlg_run`` metadata
record with the goal and the parameters used (``gear_toml``: the resolved gear as a gear file), and
rosbag2's metadata. Every BranchSummary carries its branch's gear as
``gear_toml`` too (a family member's own gear; a fold curve's base gear).
Goals may send a whole gear (``gear_toml``) or stays 2..N (``sidestays[]``): gears with up to
8 sidestay assemblies (:data:`mlg_ros.nodes.compute.MAX_STAYS`), gear_toml up to 64 KiB.
A run ended by cancellation, an exception, SIGINT or SIGTERM closes its file (valid, with
footer); after SIGKILL the file lacks its footer but holds every point computed more than
``recorder.flush_period`` (0.5 s) before the kill, and ``mlg bag recover`` completes it.
SIGINT and SIGTERM (handled by :func:`main`) first stop the running sweeps between two
continuation steps and abort their goals with ``result.interrupted = true`` and a message that
says so, keep spinning until the results are sent (bounded by :data:`SHUTDOWN_TIMEOUT`), then
close the bags and exit 0. The bag directory is resolved to an absolute path when the node starts
and every bag path is checked to lie inside it.

Parameters, all read-only (``mlg_ros/config/mlg.yaml`` lists them with ranges): ``gear.*``
(default gear, as for solver_node), ``bag_directory`` (default ``bags``, relative to the working
directory at start), ``record`` (default true), ``recorder.flush_period`` [s],
``recorder.chunk_size`` [bytes], ``continuation.ds_max``, ``continuation.max_steps``,
``family.max_members``, ``goal.max_points``, ``max_concurrent_goals`` (goals beyond it are
rejected, sweeps and designs together), ``design.max_iterations``, ``design.max_seconds``,
``design.max_variables``.

Run with ``ros2 run mlg_ros sweep_node`` or ``mlg-sweep-node`` (``--loopback`` first: DDS on
127.0.0.1 only, see :mod:`mlg_ros.config`).
"""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from mlg_msgs.action import Design, Sweep
from mlg_msgs.msg import BranchPoint, BranchSummary, Fold

from mlg_ros import config as ros_config
from mlg_ros.nodes import compute
from mlg_ros.messages import convert
from mlg_solver.gears.gearfile import gear_to_toml
from mlg_ros.nodes.config import FrozenParameters, ParameterSpec, gear_from_values, gear_parameter_specs, positive, positive_int
from mlg_ros.bags.recorder import BagRecorder, TopicSpec

NODE_NAME = "mlg_sweep"
ACTION_NAME = "sweep"
DESIGN_ACTION_NAME = "design"
MAX_DESIGN_VARIABLES = 32  # design.max_variables at most
POINTS_TOPIC = "~/branch_points"
FOLDS_TOPIC = "~/folds"
SUMMARY_TOPIC = "~/summary"
# Depths (docs/ros_interface.md): a reliable KEEP_LAST writer drops a sample a reader has not yet
# acknowledged once `depth` newer ones were written, and a reader drops samples its application
# has not taken; both sides use these depths. Points come at up to ~2000/s during a sweep:
# 10000 is seconds of slack for a slow subscriber. Folds and summaries are few per branch.
POINTS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC,
)  # fmt: skip
EVENTS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL, liveliness=LivelinessPolicy.AUTOMATIC,
)  # fmt: skip
FEEDBACK_QOS_DEPTH = 10000  # one feedback message per point
FEEDBACK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=FEEDBACK_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)  # fmt: skip
ACTION_SERVICE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)  # fmt: skip
MAX_RESULT_POINTS = 10000  # goal.result_points at most
EXECUTOR_THREADS = 4
SHUTDOWN_TIMEOUT = 30.0  # [s] to let running sweeps stop, send their results and close their bags
RESULT_LINGER = 1.0  # [s] of spinning after the last result at shutdown, for it to reach the client


@dataclass(frozen=True)
class SweepConfig:
    gear: compute.GearParams
    bag_directory: str
    record: bool
    flush_period: float
    chunk_size: int
    ds_max: float
    max_steps: int
    max_members: int
    max_points: int
    max_concurrent_goals: int
    design_max_iterations: int
    design_max_seconds: float
    design_max_variables: int


SWEEP_PARAMETERS = gear_parameter_specs() + [
    ParameterSpec("bag_directory", "bags", "directory of the bags, one per run (relative: to the working "
                  "directory at start; fixed then)", "a non-empty path"),  # fmt: skip
    ParameterSpec("record", True, "record every run to the bag <bag_directory>/<run_id>/", "true or false"),
    ParameterSpec("recorder.flush_period", 0.5, "longest time a recorded message stays in memory [s]",
                  float_range=(0.01, 0.5)),  # fmt: skip
    ParameterSpec("recorder.chunk_size", 64 * 1024, "MCAP chunk size [bytes]", int_range=(1024, 64 << 20)),
    ParameterSpec("continuation.ds_max", 0.05, "largest scaled continuation step (mlg branch --ds-max)",
                  float_range=(1e-4, 1.0)),  # fmt: skip
    ParameterSpec("continuation.max_steps", 2000, "continuation step budget per branch", int_range=(1, 20000)),
    ParameterSpec("family.max_members", compute.MAX_FAMILY_MEMBERS, "most branches in one family goal",
                  int_range=(1, compute.MAX_FAMILY_MEMBERS)),  # fmt: skip
    ParameterSpec("goal.max_points", 500_000, "largest goal accepted: branches x continuation.max_steps points",
                  int_range=(1, 5_000_000)),  # fmt: skip
    ParameterSpec("max_concurrent_goals", 2, "goals (sweeps and designs) running at once; more are rejected",
                  int_range=(1, EXECUTOR_THREADS - 2)),  # fmt: skip
    ParameterSpec("design.max_iterations", 100, "SLSQP iterations per start of a design goal",
                  int_range=(1, 1000)),  # fmt: skip
    ParameterSpec("design.max_seconds", 120.0, "longest optimisation of a design goal [s]; then it stops with the "
                  "best feasible design so far (success false)", float_range=(1.0, 3600.0)),  # fmt: skip
    ParameterSpec("design.max_variables", 8, "most design variables in a design goal; more are rejected",
                  int_range=(1, MAX_DESIGN_VARIABLES)),  # fmt: skip
]


def _build_config(values: dict) -> SweepConfig:
    directory = str(values["bag_directory"])
    if not directory.strip():
        raise ValueError("bag_directory: must not be empty")
    directory = str(Path(directory).expanduser().resolve())  # fixed at start, whatever the cwd later
    threads = positive_int("max_concurrent_goals", values["max_concurrent_goals"])
    if threads > EXECUTOR_THREADS - 2:
        raise ValueError(f"max_concurrent_goals: at most {EXECUTOR_THREADS - 2} (executor threads), got {threads}")
    return SweepConfig(
        gear=gear_from_values(values),
        bag_directory=directory,
        record=bool(values["record"]),
        flush_period=positive("recorder.flush_period", values["recorder.flush_period"]),
        chunk_size=positive_int("recorder.chunk_size", values["recorder.chunk_size"], 1024),
        ds_max=positive("continuation.ds_max", values["continuation.ds_max"]),
        max_steps=positive_int("continuation.max_steps", values["continuation.max_steps"]),
        max_members=positive_int("family.max_members", values["family.max_members"]),
        max_points=positive_int("goal.max_points", values["goal.max_points"]),
        max_concurrent_goals=threads,
        design_max_iterations=positive_int("design.max_iterations", values["design.max_iterations"]),
        design_max_seconds=positive("design.max_seconds", values["design.max_seconds"]),
        design_max_variables=positive_int("design.max_variables", values["design.max_variables"]),
    )


def bag_path_inside(directory: str, run_id: str) -> Path:
    """``<directory>/<run_id>``, checked to lie inside ``directory`` (ValueError otherwise)."""
    root = Path(directory).resolve()
    path = (root / run_id).resolve()
    if path.parent != root:
        raise ValueError(f"bag path {str(path)!r} is not directly inside bag_directory {str(root)!r}")
    return path


def make_run_id(kind: str, now: datetime | None = None) -> str:
    """UTC time + ``kind`` (a SweepKind's value, or "design")."""
    now = now or datetime.now(timezone.utc)
    return now.strftime("%Y%m%dT%H%M%S.%fZ") + "_" + kind


class _Run:
    """One goal being executed: its messages so far and how it reports them."""

    def __init__(self, node: "SweepNode", goal_handle, spec: compute.SweepSpec, run_id: str, recorder,
                 result_points: int = 0, send_feedback=None):  # fmt: skip
        self.node = node
        self.goal_handle = goal_handle
        self.spec = spec
        self.run_id = run_id
        self.recorder = recorder
        self.result_points = result_points  # the first ones go into the result
        self._send_feedback = send_feedback  # (run, phase, theta1, parameter) -> None; None: Sweep feedback
        self.n_points = 0
        self.last_point: BranchPoint | None = None
        self.points: list[BranchPoint] = []
        self.folds: list[Fold] = []
        self.summaries: list[BranchSummary] = []
        self.branches_done = 0
        self.branches_total = spec.branches_total()
        self._branch_params: dict = {}  # branch -> its gear (a family member's own), for the summary

    def branch_id(self, branch: int) -> str:
        return self.run_id if self.spec.kind in (compute.SweepKind.BRANCH, compute.SweepKind.FOLD_CURVE) \
            else f"{self.run_id}/{branch}"  # fmt: skip

    def should_stop(self) -> bool:
        return self.goal_handle.is_cancel_requested or self.node.stopping

    def _publish(self, publish, msg) -> None:
        """Publish unless the context is gone (SIGINT/SIGTERM shut it down: the run then stops at
        its next step and closes its bag)."""
        if not self.node.context.ok():
            return
        try:
            publish(msg)
        except Exception:  # noqa: BLE001
            if self.node.context.ok():
                raise

    def _output(self, topic_publisher, msg, time_ns):
        data = serialize_message(msg)  # once, for the bag and the topic
        if self.recorder is not None:  # recorded first: a point on the topic is already in the bag
            self.recorder.write(topic_publisher.topic_name, data, time_ns)
        self._publish(topic_publisher.publish, data)

    def emit(self, event) -> None:
        now = time.time_ns()
        node = self.node
        if isinstance(event, compute.SweepPoint):
            if self.spec.kind is not compute.SweepKind.FOLD_CURVE:
                self._branch_params[event.branch] = event.params
            msg = convert.branch_point_msg(event, self.branch_id(event.branch), now)
            self._output(node.points_publisher, msg, now)
            self.n_points += 1
            self.last_point = msg
            if len(self.points) < self.result_points:
                self.points.append(msg)
            self.feedback("fold curve" if self.spec.kind is compute.SweepKind.FOLD_CURVE else "continuation",
                          msg.theta1, event.parameter_value)  # fmt: skip
        elif isinstance(event, compute.SweepFold):
            msg = convert.fold_msg(event, self.branch_id(event.branch))
            self._output(node.folds_publisher, msg, now)
            self.folds.append(msg)
        elif isinstance(event, compute.SweepBranchEnd):
            gear = self._branch_params.pop(event.branch, self.spec.params)
            msg = convert.summary_msg(event, self.branch_id(event.branch), gear_to_toml(gear))
            self._output(node.summary_publisher, msg, now)
            self.summaries.append(msg)
            self.branches_done += 1
            self.feedback("branch done", event.theta1_end, event.parameter_value)
        elif isinstance(event, compute.SweepProgress):
            self.feedback(event.phase, math.nan, math.nan)

    def feedback(self, phase: str, theta1: float, parameter: float) -> None:
        if self._send_feedback is not None:
            self._send_feedback(self, phase, theta1, parameter)
            return
        fb = Sweep.Feedback(points_done=self.n_points, branches_done=self.branches_done,
                            branches_total=self.branches_total, phase=phase)  # fmt: skip
        last = self.last_point
        fb.current_theta1 = float(theta1) if math.isfinite(theta1) else (last.theta1 if last else math.nan)
        fb.current_parameter = float(parameter) if math.isfinite(parameter) else \
            (last.parameter_value if last else math.nan)  # fmt: skip
        self._publish(self.goal_handle.publish_feedback, fb)


class SweepNode(Node):
    """Serves mlg_msgs/action/Sweep, publishes the points as computed and records every run."""

    def __init__(self, **kwargs):
        super().__init__(kwargs.pop("node_name", NODE_NAME), **kwargs)
        self._settings = FrozenParameters(self, SWEEP_PARAMETERS, _build_config)
        self._group = ReentrantCallbackGroup()
        self._lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._active = 0
        self._stopping = threading.Event()
        self.points_publisher = self.create_publisher(BranchPoint, POINTS_TOPIC, POINTS_QOS)
        self.folds_publisher = self.create_publisher(Fold, FOLDS_TOPIC, EVENTS_QOS)
        self.summary_publisher = self.create_publisher(BranchSummary, SUMMARY_TOPIC, EVENTS_QOS)
        self._action = ActionServer(
            self, Sweep, ACTION_NAME, execute_callback=self._execute, goal_callback=self._on_goal,
            cancel_callback=self._on_cancel, callback_group=self._group, feedback_pub_qos_profile=FEEDBACK_QOS,
            goal_service_qos_profile=ACTION_SERVICE_QOS, result_service_qos_profile=ACTION_SERVICE_QOS,
            cancel_service_qos_profile=ACTION_SERVICE_QOS,
        )  # fmt: skip
        self._design_action = ActionServer(
            self, Design, DESIGN_ACTION_NAME, execute_callback=self._execute_design,
            goal_callback=self._on_design_goal, cancel_callback=self._on_cancel, callback_group=self._group,
            feedback_pub_qos_profile=FEEDBACK_QOS, goal_service_qos_profile=ACTION_SERVICE_QOS,
            result_service_qos_profile=ACTION_SERVICE_QOS, cancel_service_qos_profile=ACTION_SERVICE_QOS,
        )  # fmt: skip
        self.get_logger().info(
            f"actions {self.resolve_topic_name(ACTION_NAME)}, {self.resolve_topic_name(DESIGN_ACTION_NAME)}; topics {self.points_publisher.topic_name}, "
            f"{self.folds_publisher.topic_name}, {self.summary_publisher.topic_name}"
        )

    @property
    def config(self) -> SweepConfig:
        return self._settings.config

    @property
    def stopping(self) -> bool:
        """The node is shutting down: destroy_node was called, or the context is shut down
        (rclpy's SIGINT / SIGTERM handler does that before spin returns)."""
        return self._stopping.is_set() or not self.context.ok()

    def topics(self) -> list[TopicSpec]:
        return [
            TopicSpec(self.points_publisher.topic_name, BranchPoint, POINTS_QOS),
            TopicSpec(self.folds_publisher.topic_name, Fold, EVENTS_QOS),
            TopicSpec(self.summary_publisher.topic_name, BranchSummary, EVENTS_QOS),
        ]

    # -- action callbacks ------------------------------------------------------------------
    def goal_size_error(self, goal) -> str:
        """Why ``goal`` is too large to accept ("" if it is not): more points than
        ``goal.max_points`` (branches x continuation.max_steps) or result_points beyond
        MAX_RESULT_POINTS. An otherwise invalid goal is accepted and aborted with its reason."""
        config = self.config
        if goal.result_points > MAX_RESULT_POINTS:
            return f"result_points = {goal.result_points}: at most {MAX_RESULT_POINTS} are allowed"
        try:
            spec = convert.sweep_spec(config.gear, goal, ds_max=config.ds_max, max_steps=config.max_steps,
                                      max_members=config.max_members)  # fmt: skip
        except compute.ParameterError:
            return ""
        branches = spec.branches_total()
        size = branches * spec.max_steps
        if size > config.max_points:
            return (f"{branches} branches x {spec.max_steps} steps = {size} points: more than "
                    f"goal.max_points = {config.max_points}")  # fmt: skip
        return ""

    def design_size_error(self, goal) -> str:
        """Why a Design goal is too large to accept ("" if it is not): more variables than
        ``design.max_variables``. An otherwise invalid goal is accepted and aborted with its reason."""
        limit = self.config.design_max_variables
        if len(goal.variables) > limit:
            return f"{len(goal.variables)} design variables: more than design.max_variables = {limit}"
        return ""

    def _accept(self, too_large: str) -> GoalResponse:
        if too_large:
            self.get_logger().warning(f"goal rejected: {too_large}")
            return GoalResponse.REJECT
        with self._lock:
            if self.stopping or self._active >= self.config.max_concurrent_goals:
                self.get_logger().warning(
                    f"goal rejected: {self._active} goals running (max_concurrent_goals = "
                    f"{self.config.max_concurrent_goals}){', shutting down' if self.stopping else ''}"
                )
                return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_goal(self, goal_request) -> GoalResponse:
        return self._accept(self.goal_size_error(goal_request))

    def _on_design_goal(self, goal_request) -> GoalResponse:
        return self._accept(self.design_size_error(goal_request))

    def _on_cancel(self, goal_handle) -> CancelResponse:
        return CancelResponse.ACCEPT

    def _counted(self, run, goal_handle):
        with self._lock:
            self._active += 1
        try:
            return run(goal_handle)
        finally:
            with self._lock:
                self._active -= 1
                self._idle.notify_all()

    def _execute(self, goal_handle):
        return self._counted(self._run, goal_handle)

    def _execute_design(self, goal_handle):
        return self._counted(self._run_design, goal_handle)

    def _run(self, goal_handle):
        config = self.config
        result = Sweep.Result()
        try:
            spec = convert.sweep_spec(config.gear, goal_handle.request, ds_max=config.ds_max,
                                      max_steps=config.max_steps, max_members=config.max_members)  # fmt: skip
        except compute.ParameterError as exc:
            result.message = f"bad goal: {exc}"
            self.get_logger().warning(result.message)
            return self._finish(goal_handle, result, "abort")
        run_id = make_run_id(spec.kind.value)
        run, outcome, result.bag_path, error = self._stream(goal_handle, spec, run_id, goal_handle.request,
                                                            int(goal_handle.request.result_points))  # fmt: skip
        if run is None:
            result.message = error
            return self._finish(goal_handle, result, "abort")
        if outcome is not None:
            result.success = outcome.success
            result.message = outcome.message
            convert.gear_parameters_msg(outcome.parameters, result.parameters)
        else:
            result.message = error
            convert.gear_parameters_msg(spec.params, result.parameters)
        result.points = run.points
        result.n_points = run.n_points
        result.folds = run.folds
        result.summaries = run.summaries
        end = "succeed" if result.success else "abort"
        if outcome is not None and outcome.reason == "cancelled":
            end, result.interrupted, result.message = self._stopped_end(goal_handle, result.message)
        self.get_logger().info(f"run {run_id}: {end}: {result.message}")
        return self._finish(goal_handle, result, end)

    def _stopped_end(self, goal_handle, message: str) -> tuple[str, bool, str]:
        """(goal end, interrupted, message) of a goal stopped by its should_stop."""
        if self.stopping:
            return "abort", True, f"aborted: node shutting down; {message}"
        return ("canceled" if goal_handle.is_cancel_requested else "abort"), False, message

    def _stream(self, goal_handle, spec: compute.SweepSpec, run_id: str, goal, result_points: int,
                send_feedback=None, metadata=None):  # fmt: skip
        """Run ``spec``, every point, fold and summary published and recorded to the run's bag:
        (the _Run or None if the bag could not be opened, the SweepOutcome or None if the run
        raised, the bag path or "", the error message or "")."""
        config = self.config
        recorder, bag_path = None, ""
        try:
            if config.record:
                path = bag_path_inside(config.bag_directory, run_id)  # <run_id>.mcap, metadata.yaml
                recorder = BagRecorder(
                    path, self.topics(), {**self._run_metadata(run_id, spec, goal), **(metadata or {})},
                    custom_data={"mlg_run_id": run_id, "mlg_kind": run_id.rsplit("_", 1)[-1]},
                    flush_period=config.flush_period, chunk_size=config.chunk_size, library="mlg_ros sweep_node",
                )  # fmt: skip
                bag_path = str(path)
        except Exception as exc:  # noqa: BLE001 - e.g. an unwritable bag directory
            error = f"cannot record to {config.bag_directory!r}: {type(exc).__name__}: {exc}"
            self.get_logger().error(error)
            return None, None, "", error
        run = _Run(self, goal_handle, spec, run_id, recorder, result_points, send_feedback)
        self.get_logger().info(f"run {run_id}: {spec.kind.value}, {run.branches_total} branch(es)"
                               + (f", recording to {bag_path}" if recorder else ""))  # fmt: skip
        outcome, error = None, ""
        try:
            outcome = compute.run_sweep(spec, run.emit, run.should_stop)
        except compute.ParameterError as exc:
            error = f"bad goal: {exc}"
        except Exception as exc:  # noqa: BLE001 - a goal never takes the node down
            error = f"internal error ({type(exc).__name__}): {exc}"
            self.get_logger().error(f"run {run_id}: {error}")
        finally:
            if recorder is not None:
                try:
                    recorder.close()
                except Exception as exc:  # noqa: BLE001
                    self.get_logger().error(f"run {run_id}: closing {recorder.path} failed: {exc}")
        return run, outcome, bag_path, error

    def _run_design(self, goal_handle):
        """A Design goal: optimise (feedback per SLSQP iteration; stopped by cancellation, shutdown
        or design.max_seconds), then the optimum's branch published and recorded like a sweep's."""
        config = self.config
        goal = goal_handle.request
        result = Design.Result()
        try:
            request = convert.design_request(config.gear, goal, max_variables=config.design_max_variables)
        except compute.ParameterError as exc:
            result.message = f"bad goal: {exc}"
            self.get_logger().warning(result.message)
            return self._finish(goal_handle, result, "abort")
        run_id = make_run_id("design")
        deadline = time.monotonic() + config.design_max_seconds
        last = {"fb": Design.Feedback(phase="optimising")}

        def timed_out() -> bool:
            return time.monotonic() > deadline

        def should_stop() -> bool:
            return goal_handle.is_cancel_requested or self.stopping or timed_out()

        def publish(fb):
            if self.context.ok():
                goal_handle.publish_feedback(fb)

        def on_iteration(it) -> None:
            fb = Design.Feedback(iteration=it.iteration, start=it.start, starts_total=it.starts_total,
                                 peak_force=float(it.peak_force), variable_names=list(it.values),
                                 variable_values=[float(v) for v in it.values.values()], phase="optimising")  # fmt: skip
            last["fb"] = fb
            publish(fb)

        def branch_feedback(run, phase, theta1, parameter) -> None:
            fb = last["fb"]
            fb.points_done, fb.phase = run.n_points, f"branch of the optimum: {phase}"
            publish(fb)

        self.get_logger().info(f"run {run_id}: design over {', '.join(request.spec.variables)}, "
                               f"{len(request.cases) or 1} load case(s)")  # fmt: skip
        try:
            design = compute.run_design(request, on_iteration, should_stop, config.design_max_iterations)
        except compute.ParameterError as exc:
            result.message = f"bad goal: {exc}"
            self.get_logger().warning(f"run {run_id}: {result.message}")
            return self._finish(goal_handle, result, "abort")
        except Exception as exc:  # noqa: BLE001 - a goal never takes the node down
            result.message = f"internal error ({type(exc).__name__}): {exc}"
            self.get_logger().error(f"run {run_id}: {result.message}")
            return self._finish(goal_handle, result, "abort")
        convert.fill_design_result(result, design)
        stopped = goal_handle.is_cancel_requested or self.stopping
        if stopped:
            end, result.interrupted, message = self._stopped_end(goal_handle, f"cancelled: {design.message}")
            result.success, result.message = False, message
            self.get_logger().info(f"run {run_id}: {end}: {result.message}")
            return self._finish(goal_handle, result, end)
        if not design.success and timed_out():
            result.message = f"design.max_seconds = {config.design_max_seconds:g} s reached: {design.message}"
        spec = compute.optimum_branch_spec(request, design, ds_max=config.ds_max, max_steps=config.max_steps)
        convert.gear_parameters_msg(spec.params, result.parameters)
        design_json = json.dumps(convert.message_to_dict(result), default=str)
        run, outcome, result.bag_path, error = self._stream(
            goal_handle, spec, run_id, goal, 0, branch_feedback, {"kind": "design", "design_json": design_json})  # fmt: skip
        if run is not None:
            result.n_points = run.n_points
            if run.summaries:
                result.branch = run.summaries[0]
        end = "succeed" if result.success else "abort"
        if outcome is None:
            result.success, result.message = False, f"{result.message}; the optimum's branch: {error}"
            end = "abort"
        elif outcome.reason == "cancelled":
            end, result.interrupted, message = self._stopped_end(goal_handle, f"cancelled during the optimum's "
                                                                 f"branch: {outcome.message}")  # fmt: skip
            result.success, result.message = False, message
        elif not outcome.success:
            result.success, result.message = False, f"{result.message}; the optimum's branch: {outcome.message}"
            end = "abort"
        self.get_logger().info(f"run {run_id}: {end}: {result.message}")
        return self._finish(goal_handle, result, end)

    def _finish(self, goal_handle, result, end: str):
        if not self.context.ok():  # shut down by a signal: no client can be told any more
            return result
        try:
            getattr(goal_handle, end)()
        except Exception as exc:  # noqa: BLE001 - e.g. the context went away meanwhile
            if self.context.ok():
                self.get_logger().warning(f"could not set the goal state ({end}): {exc}")
        return result

    def _run_metadata(self, run_id: str, spec: compute.SweepSpec, goal) -> dict[str, str]:
        """The ``mlg_run`` metadata record: what was asked and the parameters it used."""
        params = convert.message_to_dict(convert.gear_parameters_msg(spec.params))
        flat = {}
        for name, value in params.items():
            if isinstance(value, dict):
                flat.update({f"gear.{name}.{k}": repr(v) for k, v in value.items()})
            else:
                flat[f"gear.{name}"] = repr(value)
        goal_dict = convert.message_to_dict(goal)
        return {
            "run_id": run_id,
            "kind": spec.kind.value,
            "gear_toml": gear_to_toml(spec.params, header=f"the gear of run {run_id}"),
            "node": self.get_fully_qualified_name(),
            "started_utc": datetime.now(timezone.utc).isoformat(),
            "theta1_from": repr(spec.theta1_from),
            "theta1_to": repr(spec.theta1_to),
            "unlock": spec.unlock.value,
            "parameter_name": spec.parameter_name,
            "parameter_from": repr(spec.parameter_from),
            "parameter_to": repr(spec.parameter_to),
            "parameter_step": repr(spec.parameter_step),
            "fold_parameter": spec.fold_parameter if spec.kind is compute.SweepKind.FOLD_CURVE else "",
            "fold_kind": spec.fold_kind if spec.kind is compute.SweepKind.FOLD_CURVE else "",
            "continuation.ds_max": repr(spec.ds_max),
            "continuation.max_steps": str(spec.max_steps),
            "branches_total": str(spec.branches_total()),
            "units": "SI: m, kg, N, N m, rad",
            "goal_json": json.dumps(goal_dict, default=str),
            "parameters_json": json.dumps(params),
            **flat,
        }

    # -- shutdown --------------------------------------------------------------------------
    def active_runs(self) -> int:
        with self._lock:
            return self._active

    def stop_runs(self, timeout: float = SHUTDOWN_TIMEOUT) -> bool:
        """Ask running sweeps to stop and wait (bounded) until their bags are closed."""
        self._stopping.set()
        deadline = time.monotonic() + timeout
        with self._lock:
            while self._active > 0:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._idle.wait(timeout=min(left, 0.5))
        return True

    def destroy_node(self):
        if not self.stop_runs():
            self.get_logger().error("sweeps still running at shutdown; their bags may lack a footer")
        self._action.destroy()
        self._design_action.destroy()
        return super().destroy_node()


def spin_until_signalled(executor, node: SweepNode, signals=(signal.SIGINT, signal.SIGTERM)) -> None:
    """Spin until SIGINT or SIGTERM, then shut down in order: no new goals, running sweeps stop and
    abort with ``interrupted`` (results sent while spinning on), bags closed; at most
    SHUTDOWN_TIMEOUT, then RESULT_LINGER more seconds for the last results to reach the clients."""
    received = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: received.set()) for sig in signals}
    try:
        while not received.is_set() and executor.context.ok():
            executor.spin_once(timeout_sec=0.1)
        node.get_logger().info("signal received: stopping the running sweeps")
        node._stopping.set()
        deadline = time.monotonic() + SHUTDOWN_TIMEOUT
        while node.active_runs() and time.monotonic() < deadline and executor.context.ok():
            executor.spin_once(timeout_sec=0.05)
        linger = time.monotonic() + RESULT_LINGER
        while time.monotonic() < linger and executor.context.ok():
            executor.spin_once(timeout_sec=0.05)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def main(args=None) -> int:
    args = ros_config.take_loopback_flag(sys.argv if args is None else args)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)  # SIGINT/SIGTERM: spin_until_signalled
    node = None
    executor = MultiThreadedExecutor(num_threads=EXECUTOR_THREADS)
    try:
        node = SweepNode()
        executor.add_node(node)
        spin_until_signalled(executor, node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:  # invalid start values (ParameterError is a ValueError)
        print(f"mlg_sweep: invalid parameter: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        executor.shutdown(timeout_sec=5.0)
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
