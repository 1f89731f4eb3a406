"""Node parameters: declared once, read-only, with descriptors, read into one frozen config object.

:class:`FrozenParameters` declares a node's parameters from a list of :class:`ParameterSpec` and
builds the node's config object from their values once, at start. Every parameter is read-only
(``ParameterDescriptor.read_only``): where files go, limits, tolerances and the served gear are
fixed when the node starts, and no peer on the DDS domain can change them for every other client
(a client changes its own request, never the node). Ranges are in the descriptors
(``floating_point_range`` / ``integer_range``), so a start value outside them is refused by rclpy
with the range in the reason; values the ranges cannot express (a whole gear that does not
assemble, an empty bag directory) are refused by the config's builder with a ValueError naming the
parameter. Set them at start with ``-p name:=value`` or ``--params-file`` (the shipped
``mlg_ros/config/mlg.yaml`` lists every parameter with its range and meaning). Callbacks read
``params.config``: one immutable object, never individual parameters.

Parameter names are namespaced: ``gear.*`` (the default gear, names as in mlg_msgs/GearParameters:
``gear.l1``, ``gear.hardpoint_a`` = [X, Y, Z], ``gear.actuator.psi_d``, ...), ``newton.*``,
``continuation.*``, ``recorder.*``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from mlg_ros.messages import aliases, bounds, convert

GEAR_PREFIX = "gear."


@dataclass(frozen=True)
class ParameterSpec:
    name: str
    default: object
    description: str
    constraints: str = ""
    float_range: tuple | None = None  # (from, to), inclusive
    int_range: tuple | None = None

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=True,
                                additional_constraints=self.constraints)  # fmt: skip
        if self.float_range is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(self.float_range[0]),
                                                         to_value=float(self.float_range[1]), step=0.0)]  # fmt: skip
        if self.int_range is not None:
            d.integer_range = [IntegerRange(from_value=int(self.int_range[0]), to_value=int(self.int_range[1]), step=1)]
        return d


def _gear_spec(row) -> ParameterSpec:
    b = bounds.bound(aliases.ALIASES.get(row.name, row.name.split(".")[-1]))
    scalar = not isinstance(row.default, list)
    text = "the gear is validated as a whole (mlg_solver.gears.params)"
    if b is not None and not scalar:
        text = f"each value in {b.text()}; " + text
    return ParameterSpec(GEAR_PREFIX + row.name, row.default, row.description, text,
                         float_range=(b.lo, b.hi) if b is not None and scalar else None)  # fmt: skip


def gear_parameter_specs() -> list[ParameterSpec]:
    """``gear.*``: the node's default gear (read-only; requests change their own copy with overrides)."""
    return [_gear_spec(row) for row in convert.gear_parameter_table()]


def gear_from_values(values: dict):
    """GearParams from ``{"gear.<name>": value}`` (other names ignored); ParameterError if invalid."""
    gear = {k[len(GEAR_PREFIX):]: v for k, v in values.items() if k.startswith(GEAR_PREFIX)}
    return convert.gear_params_from_ros(gear, prefix=GEAR_PREFIX)


def positive(name: str, value) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    return v


def positive_int(name: str, value, lo: int = 1) -> int:
    if not isinstance(value, int) or value < lo:
        raise ValueError(f"{name}: must be an integer >= {lo}, got {value!r}")
    return value


class FrozenParameters:
    """The read-only parameters of ``node`` declared from ``specs`` and kept as ``build(values)``.

    Raises at construction if a start value is invalid: rclpy's InvalidParameterValueException
    (outside a descriptor's range) or the builder's ValueError; the node then does not start."""

    def __init__(self, node, specs: list[ParameterSpec], build: Callable[[dict], object]):
        self._specs = list(specs)
        node.declare_parameters("", [(s.name, s.default, s.descriptor()) for s in self._specs])
        self._config = build({s.name: node.get_parameter(s.name).value for s in self._specs})

    @property
    def config(self):
        return self._config
