"""Hand-drawn 2D plots of the replay, for what rerun's native views cannot show (a curve that is
not a function of a timeline: F_act against L_act, the family's folds against its parameter).

rerun's 2D views have equal aspect and no axes, so each plot is mapped into a box of W x H view
units (:class:`PlotAxes`, logged with the plot as ``<plot>/axes`` ``AnyValues``) and drawn with its
frame, grid, tick labels and axis titles. A family whose largest member dwarfs the others gets a
capped force axis (:func:`force_cap`): what lies above is cut off, and the axis title says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mlg_ros.bags.reader import Recording
from mlg_ros.replay.colours import C_AXES, C_GRID, C_TEXT

W, H = 160.0, 100.0  # plot box in view units
MARGIN = (-30.0, W + 8.0, -8.0, H + 22.0)  # visual bounds (u0, u1, v0, v1): room for tick labels and titles
CAP_RATIO = 2.0  # a member whose peak exceeds CAP_RATIO x the median peak runs off a capped axis


def nice_ticks(lo, hi, n=5):
    """Round tick values covering [lo, hi]."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        lo, hi = 0.0, 1.0
    if hi - lo < 1e-12 * max(1.0, abs(hi)):
        lo, hi = lo - 0.5 * max(abs(lo), 1.0), hi + 0.5 * max(abs(hi), 1.0)
    raw = (hi - lo) / n
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
    t0 = math.floor(lo / step + 1e-9) * step
    t1 = math.ceil(hi / step - 1e-9) * step
    return np.round(np.arange(t0, t1 + step / 2, step), 10)


@dataclass(frozen=True)
class PlotAxes:
    """Affine map from engineering units (x, y) to view units (u, v): u in [0, W], v in [0, H], up."""

    x_ticks: tuple
    y_ticks: tuple
    x_label: str
    y_label: str

    @property
    def x_range(self):
        return self.x_ticks[0], self.x_ticks[-1]

    @property
    def y_range(self):
        return self.y_ticks[0], self.y_ticks[-1]

    def to_view(self, x, y):
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        u = (np.asarray(x, float) - x0) / (x1 - x0) * W
        v = H - (np.asarray(y, float) - y0) / (y1 - y0) * H  # rerun's 2D y axis points down
        return np.stack([u, v], axis=-1)

    def from_view(self, uv):
        uv = np.asarray(uv, float)
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        return np.stack([x0 + uv[..., 0] / W * (x1 - x0), y0 + (H - uv[..., 1]) / H * (y1 - y0)], axis=-1)

    def strips(self, x, y) -> list:
        """The curve (x, y) in view units, cut where it leaves the y range (crossings interpolated)."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        y0, y1 = self.y_range
        inside = (y >= y0 - 1e-9) & (y <= y1 + 1e-9)
        if inside.all():
            return [self.to_view(x, y)]
        out, cur = [], []
        for i in range(len(x)):
            if i > 0 and inside[i] != inside[i - 1]:  # crossing between i-1 and i
                lim = y1 if max(y[i], y[i - 1]) > y1 else y0
                t = (lim - y[i - 1]) / (y[i] - y[i - 1])
                cur.append((x[i - 1] + t * (x[i] - x[i - 1]), lim))
                if not inside[i]:
                    out.append(cur)
                    cur = []
            if inside[i]:
                cur.append((x[i], y[i]))
        out.append(cur)
        return [self.to_view(*np.array(s).T) for s in out if len(s) > 1]

    def as_values(self) -> dict:
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        return {"x_min": x0, "x_max": x1, "y_min": y0, "y_max": y1, "width": W, "height": H,
                "x_label": self.x_label, "y_label": self.y_label}  # fmt: skip

    @staticmethod
    def from_values(d: dict) -> "PlotAxes":
        return PlotAxes((d["x_min"], d["x_max"]), (d["y_min"], d["y_max"]), d.get("x_label", ""), d.get("y_label", ""))


def force_cap(r: Recording) -> float | None:
    """The top of a capped force axis [kN] for a family whose largest peak exceeds CAP_RATIO x the
    median peak (e.g. a psi_d family whose 1 deg member needs 1021 kN and the others under 300),
    else None: a round value above the peaks of every member at or under CAP_RATIO x the median."""
    peaks = np.array([float(np.max(b.actuator_force)) / 1e3 for b in r.branches if b.n and not b.is_fold_curve])
    if len(peaks) < 3:
        return None
    med = float(np.median(peaks))
    kept = peaks[peaks <= CAP_RATIO * med]
    if len(kept) == len(peaks) or med <= 0:
        return None
    return float(nice_ticks(0.0, 1.05 * float(kept.max()))[-1])


def axes_for(xs, ys, x_label, y_label, y_cap=None) -> PlotAxes:
    """Axes covering every curve of ``xs``/``ys`` (lists of arrays), y from 0 (or below), up to
    ``y_cap`` when given (then the title says that the axis is capped)."""
    xs = np.concatenate([np.ravel(x) for x in xs]) if xs else np.array([0.0, 1.0])
    ys = np.concatenate([np.ravel(y) for y in ys]) if ys else np.array([0.0, 1.0])
    xs, ys = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
    xt = nice_ticks(float(xs.min()), float(xs.max())) if len(xs) else nice_ticks(0.0, 1.0)
    lo = min(float(ys.min()) if len(ys) else 0.0, 0.0)
    hi = max(float(ys.max()) if len(ys) else 1.0, 0.0)
    if y_cap is not None and hi > y_cap:
        hi, y_label = y_cap, f"{y_label}, axis capped at {y_cap:g}"
    yt = nice_ticks(lo, hi)
    return PlotAxes(tuple(float(t) for t in xt), tuple(float(t) for t in yt), x_label, y_label)


def _fmt(t):
    return f"{t:.6g}"


def visual_bounds():
    import rerun.blueprint as rrb

    u0, u1, v0, v1 = MARGIN
    return rrb.VisualBounds2D(x_range=[u0, u1], y_range=[v0, v1])


def log_plot_axes(rec, path, ax: PlotAxes):
    """Frame, grid, tick labels and axis titles of one 2D plot (static; the view's name is its title)."""
    import rerun as rr

    (x0, x1), (y0, y1) = ax.x_range, ax.y_range
    frame = ax.to_view([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0])
    grid = [ax.to_view([t, t], [y0, y1]) for t in ax.x_ticks[1:-1]]
    grid += [ax.to_view([x0, x1], [t, t]) for t in ax.y_ticks[1:-1]]
    rec.log(f"{path}/axes", rr.LineStrips2D([frame], colors=[C_AXES], radii=0.3, draw_order=0.5), static=True)
    rec.log(f"{path}/axes", rr.AnyValues(**ax.as_values()), static=True)
    if grid:
        rec.log(f"{path}/grid", rr.LineStrips2D(grid, colors=[C_GRID], radii=0.15, draw_order=0.1), static=True)
    xt = ax.to_view(ax.x_ticks, [y0] * len(ax.x_ticks)) + [0.0, 3.0]
    yt = ax.to_view([x0] * len(ax.y_ticks), ax.y_ticks) - [10.0, 2.0]
    rec.log(f"{path}/ticks/x", rr.Points2D(xt, labels=[_fmt(t) for t in ax.x_ticks], radii=0.01, colors=[C_AXES],
                                          show_labels=True), static=True)  # fmt: skip
    rec.log(f"{path}/ticks/y", rr.Points2D(yt, labels=[_fmt(t) for t in ax.y_ticks], radii=0.01, colors=[C_AXES],
                                          show_labels=True), static=True)  # fmt: skip
    rec.log(f"{path}/title", rr.Points2D([[W / 2, H + 13.0], [20.0, -7.0]], labels=[ax.x_label, ax.y_label],
                                         radii=0.01, colors=[C_TEXT], show_labels=True), static=True)  # fmt: skip
