"""Configuration files shipped with mlg_ros: the node parameters and the loopback-only DDS profile.

* ``mlg.yaml`` (:data:`PARAMS_FILE`): every parameter of ``solver_node`` and ``sweep_node`` with its
  default, range and meaning, in the ROS 2 parameters-file format; start a node with
  ``--ros-args --params-file <path>``. Generated from the nodes' parameter specifications by
  :func:`params_yaml` (``python -m mlg_ros.config --write-params`` rewrites it; a test checks that
  the shipped file is what the specifications give).
* ``fastdds_loopback.xml`` (:data:`LOOPBACK_PROFILE`): a Fast DDS profile that restricts every
  participant of a process to UDPv4 on 127.0.0.1 (unicast discovery to 127.0.0.1, no multicast,
  no shared memory, no other interface). :func:`loopback_environment` gives the environment that
  selects it; node executables take ``--loopback`` (before ``--ros-args``) to select it
  themselves, as do ``mlg demo`` and the tests.

``python -m mlg_ros.config`` prints both paths.
"""

from __future__ import annotations

import os
from pathlib import Path

HERE = Path(__file__).resolve().parent
PARAMS_FILE = HERE / "mlg.yaml"
LOOPBACK_PROFILE = HERE / "fastdds_loopback.xml"
LOOPBACK_FLAG = "--loopback"


def loopback_environment(env: dict | None = None) -> dict:
    """``env`` (default: this process's) with the loopback profile selected: Fast DDS, the profile
    as the default profile file, and ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (the profile bounds
    discovery to 127.0.0.1; rmw_fastrtps's own LOCALHOST setting would add sockets on 0.0.0.0 and
    on the machine's other interfaces)."""
    env = dict(os.environ if env is None else env)
    env.update(RMW_IMPLEMENTATION="rmw_fastrtps_cpp", FASTRTPS_DEFAULT_PROFILES_FILE=str(LOOPBACK_PROFILE),
               ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")  # fmt: skip
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("FASTDDS_BUILTIN_TRANSPORTS", None)  # the profile names its transports
    return env


def use_environment(env: dict) -> None:
    """Make ``env`` (this process's environment as :func:`loopback_environment` and the caller
    changed it) this process's own, the keys it removes included, before rclpy creates a
    participant: then an in-process client talks exactly as the nodes started with ``env``."""
    for key in set(os.environ) - set(env):
        del os.environ[key]
    os.environ.update(env)


def take_loopback_flag(argv: list[str]) -> list[str]:
    """``argv`` without ``--loopback`` (before ``--ros-args``); if it was there, this process's
    environment selects the loopback profile (before rclpy creates a participant)."""
    argv = list(argv)
    end = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    if LOOPBACK_FLAG in argv[:end]:
        argv.remove(LOOPBACK_FLAG)
        use_environment(loopback_environment())
    return argv


def _yaml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(_yaml_value(v) for v in value) + "]"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return str(value)


def _comment(spec) -> str:
    """The meaning, range and other constraints of a parameter, for its comment line."""
    parts = [spec.description]
    if spec.float_range is not None:
        parts.append(f"range [{spec.float_range[0]:.6g}, {spec.float_range[1]:.6g}]")
    if spec.int_range is not None:
        parts.append(f"range [{spec.int_range[0]}, {spec.int_range[1]}]")
    if spec.constraints:
        parts.append(spec.constraints)
    return "; ".join(parts)


def _section(key: str, specs, title: str) -> list[str]:
    lines = [f"# {title}", f"{key}:", "  ros__parameters:"]
    for spec in specs:
        lines.append(f"    # {_comment(spec)}")
        lines.append(f"    {spec.name}: {_yaml_value(spec.default)}")
    return lines + [""]


def params_yaml() -> str:
    """The text of ``mlg.yaml``: the shared ``gear.*`` parameters for every node (``/**``), then
    each node's own (``/**/mlg_solver``, ``/**/mlg_sweep``: any namespace)."""
    from mlg_ros.nodes.config import GEAR_PREFIX
    from mlg_ros.nodes.solver_node import NODE_NAME as SOLVER, SOLVER_PARAMETERS
    from mlg_ros.nodes.sweep_node import NODE_NAME as SWEEP, SWEEP_PARAMETERS

    def own(specs):
        return [s for s in specs if not s.name.startswith(GEAR_PREFIX)]

    gear = [s for s in SOLVER_PARAMETERS if s.name.startswith(GEAR_PREFIX)]
    head = [
        "# Parameters of the mlg nodes (solver_node, sweep_node): every one is read-only, fixed when",
        "# the node starts. Start a node with",
        "#   ros2 run mlg_ros sweep_node --ros-args --params-file mlg_ros/config/mlg.yaml",
        "# (or mlg-sweep-node ...). A value outside its range is refused at start with the range in",
        "# the reason; the gear is also validated as a whole. SI units and radians.",
        "# Generated by `python -m mlg_ros.config --write-params` from the nodes' specifications.",
        "",
    ]
    return "\n".join(
        head
        + _section("/**", gear, "The default gear every node serves (requests change their own copy)")
        + _section(f"/**/{SOLVER}", own(SOLVER_PARAMETERS), "solver_node")
        + _section(f"/**/{SWEEP}", own(SWEEP_PARAMETERS), "sweep_node")
    ).rstrip() + "\n"


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m mlg_ros.config", description=__doc__.splitlines()[0])
    ap.add_argument("--write-params", action="store_true", help=f"rewrite {PARAMS_FILE.name} from the specifications")
    args = ap.parse_args(argv)
    if args.write_params:
        PARAMS_FILE.write_text(params_yaml())
    print(f"parameters file: {PARAMS_FILE}")
    print(f"loopback profile: {LOOPBACK_PROFILE}")
    return 0
