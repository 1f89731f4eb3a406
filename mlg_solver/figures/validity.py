"""The quasi-static validity figure: ``mlg crosscheck --dynamic --figure docs/figures/fig_validity.png``.

Two panels against Theta1 [deg] (retraction left to right), from a
:class:`mlg_solver.crosscheck.dynamic.Validity`:

* (a) the actuator force [kN] of Exudyn's dynamic retraction for each total time T beside mlg's
  quasi-static force at the same angles (the y range is held to the quasi-static scale; the fastest
  retractions leave it);
* (b) |dynamic - quasi-static| over the peak quasi-static force [%], log scale, with the 1 %, 5 %
  and 10 % lines: the curves are the same shape shifted by 1/T^2.

matplotlib is imported only inside :func:`validity_figure` (Agg canvas, no pyplot state).
"""

from __future__ import annotations

import math

import numpy as np

from mlg_solver.crosscheck.dynamic import START_UP
from mlg_solver.figures.report import _figure, _save


def validity_figure(v, path: str | None = None):
    """Draw (and with ``path`` save) the figure; returns the matplotlib Figure."""
    fig = _figure(10.0, 4.2)
    ax_f, ax_d = fig.subplots(1, 2)
    longest = max(v.runs, key=lambda r: r.T)
    colours = [f"C{i}" for i in range(len(v.runs))]
    for r, c in zip(sorted(v.runs, key=lambda r: r.T), colours):
        th = np.degrees(r.theta1)
        ax_f.plot(th, r.force_dynamic / 1e3, color=c, lw=1.2, label=f"T = {r.T:g} s")
        rel = np.abs(r.force_dynamic - r.force_quasi_static) / r.peak_force
        ax_d.semilogy(th[START_UP:], np.maximum(100 * rel[START_UP:], 1e-6), color=c, lw=1.2,
                      label=f"T = {r.T:g} s (max {100 * r.max_rel:.3g} %)")  # fmt: skip
    ax_f.plot(np.degrees(longest.theta1), longest.force_quasi_static / 1e3, "k--", lw=1.6, label="quasi-static (mlg)")
    qs = longest.force_quasi_static / 1e3
    lo, hi = min(0.0, float(np.min(qs))), float(np.max(qs))
    ax_f.set_ylim(lo - 0.6 * (hi - lo), hi + 0.6 * (hi - lo))
    for x in (1, 5, 10):
        ax_d.axhline(x, color="0.5", lw=0.8, ls=":")
        ax_d.annotate(f"{x} %", (math.degrees(v.theta_end), x), xytext=(-2, 2), textcoords="offset points",
                      ha="right", va="bottom", fontsize=7, color="0.4")  # fmt: skip
    for ax in (ax_f, ax_d):
        ax.set_xlim(math.degrees(v.theta_start), math.degrees(v.theta_end))
        ax.set_xlabel("strut angle Theta1 [deg] (90 deployed, 0 retracted)")
        ax.grid(alpha=0.3)
    ax_f.set_ylabel("actuator force F_act [kN]")
    ax_f.set_title("(a) dynamic retraction in total time T vs quasi-static", fontsize=9)
    ax_f.legend(fontsize=7, loc="best")
    ax_d.set_ylabel("|dynamic - quasi-static| / peak quasi-static force [%]")
    limits = "\n".join(f"under {100 * x:g} % for T > {t:.3g} s" for x, t in v.thresholds)
    ax_d.set_title("(b) difference to the quasi-static force (scales as 1/T^2)", fontsize=9)
    ax_d.text(0.98, 0.02, f"max difference x T^2 = {100 * v.coefficient:.4g} % s^2\n{limits}", transform=ax_d.transAxes,
              ha="right", va="bottom", fontsize=7, bbox=dict(fc="white", ec="0.7", alpha=0.9))
    ax_d.legend(fontsize=7, loc="lower left")
    if path:
        _save(fig, path)
    return fig
