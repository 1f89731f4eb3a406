"""Offline replay of a recorded sweep in the rerun viewer: ``mlg replay BAG.mcap``.

Reads the MCAP file with :func:`mlg_ros.bags.reader.read_bag` (no ROS graph, no rclpy) and logs:

* ``world/...`` (:mod:`mlg_ros.replay.scene3d`): the 3D gear at every branch point, the strut a
  rigid body under a ``Transform3D`` (rotation by Theta1 about X), the closed-loop links logged per
  point, every stay in its own colours, each branch's actuator labelled with its force, the joint
  traces (paper Fig. 3) and the folds. Frame: X strut axis, Y retraction direction, Z down, metres.
* ``series/F_act/<branch>``, ``series/L_act/<branch>``, ``series/F_unlock/<branch>``: scalars in
  kN, m, kN for rerun's time-series views on the Theta1 timeline, one quantity per view;
  ``series/F_act/folds/{maxima,minima}`` the folds as points.
* ``plots/force_length`` (:mod:`mlg_ros.replay.plot2d`): the retraction diagram F_act against
  L_act, which no native view can draw (L_act is not a timeline), with the bounding rectangle
  F_max x stroke of each lone branch and its efficiency, the folds, a cursor per branch;
  ``plots/family`` for a family or a fold curve: F_act at the folds and the peak force against the
  family's parameter (paper Figs. 8-13). A family whose largest member dwarfs the others
  (:func:`mlg_ros.replay.plot2d.force_cap`) has a capped force axis, and only its end members
  are labelled.
* ``notes`` (a summary document) and ``log`` (text log at the first point; a warning when the file is
  incomplete).

Timelines: ``theta1_mdeg`` (Theta1 in millidegrees: the blueprint's timeline, opened paused at its
first point, the smallest Theta1), ``step`` (the point's position in the file: for one branch,
BranchPoint.index) and, when the points carry stamps, ``computed_at``.
Colours: each branch has one colour, used for its curves, its cursor and its actuator in 3D.

Several bags (``mlg replay BAG1 BAG2 --save OUT.rrd``, :func:`combine`): one recording with every
bag's gear (side by side along Y, each labelled by its file stem), force curves and series, each
branch keyed ``<stem>__<key>`` and labelled ``<stem>: ...``, each bag's lone branch in its own
colour (BAG_COLOURS). (Two families in different bags: their fold loci are joined across bags.)

A file cut short (a run that was killed: no summary, no footer, maybe a torn chunk) is read up
to the last complete record; what is there is shown, with a note that it is incomplete.

Only the replay command imports rerun (``import rerun`` takes about a second).
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from mlg_ros.bags.reader import (  # noqa: F401 - is_mcap, FoldRecord: re-exported for the replay command and tests
    FOLD_MAXIMUM, FOLD_MINIMUM, JOINTS, PEAK_KINDS, Branch, FoldRecord, Recording, is_mcap, read_bag,
)
from mlg_ros.replay import scene3d
from mlg_ros.replay.colours import BAG_COLOURS, C_RECT, C_TEXT, assign_colours, fold_colour
from mlg_ros.replay.plot2d import PlotAxes, axes_for, force_cap, log_plot_axes, visual_bounds

TIMELINE = "theta1_mdeg"
SERIES = (("F_act", "kN", 1e-3, "actuator_force"), ("L_act", "m", 1.0, "actuator_length"),
          ("F_unlock", "kN", 1e-3, "unlock_force"))  # fmt: skip
MAX_FOLD_LABELS = 6
PLOTS = {
    "force_length": "Retraction diagram: F_act [kN] vs L_act [m]",
    "family": "Family: F_act [kN] at the folds, peak F_act vs {x}",
}


def load_recording(path) -> Recording:
    """The recording of an MCAP file, coloured for the viewer."""
    return assign_colours(read_bag(path))


@dataclass(frozen=True)
class Layout:
    """What the blueprint needs from the logged data."""

    axes: dict  # plot name -> PlotAxes
    box: tuple  # (lo, hi) corners of the 3D scene [m]
    force_cap: float | None  # [kN], top of a capped force axis
    theta1_range: tuple  # (first, last) of the Theta1 timeline [mdeg]


def theta1_mdeg(theta1) -> np.ndarray:
    """The Theta1 timeline's values: Theta1 [rad] in whole millidegrees."""
    return np.round(np.degrees(np.asarray(theta1, float)) * 1e3).astype(np.int64)


def time_columns(br: Branch) -> list:
    import rerun as rr

    cols = [rr.TimeColumn(TIMELINE, sequence=theta1_mdeg(br.theta1)), rr.TimeColumn("step", sequence=br.step)]
    if np.all(br.stamp_ns > 0):
        cols.append(rr.TimeColumn("computed_at", timestamp=br.stamp_ns.astype("datetime64[ns]")))
    return cols


def _per_bag(r: Recording) -> list:
    """(stem, branches, L1, wheel radius) of every bag in ``r`` (one for a single recording)."""
    parts = getattr(r, "parts", [r])
    out = []
    for i, p in enumerate(parts):
        brs = [b for b in r.branches if b.bag_index == i]
        out.append((brs[0].bag if brs and brs[0].bag else f"bag{i + 1}", brs, p.L1, p.wheel_radius))
    return out


def _end_members(r: Recording) -> set:
    """Keys of the branches whose curves are labelled: every branch, or a family's first and last member."""
    plain = [b for b in r.branches if not b.is_fold_curve]
    if not r.is_family:
        return {b.key for b in r.branches}
    members = sorted(r.members, key=lambda b: b.parameter_value)
    return {members[0].key, members[-1].key} | {b.key for b in r.branches if b not in members and b in plain}


# --------------------------------------------------------------------------------------------
# Native time series against Theta1
def log_series(rec, r: Recording):
    """F_act [kN], L_act [m], F_unlock [kN] of every branch on the Theta1 timeline (exact float64
    values), and the folds as points on F_act."""
    import rerun as rr

    for br in r.branches:
        times = time_columns(br)
        for name, unit, scale, attr in SERIES:
            path = f"series/{name}/{br.key}"
            rec.send_columns(path, times, rr.Scalars.columns(scalars=getattr(br, attr) * scale))
            rec.log(path, rr.SeriesLines(colors=[br.colour], names=[curve_label(br, r)], widths=[2.0]), static=True)
    for kind, what in ((FOLD_MAXIMUM, "maxima"), (FOLD_MINIMUM, "minima")):
        folds = sorted((f for f in r.folds if f.kind == kind), key=lambda f: f.theta1)
        if not folds:
            continue
        path = f"series/F_act/folds/{what}"
        rec.send_columns(path, [rr.TimeColumn(TIMELINE, sequence=theta1_mdeg([f.theta1 for f in folds]))],
                         rr.Scalars.columns(scalars=[f.actuator_force * 1e-3 for f in folds]))  # fmt: skip
        rec.log(path, rr.SeriesPoints(colors=[fold_colour(kind == FOLD_MAXIMUM)], names=[what], markers=["circle"],
                                      marker_sizes=[5.0]), static=True)  # fmt: skip


# --------------------------------------------------------------------------------------------
# Hand-drawn 2D plots: the retraction diagram and the family plot
def _peaks(r: Recording):
    """Members with a recorded peak force, in parameter order."""
    return sorted((b for b in r.members if b.summary and math.isfinite(b.summary.get("peak_force", math.nan))),
                  key=lambda b: b.parameter_value)  # fmt: skip


def _family_x(name, v):
    return np.degrees(v) if name == "psi_d" else np.asarray(v, float)


def _family_xlabel(name):
    return "psi_d [deg]" if name == "psi_d" else "b [m]"


def _lone(r: Recording) -> list:
    """The branches that get a bounding rectangle and an efficiency: those that are neither family
    members nor fold curves."""
    return [b for b in r.branches if not b.is_fold_curve and b not in r.members]


def curve_label(br: Branch, r: Recording) -> str:
    """The label of a branch's curves: a lone branch of one of several bags is named by its bag's
    file stem alone (its run id is in the notes), any other branch by its label."""
    return br.bag if br.bag and br in _lone(r) else br.label


def plot_axes(r: Recording, cap) -> dict:
    """The axes of the hand-drawn plots (from the data of all branches)."""
    F = [b.actuator_force / 1e3 for b in r.branches]
    L = [b.actuator_length for b in r.branches]
    out = {"force_length": axes_for(L, F, "L_act [m]", "F_act [kN]", y_cap=cap)}
    fam = r.family_parameter
    if fam:
        xs = [_family_x(fam, b.parameter_values) for b in r.branches if b.parameter_name == fam]
        ys = [np.array([f.actuator_force / 1e3 for f in r.folds if f.parameter_name == fam])]
        ys += [np.array([b.summary["peak_force"] / 1e3 for b in _peaks(r)])]
        ys += [b.actuator_force / 1e3 for b in r.branches if b.is_fold_curve]
        out["family"] = axes_for(xs, ys, _family_xlabel(fam), "F_act [kN]", y_cap=cap)
    return out


def _strips(rec, path, ax: PlotAxes, x, y, colour, label, radius=0.45, draw_order=2.0):
    """One curve, cut where it leaves the axes, labelled (on its first piece) when ``label`` is given."""
    import rerun as rr

    pieces = ax.strips(x, y)
    if not pieces:
        return
    labels = [label or ""] + [""] * (len(pieces) - 1)
    rec.log(path, rr.LineStrips2D(pieces, colors=[colour], radii=radius, labels=labels, draw_order=draw_order,
                                  show_labels=label is not None), static=True)  # fmt: skip


def _inside(ax: PlotAxes, x, y):
    (x0, x1), (y0, y1) = ax.x_range, ax.y_range
    return x0 <= x <= x1 and y0 <= y <= y1


def log_diagram(rec, r: Recording, ax: PlotAxes):
    """F_act against L_act: curves, folds, fold loci, the lone branches' bounding rectangles with
    their efficiency, and a cursor per branch on the replay's timelines."""
    import rerun as rr

    log_plot_axes(rec, "plots/force_length", ax)
    labelled = _end_members(r) if (r.is_family or hasattr(r, "parts")) else set()
    for br in r.branches:
        _strips(rec, f"plots/force_length/curves/{br.key}", ax, br.actuator_length, br.actuator_force / 1e3,
                br.colour, curve_label(br, r) if br.key in labelled else None)  # fmt: skip
    folds = [f for f in r.folds if _inside(ax, f.actuator_length, f.actuator_force / 1e3)]
    if folds:
        rec.log("plots/force_length/folds", rr.Points2D(
            ax.to_view([f.actuator_length for f in folds], [f.actuator_force / 1e3 for f in folds]),
            colors=[fold_colour(f.kind == FOLD_MAXIMUM) for f in folds], radii=1.6, draw_order=4.0,
            labels=[f"{f.kind_name} {f.actuator_force / 1e3:.1f} kN" for f in folds],
            show_labels=len(folds) <= MAX_FOLD_LABELS), static=True)  # fmt: skip
    for kind, loci in fold_loci(r).items():
        what = "maxima" if kind == FOLD_MAXIMUM else "minima"
        pieces = [p for lc in loci for p in ax.strips(lc[:, 3], lc[:, 2] / 1e3)]
        if pieces:
            rec.log(f"plots/force_length/fold_locus/{what}", rr.LineStrips2D(
                pieces, colors=[fold_colour(kind == FOLD_MAXIMUM)], radii=0.35, draw_order=3.0,
                labels=[f"locus of {what}"] * len(pieces), show_labels=False), static=True)  # fmt: skip
    lone = _lone(r)
    for br in lone:
        l_end, l_start, fmax, work, eff, how = br.efficiency_rectangle()
        rect = ax.to_view([l_end, l_start, l_start, l_end, l_end], [0, 0, fmax / 1e3, fmax / 1e3, 0])
        tag = f"{br.bag}: " if br.bag else ""
        text = (f"{tag}efficiency {100 * eff:.1f} % = work {work / 1e3:.2f} kJ / ({fmax / 1e3:.1f} kN x "
                f"{l_start - l_end:.4f} m), {how}")  # fmt: skip
        rec.log(f"plots/force_length/rectangle/{br.key}", rr.LineStrips2D(
            [rect], colors=[C_RECT], radii=0.3, labels=[text], show_labels=False, draw_order=1.0), static=True)
        # the efficiency written inside the rectangle, under its top edge, in the branch's colour
        at = ax.to_view([0.5 * (l_end + l_start)], [fmax / 1e3])[0] + [0.0, 9.0 + 6.0 * lone.index(br)]
        rec.log(f"plots/force_length/efficiency/{br.key}", rr.Points2D(
            [at], labels=[f"{tag}efficiency {100 * eff:.1f} %"], colors=[br.colour], radii=0.01,
            show_labels=True), static=True)  # fmt: skip
    for br in r.branches:
        F = br.actuator_force / 1e3
        uv = ax.to_view(br.actuator_length, np.where(F <= ax.y_range[1], F, np.nan))  # none above a capped axis
        labels = [f"{br.label}: {math.degrees(t):.2f} deg, {f:.1f} kN, {ln:.4f} m"
                  for t, f, ln in zip(br.theta1, F, br.actuator_length)]  # fmt: skip
        rec.send_columns(f"plots/force_length/cursor/{br.key}", time_columns(br), rr.Points2D.columns(
            positions=uv, labels=labels, colors=[br.colour] * br.n))  # fmt: skip
        rec.log(f"plots/force_length/cursor/{br.key}", rr.Points2D.from_fields(
            radii=1.8, show_labels=False, draw_order=5.0), static=True)  # fmt: skip


def log_family(rec, r: Recording, ax: PlotAxes):
    """F_act at the folds (loci of maxima and minima) and the members' peak force against the
    family's parameter; a fold curve; the members' markers on the parameter axis."""
    import rerun as rr

    log_plot_axes(rec, "plots/family", ax)
    fam = r.family_parameter
    for kind, loci in fold_loci(r).items():
        what = "maxima" if kind == FOLD_MAXIMUM else "minima"
        pieces = [p for lc in loci for p in ax.strips(_family_x(fam, lc[:, 0]), lc[:, 2] / 1e3)]
        if pieces:
            rec.log(f"plots/family/fold_locus/{what}", rr.LineStrips2D(
                pieces, colors=[fold_colour(kind == FOLD_MAXIMUM)], radii=0.5, draw_order=3.0,
                labels=[f"F_act at the {what}"] + [""] * (len(pieces) - 1), show_labels=True), static=True)  # fmt: skip
    peaks = _peaks(r)
    if len(peaks) > 1:
        x = _family_x(fam, [b.parameter_value for b in peaks])
        _strips(rec, "plots/family/peak_force", ax, x, [b.summary["peak_force"] / 1e3 for b in peaks], C_TEXT,
                "peak F_act", radius=0.3, draw_order=2.5)  # fmt: skip
    for br in r.branches:
        if br.is_fold_curve:
            _strips(rec, f"plots/family/fold_curves/{br.key}", ax, _family_x(fam, br.parameter_values),
                    br.actuator_force / 1e3, br.colour, br.label)  # fmt: skip
        elif br in r.members:  # the members' markers on the parameter axis, in their colours
            rec.log(f"plots/family/members/{br.key}", rr.Points2D(
                ax.to_view(_family_x(fam, [br.parameter_value]), [ax.y_range[0]]), colors=[br.colour], radii=1.4,
                labels=[br.label], show_labels=False), static=True)  # fmt: skip


def fold_loci(r: Recording) -> dict:
    """The loci of maxima and of minima over a family: {kind: [array (k, 4) of (parameter, theta1,
    F_act, L_act)]}, members in parameter order, each fold joined to the nearest (in Theta1) fold
    of the same kind on the previous member; a locus with one point is dropped."""
    members = sorted(r.members, key=lambda b: b.parameter_value)
    out = {}
    for kind in (FOLD_MAXIMUM, FOLD_MINIMUM):
        loci = []  # [member position of the last point, list of folds]
        for pos, br in enumerate(members):
            taken = set()
            for f in sorted((f for f in br.folds if f.kind == kind), key=lambda f: f.theta1):
                cands = [i for i, (last, fs) in enumerate(loci) if last == pos - 1 and i not in taken]
                if cands:
                    i = min(cands, key=lambda i: abs(loci[i][1][-1].theta1 - f.theta1))
                    loci[i][0] = pos
                    loci[i][1].append(f)
                    taken.add(i)
                else:
                    loci.append([pos, [f]])
                    taken.add(len(loci) - 1)
        arrays = [np.array([(f.parameter_value, f.theta1, f.actuator_force, f.actuator_length) for f in fs])
                  for _, fs in loci if len(fs) > 1]  # fmt: skip
        if arrays:
            out[kind] = arrays
    return out


def notes_markdown(r: Recording) -> str:
    lines = [f"# {' + '.join(os.path.basename(p.path) for p in getattr(r, 'parts', [r]))}", ""]
    if hasattr(r, "parts"):
        lines += [f"{len(r.parts)} bags compared: force curves and series of every bag (labelled by the bag's "
                  f"file stem); in 3D every bag's gear, side by side along Y in this order.", ""]
    if not r.complete:
        lines += [f"**Incomplete recording**: {r.problem}. Showing the {sum(b.n for b in r.branches)} points that "
                  "were read.", ""]  # fmt: skip
    lines += [f"{r.n_messages} messages, {len(r.branches)} branch(es), {len(r.folds)} fold(s), "
              f"{len(r.summaries)} summary(ies). Frame: X strut rotation axis, Y retraction direction, Z down; "
              "lengths in m, forces in kN, angles in deg.", ""]  # fmt: skip
    lines += ["| branch | points | Theta1 range [deg] | F_act range [kN] | a, b [m], psi_d [deg] | folds | "
              "peak, efficiency |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    for b in r.branches:
        act = b.actuator
        folds = "; ".join(f"{f.kind_name} {f.actuator_force / 1e3:.1f} kN at {math.degrees(f.theta1):.2f} deg"
                          for f in b.folds) or "-"  # fmt: skip
        s = b.summary
        summ = "-"
        if s and math.isfinite(s.get("peak_force", math.nan)):
            summ = (f"{s['peak_force'] / 1e3:.1f} kN ({PEAK_KINDS.get(s['peak_kind'], s['peak_kind'])}), "
                    f"{100 * s['efficiency']:.1f} %")  # fmt: skip
        elif s:
            summ = s.get("stop_reason", "-")
        rng = lambda v, f=1.0: f"{v.min() * f:.4g}" + ("" if np.ptp(v) == 0 else f" .. {v.max() * f:.4g}")  # noqa: E731
        lines.append(
            f"| {b.label} | {b.n} | {math.degrees(b.theta1[0]):.2f} .. {math.degrees(b.theta1[-1]):.2f} | "
            f"{b.actuator_force.min() / 1e3:.1f} .. {b.actuator_force.max() / 1e3:.1f} | "
            f"{rng(act['a'])}, {rng(act['b'])}, {rng(act['psi_d'], 180 / math.pi)} | {folds} | {summ} |"
        )
    if r.notes:
        lines += ["", "Notes:"] + [f"- {n}" for n in r.notes]
    lines += ["", "Topics: " + ", ".join(f"`{t}` ({s}, {n})" for t, (s, n) in r.topics.items())]
    return "\n".join(lines)


def _safe(txt: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in txt.replace(".", "p")) or "bag"


def combine(recordings: list) -> Recording:
    """Several recordings as one, for comparing their force curves: every branch keyed and labelled
    by its bag's file stem (``<stem>: <label>``, entity key ``<stem>__<key>``), the lone branches
    of each bag in the bag's colour (BAG_COLOURS); ``parts`` keeps the recordings, for each bag's
    gear in 3D. One recording is returned unchanged."""
    if len(recordings) == 1:
        return recordings[0]
    stems = []
    for r in recordings:
        stem = _safe(os.path.splitext(os.path.basename(r.path))[0])
        while stem in stems:
            stem += "_"
        stems.append(stem)
    branches, folds, summaries, topics, notes, problems = [], [], [], {}, [], []
    for i, (r, stem) in enumerate(zip(recordings, stems)):
        for br in r.branches:
            br.bag, br.bag_index = stem, i
            br.key = f"{stem}__{br.key}"
            if not br.is_fold_curve and not (br.is_member and r.is_family):
                br.colour = BAG_COLOURS[i % len(BAG_COLOURS)]
        branches += r.branches
        folds += r.folds
        summaries += r.summaries
        for t, (sn, cnt) in r.topics.items():
            topics[f"{stem}:{t}"] = (sn, cnt)
        notes += [f"{stem}: {n}" for n in r.notes]
        if not r.complete:
            problems.append(f"{stem}: {r.problem}")
    first = recordings[0]
    out = Recording(" + ".join(r.path for r in recordings), branches, folds, summaries, first.parameters,
                    first.metadata, topics, all(r.complete for r in recordings), "; ".join(problems),
                    sum(r.n_messages for r in recordings), sum(r.n_undecodable for r in recordings), first.L1,
                    first.wheel_radius, notes)  # fmt: skip
    out.parts = list(recordings)
    return out


def log_recording(rec, r: Recording) -> Layout:
    """Everything: the 3D scene of every bag, the series, the hand-drawn plots, notes and log."""
    import rerun as rr

    box = scene3d.log_scene(rec, _per_bag(r), time_columns)
    cap = force_cap(r)
    axes = plot_axes(r, cap) if r.branches else {}
    if r.branches:
        log_series(rec, r)
        log_diagram(rec, r, axes["force_length"])
        if "family" in axes:
            log_family(rec, r, axes["family"])
    rec.log("notes", rr.TextDocument(notes_markdown(r), media_type=rr.MediaType.MARKDOWN), static=True)
    level = rr.TextLogLevel.INFO if r.complete else rr.TextLogLevel.WARN
    msg = (f"read {sum(b.n for b in r.branches)} branch points in {len(r.branches)} branch(es) from {r.path}"
           + ("" if r.complete else f"; INCOMPLETE: {r.problem}"))  # fmt: skip
    th = np.concatenate([theta1_mdeg(b.theta1) for b in r.branches]) if r.branches else np.array([0, 90_000])
    # at the first point of each timeline, not static: rerun's text-log view lists no static entry
    rec.send_columns("log", [rr.TimeColumn(TIMELINE, sequence=[int(th.min())]), rr.TimeColumn("step", sequence=[0])],
                     rr.TextLog.columns(text=[msg], level=[level]))  # fmt: skip
    return Layout(axes, box, cap, (int(th.min()), int(th.max())))


def _series_title(name: str, unit: str, r: Recording, cap) -> str:
    """``<name> [<unit>] vs Theta1 [mdeg]``, with a family's colour scale on F_act and the cap."""
    what = f"{name} [{unit}] vs Theta1 [mdeg]"
    if r.is_family and name == "F_act":
        m = sorted(r.members, key=lambda b: b.parameter_value)
        what += f"; {m[0].label} (purple) .. {m[-1].label.split('= ')[-1]} (yellow)"
    if cap is not None:
        what += f"; capped at {cap:g} kN"
    return what


def blueprint(r: Recording, layout: Layout):
    """The gear in 3D as the largest view (left, full height); on the right F_act and L_act against
    Theta1 (native time series on the Theta1 timeline) over tabs: the retraction diagram (shown),
    the family plot, F_unlock, the notes (Run) and the log. Opens paused at the first point of
    the Theta1 timeline."""
    import rerun as rr
    import rerun.blueprint as rrb

    t0, t1 = layout.theta1_range
    pad = max(500, (t1 - t0) // 50)
    x_axis = rrb.TimeAxis(view_range=rr.TimeRange(start=rr.TimeRangeBoundary.absolute(seq=t0 - pad),
                                                  end=rr.TimeRangeBoundary.absolute(seq=t1 + pad)))  # fmt: skip
    legend = rrb.PlotLegend(visible=hasattr(r, "parts"))

    def series(name, unit):
        cap = layout.force_cap if unit == "kN" else None
        y_axis = rrb.ScalarAxis(range=(0.0, cap)) if cap is not None else None
        return rrb.TimeSeriesView(name=_series_title(name, unit, r, cap), origin=f"series/{name}", axis_x=x_axis,
                                  axis_y=y_axis, plot_legend=legend)  # fmt: skip

    def plot(name):
        x = layout.axes[name].x_label if name in layout.axes else "the parameter"
        return rrb.Spatial2DView(name=PLOTS[name].format(x=x), origin=f"plots/{name}", visual_bounds=visual_bounds(),
                                 background=(20, 20, 24))  # fmt: skip

    view3d = rrb.Spatial3DView(name="Gear [m]: X strut axis, Y retraction, Z down; hover a joint for its name",
                               origin="world", eye_controls=scene3d.eye(*layout.box),
                               line_grid=rrb.LineGrid3D(visible=False))  # fmt: skip
    lower = [plot("force_length")] + ([plot("family")] if "family" in layout.axes else [])
    lower += [series("F_unlock", "kN"), rrb.TextDocumentView(name="Run", origin="notes"),
              rrb.TextLogView(name="Log", origin="log")]  # fmt: skip
    return rrb.Blueprint(
        rrb.Horizontal(
            view3d,
            rrb.Vertical(series("F_act", "kN"), series("L_act", "m"), rrb.Tabs(*lower), row_shares=[1, 1, 1.4]),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, play_state="paused", state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def cursor_to_first_point(port: int, r, out) -> None:
    """Put the spawned viewer's time cursor, paused, on the retraction's first point (the
    blueprint has no field for the cursor; rerun.experimental.ViewerClient sets it)."""
    try:
        from rerun.experimental import ViewerClient

        first = int(theta1_mdeg(scene3d.gear_branch(r.branches).theta1)[0])
        ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy").set_time(TIMELINE, sequence=first,
                                                                            play_state="paused")  # fmt: skip
    except Exception as exc:  # an experimental API: the replay stands without it
        print(f"  note: the viewer opened at the timeline's start, not the first point ({exc})", file=out)


def replay(bag, save=None, spawn=False, serve=False, port=None, wait=None, out=None) -> int:
    """Read ``bag`` (a path, or a list of paths: their force curves in one recording, see
    :func:`combine`) and send it to rerun: a .rrd file, a spawned viewer, and/or a local gRPC server."""
    import rerun as rr

    out = out or sys.stdout
    bags = [bag] if isinstance(bag, (str, os.PathLike)) else list(bag)
    r = combine([load_recording(b) for b in bags])
    rec = rr.RecordingStream("mlg_replay", recording_id=" + ".join(os.path.abspath(os.fspath(b)) for b in bags))
    sinks = []
    if save:
        os.makedirs(os.path.dirname(os.path.abspath(save)), exist_ok=True)
        sinks.append(rr.FileSink(save))
    url = None
    if spawn:
        import shutil

        import rerun_bindings

        vport = port or 9876
        exe = shutil.which("rerun") or os.path.join(os.path.dirname(sys.executable), "rerun")  # the venv's viewer
        rerun_bindings.spawn(port=vport, hide_welcome_screen=True, executable_path=exe,
                             extra_args=["--bind", "127.0.0.1"], extra_env=[("RERUN_APP_ONLY", "true")])  # fmt: skip
        sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{vport}/proxy"))
    if serve:
        server = rr.GrpcServerSink(bind_ip="127.0.0.1", port=port or 9876)
        sinks.append(server)
        url = server.uri
    rec.set_sinks(*sinks)
    rec.send_blueprint(blueprint(r, log_recording(rec, r)))
    rec.flush()
    if spawn:
        cursor_to_first_point(vport, r, out)
    state = "complete" if r.complete else f"INCOMPLETE ({r.problem})"
    if len(bags) > 1:
        print(f"mlg replay: {len(bags)} bags: " + ", ".join(os.fspath(b) for b in bags), file=out)
    print(f"mlg replay: {len(r.branches)} branch(es), {sum(b.n for b in r.branches)} points, "
          f"{len(r.folds)} fold(s); file {state}", file=out)  # fmt: skip
    for n in r.notes:
        print(f"  note: {n}", file=out)
    if save:
        print(f"  saved {save} (open with: rerun {save})", file=out)
    if serve:
        print(f"  serving on {url} (bound to 127.0.0.1; connect with: rerun {url}); Ctrl-C to stop", file=out,
              flush=True)  # fmt: skip
        t0 = time.monotonic()
        try:
            while wait is None or time.monotonic() - t0 < wait:
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
    rec.flush()
    rec.disconnect()
    return 0


__all__ = ["read_bag", "Recording", "Branch", "FoldRecord", "PlotAxes", "Layout", "blueprint", "log_recording", "replay"]
