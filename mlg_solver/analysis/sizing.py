"""Hydraulic actuator sizing from the retraction's forces: bore, rod, swept and fluid volumes.

F_act > 0 is tension (docs/model.md: pulling P to Q). Tension is carried by the rod side (the annulus,
area pi/4 (D^2 - d^2), d = rod_ratio D), compression by the cap side (the full bore, pi/4 D^2),
both at the supply pressure. The bore is the larger of the two requirements, the rod d = rod_ratio
D. Over a retraction the actuator shortens by the stroke (L_act rises monotonically with Theta1 on
[0, 90] deg), so the fluid supplied per retraction fills the rod side: pi/4 (D^2 - d^2) stroke; the
swept volume is the cap side's, pi/4 D^2 stroke. SI units throughout (Pa, m, m^3).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from mlg_solver.gears.params import ParameterError, finite_number

DEFAULT_PRESSURE = 20.7e6  # [Pa] 3000 psi, a common aircraft hydraulic supply pressure
DEFAULT_ROD_RATIO = 0.5  # [1] rod diameter / bore


@dataclass(frozen=True)
class SizingInputs:
    """Supply pressure [Pa] (> 0) and rod-to-bore diameter ratio, in (0, 1)."""

    pressure: float = DEFAULT_PRESSURE
    rod_ratio: float = DEFAULT_ROD_RATIO

    def __post_init__(self):
        if not finite_number("pressure", self.pressure) > 0:
            raise ParameterError("pressure", f"must be > 0 Pa, got {self.pressure!r}")
        if not 0 < finite_number("rod_ratio", self.rod_ratio) < 1:
            raise ParameterError("rod_ratio", f"must be in (0, 1), got {self.rod_ratio!r}")


@dataclass(frozen=True)
class ActuatorSizing:
    pressure: float  # [Pa]
    rod_ratio: float  # [1]
    peak_tension: float  # [N] largest F_act > 0 (0 if none)
    peak_compression: float  # [N] largest -F_act > 0 (0 if none)
    bore_for_tension: float  # [m] bore whose annulus carries the peak tension
    bore_for_compression: float  # [m] bore that carries the peak compression
    bore: float  # [m] the larger
    rod: float  # [m] rod_ratio * bore
    sized_by: str  # "tension" | "compression"
    stroke: float  # [m]
    swept_volume: float  # [m^3] cap side: pi/4 bore^2 stroke
    fluid_per_retraction: float  # [m^3] rod side filled as the actuator shortens

    def as_dict(self) -> dict:
        return asdict(self)


def size_actuator(peak_tension: float, peak_compression: float, stroke: float,
                  inputs: SizingInputs = SizingInputs()) -> ActuatorSizing:  # fmt: skip
    """Bore and rod for the given peak tension and compression [N] (each >= 0) and stroke [m]."""
    for name, v in (("peak_tension", peak_tension), ("peak_compression", peak_compression), ("stroke", stroke)):
        if not finite_number(name, v) >= 0:
            raise ParameterError(name, f"must be >= 0, got {v!r}")
    p, r = inputs.pressure, inputs.rod_ratio
    d_t = math.sqrt(4 * peak_tension / (math.pi * p * (1 - r * r)))
    d_c = math.sqrt(4 * peak_compression / (math.pi * p))
    bore = max(d_t, d_c)
    cap = math.pi / 4 * bore**2
    return ActuatorSizing(p, r, peak_tension, peak_compression, d_t, d_c, bore, r * bore,
                          "tension" if d_t >= d_c else "compression", stroke, cap * stroke,
                          cap * (1 - r * r) * stroke)  # fmt: skip


__all__ = ["ActuatorSizing", "SizingInputs", "size_actuator", "DEFAULT_PRESSURE", "DEFAULT_ROD_RATIO"]
