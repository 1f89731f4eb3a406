"""Actuator sizing: the sized cylinder delivers the peak forces at the supply pressure."""

import math

import pytest

from mlg_solver.analysis.sizing import DEFAULT_PRESSURE, SizingInputs, size_actuator
from mlg_solver.gears.params import ParameterError


def test_bore_carries_the_peaks_at_the_supply_pressure():
    assert DEFAULT_PRESSURE == pytest.approx(3000 * 6894.757, rel=1e-3)  # 3000 psi
    s = size_actuator(233.8e3, 50e3, 0.2134, SizingInputs(rod_ratio=0.5))
    annulus = math.pi / 4 * (s.bore_for_tension**2 - (0.5 * s.bore_for_tension) ** 2)
    assert DEFAULT_PRESSURE * annulus == pytest.approx(233.8e3, rel=1e-12)  # rod side: tension
    assert DEFAULT_PRESSURE * math.pi / 4 * s.bore_for_compression**2 == pytest.approx(50e3, rel=1e-12)
    assert s.bore == s.bore_for_tension and s.sized_by == "tension" and s.rod == 0.5 * s.bore
    assert s.swept_volume == pytest.approx(math.pi / 4 * s.bore**2 * 0.2134, rel=1e-12)
    assert s.fluid_per_retraction == pytest.approx(s.swept_volume * 0.75, rel=1e-12)  # annulus: 1 - 0.5^2


def test_compression_can_size_the_bore():
    s = size_actuator(10e3, 100e3, 0.3, SizingInputs(pressure=10e6, rod_ratio=0.7))
    assert s.sized_by == "compression" and s.bore == s.bore_for_compression > s.bore_for_tension


@pytest.mark.parametrize("kw, field", [({"pressure": 0.0}, "pressure"), ({"rod_ratio": 1.0}, "rod_ratio"),
                                       ({"rod_ratio": float("nan")}, "rod_ratio")])  # fmt: skip
def test_bad_inputs_name_the_field(kw, field):
    with pytest.raises(ParameterError) as exc:
        SizingInputs(**kw)
    assert exc.value.field == field
    with pytest.raises(ParameterError, match="peak_tension"):
        size_actuator(-1.0, 0.0, 0.2)
