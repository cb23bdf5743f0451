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
#: Each screen write ends with a cursor position query, which xterm.js answers once it has
#: parsed everything before it: the browser's own receipt, through every buffer on the way.
ASK = "\x1b[6n"
#: Writes the browser may have left unanswered before the view skips frames.
IN_FLIGHT = 6


class InFlight:
    """The screen writes the browser has not answered yet. Past `limit` of them one held
    character keeps the meter's `pending` above zero, so the view skips frames and says "link
    behind", as when an SSH link's writes wait; the answers release it. A front end that never
    answers is never held. Thread-safe."""

    def __init__(self, meter: LinkMeter, limit: int = IN_FLIGHT) -> None:
        self._meter, self._limit = meter, limit
        self._lock = threading.Lock()
        self.count = 0
        self._holding = False
        self._heard = False  # an answer came: this front end answers

    def sent(self) -> None:
        with self._lock:
            self.count += 1
            if self.count > self._limit and self._heard and not self._holding:
                self._holding = True
                self._meter.queued(1)

    def answered(self) -> None:
        with self._lock:
            self.count = max(self.count - 1, 0)
            self._heard = True
            if self._holding and self.count <= self._limit:
                self._holding = False
                now = self._meter.clock()
                self._meter.record(0, now, now, 1)


def metered_driver(meter: LinkMeter) -> type:
    """Textual's WebDriver with its packets metered (the link meter sees the tab's link as it
    sees an SSH one: bytes, the time writes wait, and writes the browser has not taken in, see
    InFlight) and written whole under one lock: Textual writes screen packets on the UI
    thread and download chunks on its input thread, and two writers of more than PIPE_BUF
    bytes could interleave."""
    from textual import events
    from textual.drivers.web_driver import WebDriver

    class MeteredWebDriver(WebDriver):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self._lock = threading.Lock()
            self._write = self._packet
            self.in_flight = InFlight(meter)

        def process_message(self, message: Any) -> None:
            if isinstance(message, events.CursorPosition):  # an answer to ASK, not input
                self.in_flight.answered()
                return
            super().process_message(message)

        def _packet(self, data: bytes, chars: int = 0) -> None:
            with self._lock:
                start = meter.clock()
                view = memoryview(data)
                while view:
                    view = view[os.write(self.fileno, view):]
                meter.record(len(data), start, meter.clock(), chars)

        def write(self, data: str) -> None:
            data += ASK
            meter.queued(len(data))
            payload = data.encode("utf-8")
            self.in_flight.sent()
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
    from termphong.renderer.image import write_animation

    data = io.BytesIO()  # the GIF save_animation writes, in memory
    write_animation(data, frames, "GIF", fps, name=path.name)
    app.deliver_binary(data, save_filename=path.name, mime_type="image/gif")


def deliver_scene(app: App, text: str, name: str) -> None:
    """The scene file as ctrl+s would save it, to the browser as a download."""
    app.deliver_text(io.StringIO(text), save_filename=name, mime_type="application/toml")
