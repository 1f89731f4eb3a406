"""The dual-stay design study as a figure: ``mlg report --gear gears/dual_sidestay.toml --vary-stay 2``.

``figdual_stay_study.png``, four panels against the varied stay's cone angle phi [deg] (the data of
:func:`mlg_solver.analysis.stay_study.run_stay_study`):

* (a) the peak actuator force over the retraction [kN], its kind (start value, interior maximum,
  retracted hold, ...) as the marker;
* (b) the efficiency [%] (the stroke, the same at every phi here, in the title);
* (c) the lock links' axial force over the retraction, min and max of N4 and N5 [N], tension
  positive, with the zero line and the angles where a link's min or max crosses zero;
* (d) the fold locus in (phi, F_act): the interior maxima and minima of F_act(Theta1).

In every panel the angles where the stay cannot close somewhere along the retraction (outside the
assembly boundaries) are shaded. Data beside the PNG, floats written with ``repr`` (exact):
``figdual_stay_study.csv`` (one row per representative phi) and ``figdual_stay_study_marks.csv``
(assembly boundaries, sign changes, fold locus points).

matplotlib is imported only inside :func:`fig_dual_stay_study` (Agg canvas, no pyplot state).
"""

from __future__ import annotations

import math
import os

import numpy as np

from mlg_solver.figures.report import C_MAX, C_MIN, FigureFile, _csv, _figure, _save

NAME = "figdual_stay_study"
ROW_HEADER = ["phi_deg", "peak_force_N", "peak_kind", "peak_theta1_deg", "efficiency", "stroke_m",
              "N4_min_N", "N4_theta1_min_deg", "N4_max_N", "N4_theta1_max_deg",
              "N5_min_N", "N5_theta1_min_deg", "N5_max_N", "N5_theta1_max_deg"]  # fmt: skip
MARK_HEADER = ["mark", "phi_deg", "theta1_deg", "value_N", "detail"]
KIND_STYLE = {  # peak kind -> (marker, label)
    "start": ("o", "start value (Theta1 = 89.5 deg)"),
    "fold_maximum": ("^", "interior maximum"),
    "retracted_hold": ("s", "retracted hold (Theta1 = 0)"),
}
C_N4, C_N5 = "#1b9e77", "#d95f02"
C_OUT = "#bdbdbd"
C_SIGN = "#7570b3"
QUICK_SIZE = dict(n_dense=21, n_theta=481, n_scan=241)  # as `mlg study --vary-stay K --quick`


def study_rows(res) -> list:
    """The per-phi rows of the CSV (floats as computed)."""
    deg = math.degrees
    out = []
    for r in res.rows:
        m, a4, a5 = r.metrics, r.axial_of(4), r.axial_of(5)
        out.append([deg(r.phi), float(m.peak_force), str(m.peak_kind), deg(m.peak_theta1), float(m.efficiency),
                    float(m.stroke), float(a4.min), deg(a4.theta1_min), float(a4.max), deg(a4.theta1_max),
                    float(a5.min), deg(a5.theta1_min), float(a5.max), deg(a5.theta1_max)])  # fmt: skip
    return out


def study_marks(res) -> list:
    deg = math.degrees
    out = [["boundary", deg(b.phi), deg(b.theta1), "", f"{b.side}:{b.closure}"] for b in res.boundaries]
    out += [["sign_change", deg(c.phi), deg(c.theta1), 0.0, f"N{c.link}:{c.extreme}"] for c in res.sign_changes]
    out += [["fold", deg(f.phi), deg(f.theta1), float(f.actuator_force), f.kind] for f in res.fold_locus]
    return out


def _shade(ax, res, xlim):
    """Grey where the stay cannot close somewhere along the retraction (outside the boundaries)."""
    for b in res.boundaries:
        p = math.degrees(b.phi)
        lo, hi = (xlim[0], p) if b.side == "lower" else (p, xlim[1])
        ax.axvspan(lo, hi, color=C_OUT, alpha=0.45, lw=0, zorder=0)
        ax.axvline(p, color="dimgrey", lw=1.0, ls="-", zorder=1)


def fig_dual_stay_study(out, res, gear_label="") -> FigureFile:
    """Draw the study ``res`` (a :class:`~mlg_solver.analysis.stay_study.StayStudy`) into ``out``."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    deg = math.degrees
    rows = study_rows(res)
    phi = np.array([r[0] for r in rows])
    peak = np.array([r[1] for r in rows]) / 1e3
    kinds = [r[2] for r in rows]
    eff = 100 * np.array([r[4] for r in rows])
    stroke = np.array([r[5] for r in rows])
    n4 = np.array([[r[6], r[8]] for r in rows])
    n5 = np.array([[r[10], r[12]] for r in rows])
    lo, hi = (deg(v) for v in res.phi_range)
    pad = max(4.0, 0.08 * (hi - lo))
    xlim = (lo - pad, hi + pad)
    s = res.stay

    fig = _figure(12.5, 8.6)
    ax_p, ax_e, ax_n, ax_f = (fig.add_subplot(2, 2, i + 1) for i in range(4))
    for ax in (ax_p, ax_e, ax_n, ax_f):
        _shade(ax, res, xlim)
        ax.set_xlim(*xlim)
        ax.grid(alpha=0.3)
        ax.set_xlabel(f"phi [deg] (cone angle of stay {s}'s airframe point A)")

    # (a) peak force and its kind
    ax_p.plot(phi, peak, "-", color="black", lw=1.4, zorder=3)
    for kind in dict.fromkeys(kinds):
        mk, lab = KIND_STYLE.get(kind, ("D", kind.replace("_", " ")))
        sel = np.array([k == kind for k in kinds])
        ax_p.plot(phi[sel], peak[sel], mk, color="black", mfc="white", ms=6, zorder=4, label=f"peak = {lab}")
    ax_p.set_ylabel("peak F_act over the retraction [kN]")
    ax_p.set_title("(a) peak actuator force, marker = where the peak is", fontsize=10)

    # (b) efficiency
    ax_e.plot(phi, eff, "-o", color="#6a3d9a", lw=1.4, ms=3.5, zorder=3)
    ax_e.set_ylabel("efficiency = work / (F_max x stroke) [%]")
    st = (f"stroke {stroke.min():.4f} m at every phi" if np.ptp(stroke) < 1e-9
          else f"stroke {stroke.min():.4f} - {stroke.max():.4f} m")  # fmt: skip
    ax_e.set_title(f"(b) efficiency ({st})", fontsize=10)

    # (c) lock-link axial forces
    ax_n.axhline(0.0, color="black", lw=1.0, zorder=2)
    for n, col, name in ((n4, C_N4, "N4 (link 4, D-C)"), (n5, C_N5, "N5 (link 5, D-E)")):
        ax_n.plot(phi, n[:, 1], "-", color=col, lw=1.6, zorder=3, label=f"{name} max")
        ax_n.plot(phi, n[:, 0], "--", color=col, lw=1.6, zorder=3, label=f"{name} min")
    for n, col, k in ((n4, C_N4, 4), (n5, C_N5, 5)):  # where a link stays in tension (or compression) throughout
        for col_i, extreme, sgn, what in ((0, "min", 1.0, "tension"), (1, "max", -1.0, "compression")):
            cuts = sorted(deg(c.phi) for c in res.sign_changes if c.link == k and c.extreme == extreme)
            edges = [lo, *cuts, hi]
            labelled = False
            for a, b in zip(edges[:-1], edges[1:]):
                inside = (phi > a) & (phi < b)
                if inside.any() and np.all(sgn * n[inside, col_i] > 0):
                    ax_n.axvspan(a, b, color=col, alpha=0.12, lw=0, zorder=1,
                                 label=None if labelled else f"link {k} in {what} along the whole retraction")
                    labelled = True
    for c in res.sign_changes:
        ax_n.axvline(deg(c.phi), color=C_SIGN, ls=":", lw=1.3, zorder=2)
        ax_n.plot([deg(c.phi)], [0.0], "o", color=C_SIGN, ms=7, mec="black", zorder=5)
    ax_n.set_ylabel("axial force over the retraction [N] (tension > 0)")
    ax_n.set_title("(c) lock-link axial force: max (solid) and min (dashed) over the retraction", fontsize=10)

    # (d) fold locus: the continued curves, coloured by the kind of each piece, cusps starred
    labelled = set()
    for c in res.fold_curves:
        x, y = np.degrees(c.phi), c.actuator_force / 1e3
        kinds = np.array(c.kind)
        for kind, col in (("maximum", C_MAX), ("minimum", C_MIN)):
            yk = np.where(kinds == kind, y, np.nan)  # pieces of this kind (a cusp joins two kinds)
            ax_f.plot(x, yk, "-", color=col, lw=2, zorder=3,
                      label=None if kind in labelled else f"interior {kind} of F_act(Theta1)")  # fmt: skip
            labelled.add(kind)
    for c in res.cusps:
        ax_f.plot([deg(c.phi)], [c.actuator_force / 1e3], "*", color="black", ms=11, zorder=5,
                  label=None if "cusp" in labelled else "cusp: a maximum and a minimum meet")  # fmt: skip
        labelled.add("cusp")
    ax_f.set_ylabel("F_act at a fold [kN]")
    ax_f.set_title("(d) fold locus in (phi, F_act), continued in phi", fontsize=10)

    # legends: what the grey and the sign marks mean
    side = {"lower": "<", "upper": ">"}
    edges = ", ".join(f"phi {side[b.side]} {deg(b.phi):.2f} deg: {b.closure.split('.')[-1]}" for b in res.boundaries)
    grey_lab = f"stay {s} cannot close along the retraction" + (f"\n({edges})" if edges else "")
    grey = Patch(color=C_OUT, alpha=0.45, label=grey_lab)
    grey_short = Patch(color=C_OUT, alpha=0.45, label=f"stay {s} cannot close")
    dead = Line2D([], [], color="dimgrey", lw=1.0, label="assembly boundary (dead point: F_act unbounded)")
    cross = "; ".join(f"N{c.link} {c.extreme} = 0 at {deg(c.phi):.2f} deg" for c in res.sign_changes) or "none"
    sign = Line2D([], [], color=C_SIGN, ls=":", marker="o", mec="black", label=f"sign-change angle ({cross})")
    ax_p.legend(handles=[*ax_p.get_legend_handles_labels()[0], grey, dead], fontsize=8, loc="lower left")
    ax_e.legend(handles=[grey_short, dead], fontsize=8, loc="upper left")
    ax_n.legend(handles=[*ax_n.get_legend_handles_labels()[0], sign], fontsize=7.5, loc="center left",
                framealpha=0.9)  # fmt: skip
    ax_f.legend(handles=[*ax_f.get_legend_handles_labels()[0], grey_short], fontsize=8, loc="center right")
    fig.suptitle(f"Dual-stay design study{gear_label}: stay {s}'s plane angle phi; F_unlock {res.unlock} "
                 f"({res.unlock_force:.0f} N), Theta1 {deg(res.theta_range[0]):g} -> {deg(res.theta_range[1]):g} deg",
                 fontsize=10)  # fmt: skip

    png = os.path.join(out, f"{NAME}.png")
    _save(fig, png)
    d1 = _csv(os.path.join(out, f"{NAME}.csv"), ROW_HEADER, rows)
    d2 = _csv(os.path.join(out, f"{NAME}_marks.csv"), MARK_HEADER, study_marks(res))
    values = {"phi_range_deg": [lo, hi], "boundaries_deg": [deg(b.phi) for b in res.boundaries],
              "sign_changes_deg": [deg(c.phi) for c in res.sign_changes], "n_rows": len(rows),
              "n_fold_points": len(res.fold_locus)}  # fmt: skip
    caption = (f"Dual-stay design study over stay {s}'s plane angle phi: peak force, efficiency, lock-link axial "
               "forces, fold locus; assembly boundaries shaded.")
    return FigureFile(NAME, png, [d1, d2], caption, values)


def make_stay_report(out_dir, params, stay=2, quick=False, n_phi=25, unlock="fixed", gear_label=""):
    """Run the study (``quick``: the coarse grids of `mlg study --vary-stay --quick`) and draw it.
    Returns (FigureFile, StayStudy)."""
    from mlg_solver.analysis.stay_study import run_stay_study

    os.makedirs(out_dir, exist_ok=True)
    res = run_stay_study(params, stay, n_phi=n_phi, unlock=unlock, **(QUICK_SIZE if quick else {}))
    return fig_dual_stay_study(out_dir, res, gear_label), res


__all__ = ["fig_dual_stay_study", "make_stay_report", "study_rows", "study_marks", "NAME", "QUICK_SIZE"]
