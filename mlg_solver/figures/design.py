"""The Pareto front of peak actuator force against stroke: ``mlg design --pareto --plot OUT.png``.

One panel: the optimum peak force [kN] for each stroke limit S_max (epsilon-constraint,
:func:`mlg_solver.analysis.design.pareto`), each point marked by the kind of its peak (start value,
interior maximum, retracted hold), and the gear's own design (the paper's default a = b = 10 % L1,
psi_d = 6 deg) as a star. Beside the PNG a CSV with exactly what is drawn (floats by ``repr``).

matplotlib is imported only inside :func:`fig_pareto` (Agg canvas, no pyplot state).
"""

from __future__ import annotations

import math
import os

from mlg_solver.figures.report import C_PAPER, FigureFile, _csv, _figure, _save
from mlg_solver.figures.stay_study import KIND_STYLE

NAME = "figdesign_pareto"
HEADER = ["stroke_max_m", "stroke_m", "peak_force_N", "peak_kind", "a_m", "b_m", "psi_d_deg", "efficiency", "success"]


def pareto_rows(front) -> list:
    return [[float(s), float(p.stroke), float(p.peak_force), str(p.peak_kind), p.params.actuator.a,
             p.params.actuator.b, math.degrees(p.params.actuator.psi_d), float(p.efficiency), bool(ok)]
            for s, p, ok in zip(front.stroke_max, front.points, front.success)]  # fmt: skip


def fig_pareto(front, png: str) -> FigureFile:
    """Draw the front into ``png`` (and ``<png stem>.csv``); returns the FigureFile."""
    fig = _figure(7.0, 4.6)
    ax = fig.add_subplot(1, 1, 1)
    ok = [p for p, s in zip(front.points, front.success) if s]
    ax.plot([p.stroke for p in ok], [p.peak_force / 1e3 for p in ok], "-", color="0.5", lw=1, zorder=1)
    for kind, (marker, label) in KIND_STYLE.items():
        pts = [p for p in ok if str(p.peak_kind) == kind]
        if pts:
            ax.plot([p.stroke for p in pts], [p.peak_force / 1e3 for p in pts], marker, ls="none", label=f"optimum: {label}")
    ref = front.reference
    ax.plot([ref.stroke], [ref.peak_force / 1e3], "*", ms=14, color=C_PAPER, ls="none",
            label=f"the gear's design (a = {ref.params.actuator.a:.3g} m, b = {ref.params.actuator.b:.3g} m, "
            f"psi_d = {math.degrees(ref.params.actuator.psi_d):.3g} deg)")  # fmt: skip
    ax.set_xlabel("stroke [m]")
    ax.set_ylabel("enveloping peak actuator force [kN]")
    ax.set_title("Pareto front: minimum peak force for each stroke limit (epsilon-constraint)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    os.makedirs(os.path.dirname(os.path.abspath(png)), exist_ok=True)
    _save(fig, png)
    data = _csv(os.path.splitext(png)[0] + ".csv", HEADER, pareto_rows(front))
    caption = "peak actuator force against stroke at the optimum for each S_max; star: the gear's own design"
    return FigureFile(NAME, png, [data], caption, {"reference_stroke_m": ref.stroke, "reference_peak_N": ref.peak_force},
                      fig)  # fmt: skip


__all__ = ["fig_pareto", "pareto_rows"]
