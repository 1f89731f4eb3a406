"""`mlg report`: every PNG exists and is a real picture, and the data written beside it is the
solver's (continuation branches, the case study's families and fold loci, the closed forms)."""

import csv
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from mlg_solver.cli.main import main as mlg  # noqa: E402
from mlg_solver.gears.geometric import geometric_force  # noqa: E402
from mlg_solver.gears.kinematics import P, actuator_lever, kinematics  # noqa: E402
from mlg_solver.analysis.metrics import required_moment, scan  # noqa: E402
from mlg_solver.gears.params import GearParams  # noqa: E402
from mlg_solver.gears.statics import equilibrium_batch  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
FIGURES = ["fig03_gear", "fig08ab_force_theta", "fig08c_surface", "fig11_13_metrics", "fig15_16_geometric"]


@pytest.fixture(scope="module")
def drawn(tmp_path_factory, reuse_quick_study):
    """`mlg report --quick`, its case study the session's (run once, shared with the `mlg study` test):
    the output directory and the matplotlib figures it drew (name -> Figure)."""
    import mlg_solver.figures.report as report_mod

    out = tmp_path_factory.mktemp("report")
    made = []
    real = report_mod.make_report

    def keep(*args, **kwargs):
        made.append(real(*args, **kwargs))
        return made[-1]

    with reuse_quick_study(), pytest.MonkeyPatch.context() as mp:
        mp.setattr(report_mod, "make_report", keep)
        assert mlg(["report", "--quick", "--out", str(out)]) == 0
    return out, {f.name: f.figure for f in made[0].figures}


@pytest.fixture(scope="module")
def report(drawn):
    return drawn[0]


@pytest.fixture(scope="module")
def figures(drawn):
    return drawn[1]


def rows(path):
    with open(path, newline="") as fh:
        r = list(csv.reader(fh))
    return r[0], r[1:]


def numbers(path):
    head, body = rows(path)
    return head, np.array([[float(v) for v in row] for row in body])


def picture_ok(path):
    from matplotlib.image import imread

    size = path.stat().st_size
    img = imread(path)[..., :3]
    ink = np.mean(np.any(img < 0.9, axis=-1))  # share of pixels that are not (near) white
    return size, float(img.std()), float(ink)


@pytest.mark.parametrize("name", FIGURES)
def test_png_is_a_picture(report, name):
    size, std, ink = picture_ok(report / f"{name}.png")
    assert 20_000 < size < 300_000, size
    assert std > 0.05 and ink > 0.03, (std, ink)  # not blank


def test_index(report):
    idx = json.loads((report / "report.json").read_text())
    assert [f["name"] for f in idx["figures"]] == FIGURES and idx["quick"] is True
    for f in idx["figures"]:
        for d in [f["png"], *f["data"]]:
            assert (report / d).stat().st_size > 0
    assert idx["paper"]["peak_b10_psi6_kN"] == 230.0


def test_fig08ab_is_the_continuation_branch(report):
    from mlg_solver.analysis.retraction import compute_branch

    values = json.loads((report / "fig08ab_force_theta.json").read_text())
    for tag, psi in (("a", 6), ("b", 50)):
        br = compute_branch(GearParams().with_actuator(psi_d=math.radians(psi)))
        head, x = numbers(report / f"fig08{tag}_force_theta_psi{psi}.csv")
        assert head == ["theta1_deg", "actuator_force_N", "actuator_length_m"]
        np.testing.assert_allclose(x[:, 0], np.degrees(br.theta1), rtol=1e-9)
        np.testing.assert_allclose(x[:, 1], br.actuator_force, rtol=1e-9)
        np.testing.assert_allclose(x[:, 2], br.actuator_length, rtol=1e-9)
        v = values[f"psi{psi}"]
        assert [f["kind"] for f in v["folds"]] == [f.kind for f in br.folds]
        for f, g in zip(v["folds"], br.folds):
            assert abs(f["theta1_deg"] - math.degrees(g.theta1)) < 1e-9
            assert abs(f["actuator_force_N"] / g.actuator_force - 1) < 1e-12
        assert v["peak_kind"] == ("fold_maximum" if psi == 6 else "retracted_hold")
    assert abs(values["psi6"]["peak_force_N"] / 1e3 - 230) < 15  # the paper's 230 kN


def test_fig08c_surface_and_loci(report):
    p = GearParams()
    head, x = numbers(report / "fig08c_surface.csv")
    psi = np.radians([float(h) for h in head[1:]])
    th = np.radians(x[:, 0])
    assert len(psi) >= 12 and 100 < len(th) < 200
    want = equilibrium_batch(p, th[:, None], psi_d=psi[None, :], check=False).actuator_force
    np.testing.assert_allclose(x[:, 1:], want, rtol=1e-9)
    loci = json.loads((report / "fig08c_fold_loci.json").read_text())
    up = loci["maximum_up"]
    # it starts at the maximum of the psi_d = 6 deg branch and leaves the range at Theta1 = 0
    from mlg_solver.analysis.retraction import compute_branch

    fmax = next(f for f in compute_branch().folds if f.kind == "maximum")
    assert abs(up["psi_d_deg"][0] - 6) < 1e-9 and abs(up["theta1_deg"][0] - math.degrees(fmax.theta1)) < 1e-6
    assert abs(up["actuator_force_N"][0] / fmax.actuator_force - 1) < 1e-9
    assert up["end"]["reason"] == "left_retraction_range" and up["theta1_deg"][-1] == 0.0
    assert any(c["kind_before"] != c["kind_after"] for c in up["cusps"])
    # every point is a fold: dF/dTheta1 = 0 there (central difference of the closed form)
    for t, s in list(zip(up["theta1_deg"], up["psi_d_deg"]))[5:-5:7]:
        h = 1e-5
        f = equilibrium_batch(p, np.radians([t - h, t + h]), psi_d=math.radians(s), check=False).actuator_force
        assert abs(f[1] - f[0]) / (2 * h) < 5.0  # N/deg, against forces of 1e5 N


def test_fig11_13_metrics_equal_the_scan(report):
    head, body = rows(report / "fig11_13_metrics.csv")
    assert head[:3] == ["b_fraction", "psi_d_deg", "peak_force_N"]
    table = {(float(r[0]), round(float(r[1]), 6)): r for r in body}
    assert {float(r[0]) for r in body} == {0.1, 0.15, 0.2, 0.25, 0.3, 0.35}
    L1 = GearParams().L1
    for frac, psi in ((0.10, 6), (0.10, 50), (0.35, 6)):
        r = table[(frac, psi)]
        *_, met = scan(GearParams().with_actuator(b=frac * L1, psi_d=math.radians(psi)))
        assert abs(float(r[2]) / met.peak_force - 1) < 1e-6 and r[3] == met.peak_kind
        assert abs(float(r[5]) - met.efficiency) < 1e-6 and abs(float(r[6]) - met.stroke) < 1e-12
    assert abs(float(table[(0.10, 6)][5]) - 0.92) < 0.03 and abs(float(table[(0.10, 50)][5]) - 0.43) < 0.03


def test_fig15_16_geometric(report):
    p = GearParams()
    act = p.actuator
    head, x = numbers(report / "fig15_16_geometric.csv")
    th = np.radians(x[:, 0])
    M = required_moment(p, th)
    np.testing.assert_allclose(x[:, head.index("required_moment_Nm")], M, rtol=1e-9)
    for psi in (6, 50):
        r = math.radians(psi)
        full = M / actuator_lever(th, act.a, act.b, r)
        np.testing.assert_allclose(x[:, head.index(f"F_full_psi{psi}_N")], full, rtol=1e-9)
        np.testing.assert_allclose(x[:, head.index(f"F_geometric_psi{psi}_N")],
                                   geometric_force(th, act.a, act.b, r, moment_scale=M.max()), rtol=1e-9)  # fmt: skip


def test_fig03_gear_is_the_kinematics(report):
    head, body = rows(report / "fig03_gear.csv")
    assert head == ["kind", "theta1_deg", "point", "X_m", "Y_m", "Z_m"]
    poses = [r for r in body if r[0] == "pose"]
    assert sorted({float(r[1]) for r in poses}) == [0.0, 40.0, 89.5]
    k = kinematics(np.radians([89.5, 40.0, 0.0]), P.of(GearParams()))
    for r in poses:
        if r[2] in "OABCDE":
            i = [89.5, 40.0, 0.0].index(float(r[1]))
            np.testing.assert_allclose([float(v) for v in r[3:]], k.joints[r[2]][i], atol=1e-9)
    assert {r[2] for r in body if r[0] == "trace"} == {"B", "C", "D", "E", "wheel"}


def test_gallery_figures_exist_and_are_small():
    """The PNGs the gallery (docs/figures.md) and the README show are committed in docs/figures/
    (mlg report --out docs/figures)."""
    links = []
    for page, prefix in (("docs/figures.md", "docs/"), ("README.md", "")):
        if (REPO / page).exists():
            found = re.findall(r"\(((?:docs/)?figures/[\w.-]+\.png)\)", (REPO / page).read_text())
            links += [prefix + link for link in found]
    assert set(Path(link).stem for link in links) >= set(FIGURES)
    for link in links:
        size, std, ink = picture_ok(REPO / link)
        assert size < 300_000 and std > 0.05 and ink > 0.03, (link, size)


def test_report_imports_matplotlib_lazily():
    res = subprocess.run([sys.executable, "-c", "import sys, mlg_solver.figures.report, mlg_solver.cli.report\n"
                          "assert 'matplotlib' not in sys.modules"], capture_output=True, text=True, timeout=60,
                         cwd=REPO)  # fmt: skip
    assert res.returncode == 0, res.stderr


# --------------------------------------------------------------------------------------------
# What the figures draw: fold kinds, axes limits, notes, hidden lines


def _axes(fig, three_d):
    return [ax for ax in fig.axes if (ax.name == "3d") == three_d and ax.get_label() != "<colorbar>"]


def _locus_lines(ax):
    """(label, kind, Line2D) of every fold-locus line drawn in an axes (gid "locus <label> <kind>")."""
    out = []
    for ln in ax.get_lines():
        gid = ln.get_gid() or ""
        if gid.startswith("locus "):
            _, label, kind = gid.split()
            out.append((label, kind, ln))
    return out


def dense_extrema(psi_deg, th_lo=0.3, th_hi=89.3, step=0.01):
    """Interior extrema of F_act(Theta1) at each psi_d by a dense scan of the closed-form equilibria
    (independent of the fold continuation): {psi: [(theta_deg, kind), ...]}."""
    th = np.arange(th_lo, th_hi, step)
    F = equilibrium_batch(GearParams(), np.radians(th)[:, None], psi_d=np.radians(psi_deg)[None, :],
                          check=False).actuator_force  # fmt: skip
    out = {}
    for k, psi in enumerate(psi_deg):
        d = np.diff(F[:, k])
        i = np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0] + 1
        out[psi] = sorted((float(th[j]), "maximum" if d[j - 1] > 0 else "minimum") for j in i)
    return out


def drawn_crossings(lines, psi):
    """Where the drawn loci cross psi_d = psi: [(theta_deg, drawn kind), ...] sorted by Theta1."""
    out = []
    for _, kind, ln in lines:
        x, y = (np.asarray(v, float) for v in ln.get_data())
        for i in np.nonzero((y[:-1] - psi) * (y[1:] - psi) < 0)[0]:
            out.append((float(x[i] + (psi - y[i]) / (y[i + 1] - y[i]) * (x[i + 1] - x[i])), kind))
    return sorted(out)


# psi_d values away from the cusps (1.37, 21.09, 23.82 deg) and the loci's joints at 6 deg; 22.5 lies
# between the cusps, where `mlg scan --set psi_d_deg=22.5` finds max 25.47, min 16.41, max 5.68 deg
PSI_CHECK = [3.0, 5.0, 10.0, 15.0, 20.0, 21.5, 22.5, 23.5, 24.2, 30.0, 45.0]


def test_fig08c_drawn_fold_kinds_are_the_data_kinds(figures, report):
    from matplotlib.colors import to_hex

    from mlg_solver.figures.report import C_MAX, C_MIN

    fig = figures["fig08c_surface"]
    (top,) = [ax for ax in _axes(fig, False) if _locus_lines(ax)]
    lines = _locus_lines(top)
    for _, kind, ln in lines:  # drawn in the colour of its kind
        assert to_hex(ln.get_color()) == (C_MAX if kind == "maximum" else C_MIN)
    scan = dense_extrema(np.array(PSI_CHECK))
    for psi in PSI_CHECK:
        got, want = drawn_crossings(lines, psi), scan[psi]
        assert [k for _, k in got] == [k for _, k in want], (psi, got, want)
        np.testing.assert_allclose([t for t, _ in got], [t for t, _ in want], atol=0.1, err_msg=str(psi))
    # at 22.5 deg by Theta1: maximum 5.7, minimum 16.4, maximum 25.5, minimum 87.9 deg
    assert [k for _, k in scan[22.5]] == ["maximum", "minimum", "maximum", "minimum"]
    # along the locus from the 6 deg maximum the drawn kind switches exactly at the located cusps
    up = [(kind, ln) for label, kind, ln in lines if label == "maximum_up"]
    assert [k for k, _ in up] == ["maximum", "minimum", "maximum"]
    cusps = json.loads((report / "fig08c_fold_loci.json").read_text())["maximum_up"]["cusps"]
    for (_, a), (_, b), cu in zip(up, up[1:], cusps):
        joint = np.array(a.get_xydata()[-1])
        np.testing.assert_allclose(joint, b.get_xydata()[0])
        np.testing.assert_allclose(joint, [cu["theta1_deg"], cu["psi_d_deg"]], rtol=1e-12)  # the located cusp
    # the 3D panel draws the same lines, same kinds and colours
    (ax3,) = _axes(fig, True)
    assert [(lab, k, to_hex(ln.get_color())) for lab, k, ln in _locus_lines(ax3)] == \
        [(lab, k, to_hex(ln.get_color())) for lab, k, ln in lines]  # fmt: skip


def test_fig08c_loci_on_the_surface_are_not_hidden_by_it(figures):
    """Each drawn 3D locus point is seen over the surface: no point of its ray toward the viewer lies
    under the closed-form surface; and the view direction used is matplotlib's line of sight."""
    from mpl_toolkits.mplot3d import proj3d

    from mlg_solver.figures.report import SURFACE_PSI_DEG, from_box, seen_over_surface, to_box, view_direction

    (ax3,) = _axes(figures["fig08c_surface"], True)
    p = np.array([40.0, 20.0, 150.0])
    ends = [proj3d.proj_transform(*np.array([q]).T, ax3.get_proj())
            for q in (p, from_box(ax3, to_box(ax3, p) + 0.3 * view_direction(ax3)))]  # fmt: skip
    np.testing.assert_allclose(np.ravel(ends[0][:2]), np.ravel(ends[1][:2]), atol=1e-12)  # along the line of sight
    assert ends[1][2][0] < ends[0][2][0]  # toward the viewer (matplotlib draws larger depth first)
    lo, hi = SURFACE_PSI_DEG
    gear = GearParams()

    def height(x, y):
        out = np.full(np.shape(x), np.nan)
        ok = (x >= 0) & (x <= 89.5) & (y >= lo) & (y <= hi)
        out[ok] = equilibrium_batch(gear, np.radians(x[ok]), psi_d=np.radians(y[ok]), check=False).actuator_force / 1e3
        return out

    shown = total = 0
    for _, _, ln in _locus_lines(ax3):
        xyz = np.array(ln.get_data_3d(), float).T
        inside = (xyz[:, 1] >= lo - 1e-9) & (xyz[:, 1] <= hi + 1e-9)
        drawn = inside & np.all(np.isfinite(xyz), axis=1)
        assert np.all(seen_over_surface(ax3, xyz[drawn], height)), ln.get_gid()
        shown, total = shown + drawn.sum(), total + inside.sum()
    assert total > 50 and shown / total > 0.9, (shown, total)  # this view hides almost nothing


def _inside(pts, box, tol=1.5):
    return np.all((pts[:, 0] >= box.x0 - tol) & (pts[:, 0] <= box.x1 + tol)
                  & (pts[:, 1] >= box.y0 - tol) & (pts[:, 1] <= box.y1 + tol))  # fmt: skip


@pytest.mark.parametrize("name", FIGURES)
def test_plotted_data_stays_within_the_axes(figures, name):
    from matplotlib.collections import LineCollection, PathCollection

    fig = figures[name]
    renderer = fig.canvas.get_renderer()
    n = 0
    for ax in _axes(fig, False):
        box = ax.get_window_extent(renderer)
        for ln in ax.get_lines():
            xy = ln.get_transform().transform(np.asarray(ln.get_xydata(), float))
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            assert _inside(xy, box), (name, ax.get_title(), ln.get_label())
            n += len(xy)
        for c in ax.collections:
            if isinstance(c, LineCollection):
                for seg in c.get_segments():
                    assert _inside(c.get_transform().transform(np.asarray(seg, float)), box), (name, ax.get_title())
            elif isinstance(c, PathCollection):
                assert _inside(c.get_offset_transform().transform(c.get_offsets()), box), (name, ax.get_title())
    for ax in _axes(fig, True):
        lims = [sorted(ax.get_xlim3d()), sorted(ax.get_ylim3d()), sorted(ax.get_zlim3d())]
        for ln in ax.get_lines():
            xyz = np.array(ln.get_data_3d(), float).T
            xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
            for k, (lo, hi) in enumerate(lims):
                assert np.all((xyz[:, k] >= lo - 1e-9) & (xyz[:, k] <= hi + 1e-9)), (name, ln.get_gid(), k)
            n += len(xyz)
    assert n > 100


@pytest.mark.parametrize("name", FIGURES)
def test_notes_are_inside_their_axes_and_off_the_curves(figures, name):
    """Every text written in a 2D panel lies inside it and covers no drawn line, marker or error bar."""
    from mlg_solver.figures.layout import drawn_points, text_box

    fig = figures[name]
    renderer = fig.canvas.get_renderer()
    for ax in _axes(fig, False):
        box, pts = ax.get_window_extent(renderer), drawn_points(ax)
        for t in ax.texts:
            tb = text_box(t, renderer)
            assert box.x0 <= tb.x0 and tb.x1 <= box.x1 and box.y0 <= tb.y0 and tb.y1 <= box.y1, (name, t.get_text())
            covered = (pts[:, 0] > tb.x0) & (pts[:, 0] < tb.x1) & (pts[:, 1] > tb.y0) & (pts[:, 1] < tb.y1)
            assert not covered.any(), (name, t.get_text(), int(covered.sum()))
