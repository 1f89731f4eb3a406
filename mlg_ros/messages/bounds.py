r"""What the ROS side accepts: physical bounds of gear parameters and sizes of requests.

:mod:`mlg_solver.gears.params` refuses values that make no gear (negative lengths, a non-positive
gravity, psi_d outside (0, 90) deg); a served node also refuses values no landing gear has, so that
no request can make the solver compute with masses of 1e200 kg and report an infinite residual as
a solution. The bounds are wide (a gear of an aircraft ten times an A380's size and a load factor
of 10 g pass) and stated in every refusal:

=================  ==========================================  ==============================
unit               parameters                                  accepted
=================  ==========================================  ==============================
m                  l1..l5, actuator a and b, hardpoints,       \|value\| <= 100 m
                   strut_diameter, wheel_radius
kg                 m1..m5, m_wheel                             0 .. 100,000 kg
N, N m             unlock_force, moment                        \|value\| <= 1e8
m/s^2              gravity (load factor times g)               \|value\| <= 100 m/s^2 (10 g = 98.1)
m/s                flow_speed                                  \|value\| <= 400 m/s
kg/m^3             air_density                                 0 .. 10 kg/m^3
1                  cd_strut, cd_wheel                          \|value\| <= 10
rad                flow_angle                                  \|value\| <= 2 pi
=================  ==========================================  ==============================

Request sizes: at most :data:`MAX_OVERRIDES` overrides, names at most :data:`MAX_NAME_LENGTH`
characters (gear_toml and sidestays are bounded in :mod:`mlg_ros.messages.convert`).
"""

from __future__ import annotations

import dataclasses
import math

from mlg_solver.gears.params import GearParams, ParameterError, Sidestay

from mlg_ros.messages import aliases

MAX_GRAVITY = 100.0  # [m/s^2]: a load factor of 10 g (10 x the model's 9.81) passes
MAX_OVERRIDES = 256  # override_names / override_values entries in one request
MAX_NAME_LENGTH = 64  # characters of one override name


@dataclasses.dataclass(frozen=True)
class Bound:
    lo: float
    hi: float
    unit: str

    def text(self) -> str:
        return f"[{self.lo:.6g}, {self.hi:.6g}] {self.unit}"


_BY_UNIT = {
    "m": Bound(-100.0, 100.0, "m"),
    "kg": Bound(0.0, 1e5, "kg"),
    "N": Bound(-1e8, 1e8, "N"),
    "N m": Bound(-1e8, 1e8, "N m"),
    "m/s^2": Bound(-MAX_GRAVITY, MAX_GRAVITY, "m/s^2"),
    "m/s": Bound(-400.0, 400.0, "m/s"),
    "kg/m^3": Bound(0.0, 10.0, "kg/m^3"),
    "1": Bound(-10.0, 10.0, "[1]"),
    "rad": Bound(-2 * math.pi, 2 * math.pi, "rad"),
}


def _fields(cls) -> dict:
    return {f.name: f.metadata for f in dataclasses.fields(cls) if f.metadata.get("unit") in _BY_UNIT}


_GEAR, _STAY, _ACTUATOR = _fields(GearParams), _fields(Sidestay), _fields(type(GearParams().actuator))


def bound(canonical: str) -> Bound | None:
    """The bound of a canonical parameter name (``L1``, ``m2``, ``A``, ``gravity``, ``b``)."""
    for table in (_GEAR, _STAY, _ACTUATOR):
        if canonical in table:
            return _BY_UNIT[table[canonical]["unit"]]
    return None


def _check(name: str, doc: str, b: Bound, value) -> None:
    values = value if isinstance(value, tuple) else (value,)
    for k, v in enumerate(values):
        if not b.lo <= v <= b.hi:
            axes = aliases.POINT_AXES.get(name.split(".")[-1])
            label = f"{name}.{axes[k]}" if isinstance(value, tuple) and axes else name
            raise ParameterError(label, f"must be in {b.text()} ({doc}), got {v!r}")


def check_bounds(params: GearParams, prefix: str = "") -> GearParams:
    """``params`` if every value is within its bound, else a ParameterError naming the ROS name
    (``prefix`` + ``m2``, ``stay2.hardpoint_a.y``, ``actuator.b``) and the bound."""
    for field, meta in _GEAR.items():
        _check(prefix + aliases.CANONICAL_TO_ROS[field], meta["doc"], _BY_UNIT[meta["unit"]], getattr(params, field))
    for field, meta in _ACTUATOR.items():
        _check(f"{prefix}actuator.{field}", meta["doc"], _BY_UNIT[meta["unit"]], getattr(params.actuator, field))
    for k, stay in enumerate(params.stays):
        stay_prefix = prefix + ("" if k == 0 else f"stay{k + 1}.")
        for field, meta in _STAY.items():
            _check(stay_prefix + aliases.CANONICAL_TO_ROS[field], meta["doc"], _BY_UNIT[meta["unit"]],
                   getattr(stay, field))
    return params


def check_overrides_size(names, values) -> None:
    """Refuse override lists beyond :data:`MAX_OVERRIDES` or names beyond :data:`MAX_NAME_LENGTH`
    before anything else is done with them."""
    for field, seq in (("override_names", names), ("override_values", values)):
        if len(seq) > MAX_OVERRIDES:
            raise ParameterError(field, f"has {len(seq)} entries; at most {MAX_OVERRIDES} are allowed")
    for i, name in enumerate(names):
        if len(name) > MAX_NAME_LENGTH:
            raise ParameterError(f"override_names[{i}]", f"is {len(name)} characters long; at most "
                                 f"{MAX_NAME_LENGTH} are allowed")  # fmt: skip
