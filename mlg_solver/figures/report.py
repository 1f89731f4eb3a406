"""Figures of the paper's case study as PNG files, each with the data behind it: ``mlg report``.

One figure per result of the paper that the model reproduces, in engineering units (kN, deg, m),
with the paper's reported values marked where the paper gives them:

* ``fig03_gear``: the gear at Theta1 = 89.5 (deployed), 40 and 0 deg, 3D + top (X, Y) + side
  (Y, Z) views, joint traces in red (paper Fig. 3); closed-form kinematics.
* ``fig08ab_force_theta``: F_act against Theta1 for psi_d = 6 and 50 deg, a = b = 10 % L1, with
  the folds (paper Fig. 8a, b); the continuation branches of :func:`retraction.compute_branch`.
* ``fig08c_surface``: F_act over (Theta1, psi_d) for b = 10 % L1 (the family of the case study)
  with the loci of maxima (red) and minima (blue) continued on the extended system, and the cusps
  (paper Fig. 8c).
* ``fig11_13_metrics``: stroke, efficiency and peak force against psi_d for b = 10 .. 35 % L1,
  with the F_act of the interior maxima (paper Figs. 11, 13).
* ``fig15_16_geometric``: the retraction moment against M_max cos(Theta1) (Fig. 15) and the
  geometric model, corrected Eq. 27 scaled by the peak retraction moment, against the full model
  (Fig. 16 against Fig. 8).

Data: :func:`mlg_solver.analysis.study.run_study` (its result objects; ``quick``: psi_d in 5 deg steps),
:mod:`mlg_solver.analysis.retraction`, :mod:`mlg_solver.gears.kinematics`, :mod:`mlg_solver.gears.geometric`. Next to
each PNG, a CSV (and for some a JSON) holds exactly what is drawn. ``report.json`` indexes the
figures, their captions and the computed values beside the paper's.

matplotlib is imported only inside the functions that draw (Agg canvas, no pyplot state).
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from mlg_solver.gears.geometric import geometric_force
from mlg_solver.gears.kinematics import P, actuator_length, actuator_lever, kinematics
from mlg_solver.analysis.metrics import DEFAULT_START, required_moment
from mlg_solver.gears.params import GearParams
from mlg_solver.figures.layout import RING, note, place_notes

DPI = 100
SURFACE_VIEW = (20.0, 75.0)  # elevation, azimuth of the 3D surface [deg]
SURFACE_PSI_DEG = (6.0, 50.0)  # psi_d range of the 3D surface, as the paper's Fig. 8c
# Values the paper reports (read from its text; figures by eye).
PAPER = {
    "peak_b10_psi6_kN": 230.0,  # Fig. 8a / 13c
    "efficiency_b10_psi6": 0.92,  # Fig. 10a
    "efficiency_b10_psi50": 0.43,  # Fig. 10b
    "maxima_disappear_b10_psi_deg": 28.0,  # Sec. 3.2 (Fig. 8c)
    "min_peak_b10_kN": 180.0,  # Sec. 3.5
    "min_peak_b10_psi_deg": 27.0,
    "peak_b35_psi6_kN": 140.0,  # Fig. 13c
    "min_peak_b35_kN": (40.0, 45.0),  # Sec. 3.5 text 40 kN; Fig. 13c 40-45 kN
    "min_peak_b35_psi_deg": 38.0,
}
C_MAX, C_MIN, C_CUSP = "#d62728", "#1f77b4", "black"
C_PAPER = "#ff7f0e"
POSE_COLOURS = ("#2ca02c", "#1f77b4", "black")  # deployed, mid-cycle, retracted (paper Fig. 3)


@dataclass
class FigureFile:
    name: str
    png: str
    data: list
    caption: str
    values: dict = field(default_factory=dict)  # computed numbers the figure shows, beside the paper's
    figure: object = field(default=None, repr=False, compare=False)  # the matplotlib Figure drawn (for tests)


@dataclass
class Report:
    out_dir: str
    figures: list
    study_elapsed_s: float
    elapsed_s: float
    quick: bool

    def index(self) -> dict:
        return {
            "out_dir": self.out_dir, "quick": self.quick, "elapsed_s": self.elapsed_s,
            "study_elapsed_s": self.study_elapsed_s, "paper": {k: v for k, v in PAPER.items()},
            "figures": [{"name": f.name, "png": os.path.basename(f.png), "data": [os.path.basename(d) for d in f.data],
                         "caption": f.caption, "values": f.values} for f in self.figures],
        }  # fmt: skip


# --------------------------------------------------------------------------------------------
def _figure(w, h):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)  # a renderer for placing the notes
    return fig


def _save(fig, path):
    fig.savefig(path, dpi=DPI, metadata={"Software": "mlg report (matplotlib)"})


def _csv(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow([repr(v) if isinstance(v, float) else v for v in r])  # exact round trip
    return path


def _json(path, obj):
    with open(path, "w") as fh:
        json.dump(obj, fh, indent=1, allow_nan=False, default=float)
    return path


def _deg(x):
    return np.degrees(np.asarray(x, float))


def _kN(x):
    return np.asarray(x, float) / 1e3


def _paper_mark(ax, x, y, yerr=None):
    """An orange diamond (with an optional error bar): a value the paper reports."""
    if yerr is not None:
        ax.errorbar([x], [y], yerr=[[yerr[0]], [yerr[1]]], fmt="D", color=C_PAPER, ms=6, capsize=4, zorder=6)
    else:
        ax.plot([x], [y], "D", color=C_PAPER, ms=6, zorder=6, mec="black", mew=0.6)


def _paper_point(ax, x, y, text, yerr=None, offsets=RING):
    """A value the paper reports, with a note placed off the curves."""
    _paper_mark(ax, x, y, yerr)
    note(ax, text, (x, y), C_PAPER, offsets=offsets, fontweight="bold")


def _runs(kinds):
    """(start, stop, kind) runs of equal kind in a list (a locus through a cusp changes kind)."""
    out, i = [], 0
    while i < len(kinds):
        j = i
        while j + 1 < len(kinds) and kinds[j + 1] == kinds[i]:
            j += 1
        out.append((i, j + 1, kinds[i]))
        i = j + 1
    return out


def _kind_segments(fc, kinds):
    """A fold locus cut where its kind changes: [(kind, Theta1 [deg], psi_d [deg], F_act [kN]), ...], each
    run ending and the next starting at the located cusp between them (the cusp nearest the change)."""
    pts = np.stack([_deg(fc.theta1), _deg(fc.psi_d), _kN(fc.actuator_force)], axis=-1)
    cusps = np.array([[cu["theta1_deg"], cu["psi_d_deg"], cu["actuator_force"] / 1e3] for cu in fc.cusps])
    runs = _runs(kinds)
    joints = []
    for (_, j, _), _ in zip(runs, runs[1:]):
        mid = (pts[j - 1, :2] + pts[j, :2]) / 2
        joints.append(cusps[np.argmin(np.hypot(*(cusps[:, :2] - mid).T))] if len(cusps) else (pts[j - 1] + pts[j]) / 2)
    out = []
    for k, (i, j, kind) in enumerate(runs):
        seg = [joints[k - 1][None]] if k > 0 else []
        seg += [pts[i:j]] + ([joints[k][None]] if k < len(joints) else [])
        seg = np.vstack(seg)
        out.append((kind, seg[:, 0], seg[:, 1], seg[:, 2]))
    return out


# --------------------------------------------------------------------------------------------
# Fig. 3: the gear at three angles
GEAR_ANGLES_DEG = (89.5, 40.0, 0.0)


def gear_poses(params: GearParams, angles_deg=GEAR_ANGLES_DEG, n_trace=91):
    """Joint positions at the given angles and their traces over [0, 89.5] deg (global, m)."""
    p = P.of(params)
    act = params.actuator
    th = np.radians(np.asarray(angles_deg, float))
    k = kinematics(th, p)
    tr_th = np.radians(np.linspace(DEFAULT_START * 180 / math.pi, 0.0, n_trace))
    kt = kinematics(tr_th, p)

    def extra(theta, kk):
        es = np.stack([np.zeros_like(theta), np.cos(theta), np.sin(theta)], axis=-1)
        c = act.c
        return {"wheel": params.L1 * es, "P": act.b * es, "Q": np.broadcast_to([0.0, c, -act.a], es.shape)}

    poses = {**{j: np.asarray(v) for j, v in k.joints.items()}, **extra(th, k)}
    traces = {**{j: np.asarray(v) for j, v in kt.joints.items()}, **extra(tr_th, kt)}
    return th, poses, tr_th, traces


def _frame(ax, pts, pad=0.12):
    """Limits of a 2D view: the drawn points plus a margin, equal scales, the box fitted to them."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")


def fig_gear(out, params: GearParams) -> FigureFile:
    th, poses, tr_th, traces = gear_poses(params)
    every = np.concatenate([np.reshape(v, (-1, 3)) for v in (*poses.values(), *traces.values())])
    span = every.max(axis=0) - every.min(axis=0)
    fig = _figure(12.0, 7.4)
    gs = fig.add_gridspec(2, 2, width_ratios=[0.9, 1.0], height_ratios=[span[0] + 0.3, span[2] + 0.3])
    ax3 = fig.add_subplot(gs[:, 0], projection="3d")
    axt = fig.add_subplot(gs[0, 1])
    axs = fig.add_subplot(gs[1, 1])
    links = (("O", "wheel", 3.0), ("A", "C", 2.0), ("C", "B", 2.0), ("D", "C", 1.4), ("D", "E", 1.4), ("P", "Q", 1.2))
    moving = ("B", "C", "D", "E", "wheel")
    for i, (t, col) in enumerate(zip(th, POSE_COLOURS)):
        lab = f"Theta1 = {math.degrees(t):g} deg" + (" (deployed)" if i == 0 else " (retracted)" if t == 0 else "")
        for a, b, lw in links:
            seg = np.stack([poses[a][i], poses[b][i]])
            ls = ":" if a == "P" else "-"
            ax3.plot(seg[:, 0], seg[:, 1], seg[:, 2], ls, color=col, lw=lw, label=lab if a == "O" else None)
            axt.plot(seg[:, 1], seg[:, 0], ls, color=col, lw=lw)
            axs.plot(seg[:, 1], seg[:, 2], ls, color=col, lw=lw)
        J = np.array([poses[j][i] for j in "OABCDE"])
        ax3.scatter(J[:, 0], J[:, 1], J[:, 2], color=col, s=10)
        axt.plot(J[:, 1], J[:, 0], "o", color=col, ms=3)
        axs.plot(J[:, 1], J[:, 2], "o", color=col, ms=3)
    for j in moving:
        T = traces[j]
        ax3.plot(T[:, 0], T[:, 1], T[:, 2], color=C_MAX, lw=0.9, label="joint traces" if j == "B" else None)
        axt.plot(T[:, 1], T[:, 0], color=C_MAX, lw=0.9)
        axs.plot(T[:, 1], T[:, 2], color=C_MAX, lw=0.9)
    mid = POSE_COLOURS[1]
    for j in (*"OABCDE", "wheel"):  # the joints of the mid-cycle pose, named in every view
        x, y, z = poses[j][1]
        ax3.text(x, y, z, f" {j}", fontsize=9, color=mid, fontweight="bold", zorder=20,
                 bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.75))
        note(axs, j, (y, z), mid, fontsize=8.5, offsets=RING[:32])
        note(axt, j, (y, x), mid, fontsize=8.5, offsets=RING[:32])
    lo, hi = every.min(axis=0) - 0.1, every.max(axis=0) + 0.1
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(hi[2], lo[2])  # Z points down
    ax3.set_box_aspect(tuple(hi - lo), zoom=0.95)
    ax3.set_xticks([0.0, 0.5])
    ax3.set_xlabel("X [m]")
    ax3.set_ylabel("Y [m]")
    ax3.set_zlabel("Z [m] (down)")
    ax3.view_init(elev=18, azim=-50)
    ax3.set_title("(a) 3D view (Z down); joints named on the Theta1 = 40 deg pose", fontsize=10)
    ax3.legend(fontsize=8, loc="upper left")
    axt.set_xlabel("Y [m] (retraction direction)")
    axt.set_ylabel("X [m]")
    axt.set_title("(b) top view, (X, Y) plane", fontsize=10)
    _frame(axt, every[:, [1, 0]], pad=0.1)
    axs.set_xlabel("Y [m] (retraction direction)")
    axs.set_ylabel("Z [m] (down)")
    _frame(axs, every[:, [1, 2]], pad=0.1)
    axs.invert_yaxis()
    axs.set_title("(c) side view, (Y, Z) plane", fontsize=10)
    for ax in (axt, axs):
        ax.grid(alpha=0.3)
    fig.suptitle("The gear at three points of the retraction (paper Fig. 3): strut O-wheel, sidestay A-C-B, "
                 "lockstay C-D-E, actuator P-Q (dotted)", fontsize=10)  # fmt: skip
    place_notes(fig)
    png = os.path.join(out, "fig03_gear.png")
    _save(fig, png)
    rows = []
    for i, t in enumerate(th):
        for j in ("O", "A", "B", "C", "D", "E", "wheel", "P", "Q"):
            rows.append(["pose", math.degrees(t), j, *(float(v) for v in poses[j][i])])
    for i, t in enumerate(tr_th):
        for j in moving:
            rows.append(["trace", math.degrees(t), j, *(float(v) for v in traces[j][i])])
    data = _csv(os.path.join(out, "fig03_gear.csv"), ["kind", "theta1_deg", "point", "X_m", "Y_m", "Z_m"], rows)
    return FigureFile("fig03_gear", png, [data], "The gear at Theta1 = 89.5, 40 and 0 deg (paper Fig. 3).", figure=fig)


# --------------------------------------------------------------------------------------------
# Fig. 8a, b: F_act against Theta1 for psi_d = 6 and 50 deg
def fig_force_theta(out, params: GearParams, psis=(6.0, 50.0)) -> FigureFile:
    from mlg_solver.analysis.retraction import compute_branch

    branches = {psi: compute_branch(params.with_actuator(psi_d=math.radians(psi))) for psi in psis}
    fig = _figure(11.5, 4.3)
    axes = [fig.add_subplot(1, len(psis), i + 1) for i in range(len(psis))]
    data, values = [], {}
    fmax = max(float(np.max(br.actuator_force)) for br in branches.values())
    for ax, (psi, br), tag in zip(axes, branches.items(), "ab"):
        th, F = _deg(br.theta1), _kN(br.actuator_force)
        ax.plot(th, F, "-", color="#6a3d9a", lw=1.6, label="equilibria (continuation)")
        ax.plot(th, F, ".", color="#6a3d9a", ms=2.5)
        m = br.metrics
        for f in br.folds:
            c = C_MAX if f.kind == "maximum" else C_MIN
            peak = f.kind == "maximum" and m.peak_kind == "fold_maximum" and abs(f.theta1 - m.peak_theta1) < 1e-9
            ax.plot(math.degrees(f.theta1), f.actuator_force / 1e3, "o", color=c, ms=7, mec="black", zorder=5,
                    label=f"fold ({f.kind}{' = peak' if peak else ''})")  # fmt: skip
            note(ax, f"{f.kind}{' (peak)' if peak else ''}\n{f.actuator_force / 1e3:.1f} kN at "
                 f"{math.degrees(f.theta1):.1f} deg", (math.degrees(f.theta1), f.actuator_force / 1e3), c)
        if m.peak_kind != "fold_maximum":
            ax.plot(math.degrees(m.peak_theta1), m.peak_force / 1e3, "*", color="black", ms=11, zorder=6,
                    label=f"peak {m.peak_force / 1e3:.1f} kN ({m.peak_kind.replace('_', ' ')})")  # fmt: skip
        if psi == 6.0:
            _paper_point(ax, math.degrees(m.peak_theta1), PAPER["peak_b10_psi6_kN"], "paper: 230 kN",
                         offsets=[o for o in RING if o[1] > 0])  # fmt: skip
        if psi == 50.0 and 6.0 in branches:
            ref = branches[6.0].metrics.peak_force
            ax.annotate(f"paper: no maximum; the retracted hold is\n'slightly higher' than the 6 deg peak "
                        f"(here {m.peak_force / ref:.2f} x)", (0.97, 0.97), xycoords="axes fraction", va="top",
                        ha="right",
                        fontsize=8.5, color=C_PAPER, fontweight="bold")  # fmt: skip
        ax.set_xlim(-2, 92)
        ax.set_ylim(0, 1.12 * fmax / 1e3)
        ax.set_xlabel("Theta1 [deg] (90 deployed, 0 retracted)")
        ax.set_ylabel("F_act [kN]")
        ax.set_title(f"({tag}) psi_d = {psi:g} deg, a = b = 10 % L1", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
        rows = [[float(t), float(f), float(ln)] for t, f, ln in zip(th, br.actuator_force, br.actuator_length)]
        data.append(_csv(os.path.join(out, f"fig08{tag}_force_theta_psi{psi:g}.csv"),
                         ["theta1_deg", "actuator_force_N", "actuator_length_m"], rows))  # fmt: skip
        values[f"psi{psi:g}"] = {
            "peak_force_N": m.peak_force, "peak_kind": m.peak_kind, "peak_theta1_deg": math.degrees(m.peak_theta1),
            "efficiency": m.efficiency, "n_points": int(len(th)),
            "folds": [{"kind": f.kind, "theta1_deg": math.degrees(f.theta1), "actuator_force_N": f.actuator_force,
                       "actuator_length_m": f.actuator_length, "located": f.located} for f in br.folds],
        }  # fmt: skip
    fig.suptitle("Retraction equilibria: actuator force against strut angle (paper Fig. 8a, b), F_unlock = 0",
                 fontsize=10)  # fmt: skip
    place_notes(fig)
    png = os.path.join(out, "fig08ab_force_theta.png")
    _save(fig, png)
    data.append(_json(os.path.join(out, "fig08ab_force_theta.json"), values))
    return FigureFile("fig08ab_force_theta", png, data, "F_act against Theta1 for psi_d = 6 and 50 deg, b = 10 % L1 "
                      "(paper Fig. 8a, b); folds marked.", values, fig)  # fmt: skip


# --------------------------------------------------------------------------------------------
# Fig. 8c: the surface over (Theta1, psi_d) with the fold loci
def _surface(study, frac=0.10, every=6):
    """(theta [rad] rows, psi [rad] columns, F [N] matrix) on the study's uniform Theta1 grid."""
    fam = study.families[frac]
    th_all = fam.members[0].theta1
    grid = np.linspace(DEFAULT_START, 0.0, 721)[::every]
    rows = np.nonzero(np.isin(th_all, grid))[0]
    psi = np.array([m.value for m in fam.members])
    F = np.array([m.actuator_force[rows] for m in fam.members]).T  # (theta, psi)
    return th_all[rows], psi, F


def _loci(study, frac):
    return [(label, fc) for (f, label), fc in study.fold_curves.items() if f == frac]


def view_direction(ax):
    """Unit vector toward the viewer of a 3D axes, in its box coordinates (exact for an orthographic
    projection: every ray of sight is parallel to it)."""
    e, a = math.radians(ax.elev), math.radians(ax.azim)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def _limits(ax):
    return np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()], float), np.asarray(ax.get_box_aspect(), float)


def to_box(ax, xyz):
    """Data coordinates (..., 3) of a 3D axes to its box coordinates."""
    lim, box = _limits(ax)
    return (np.asarray(xyz, float) - lim[:, 0]) / (lim[:, 1] - lim[:, 0]) * box


def from_box(ax, q):
    lim, box = _limits(ax)
    return lim[:, 0] + np.asarray(q, float) / box * (lim[:, 1] - lim[:, 0])


def seen_over_surface(ax, xyz, height, n_steps=400, lift=0.004):
    """Whether each point (x, y, z) of a 3D axes is seen from the viewer over the graph z = height(x, y):
    no point of its ray of sight (toward the viewer) lies under the graph by more than ``lift`` of the box
    height. ``height(x, y)`` returns NaN outside the graph's domain (the ray has left it: nothing there hides)."""
    q0 = to_box(ax, xyz)
    d = view_direction(ax)
    box = _limits(ax)[1]
    t = np.linspace(0.0, float(np.linalg.norm(box)), n_steps)[1:]
    ray = from_box(ax, q0[:, None, :] + t[None, :, None] * d)  # (points, steps, 3)
    h = height(ray[..., 0], ray[..., 1])
    tol = lift * (ax.get_zlim3d()[1] - ax.get_zlim3d()[0])
    under = np.isfinite(h) & (ray[..., 2] < h - tol)
    return ~np.any(under, axis=1)


def _grid_height(th_deg, psi_deg, F_kN):
    """height(Theta1 [deg], psi_d [deg]) -> F_act [kN] by bilinear interpolation of the surface grid, NaN outside."""
    from scipy.interpolate import RegularGridInterpolator

    order = np.argsort(th_deg)
    f = RegularGridInterpolator((th_deg[order], psi_deg), F_kN[order], bounds_error=False, fill_value=np.nan)
    return lambda x, y: f(np.stack([x, y], axis=-1))


def _light_map():
    from matplotlib import colormaps
    from matplotlib.colors import ListedColormap

    return ListedColormap(colormaps["Greens"](np.linspace(0.04, 0.62, 256)), name="mlg_light_greens")


def fig_surface(out, study, frac=0.10) -> FigureFile:
    from matplotlib import patheffects

    th, psi, F = _surface(study, frac)
    fig = _figure(13.5, 5.6)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d", computed_zorder=False)
    ax = fig.add_subplot(1, 2, 2)
    TT, PP = np.meshgrid(_deg(th), _deg(psi), indexing="ij")
    # (c) over the paper's range psi_d = 6..50 deg; (d) over the whole study, colours capped (psi_d = 1 deg
    # needs about 1 MN at the start, which would flatten everything else)
    lo3, hi3 = SURFACE_PSI_DEG
    sel = (_deg(psi) >= lo3 - 1e-9) & (_deg(psi) <= hi3 + 1e-9)
    f_cap = float(np.ceil(np.max(_kN(F[:, sel])) / 50.0) * 50.0)
    levels = np.linspace(0.0, f_cap, 25)
    cmap = _light_map()
    ax3.plot_surface(TT[:, sel], PP[:, sel], _kN(F[:, sel]), cmap=cmap, vmin=0, vmax=f_cap, linewidth=0.2,
                     edgecolor=(0, 0, 0, 0.12), antialiased=True, rstride=2, cstride=1, zorder=1)  # fmt: skip
    ax3.set_proj_type("ortho")
    ax3.view_init(*SURFACE_VIEW)
    ax3.set_xlim(0, 89.5)
    ax3.set_ylim(lo3, hi3)
    ax3.set_zlim(0, f_cap)
    height = _grid_height(_deg(th), _deg(psi[sel]), _kN(F[:, sel]))
    cs = ax.contourf(TT, PP, np.minimum(_kN(F), f_cap), levels=levels, cmap=cmap, extend="max")
    cb = fig.colorbar(cs, ax=ax, shrink=0.9)
    cb.set_label("F_act [kN]")
    halo = [patheffects.withStroke(linewidth=4.2, foreground="white", capstyle="butt")]  # no cap over a joined locus
    drawn = set()
    loci_json = {}
    for label, fc in _loci(study, frac):
        kinds = [str(k) for k in fc.kind]
        for kind, t_deg, p_deg, f_kN in _kind_segments(fc, kinds):
            c = C_MAX if kind == "maximum" else C_MIN
            lab = f"locus of {'maxima' if kind == 'maximum' else 'minima'}"
            ax.plot(t_deg, p_deg, "-", color=c, lw=2.2, label=None if lab in drawn else lab, path_effects=halo,
                    gid=f"locus {label} {kind}")  # fmt: skip
            drawn.add(lab)
            # on the surface: inside panel (c)'s range and where the surface does not hide it
            xyz = np.stack([t_deg, p_deg, f_kN], axis=-1)
            show = (p_deg >= lo3 - 1e-9) & (p_deg <= hi3 + 1e-9)
            show[show] = seen_over_surface(ax3, xyz[show], height)
            ax3.plot(np.where(show, t_deg, np.nan), p_deg, f_kN, color=c, lw=2.4, zorder=3, path_effects=halo,
                     gid=f"locus {label} {kind}")  # fmt: skip
            if kind == "minimum" and label.startswith("maximum") and kinds[0] == kinds[-1] == "maximum":
                k = int(np.argmin(np.abs(p_deg - (p_deg[0] + p_deg[-1]) / 2)))
                span = f"psi_d = {min(p_deg[[0, -1]]):.2f} .. {max(p_deg[[0, -1]]):.2f} deg"
                note(ax, f"minima between the cusps\n({span})", (t_deg[k], p_deg[k]), C_MIN,
                     offsets=[o for o in RING if o[1] > 0])  # fmt: skip
        for cu in fc.cusps:
            ax.plot(cu["theta1_deg"], cu["psi_d_deg"], "*", color=C_CUSP, ms=12, mfc="white", zorder=7,
                    label=None if "cusp" in drawn else "cusp (maximum meets minimum)")  # fmt: skip
            drawn.add("cusp")
            pt = np.array([[cu["theta1_deg"], cu["psi_d_deg"], cu["actuator_force"] / 1e3]])
            if lo3 <= cu["psi_d_deg"] <= hi3 and seen_over_surface(ax3, pt, height)[0]:
                ax3.plot(*pt.T, "*", ms=11, color="white", mec="black", zorder=4)
        loci_json[label] = {"psi_d_deg": _deg(fc.psi_d).tolist(), "theta1_deg": _deg(fc.theta1).tolist(),
                            "actuator_force_N": fc.actuator_force.tolist(), "kind": kinds, "cusps": fc.cusps,
                            "end": fc.end}  # fmt: skip
    leave = [fc.end.get("psi_d_deg") for label, fc in _loci(study, frac) if label.startswith("maximum")
             and fc.end.get("reason") == "left_retraction_range"]  # fmt: skip
    psi_leave = max(leave) if leave else None
    pd = PAPER["maxima_disappear_b10_psi_deg"]
    ax.axhline(pd, color=C_PAPER, ls="--", lw=1.3)
    note(ax, f"paper: maxima disappear at {pd:g} deg", (60, pd), C_PAPER, fontweight="bold",
         offsets=[(0, 4), (0, -4), (-40, 4), (40, 4), (-40, -4), (40, -4)])  # fmt: skip
    if psi_leave is not None:
        ax.plot(0, psi_leave, "s", color=C_MAX, ms=7, mec="black", zorder=8, clip_on=False,
                label=f"maxima leave at Theta1 = 0: psi_d = {psi_leave:.2f} deg")  # fmt: skip
    ax.set_xlabel("Theta1 [deg]")
    ax.set_ylabel("psi_d [deg]")
    ax.set_xlim(0, 89.5)
    on_loci = np.concatenate([_deg(fc.psi_d) for _, fc in _loci(study, frac)] + [_deg(psi)])
    ax.set_ylim(float(on_loci.min()), float(on_loci.max()))  # the family's range, and the loci's beyond it
    ax.legend(fontsize=8, loc="upper left", framealpha=0.9)
    ax.set_title(f"(d) top view over psi_d = {math.degrees(psi[0]):g}..{math.degrees(psi[-1]):g} deg "
                 f"(colours capped at {f_cap:g} kN)", fontsize=10)  # fmt: skip
    ax3.set_xlabel("Theta1 [deg]")
    ax3.set_ylabel("psi_d [deg]")
    ax3.set_zlabel("F_act [kN]")
    ax3.set_title(f"(c) surface of equilibria, psi_d = {lo3:g}..{hi3:g} deg (as the paper);\n"
                  "loci drawn where the surface does not hide them", fontsize=10)  # fmt: skip
    fig.suptitle(f"Equilibria over the actuator angle, a = b = {100 * frac:.0f} % L1 (paper Fig. 8c): red maxima, "
                 "blue minima, stars cusps", fontsize=10)  # fmt: skip
    place_notes(fig)
    png = os.path.join(out, "fig08c_surface.png")
    _save(fig, png)
    rows = [[math.degrees(t), *(float(v) for v in F[i])] for i, t in enumerate(th)]
    d1 = _csv(os.path.join(out, "fig08c_surface.csv"),
              ["theta1_deg \\ psi_d_deg"] + [f"{math.degrees(v):.6g}" for v in psi], rows)  # fmt: skip
    d2 = _json(os.path.join(out, "fig08c_fold_loci.json"), loci_json)
    return FigureFile("fig08c_surface", png, [d1, d2], "F_act over (Theta1, psi_d) for b = 10 % L1 with the loci of "
                      "maxima and minima and the cusps (paper Fig. 8c).",
                      {"maxima_leave_theta0_psi_d_deg": psi_leave, "paper_maxima_disappear_psi_d_deg": pd},
                      fig)  # fmt: skip


# --------------------------------------------------------------------------------------------
# Figs. 11, 13: stroke, efficiency and peak force against psi_d for each b
def fig_metrics(out, study) -> FigureFile:
    from matplotlib import colormaps

    fig = _figure(14.0, 4.6)
    ax_s, ax_e, ax_p = (fig.add_subplot(1, 3, i + 1) for i in range(3))
    cmap = colormaps["viridis"]
    fracs = list(study.families)
    rows, values = [], {}
    for k, frac in enumerate(fracs):
        fam = study.families[frac]
        col = cmap(k / max(1, len(fracs) - 1) * 0.9)
        psi = _deg([m.value for m in fam.members])
        peak = np.array([m.metrics.peak_force for m in fam.members])
        eff = np.array([m.metrics.efficiency for m in fam.members])
        stroke = np.array([m.metrics.stroke for m in fam.members])
        lab = f"b = {100 * frac:.0f} % L1"
        ax_s.plot(psi, stroke, "-", color=col, lw=1.6, label=lab)
        ax_e.plot(psi, 100 * eff, "-", color=col, lw=1.6, label=lab)
        ax_p.plot(psi, _kN(peak), "-", color=col, lw=1.8, label=lab)
        # F_act at the interior maxima (the fold locus) where a member has one
        fx = [(p, max(f.actuator_force for f in m.folds if f.kind == "maximum")) for p, m in zip(psi, fam.members)
              if any(f.kind == "maximum" for f in m.folds)]  # fmt: skip
        if fx:
            fx = np.array(fx)
            ax_p.plot(fx[:, 0], _kN(fx[:, 1]), "o", color=col, ms=2.8, mfc="none", mew=0.8)
        i_min = int(np.argmin(peak))
        ax_p.plot(psi[i_min], peak[i_min] / 1e3, "v", color=col, ms=7, mec="black", mew=0.6)
        for m, p, pk, ef, st in zip(fam.members, psi, peak, eff, stroke):
            rows.append([frac, float(p), float(pk), m.metrics.peak_kind, math.degrees(m.metrics.peak_theta1), float(ef),
                         float(st), len([f for f in m.folds if f.kind == "maximum"])])  # fmt: skip
        values[f"b{100 * frac:.0f}"] = {"min_peak_N": float(peak[i_min]), "min_peak_psi_d_deg": float(psi[i_min])}
    b10 = study.families.get(0.10)
    if b10 is not None:
        psi = _deg([m.value for m in b10.members])
        e6, e50 = (b10.members[int(np.argmin(np.abs(psi - v)))].metrics.efficiency for v in (6, 50))
        values["b10"].update({"efficiency_psi6": e6, "efficiency_psi50": e50})
        _paper_point(ax_e, 6, 100 * PAPER["efficiency_b10_psi6"], "paper 92 % (b = 10 %)")
        _paper_point(ax_e, 50, 100 * PAPER["efficiency_b10_psi50"], "paper 43 % (b = 10 %)")
        _paper_mark(ax_p, 6, PAPER["peak_b10_psi6_kN"])
        _paper_mark(ax_p, PAPER["min_peak_b10_psi_deg"], PAPER["min_peak_b10_kN"])
    if 0.35 in study.families:
        lo, hi = PAPER["min_peak_b35_kN"]
        _paper_mark(ax_p, 6, PAPER["peak_b35_psi6_kN"])
        _paper_mark(ax_p, PAPER["min_peak_b35_psi_deg"], (lo + hi) / 2, yerr=((hi - lo) / 2, (hi - lo) / 2))
    # the curves crowd the marks: their values in one note, in the free space under the curves
    note(ax_p, "paper (diamonds):\nb = 10 %: 230 kN at 6 deg,\n  smallest 180 kN at 27 deg\n"
         "b = 35 %: 140 kN at 6 deg,\n  smallest 40-45 kN at 38 deg", (0.0, 0.0), C_PAPER, xycoords="axes fraction",
         fontsize=7.5, fontweight="bold", offsets=[(4, 4), (4, 30), (4, 60)])  # fmt: skip
    ax_s.set_ylabel("stroke = L_act(89.5 deg) - L_act(0) [m]")
    ax_e.set_ylabel("efficiency = work / (F_max x stroke) [%]")
    ax_p.set_ylabel("peak F_act over the retraction [kN]")
    ax_s.set_title("(a) actuator stroke (paper Figs. 11a, 13b)", fontsize=10)
    ax_e.set_title("(b) efficiency (paper Figs. 11b, 13a)", fontsize=10)
    ax_p.set_title("(c) peak force (paper Figs. 11c, 13c)", fontsize=10)
    h1, = ax_p.plot([], [], "o", color="grey", mfc="none", label="F_act at an interior maximum")
    h2, = ax_p.plot([], [], "v", color="grey", mec="black", label="smallest peak of each b")
    for ax in (ax_s, ax_e, ax_p):
        ax.set_xlabel("psi_d [deg]")
        ax.grid(alpha=0.3)
    ax_s.legend(fontsize=8)
    ax_p.legend(handles=[h1, h2], fontsize=8, loc="upper right")  # the colours of b: panel (a)
    # every member on the scale: psi_d = 1 deg needs about 1 MN, the smallest peaks are about 40 kN, so a log axis
    every = np.array([m.metrics.peak_force for fam in study.families.values() for m in fam.members]) / 1e3
    ax_p.set_yscale("log")
    ax_p.set_ylim(10 ** (math.floor(math.log10(0.8 * every.min()) * 10) / 10),
                  10 ** (math.ceil(math.log10(1.15 * every.max()) * 10) / 10))  # fmt: skip
    ax_p.grid(alpha=0.3, which="both")
    ticks = [t for t in (20, 50, 100, 200, 500, 1000, 2000) if ax_p.get_ylim()[0] <= t <= ax_p.get_ylim()[1]]
    ax_p.set_yticks(ticks, [f"{t:g}" for t in ticks])
    ax_p.minorticks_off()
    ax_e.set_ylim(0, 100)
    fig.suptitle("Design drivers against the deployed actuator angle for each moment arm b (a = 10 % L1, "
                 "F_unlock = 0, Theta1 89.5 -> 0 deg)", fontsize=10)  # fmt: skip
    place_notes(fig)
    png = os.path.join(out, "fig11_13_metrics.png")
    _save(fig, png)
    data = _csv(os.path.join(out, "fig11_13_metrics.csv"),
                ["b_fraction", "psi_d_deg", "peak_force_N", "peak_kind", "peak_theta1_deg", "efficiency", "stroke_m",
                 "n_maxima"], rows)  # fmt: skip
    return FigureFile("fig11_13_metrics", png, [data], "Stroke, efficiency and peak force against psi_d for b = 10 to "
                      "35 % L1 (paper Figs. 11, 13).", values, fig)  # fmt: skip


# --------------------------------------------------------------------------------------------
# Figs. 15, 16: the geometric model against the full model
def fig_geometric(out, params: GearParams, psis=(6.0, 50.0), n=361) -> FigureFile:
    th = np.linspace(DEFAULT_START, 0.0, n)
    act = params.actuator
    M = required_moment(params, th)
    m_max = float(np.max(M))
    fig = _figure(14.0, 4.4)
    ax_m = fig.add_subplot(1, 3, 1)
    ax_m.plot(_deg(th), M / 1e3, "-", color="grey", lw=2.2, label="M_req, full model")
    ax_m.plot(_deg(th), m_max * np.cos(th) / 1e3, "--", color="black", lw=1.4, label="M_max cos(Theta1)")
    ax_m.set_xlabel("Theta1 [deg]")
    ax_m.set_ylabel("retraction moment about X [kN m]")
    ax_m.set_title("(a) moment the actuator must supply (paper Fig. 15)", fontsize=10)
    ax_m.legend(fontsize=8)
    ax_m.grid(alpha=0.3)
    cols = {"theta1_deg": _deg(th), "required_moment_Nm": M}
    values = {"moment_max_Nm": m_max, "moment_max_theta1_deg": float(math.degrees(th[int(np.argmax(M))]))}
    for k, psi in enumerate(psis):
        ax = fig.add_subplot(1, 3, 2 + k)
        psi_r = math.radians(psi)
        F_full = M / actuator_lever(th, act.a, act.b, psi_r)
        F_geo = geometric_force(th, act.a, act.b, psi_r, moment_scale=m_max)
        ax.plot(_deg(th), _kN(F_full), "-", color="#6a3d9a", lw=1.8, label="full model (39 equations)")
        ax.plot(_deg(th), _kN(F_geo), "--", color="black", lw=1.4, label="geometric, Eq. 27 x M_max")
        ax.set_xlabel("Theta1 [deg]")
        ax.set_ylabel("F_act [kN]")
        ax.set_title(f"({'bc'[k]}) psi_d = {psi:g} deg (paper Fig. 16 vs Fig. 8{'ab'[k]})", fontsize=10)
        ax.set_ylim(0, None)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
        cols[f"F_full_psi{psi:g}_N"] = F_full
        cols[f"F_geometric_psi{psi:g}_N"] = F_geo
        values[f"psi{psi:g}"] = {"peak_full_N": float(F_full.max()), "peak_geometric_N": float(F_geo.max()),
                                 "L_act_deployed_m": float(actuator_length(th[0], act.a, act.b, psi_r))}  # fmt: skip
    fig.suptitle("The simplified geometric model (corrected Eq. 27, scaled by the peak retraction moment of the full "
                 "model) against the full model, a = b = 10 % L1", fontsize=10)  # fmt: skip
    png = os.path.join(out, "fig15_16_geometric.png")
    _save(fig, png)
    names = list(cols)
    data = _csv(os.path.join(out, "fig15_16_geometric.csv"), names,
                [[float(cols[c][i]) for c in names] for i in range(n)])  # fmt: skip
    caption = ("Retraction moment against M_max cos(Theta1) (paper Fig. 15), and the geometric model against the "
               "full one (paper Fig. 16 against Fig. 8).")
    return FigureFile("fig15_16_geometric", png, [data], caption, values, fig)


# --------------------------------------------------------------------------------------------
def make_report(out_dir="out/report", quick=False, params: GearParams | None = None, study=None,
                on_progress=None) -> Report:  # fmt: skip
    """Compute the case study and write every figure (PNG + data) and ``report.json`` to ``out_dir``."""
    from mlg_solver.analysis.study import run_study

    t0 = time.perf_counter()
    params = params or GearParams()
    base = params.with_actuator(a=0.10 * params.L1, b=0.10 * params.L1)
    os.makedirs(out_dir, exist_ok=True)
    if study is None:
        study = run_study(params, out_dir=None, quick=quick)
    t_study = study.elapsed_s
    figs = []
    for make in (lambda: fig_gear(out_dir, base), lambda: fig_force_theta(out_dir, base),
                 lambda: fig_surface(out_dir, study), lambda: fig_metrics(out_dir, study),
                 lambda: fig_geometric(out_dir, base)):  # fmt: skip
        figs.append(make())
        if on_progress:
            on_progress(figs[-1].png)
    rep = Report(out_dir, figs, t_study, time.perf_counter() - t0, quick)
    _json(os.path.join(out_dir, "report.json"), rep.index())
    return rep


__all__ = ["make_report", "Report", "FigureFile", "PAPER", "gear_poses", "fig_gear", "fig_force_theta", "fig_surface",
           "fig_metrics", "fig_geometric"]  # fmt: skip
