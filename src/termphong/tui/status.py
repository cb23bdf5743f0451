"""The status bar: shader, fps and its cap, output rate, colour mode, then the last frame's
costs, on one line. It is one label, repainted only when its text changes (every repaint
costs bytes on a slow link); a narrow terminal loses the last entries first. (A label per
entry, each of auto width, cost a layout per change: a frame more from key to picture.)
"""

from __future__ import annotations

import time
from collections.abc import Callable

from textual.widgets import Static

from termphong.mesh import lod
from termphong.terminal.link import LinkMeter, StatusGate, format_rate
from termphong.tui.view import LINK_POLL, Frame
from termphong.util.text import safe_text

STATUS_PERIOD = 0.5  # seconds between status bar refreshes (each costs bytes only on a change)
BEHIND = 0.25  # "link behind" once frames waited for the link this share of the time
SEPARATOR = " │ "
# The entries, left to right: the last are the first to be cut off in a narrow terminal.
ENTRIES = ("shaders", "showing", "fps", "link", "colours", "occlusion", "edited", "render",
           "encode", "triangles", "presenter")


def triangles_text(frame: Frame) -> str:
    """The triangles drawn, out of those in the mesh files (as the render thread counted
    them), and a detail chain's progress."""
    text = f"{frame.triangles:,} triangles"
    if frame.file_triangles:
        text = f"{frame.triangles:,}/{frame.file_triangles:,} triangles"
    building = lod.progress()
    if building:
        text += " (detail " + ", ".join(f"{name} {100 * f:.0f}%" for name, f in building) + ")"
    return text


class LinkRate:
    """The measured output rate, and "(link behind)" while the render thread spent more than
    BEHIND of the time since the last look waiting for the link. (LinkMeter.status flags any
    byte still in flight, which every frame is for a moment: it would flicker.)"""

    def __init__(self, meter: LinkMeter, clock: Callable[[], float] = time.monotonic) -> None:
        self._meter, self._clock = meter, clock
        self._skips = (clock(), 0)  # (when, meter.skipped) at the last look
        self._behind = False

    def text(self) -> str:
        now = self._clock()
        then, before = self._skips
        if now - then >= STATUS_PERIOD:
            waited = (self._meter.skipped - before) * LINK_POLL  # one poll per skip
            self._behind = waited > BEHIND * (now - then)
            self._skips = (now, self._meter.skipped)
        rate = format_rate(self._meter.rate(now))
        return f"{rate} (link behind)" if self._behind else rate


class StatusBar(Static):
    """The status line. Attributes down: the app `show`s what it knows at each look; the link
    entry measures for itself, on `clock`."""

    def __init__(self, meter: LinkMeter, *, fps_cap: float, fps_reason: str, colours: str,
                 clock: Callable[[], float] = time.monotonic, id: str | None = None) -> None:
        """`fps_reason`: why the cap is not the local default ("SSH session"), or ""."""
        # markup=False: plugin and file names show as written ("[bold]" is no style here)
        super().__init__("", markup=False, id=id)
        self.link = LinkRate(meter, clock)
        self._cap, self._reason, self._colours = fps_cap, fps_reason, colours
        self._texts: list[str | None] = [None] * len(ENTRIES)  # None: the entry is absent
        self._gate = StatusGate()

    def show(self, *, shaders: str, paused: bool, fps: float, frame: Frame | None,
             edited: bool, presenter: str, activity: str = "still", showing: str = "") -> None:
        """Every figure settles while the view is idle (paused shows "PAUSED", not a falling
        fps; the rate is in whole KB/s), so an idle status line stops changing."""
        moving = f"{fps:.0f}/{self._cap:g} fps" + (f": {self._reason}" if self._reason else "")
        if activity == "refining":
            rate = "refining"
        elif activity == "moving" or (frame is None and not paused):
            rate = f"PAUSED, {moving}" if paused else moving
        else:
            rate = "PAUSED" if paused else "still (nothing moves: drawn once per change)"
        texts: dict[str, str | None] = dict.fromkeys(ENTRIES)
        texts.update(shaders=shaders, showing=showing or None, fps=rate, link=self.link.text(),
                     colours=self._colours, presenter=presenter)  # "kitty 960x640: why"
        if frame is not None and frame.ao_status:
            texts["occlusion"] = frame.ao_status + (" (term alone)" if frame.state.ao_only
                                                    else "")
        if edited:
            texts["edited"] = "edited"
        if frame is not None:
            texts.update(render=f"render {frame.render_ms:.1f} ms",
                         encode=f"encode {frame.encode_ms:.1f} ms",
                         triangles=triangles_text(frame))
        # mesh file names (detail) and reasons from the environment: escaped
        self._texts = [None if t is None else safe_text(t) for t in texts.values()]
        if self._gate.changed(self.text):
            self.update(self.text)

    @property
    def text(self) -> str:
        """The whole line (a narrow bar shows its first wrapped row)."""
        return SEPARATOR.join(t for t in self._texts if t is not None)
