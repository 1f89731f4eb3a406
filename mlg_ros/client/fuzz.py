"""Hostile requests for the fuzz test (tests/ros/test_hardening.py) and the load benchmark
(bench/bench_ros_load.py): one seeded generator, so both throw the same kinds of input."""

from __future__ import annotations

import math
import random

from mlg_msgs.msg import ActuatorGeometry, Sidestay
from mlg_msgs.srv import SolveEquilibrium

from mlg_ros.messages import convert


def hostile_request(rng: random.Random) -> SolveEquilibrium.Request:
    """A seeded random SolveEquilibrium request, mostly invalid: extreme and non-finite numbers,
    unknown, empty and over-long names, unpaired lists, lists beyond the bounds, bad gear_toml and
    too many sidestays."""

    extremes = [0.0, -0.0, 1e-300, 1e300, -1e300, 1e200, math.nan, math.inf, -math.inf, 1.0, -1.0, 0.5, 3.0, 98.1,
                1e5, 1e9]  # fmt: skip
    names = list(convert.OVERRIDE_NAMES) + ["bogus", "", "l1.x", "actuator", "hardpoint_a", "stay2.l3", "stay9.m2",
                                            "\x00", "gear.l1", "../l1"]  # fmt: skip

    def value():
        return rng.choice(extremes) if rng.random() < 0.5 else rng.uniform(-10, 10) * 10 ** rng.randint(-3, 6)

    r = SolveEquilibrium.Request()
    r.mode = rng.choice([0, 0, 0, 1, 2, 3, 255])
    r.theta1 = value() if rng.random() < 0.3 else rng.uniform(-0.2, 1.7)
    r.actuator_force = value()
    r.unlock_force = value() if rng.random() < 0.3 else 0.0
    r.actuator = ActuatorGeometry(**{k: value() for k in ("a", "b", "psi_d") if rng.random() < 0.2})
    shape = rng.random()
    k = rng.randint(0, 5) if shape < 0.95 else rng.choice([300, 5000])
    r.override_names = [rng.choice(names) if rng.random() < 0.98 else "n" * rng.randint(65, 2000) for _ in range(k)]
    r.override_values = [value() for _ in range(k if rng.random() < 0.95 else max(0, k - 1))]
    r.other_lock_knee = rng.random() < 0.1
    r.other_roots = rng.random() < 0.1
    if rng.random() < 0.03:
        r.gear_toml = rng.choice(["x = [", "[strut]\nL1 = -1\n", "\x00" * 10, "L1 = 1e300\n", "[[stays]]\n" * 20])
    if rng.random() < 0.03:
        r.sidestays = [Sidestay(l2=value(), m3=value()) for _ in range(rng.choice([1, 8, 12]))]
    return r
