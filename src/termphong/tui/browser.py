"""The viewer in a browser tab (`termphong serve`: textual-serve runs one viewer process per tab
and draws it with xterm.js). textual-serve tells the process by the driver it names in
TEXTUAL_DRIVER; there the view is half-blocks paced by the SSH link policy, and every file the
viewer makes goes to the browser as a download: nothing is written on the server's disk.
"""

from __future__ import annotations

import io
import os
import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from termphong.terminal.colors import ColorMode
from termphong.terminal.link import SSH_FPS, LinkMeter
from termphong.terminal.presenters import HALFBLOCKS, GraphicsChoice

if TYPE_CHECKING:  # run.py asks `served` before Textual is imported
    import numpy as np
    from textual.app import App


def served(env: Mapping[str, str]) -> bool:
    """True when Textual will run this process with its web driver (textual-serve, textual-web):
    the output is a packet pipe to a browser, not a terminal."""
    return "web_driver" in env.get("TEXTUAL_DRIVER", "")


def fps(requested: float | None) -> tuple[float, str]:
    """The frame cap in a browser and its reason: --fps, else the SSH cap (a browser is often
    across a network)."""
    if requested is not None:
        return float(requested), f"{requested:g} fps cap: --fps"
    return SSH_FPS, f"{SSH_FPS:g} fps cap: browser"


def budget(mode: str, requested: float | None) -> float | None:
    """The link's bytes/s in a browser: --bandwidth, else the half-block budget over SSH."""
    return float(requested) if requested is not None else ColorMode(mode).ssh_budget


GRAPHICS = GraphicsChoice(HALFBLOCKS, "a browser (xterm.js) draws text cells only")


def metered_driver(meter: LinkMeter) -> type:
    """Textual's WebDriver with its packets metered (the link meter sees the tab's link as it
    sees an SSH one: bytes, and the time writes wait for the browser) and written whole under
    one lock: Textual writes screen packets on the UI thread and download chunks on its input
    thread, and two writers of more than PIPE_BUF bytes could interleave."""
    from textual.drivers.web_driver import WebDriver

    class MeteredWebDriver(WebDriver):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self._lock = threading.Lock()
            self._write = self._packet

        def _packet(self, data: bytes, chars: int = 0) -> None:
            with self._lock:
                start = meter.clock()
                view = memoryview(data)
                while view:
                    view = view[os.write(self.fileno, view):]
                meter.record(len(data), start, meter.clock(), chars)

        def write(self, data: str) -> None:
            meter.queued(len(data))
            payload = data.encode("utf-8")
            self._packet(b"D%s%s" % (len(payload).to_bytes(4, "big"), payload), len(data))

    return MeteredWebDriver


def deliver_image(app: App, image: np.ndarray, path: Path, gamma: str) -> None:
    """An export's PNG to the browser as a download named `path.name` (never `path` on disk)."""
    from PIL import Image

    from termphong.renderer.image import to_rgb8

    data = io.BytesIO()
    Image.fromarray(to_rgb8(image, gamma), "RGB").save(data, format="PNG")
    app.deliver_binary(data, save_filename=path.name, mime_type="image/png")


def deliver_animation(app: App, frames: Iterable[np.ndarray], path: Path, fps: float) -> None:
    """A turntable GIF (uint8 frames) to the browser as a download named `path.name`."""
    import numpy as np
    from PIL import Image

    images = (Image.fromarray(np.ascontiguousarray(a, dtype=np.uint8), "RGB") for a in frames)
    data = io.BytesIO()  # as renderer.image.save_animation writes a GIF, in memory
    next(images).save(data, format="GIF", save_all=True, append_images=images,
                      duration=1000.0 / fps, loop=0)
    app.deliver_binary(data, save_filename=path.name, mime_type="image/gif")


def deliver_scene(app: App, text: str, name: str) -> None:
    """The scene file as ctrl+s would save it, to the browser as a download."""
    app.deliver_text(io.StringIO(text), save_filename=name, mime_type="application/toml")
