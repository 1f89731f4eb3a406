"""`make screenshots`: PNGs of the rerun replay at three points of the retraction, in docs/figures.

Records three sweeps as the sweep node records them (mlg_ros.replay.samples: the default gear's
retraction branch, a psi_d family 1..56 deg in steps of 5 deg, and the retraction branch of the
two-stay gear gears/dual_sidestay.toml), replays each to an .rrd
(`mlg replay`), opens it in a headless rerun viewer (mlg_ros.replay.screenshot) and saves the
whole viewer at the first point of the retraction (Theta1 at its start, the gear down), near its
middle and at its last point (the gear up):

    docs/figures/replay_branch_1.png .. replay_branch_3.png
    docs/figures/replay_family_1.png .. replay_family_3.png
    docs/figures/replay_dual_1.png .. replay_dual_3.png

Needs a Vulkan driver (on a machine without a GPU Mesa's llvmpipe: apt-get install
mesa-vulkan-drivers libvulkan1); says why and exits 1 when there is none.
Usage: python scripts/screenshots.py [--out DIR] [--width PX]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PNG_WIDTH = 1600  # [px] of the saved PNGs (the viewer paints 1920 x 1080)


def sweeps():
    from mlg_ros.nodes import compute
    from mlg_solver.gears.gearfile import load_gear

    return {
        "branch": compute.SweepSpec(kind="branch"),
        "family": compute.SweepSpec(kind="family_psi_d", parameter_from=math.radians(1),
                                    parameter_to=math.radians(56), parameter_step=math.radians(5)),  # fmt: skip
        "dual": compute.SweepSpec(kind="branch", params=load_gear(REPO / "gears" / "dual_sidestay.toml")),
    }


def retraction_points(rec) -> list:
    """Theta1 [mdeg] at the first point of the retraction, the point nearest its middle, its last point."""
    import numpy as np

    from mlg_ros.replay.scene3d import gear_branch
    from mlg_ros.replay.viewer import theta1_mdeg

    th = theta1_mdeg(gear_branch(rec.branches).theta1)
    mid = th[np.argmin(np.abs(th - 0.5 * (th[0] + th[-1])))]
    return [int(th[0]), int(mid), int(th[-1])]


def save_png(src: Path, dst: Path, width: int) -> None:
    """``src`` scaled to ``width`` pixels and written as an optimised palette PNG."""
    from PIL import Image

    img = Image.open(src).convert("RGB")
    if img.width > width:
        img = img.resize((width, round(img.height * width / img.width)), Image.LANCZOS)
    img.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(dst, optimize=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "figures", help="directory of the PNGs")
    ap.add_argument("--width", type=int, default=PNG_WIDTH, help="width of the PNGs [px]")
    args = ap.parse_args(argv)
    from mlg_ros.replay.screenshot import HeadlessViewer, cannot_render

    why = cannot_render()
    if why:
        print(f"screenshots: the rerun viewer cannot render here: {why}", file=sys.stderr)
        return 1
    from mlg_ros.replay.samples import record_sweep
    from mlg_ros.replay.viewer import load_recording, replay

    t0 = time.monotonic()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mlg_screenshots_") as tmp:
        for name, spec in sweeps().items():
            bag = record_sweep(spec, Path(tmp) / name)
            rrd = Path(tmp) / f"{name}.rrd"
            replay(bag, save=str(rrd))
            # a fresh viewer per recording: a viewer keeps the blueprint it showed first for every
            # recording of the same application (mlg_replay) that it opens afterwards
            with HeadlessViewer() as viewer:
                viewer.open(rrd)
                for k, t in enumerate(retraction_points(load_recording(bag)), start=1):
                    raw = viewer.shot(Path(tmp) / f"{name}_{k}.png", "theta1_mdeg", t)
                    dst = args.out / f"replay_{name}_{k}.png"
                    save_png(raw, dst, args.width)
                    print(f"screenshots: {dst.relative_to(REPO) if dst.is_relative_to(REPO) else dst} "
                          f"(Theta1 = {t / 1e3:.2f} deg, {dst.stat().st_size // 1024} KiB)")  # fmt: skip
    print(f"screenshots: done in {time.monotonic() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
