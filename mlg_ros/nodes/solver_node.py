"""``solver_node``: the equilibrium service of mlg.

Node ``mlg_solver``; service ``solve_equilibrium`` (mlg_msgs/srv/SolveEquilibrium, relative to the
node's namespace). Parameters, all read-only (see :mod:`mlg_ros.nodes.config` and
``mlg_ros/config/mlg.yaml``): ``gear.*`` (the default gear; a request changes its own copy with
overrides), ``newton.tolerance`` (scaled residual tolerance, default 1e-10) and
``newton.max_iterations`` (default 30) - the defaults of ``mlg solve`` - and ``executor.threads``
(requests solved at once, default 4).

Requests are taken by a MultiThreadedExecutor of ``executor.threads`` threads with the service in
a reentrant callback group; fast requests are solved there, slow ones (MODE_FORCE, a request with
its own gear: :func:`is_slow`) in a bounded pool of ``executor.slow_workers`` threads while the
executor goes on taking requests, so a slow request never holds up the fast ones behind it. The service's queues keep
:data:`SERVICE_QOS_DEPTH` requests and responses (reliable), so clients with windows of requests in
flight lose none (docs/ros_interface.md). ``success`` is true only for a converged solve whose
state holds finite numbers only; every value of a request is within the bounds of
:mod:`mlg_ros.messages.bounds` or the request is refused naming the field and the bound.

A request may send a whole gear as ``gear_toml`` (a gear file's text, at most 64 KiB) and/or stays
2..N as ``sidestays[]`` (at most 8 stays in all); the overrides then apply on top of that gear.
A request that is invalid (a gear_toml that does not parse, too many stays, unknown override, NaN, out-of-range value, a geometry that cannot
assemble at the angle) gets ``success = false`` and a message naming the field; so does a solve
that fails or hits a singular point (the message says why). Nothing a request contains stops the
node. Run with ``ros2 run mlg_ros solver_node`` or ``mlg-solver-node`` (ROS arguments as usual,
e.g. ``--ros-args -p gear.m_wheel:=450.0`` or ``--ros-args --params-file mlg_ros/config/mlg.yaml``;
``--loopback`` first: DDS on 127.0.0.1 only, see :mod:`mlg_ros.config`).
"""

from __future__ import annotations

import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_services_default
from rclpy.task import Future

from mlg_msgs.srv import SolveEquilibrium

from mlg_ros import config as ros_config
from mlg_ros.nodes import compute
from mlg_ros.messages import convert
from mlg_ros.nodes.config import FrozenParameters, ParameterSpec, gear_from_values, gear_parameter_specs, positive, positive_int

SERVICE_NAME = "solve_equilibrium"
NODE_NAME = "mlg_solver"
# Requests queue in the service's request reader until a worker takes them, responses in its
# response writer until acknowledged: with the default depth (10) requests and responses are
# silently dropped when several clients keep windows of calls in flight. 1000 covers 125 clients
# with 8 calls in flight each; clients use the same profile for their response reader.
SERVICE_QOS_DEPTH = 1000
SERVICE_QOS = QoSProfile(
    history=qos_profile_services_default.history, depth=SERVICE_QOS_DEPTH,
    reliability=qos_profile_services_default.reliability, durability=qos_profile_services_default.durability,
)  # fmt: skip


@dataclass(frozen=True)
class SolverConfig:
    gear: compute.GearParams
    newton_tolerance: float
    newton_max_iterations: int
    threads: int
    slow_workers: int


def is_slow(request) -> bool:
    """MODE_FORCE (a scan of the closed form over [0, 90] deg) and requests with their own gear
    (gear_toml to parse, further stays): the requests served by the slow pool."""
    return request.mode == SolveEquilibrium.Request.MODE_FORCE or bool(request.gear_toml) or len(request.sidestays) > 0


SOLVER_PARAMETERS = gear_parameter_specs() + [
    ParameterSpec("newton.tolerance", 1e-10, "Newton tolerance on the scaled residual inf-norm [1]",
                  "in [1e-14, 1e-6]", float_range=(1e-14, 1e-6)),  # fmt: skip
    ParameterSpec("newton.max_iterations", 30, "Newton iteration budget per solve", "in [1, 200]",
                  int_range=(1, 200)),  # fmt: skip
    ParameterSpec("executor.threads", 4, "executor threads: requests taken and fast ones solved at once (main)",
                  int_range=(1, 32)),  # fmt: skip
    ParameterSpec("executor.slow_workers", 2, "threads of the slow pool (MODE_FORCE, own gears): slow requests "
                  "solved at once", int_range=(1, 16)),  # fmt: skip
]


def _build_config(values: dict) -> SolverConfig:
    return SolverConfig(
        gear=gear_from_values(values),
        newton_tolerance=positive("newton.tolerance", values["newton.tolerance"]),
        newton_max_iterations=positive_int("newton.max_iterations", values["newton.max_iterations"]),
        threads=positive_int("executor.threads", values["executor.threads"]),
        slow_workers=positive_int("executor.slow_workers", values["executor.slow_workers"]),
    )


class SolverNode(Node):
    """Serves mlg_msgs/srv/SolveEquilibrium from mlg_solver.analysis.equilibrium.solve."""

    def __init__(self, **kwargs):
        super().__init__(kwargs.pop("node_name", NODE_NAME), **kwargs)
        self._settings = FrozenParameters(self, SOLVER_PARAMETERS, _build_config)
        self._slow = ThreadPoolExecutor(max_workers=self.config.slow_workers, thread_name_prefix="mlg_slow")
        self._service = self.create_service(SolveEquilibrium, SERVICE_NAME, self._on_solve, qos_profile=SERVICE_QOS,
                                            callback_group=ReentrantCallbackGroup())  # fmt: skip
        self.get_logger().info(f"serving {self._service.srv_name}")

    @property
    def config(self) -> SolverConfig:
        return self._settings.config

    def destroy_node(self):
        self._slow.shutdown(wait=True, cancel_futures=True)
        return super().destroy_node()

    async def _on_solve(self, request, response):
        """The service callback: fast requests are answered in the executor's thread; slow ones
        (:func:`is_slow`) in the bounded slow pool while the executor thread goes on taking
        requests, so requests queued behind slow ones are not held up."""
        if not is_slow(request) or self.executor is None:
            return self.answer(request, response)
        done = Future(executor=self.executor)
        done.add_done_callback(lambda _f: None)  # completing it then wakes the executor
        self._slow.submit(lambda: done.set_result(self.answer(request, response)))
        return await done

    def answer(self, request, response):
        """The response to ``request`` (any request: nothing in it raises out of here)."""
        config = self._settings.config
        params = None
        try:
            params, kwargs = convert.solve_arguments(config.gear, request)
            eq, state = compute.solve_equilibrium(params, request.theta1, tol=config.newton_tolerance,
                                                  max_iter=config.newton_max_iterations,
                                                  other_roots=request.other_roots, **kwargs)  # fmt: skip
            success, message = compute.honest_outcome(eq, state)
        except compute.ParameterError as exc:
            return convert.fill_solve_response(response, success=False, message=f"bad request: {exc}", params=params)
        except Exception as exc:  # noqa: BLE001 - a request never takes the node down
            self.get_logger().error(f"solve failed unexpectedly: {type(exc).__name__}: {exc}")
            return convert.fill_solve_response(
                response, success=False, message=f"internal error ({type(exc).__name__}): {exc}", params=params
            )
        response.other_theta1 = list(eq.other_theta1)
        return convert.fill_solve_response(response, success=success, message=message, state=state, params=params)


def main(args=None) -> int:
    args = ros_config.take_loopback_flag(sys.argv if args is None else args)
    rclpy.init(args=args)
    node = None
    executor = None
    try:
        node = SolverNode()
        executor = MultiThreadedExecutor(num_threads=node.config.threads)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:  # invalid start values (ParameterError is a ValueError)
        print(f"mlg_solver: invalid parameter: {exc}", file=sys.stderr)
        return 2
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=5.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
