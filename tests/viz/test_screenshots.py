"""The replay seen in a real rerun viewer (headless, rendering offscreen through Vulkan; here
Mesa's llvmpipe): it opens paused at the first point of the Theta1 timeline, a screenshot of the
viewer is not blank, and the 3D view's pixels change between two points of the retraction.
Skipped, saying why, where no Vulkan driver is installed (see mlg_ros.replay.screenshot)."""

import time

import numpy as np
import pytest

pytest.importorskip("rerun")
pytest.importorskip("mcap_ros2")
PIL = pytest.importorskip("PIL.Image")

from mlg_ros.replay.screenshot import HeadlessViewer, cannot_render  # noqa: E402

WHY = cannot_render()
pytestmark = pytest.mark.skipif(bool(WHY), reason=f"the rerun viewer cannot render here: {WHY}")


def _pixels(path) -> np.ndarray:
    return np.asarray(PIL.open(path).convert("RGB"), dtype=np.int16)


def _not_blank(img: np.ndarray, what: str, min_share=0.01):
    """Content, not one flat colour: many distinct colours and a share of pixels away from the
    most common one (the background; the gear's thin links cover about 3 % of the 3D view)."""
    flat = img.reshape(-1, 3)
    colours, counts = np.unique(flat, axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    share = np.mean(np.any(np.abs(flat - background) > 24, axis=1))
    assert len(colours) > 200, f"{what}: only {len(colours)} colours"
    assert share > min_share, f"{what}: {100 * share:.2f} % of the pixels differ from the background"


def test_viewer_renders_the_replay(bags, tmp_path):
    from mlg_ros.replay.viewer import load_recording, replay, theta1_mdeg

    rrd = tmp_path / "branch.rrd"
    replay(bags["branch"], save=str(rrd))
    (br,) = load_recording(bags["branch"]).branches
    th = theta1_mdeg(br.theta1)
    first, last = int(th[0]), int(th[-1])  # the retraction: the gear down, then up
    with HeadlessViewer(size="1280x720") as viewer:
        viewer.open(rrd)
        (rec,) = viewer.state().recordings
        # a paused start at the first point of the Theta1 timeline (the smallest Theta1)
        assert rec.current_timeline == "theta1_mdeg" and rec.current_time == int(th.min())
        time.sleep(0.5)  # playing, the cursor would have moved by about 15 frames
        assert viewer.state().recordings[0].current_time == int(th.min()), "the recording plays on its own"
        # what `mlg replay --spawn` does next: the cursor to the retraction's first point, paused
        from mlg_ros.replay.viewer import cursor_to_first_point, combine

        cursor_to_first_point(viewer.port, combine([load_recording(bags["branch"])]), None)
        time.sleep(0.5)
        assert viewer.state().recordings[0].current_time == first
        whole = _pixels(viewer.shot(tmp_path / "viewer.png"))
        assert whole.shape[:2] == (720, 1280)
        _not_blank(whole, "the viewer", min_share=0.02)
        gear = viewer.view_id("Gear")
        a = _pixels(viewer.shot(tmp_path / "gear_first.png", "theta1_mdeg", first, view_id=gear))
        b = _pixels(viewer.shot(tmp_path / "gear_last.png", "theta1_mdeg", last, view_id=gear))
        again = _pixels(viewer.shot(tmp_path / "gear_first_again.png", "theta1_mdeg", first, view_id=gear))
    _not_blank(a, "the 3D view")
    assert a.shape == b.shape and a.shape[0] * a.shape[1] > 0.25 * whole.shape[0] * whole.shape[1]  # the largest view
    changed = np.mean(np.any(np.abs(a - b) > 24, axis=2))
    assert changed > 0.01, f"the 3D view changed in only {100 * changed:.2f} % of its pixels from Theta1 first to last"
    same = np.mean(np.any(np.abs(a - again) > 24, axis=2))
    assert same < 0.2 * changed, "the 3D view at one point differs between two screenshots as much as between points"
