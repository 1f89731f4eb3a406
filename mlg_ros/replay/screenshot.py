"""Screenshots of the replay in a real rerun viewer: a headless viewer (``rerun --headless``, which
renders offscreen through Vulkan: on a machine without a GPU, Mesa's software driver llvmpipe;
no X server needed) bound to 127.0.0.1, driven by ``rerun.experimental.ViewerClient``: open an
.rrd, move the Theta1 timeline to a point, save the whole viewer or one view as PNG.

:func:`cannot_render` says why this machine cannot (no Vulkan loader, no Vulkan driver), or ''.
The viewer runs with its own empty XDG directories, so no state saved by an earlier viewer (the
camera, the time cursor) changes what it shows.
"""

from __future__ import annotations

import ctypes.util
import glob
import os
import socket
import subprocess
import tempfile
import time
from pathlib import Path

VULKAN_ICD_DIRS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")
LOAD_TIMEOUT = 60.0  # [s] for the viewer to start and to load a recording
SETTLE = 0.5  # [s] after loading or moving the time cursor, for the views to repaint


def viewer_executable() -> str:
    """The rerun viewer binary itself (``.venv/bin/rerun`` is a Python wrapper that starts it as a
    child: ending the wrapper would leave the viewer running)."""
    import rerun_cli

    return os.path.join(os.path.dirname(rerun_cli.__file__), "rerun")


def cannot_render() -> str:
    """Why a headless rerun viewer cannot render here ('' when it can)."""
    try:
        exe = viewer_executable()
    except ImportError:
        return "rerun-sdk is not installed (no rerun_cli)"
    if not os.access(exe, os.X_OK):
        return f"no rerun viewer binary at {exe}"
    if ctypes.util.find_library("vulkan") is None:
        return "no Vulkan loader (libvulkan.so.1; Debian: apt-get install libvulkan1)"
    icds = [f for d in VULKAN_ICD_DIRS for f in glob.glob(os.path.join(d, "*.json"))]
    if not icds:
        return "no Vulkan driver (no ICD in /usr/share/vulkan/icd.d; Debian: apt-get install mesa-vulkan-drivers)"
    return ""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class HeadlessViewer:
    """A headless rerun viewer on 127.0.0.1 for the life of a ``with`` block; ended by its PID.
    ``size``: the viewer's resolution in points, e.g. "1280x720" (software rendering costs in
    proportion to the pixels; rerun's default is 1920x1080)."""

    def __init__(self, size: str | None = None):
        self.size = size
        self.port = _free_port()
        self.home = tempfile.TemporaryDirectory(prefix="mlg_rerun_")
        self.proc = None
        self.client = None

    def __enter__(self) -> "HeadlessViewer":
        from rerun.experimental import ViewerClient

        env = dict(os.environ)
        for k in ("XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME"):
            env[k] = os.path.join(self.home.name, k.lower())
        self.log = open(os.path.join(self.home.name, "viewer.log"), "w")  # noqa: SIM115 - closed in __exit__
        self.proc = subprocess.Popen(
            [viewer_executable(), "--headless", "--bind", "127.0.0.1", "--port", str(self.port),
             "--hide-welcome-screen", *(["--window-size", self.size] if self.size else [])],
            stdout=self.log, stderr=subprocess.STDOUT, env=env)  # fmt: skip
        t0 = time.monotonic()
        while True:
            try:
                self.client = ViewerClient.connect(f"rerun+http://127.0.0.1:{self.port}/proxy")
                self.client.get_state()
                return self
            except Exception:  # noqa: BLE001 - not listening yet
                if self.proc.poll() is not None or time.monotonic() - t0 > LOAD_TIMEOUT:
                    self.__exit__(None, None, None)
                    raise RuntimeError(f"the headless rerun viewer did not start: {self.viewer_log()[-2000:]}")
                time.sleep(0.2)

    def viewer_log(self) -> str:
        return Path(self.home.name, "viewer.log").read_text(errors="replace")

    def open(self, rrd) -> None:
        """Open an .rrd and wait until it is loaded and painted."""
        if self.client.get_state().recordings:
            self.client.close("all")
        self.client.open(os.path.abspath(os.fspath(rrd)))
        t0 = time.monotonic()
        while self.client.get_state().loading:
            if time.monotonic() - t0 > LOAD_TIMEOUT:
                raise RuntimeError(f"the viewer did not load {rrd} in {LOAD_TIMEOUT} s")
            time.sleep(0.2)
        time.sleep(SETTLE)

    def state(self):
        return self.client.get_state()

    def view_id(self, name_start: str) -> str:
        """The id of the open recording's view whose name starts with ``name_start``."""
        (vid,) = [v.view_id for v in self.state().views if v.name.startswith(name_start)]
        return vid

    def shot(self, path, timeline=None, sequence=None, view_id=None) -> Path:
        """Save a PNG of the viewer (or of view ``view_id``), after moving the time cursor of
        ``timeline`` to ``sequence`` (paused) when given."""
        if timeline is not None:
            self.client.set_time(timeline, sequence=int(sequence), play_state="paused")
            time.sleep(SETTLE)
        path = Path(path).resolve()
        path.parent.mkdir(parents=True, exist_ok=True)
        self.client.save_screenshot(str(path), view_id=view_id)
        return path

    def __exit__(self, *exc) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        if hasattr(self, "log"):
            self.log.close()
        self.home.cleanup()
