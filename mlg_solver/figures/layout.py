"""Notes placed where they cover no curve, inside their axes (for the figures of ``mlg report``).

A note is an annotation of a point with a list of candidate text offsets; :func:`place_notes` fixes
the figure's layout, then gives each note the first candidate whose text box lies inside its axes,
covers no drawn line, marker, line collection, legend or earlier note, and whose leader line (drawn
only for a far note) crosses no earlier note (all in display pixels); if none is free, the
candidate with the fewest such conflicts. matplotlib is imported inside the functions only.
"""

from __future__ import annotations

import numpy as np

# offsets [points] tried in order: near the point first, then further out, in sixteen directions
_DIRECTIONS = ((1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1),
               (1, 0.5), (1, -0.5), (-1, 0.5), (-1, -0.5), (0.5, 1), (-0.5, 1), (0.5, -1), (-0.5, -1))
RING = [(round(r * dx), round(r * dy)) for r in (10, 22, 40, 62, 90) for dx, dy in _DIRECTIONS]
PAD_PX = 3.0


def note(ax, text, xy, color, offsets=RING, **kw):
    """An annotation of ``xy`` (data coordinates unless ``xycoords`` says otherwise) to be placed by
    :func:`place_notes`; ``offsets`` are the candidate text offsets in points."""
    ann = ax.annotate(text, xy, xytext=offsets[0], textcoords="offset points", color=color,
                      fontsize=kw.pop("fontsize", 8.5), annotation_clip=False, zorder=8,
                      arrowprops=dict(arrowstyle="-", color=color, lw=0.8, shrinkB=3),
                      bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.85), **kw)  # fmt: skip
    ann.set_in_layout(False)
    ann.mlg_offsets = list(offsets)
    return ann


def _align(dx, dy):
    ha = "left" if dx > 0 else "right" if dx < 0 else "center"
    return ha, ("bottom" if dy > 0 else "top" if dy < 0 else "center")


def _densify(xy, step=2.0):
    """Display-space points along a polyline, at most ``step`` pixels apart (NaN breaks kept out)."""
    xy = xy[np.all(np.isfinite(xy), axis=1)] if len(xy) else xy
    if len(xy) < 2:
        return xy
    seg = np.diff(xy, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step)).astype(int)
    n = np.minimum(n, 2000)
    t = np.concatenate([np.arange(k) / k for k in n])
    i = np.repeat(np.arange(len(seg)), n)
    return np.vstack([xy[i] + t[:, None] * seg[i], xy[-1:]])


def drawn_points(ax):
    """Display coordinates of everything drawn as data in a 2D axes: lines (densified), markers,
    line collections (error bars)."""
    from matplotlib.collections import LineCollection

    pts = []
    for ln in ax.get_lines():
        if not ln.get_visible() or len(ln.get_xydata()) == 0:
            continue
        xy = ln.get_transform().transform(np.asarray(ln.get_xydata(), float))
        pts.append(_densify(xy) if ln.get_linestyle() not in ("None", "", " ") else xy[np.all(np.isfinite(xy), axis=1)])
    for c in ax.collections:
        if isinstance(c, LineCollection) and c.get_visible():
            for s in c.get_segments():
                pts.append(_densify(c.get_transform().transform(np.asarray(s, float))))
    return np.vstack(pts) if pts else np.empty((0, 2))


def text_box(t, renderer):
    """The window extent of a text (of an annotation: its text only, not its arrow)."""
    from matplotlib.text import Text

    return Text.get_window_extent(t, renderer)


def _leader(ann, box):
    """Display points along a note's leader line (text centre to the annotated point)."""
    end = ann._get_xy_display()  # the annotated point in display pixels, whatever its xycoords
    c = np.array([(box.x0 + box.x1) / 2, (box.y0 + box.y1) / 2])
    return _densify(np.array([c, np.asarray(end, float)]))


def _cost(box, frame, pts, boxes, leader):
    if not (box.x0 >= frame.x0 and box.x1 <= frame.x1 and box.y0 >= frame.y0 and box.y1 <= frame.y1):
        return 1_000_000
    p = box.padded(PAD_PX)
    hits = int(np.count_nonzero((pts[:, 0] >= p.x0) & (pts[:, 0] <= p.x1) & (pts[:, 1] >= p.y0) & (pts[:, 1] <= p.y1)))
    grazed = 0  # leader points that touch a drawn line
    if len(leader) and len(pts):
        diff = leader[:, None, :] - pts[None, :, :]
        grazed = int(np.count_nonzero(np.min(np.hypot(diff[..., 0], diff[..., 1]), axis=1) < 1.5))
    crossed = sum(bool(np.any((leader[:, 0] >= b.x0) & (leader[:, 0] <= b.x1) & (leader[:, 1] >= b.y0)
                              & (leader[:, 1] <= b.y1))) for b in boxes)  # fmt: skip
    return hits + grazed + 1000 * (sum(box.overlaps(b) for b in boxes) + crossed)


def _far(dx, dy):
    return abs(dx) + abs(dy) > 30  # a leader line only for a far note


def place_notes(fig):
    """Fix the figure's layout (one draw, then no layout engine) and place every :func:`note`."""
    fig.canvas.draw()
    fig.set_layout_engine("none")
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        notes = [t for t in ax.texts if hasattr(t, "mlg_offsets")]
        if not notes:
            continue
        frame = ax.get_window_extent(renderer)
        pts = drawn_points(ax)
        boxes = [ax.get_legend().get_window_extent(renderer)] if ax.get_legend() else []
        boxes += [text_box(t, renderer) for t in ax.texts if not hasattr(t, "mlg_offsets")]
        for ann in notes:
            best = None
            for dx, dy in ann.mlg_offsets:
                ha, va = _align(dx, dy)
                ann.set_position((dx, dy))
                ann.set_ha(ha)
                ann.set_va(va)
                box = text_box(ann, renderer)
                leader = _leader(ann, box) if _far(dx, dy) else np.empty((0, 2))
                cost = _cost(box, frame, pts, boxes, leader)
                if best is None or cost < best[0]:
                    best = (cost, dx, dy, ha, va)
                if cost == 0:
                    break
            _, dx, dy, ha, va = best
            ann.set_position((dx, dy))
            ann.set_ha(ha)
            ann.set_va(va)
            ann.arrow_patch.set_visible(_far(dx, dy))
            box = text_box(ann, renderer)
            boxes.append(box)
            if _far(dx, dy):
                pts = np.vstack([pts, _leader(ann, box)])


__all__ = ["note", "place_notes", "drawn_points", "text_box", "RING"]
