"""The README's demo, end to end: the paper's case study through the solver library and the ROS 2 nodes.

1. The solver library's demo (:mod:`mlg_solver.cli.demo`): equilibria, the validation table, a
   retraction branch, the case study in both unlock modes (data in ``out/study``).
2. Both nodes start as processes (DDS on the loopback interface only, a random ROS_DOMAIN_ID), a few
   equilibria are requested from ``solver_node`` and printed, and the case study's sweeps run
   through ``sweep_node`` (branches at psi_d = 6 and 50 deg, the family over psi_d for b = 10 % L1,
   the locus of maxima), each recorded to an MCAP file in ``bags/``.
3. The figures (``mlg report``) into ``out/report`` and, when rerun is installed, a replay of the
   recorded branch into an ``.rrd`` file beside the bag.

Run: ``make demo`` (builds .venv first) or ``.venv/bin/python -m mlg_ros.demo``.
"""

from __future__ import annotations

import math
import os
import random
import signal
import subprocess
import sys
import time

from mlg_solver.cli import demo as solver_demo
from mlg_solver.gears.params import GearParams


def _env():
    """This process's environment with DDS on the loopback interface only (the shipped profile,
    :func:`mlg_ros.config.loopback_environment`), a random domain and the log inside the project."""
    from mlg_ros.config import loopback_environment

    env = loopback_environment()
    env.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 101)))
    env.setdefault("ROS_LOG_DIR", os.path.abspath(".ros_log"))
    return env


def _start(exe: str, env, *ros_args):
    path = os.path.join(os.path.dirname(sys.executable), exe)
    return subprocess.Popen([path, "--ros-args", *ros_args], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


def ros_demo(bag_dir="bags"):
    from mlg_ros.config import use_environment

    env = _env()
    use_environment(env)  # the demo's own client: the nodes' profile, domain and log directory
    from mlg_ros.messages import convert
    from mlg_ros.client.client import RosClient
    from mlg_ros.nodes.compute import SweepSpec

    solver_demo.section(f"ROS 2: solver_node and sweep_node (ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, loopback only)")
    procs = [_start("mlg-solver-node", env), _start("mlg-sweep-node", env, "-p", f"bag_directory:={bag_dir}")]
    bags = []
    try:
        with RosClient("mlg_demo") as client:
            client.wait_for_solver(timeout=30.0)
            p = GearParams()
            for deg, mode, force in ((89.5, "theta", 0.0), (44.0, "theta", 0.0), (0.0, "theta", 0.0),
                                     (60.0, "force", 200e3), (89.5, "start_point", 0.0)):  # fmt: skip
                resp = client.solve(convert.solve_request(p, math.radians(deg), mode, force))
                s = resp.state
                print(f"  {mode:<11} Theta1 = {math.degrees(s.theta1):8.4f} deg  F_act = {s.actuator_force / 1e3:9.3f} kN"
                      f"  L_act = {s.actuator_length:.4f} m  F_unlock = {s.unlock_force:8.1f} N  success = {resp.success}")
            bad = client.solve(convert.solve_request(p, math.radians(90.0)))
            print(f"  at the dead point: success = {bad.success}: {bad.message[:110]}...")
            b10 = 0.10 * p.L1
            sweeps = [
                ("branch psi_d = 6 deg", SweepSpec("branch", params=p)),
                ("branch psi_d = 50 deg, F_unlock from the start point",
                 SweepSpec("branch", params=p.with_actuator(psi_d=math.radians(50)), unlock="start")),
                ("family over psi_d = 1..60 deg (5 deg steps), b = 10 % L1",
                 SweepSpec("family_psi_d", params=p.with_actuator(b=b10), parameter_from=math.radians(1),
                           parameter_to=math.radians(56), parameter_step=math.radians(5))),
                ("locus of maxima in (psi_d, F_act) from 6 to 60 deg",
                 SweepSpec("fold_curve", params=p, parameter_from=math.radians(6), parameter_to=math.radians(60))),
            ]  # fmt: skip
            for title, spec in sweeps:
                t0 = time.perf_counter()
                accepted, status, result = client.sweep(convert.sweep_goal(spec), timeout=600.0)
                dt = time.perf_counter() - t0
                folds = ", ".join(f"{'max' if f.kind == 1 else 'min'} {f.actuator_force / 1e3:.1f} kN @ "
                                  f"{math.degrees(f.theta1):.2f} deg" for f in list(result.folds)[:4])  # fmt: skip
                print(f"  {title}: {status}, {result.n_points} points, {len(result.summaries)} branches, "
                      f"{dt:.1f} s -> {result.bag_path}")
                if folds:
                    print(f"      folds: {folds}{' ...' if len(result.folds) > 4 else ''}")
                if result.summaries and math.isfinite(result.summaries[0].peak_force):
                    sm = result.summaries[0]
                    print(f"      first branch: peak {sm.peak_force / 1e3:.1f} kN, efficiency {100 * sm.efficiency:.1f} %, "
                          f"stroke {sm.stroke:.4f} m")
                bags.append(result.bag_path)
    finally:
        for proc in procs:
            _stop(proc)
    return bags


def main(argv=None) -> int:
    t0 = time.perf_counter()
    solver_demo.main()
    bags = ros_demo()
    solver_demo.section("Figures and replay")
    from mlg_solver.cli.main import main as mlg

    mlg(["report", "--out", "out/report"])
    try:
        import rerun  # noqa: F401
    except ImportError:
        print("rerun-sdk not installed: skipping the replay")
    else:
        if bags and bags[0]:
            mlg(["replay", bags[0]])  # the .rrd lands beside the .mcap, inside the run directory
    print(f"\nwhole demo finished in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
