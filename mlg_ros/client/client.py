"""Clients of the mlg nodes for scripts: the ``mlg call`` command, the load benchmark, tests.

:class:`RosClient` owns a private rclpy Context, one node and a single-threaded executor that
is spun only while waiting for a future, so a script can make blocking calls without ever
calling ``spin_until_future_complete`` inside a callback. Every wait has a timeout.
"""

from __future__ import annotations

import os
import time

import rclpy
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from mlg_msgs.action import Design, Sweep
from mlg_msgs.srv import SolveEquilibrium

from mlg_ros.nodes.solver_node import SERVICE_NAME, SERVICE_QOS
from mlg_ros.nodes.sweep_node import ACTION_NAME, ACTION_SERVICE_QOS, DESIGN_ACTION_NAME, FEEDBACK_QOS

STATUS_NAMES = {
    GoalStatus.STATUS_SUCCEEDED: "succeeded",
    GoalStatus.STATUS_CANCELED: "canceled",
    GoalStatus.STATUS_ABORTED: "aborted",
    GoalStatus.STATUS_UNKNOWN: "unknown",
}


SERVER_GONE_GRACE = 3.0  # [s] an action server missing from the graph this long has gone away


FEEDBACK_GRACE = 5.0  # [s] to wait after a result for the feedback still on its way


class SweepActionClient(ActionClient):
    """The Sweep (or Design) action's client with the server's queue depths (one feedback message
    per point; a Design goal's: per iteration, then per point of the optimum's branch).

    The result and the feedback travel on different channels, so the result can arrive while the
    last feedback messages are still queued in the client's (reliable) feedback reader; rclpy's
    ActionClient forgets a goal's feedback callback when its result arrives and then drops them.
    This client keeps the callback until :meth:`forget_feedback`, so every feedback message reaches
    it (``RosClient.sweep`` waits for the feedback of ``result.n_points`` points, bounded)."""

    def __init__(self, node, action: str = ACTION_NAME, action_type=Sweep):
        super().__init__(node, action_type, action, feedback_sub_qos_profile=FEEDBACK_QOS,
                         goal_service_qos_profile=ACTION_SERVICE_QOS, result_service_qos_profile=ACTION_SERVICE_QOS,
                         cancel_service_qos_profile=ACTION_SERVICE_QOS)  # fmt: skip

    def _remove_pending_result_request(self, future):  # rclpy's hook: keep the feedback callbacks
        kept = dict(self._feedback_callbacks)
        super()._remove_pending_result_request(future)
        self._feedback_callbacks.update(kept)

    def forget_feedback(self, goal_handle) -> None:
        self._feedback_callbacks.pop(bytes(goal_handle.goal_id.uuid), None)


def sweep_action_client(node, action: str = ACTION_NAME) -> SweepActionClient:
    return SweepActionClient(node, action)


def design_action_client(node, action: str = DESIGN_ACTION_NAME) -> SweepActionClient:
    return SweepActionClient(node, action, Design)


class NodeUnavailable(RuntimeError):
    """The service or action server was not discovered, or did not answer, in time."""


class RosClient:
    """A private ROS context with one node, for blocking calls from a script."""

    def __init__(self, name: str = "mlg_call", *, domain_id: int | None = None, args=None):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, args=args)
        try:
            self.node = rclpy.create_node(f"{name}_{os.getpid()}", context=self.context)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
        except Exception:
            self.context.try_shutdown()
            raise
        self._clients = {}

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        for client in self._clients.values():
            client.destroy()
        self.node.destroy_node()
        self.context.try_shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def spin_until(self, future, timeout: float) -> bool:
        """Spin until ``future`` is done or ``timeout`` [s] passed; True if done."""
        deadline = time.monotonic() + timeout
        while not future.done():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(left, 0.1))
        return True

    # -- service -----------------------------------------------------------------------------
    def solve_client(self, service: str = SERVICE_NAME):
        key = ("srv", service)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(SolveEquilibrium, service, qos_profile=SERVICE_QOS)
        return self._clients[key]

    def wait_for_solver(self, service: str = SERVICE_NAME, timeout: float = 10.0):
        client = self.solve_client(service)
        if not client.wait_for_service(timeout_sec=timeout):
            raise NodeUnavailable(f"service {service!r} not available after {timeout:g} s (is solver_node running "
                                  "with the same ROS_DOMAIN_ID and RMW?)")  # fmt: skip
        return client

    def solve(self, request, service: str = SERVICE_NAME, timeout: float = 10.0):
        """Call the equilibrium service; the response, or NodeUnavailable."""
        t0 = time.monotonic()
        client = self.wait_for_solver(service, timeout)
        future = client.call_async(request)
        if not self.spin_until(future, max(timeout - (time.monotonic() - t0), 1.0)):
            client.remove_pending_request(future)
            raise NodeUnavailable(f"no response from {service!r} within {timeout:g} s")
        return future.result()

    # -- action ------------------------------------------------------------------------------
    def sweep_client(self, action: str = ACTION_NAME, action_type=Sweep):
        key = ("action", action)
        if key not in self._clients:
            self._clients[key] = SweepActionClient(self.node, action, action_type)
        return self._clients[key]

    def design(self, goal, action: str = DESIGN_ACTION_NAME, **options):
        """Send a Design goal and wait for its result, as :meth:`sweep` (the same options)."""
        return self.sweep(goal, action, action_type=Design, **options)

    def sweep(self, goal, action: str = ACTION_NAME, *, timeout: float = 600.0, discovery_timeout: float = 10.0,
              on_feedback=None, cancel_when=None, cancel_timeout: float = 30.0, action_type=Sweep):  # fmt: skip
        """Send a Sweep goal (``action_type`` Design: a Design goal) and wait for its result:
        (accepted, status name, result or None).

        ``on_feedback(feedback)`` is called for every feedback message; ``cancel_when(feedback)``
        returning True cancels the goal (then the result holds what was computed). A
        KeyboardInterrupt while waiting cancels the goal too, then re-raises.
        """
        client = self.sweep_client(action, action_type)
        if not client.wait_for_server(timeout_sec=discovery_timeout):
            raise NodeUnavailable(f"action {action!r} not available after {discovery_timeout:g} s (is sweep_node "
                                  "running with the same ROS_DOMAIN_ID and RMW?)")  # fmt: skip
        state = {"cancel": False, "points_done": 0}

        def feedback(msg):
            state["points_done"] = max(state["points_done"], msg.feedback.points_done)
            if on_feedback is not None:
                on_feedback(msg.feedback)
            if cancel_when is not None and cancel_when(msg.feedback):
                state["cancel"] = True

        send = client.send_goal_async(goal, feedback_callback=feedback)
        if not self.spin_until(send, discovery_timeout):
            raise NodeUnavailable(f"goal not answered by {action!r} within {discovery_timeout:g} s")
        handle = send.result()
        if not handle.accepted:
            return False, "rejected", None
        result = handle.get_result_async()
        deadline = time.monotonic() + timeout
        cancelled = False
        gone_since = None
        try:
            while not result.done():
                now = time.monotonic()
                if state["cancel"] and not cancelled:
                    handle.cancel_goal_async()
                    cancelled = True
                    deadline = min(deadline, now + cancel_timeout)
                if now > deadline:
                    raise NodeUnavailable(f"no result from {action!r} within {timeout:g} s")
                if client.server_is_ready():
                    gone_since = None
                elif gone_since is None:
                    gone_since = now
                elif now - gone_since > SERVER_GONE_GRACE:
                    raise NodeUnavailable(f"action server {action!r} went away before sending the result")
                self.executor.spin_once(timeout_sec=0.1)
        except KeyboardInterrupt:
            handle.cancel_goal_async()
            self.spin_until(result, cancel_timeout)
            raise
        response = result.result()
        grace = time.monotonic() + FEEDBACK_GRACE  # the feedback of the last points may still be queued
        while state["points_done"] < response.result.n_points and time.monotonic() < grace:
            self.executor.spin_once(timeout_sec=0.05)
        client.forget_feedback(handle)
        return True, STATUS_NAMES.get(response.status, str(response.status)), response.result
