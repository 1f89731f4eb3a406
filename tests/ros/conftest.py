"""Fixtures of the ROS tests (tests/ros): environment, private contexts, spinning executors.

Every ROS test runs with Fast DDS restricted to the loopback interface by the shipped profile
(mlg_ros/config/fastdds_loopback.xml: UDPv4 on 127.0.0.1 only), a random ROS_DOMAIN_ID per module,
ROS_LOG_DIR inside the project (Makefile) or the test's tmp dir, and ROS_PYTHON_CHECK_FIELDS=1
(set before any message module is imported, so that every message built checks its fields).
"""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path

import pytest

os.environ["ROS_PYTHON_CHECK_FIELDS"] = "1"
sys.path.insert(0, os.path.dirname(__file__))

from _ros_helpers import Clients, Spinner, add_client_entities  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def ros_environment(tmp_path_factory):
    from mlg_ros.config import loopback_environment

    mp = pytest.MonkeyPatch()
    for name in ("ROS_LOCALHOST_ONLY", "FASTDDS_BUILTIN_TRANSPORTS"):
        mp.delenv(name, raising=False)
    for name, value in loopback_environment({}).items():
        mp.setenv(name, value)
    mp.setenv("ROS_PYTHON_CHECK_FIELDS", "1")
    if not os.environ.get("ROS_LOG_DIR"):
        mp.setenv("ROS_LOG_DIR", str(tmp_path_factory.mktemp("ros_log")))
    yield
    mp.undo()


@pytest.fixture(scope="module")
def ros_domain() -> int:
    return random.randint(0, 101)


@pytest.fixture(scope="module")
def ros_namespace() -> str:
    """A namespace of this module's nodes: other ROS users of the machine that happen to pick the
    same random domain cannot mix their messages into ours."""
    return f"/mlg_test_{os.getpid()}_{random.randrange(16**6):06x}"


def _needs_ros():
    pytest.importorskip("rclpy")
    pytest.importorskip("mlg_msgs")


@pytest.fixture(scope="module")
def ros_context(ros_domain):
    """A private, initialised rclpy Context in the module's domain."""
    _needs_ros()
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain)
    yield context
    context.try_shutdown()


@pytest.fixture(scope="module")
def inproc(ros_context, ros_namespace, tmp_path_factory):
    """solver_node and sweep_node in this process (one context), plus a client node with a
    service client, an action client and subscribers to the sweep topics, all spinning in a
    MultiThreadedExecutor thread. Client-side entities live as long as the executor (destroying
    them while it spins races with its wait set)."""
    import rclpy
    from rclpy.parameter import Parameter

    from mlg_ros.nodes.solver_node import SolverNode
    from mlg_ros.nodes.sweep_node import SweepNode

    bags = tmp_path_factory.mktemp("bags")
    ns = ros_namespace
    solver = SolverNode(context=ros_context, namespace=ns)
    sweep = SweepNode(context=ros_context, namespace=ns,
                      parameter_overrides=[Parameter("bag_directory", value=str(bags))])  # fmt: skip
    client = rclpy.create_node("mlg_test_client", namespace=ns, context=ros_context)

    env = Clients()
    env.context, env.solver, env.sweep, env.client, env.bags = ros_context, solver, sweep, client, Path(bags)
    add_client_entities(env, client, ns)
    spinner = Spinner(ros_context, [solver, sweep, client], threads=6)
    yield env
    spinner.close()


@pytest.fixture(scope="module")
def solve_client(inproc):
    """Blocking calls of the in-process solver's service (retried if the middleware drops one)."""
    from _ros_helpers import call_retrying

    assert inproc.solve_client.wait_for_service(timeout_sec=30.0), "service not discovered"
    return lambda request: call_retrying(inproc.solve_client, request, 30.0, what="the service response")


@pytest.fixture(scope="module")
def sweep_client(inproc):
    """The in-process sweep node's action client, its server discovered."""
    assert inproc.action_client.wait_for_server(timeout_sec=30.0), "action server not discovered"
    return inproc.action_client
