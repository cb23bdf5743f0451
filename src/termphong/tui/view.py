"""The live view: half-block cells drawn with the Line API, fed by one render thread.

Why a thread: a frame costs milliseconds of numba work (the raster and shading kernels are
`nogil`), which must not stall key handling. The thread renders immutable `ViewState`s (the app
hands over a private copy of the scene after every edit) and leaves at most ONE finished
`Frame` in a slot: a frame the UI has not taken yet is replaced, never queued, and the thread
renders nothing new until the UI has taken the last one (a slow terminal slows the renderer
instead of piling up work). The encoder runs in the thread too, so the UI thread only swaps
strips and refreshes the rows that changed.

The link to the terminal gets a say as well (`link_ready`, the LinkMeter's `ready` in the real
app): while the bytes of earlier frames are still on their way, or a byte budget is not paid
off, the thread skips frames instead of rendering them, and the next frame it does render shows
the newest state. Key presses therefore never wait behind a queue of stale frames.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from rich.segment import Segment
from textual import events
from textual.binding import Binding
from textual.geometry import Region
from textual.message import Message
from textual.strip import Strip
from textual.widget import Widget

from termphong import pipeline
from termphong.image import to_rgb8
from termphong.scene import Scene
from termphong.shading import ShadingModel
from termphong.terminal import HalfBlockEncoder
from termphong.terminal.link import should_send

DIVIDER = np.array([24, 24, 24], dtype=np.uint8)  # the column between compare halves
LINK_POLL = 0.005  # seconds between looks at a link that is behind


def dithered(mode: str, bits: int) -> bool:
    """Whether the encoder dithers: always in the indexed modes, never for truecolor below 8
    bits, where each dithered pixel starts a new colour run and so costs MORE bytes (200x60,
    one repaint: 5 bits dithered ~266 KB, plain ~87 KB); fewer bits then save bytes at the
    price of some banding."""
    return mode != "truecolor" or bits >= 8


# ------------------------------------------------------------------------------------------
# What the thread renders.


@dataclass(frozen=True)
class Clock:
    """Scene time: `base` at monotonic `wall`, advancing only while playing."""

    base: float = 0.0
    wall: float = 0.0
    playing: bool = True

    def now(self) -> float:
        return self.base + (time.monotonic() - self.wall if self.playing else 0.0)

    def set_playing(self, playing: bool) -> Clock:
        return Clock(self.now(), time.monotonic(), playing)


@dataclass(frozen=True)
class ViewState:
    """One immutable request: never mutate `scene` after submitting it."""

    scene: Scene
    shaders: tuple[ShadingModel, ...]  # one, or two in compare mode (left, right)
    clock: Clock
    cells: tuple[int, int]  # (columns, rows)
    pixel_aspect: float = 1.0  # on-screen width / height of one half-block pixel
    version: int = 0

    @property
    def pixels(self) -> tuple[int, int]:
        return self.cells[0], 2 * self.cells[1]

    @cached_property
    def moving(self) -> bool:
        """Whether scene time changes the picture; a still scene is rendered once per edit."""
        return pipeline.animated(self.scene)

    def halves(self) -> list[tuple[ShadingModel, int]]:
        """(shader, pixel width) of each part, left to right; compare leaves a divider column."""
        width = self.cells[0]
        if len(self.shaders) == 1:
            return [(self.shaders[0], width)]
        left = (width - 1) // 2
        return [(self.shaders[0], left), (self.shaders[1], width - 1 - left)]


@dataclass
class Frame:
    """A finished frame (or the failure of one), as the UI takes it from the slot."""

    state: ViewState
    time: float
    strips: list[Strip] = field(default_factory=list)
    changed: set[int] = field(default_factory=set)
    render_ms: float = 0.0
    encode_ms: float = 0.0
    triangles: int = 0
    failure: tuple[int, str] | None = None  # (index of the failing shader, message)


def export_size(state: ViewState) -> tuple[int, int]:
    """The view's own size in square pixels: what the view shows, as a PNG."""
    width, height = state.pixels
    return width, max(1, round(height / state.pixel_aspect))


def render_part(scene: Scene, width: int, height: int, model: ShadingModel, t: float,
                pixel_aspect: float = 1.0, lod_wait: bool = True) -> tuple[np.ndarray, int]:
    """The float frame of one part and its triangle count; = termphong.render when square
    (and, with `lod_wait=False`, once the mesh files' detail chains are built)."""
    setup = pipeline.prepare(scene, width, height, model, t, pixel_aspect, lod_wait)
    return pipeline.render_setup(setup, model), setup.triangles


class ShaderFailed(Exception):
    def __init__(self, index: int, message: str) -> None:
        super().__init__(message)
        self.index = index


def render_state(state: ViewState, t: float) -> tuple[np.ndarray, int]:
    """The whole view as 8-bit RGB; raises ShaderFailed naming the part that broke."""
    _, height = state.pixels
    parts: list[np.ndarray] = []
    triangles = 0
    for index, (model, width) in enumerate(state.halves()):
        try:
            frame, count = render_part(state.scene, max(width, 1), height, model, t,
                                       state.pixel_aspect, lod_wait=False)
        except Exception as exc:  # a plugin may raise anything, even while compiling
            raise ShaderFailed(index, f"{type(exc).__name__}: {exc}") from exc
        if not np.isfinite(frame).all():
            raise ShaderFailed(index, "it returned NaN or infinite colours")
        if index:
            parts.append(np.broadcast_to(DIVIDER, (height, 1, 3)))
        parts.append(to_rgb8(frame, state.scene.gamma)[:, :width])
        triangles = max(triangles, count)
    return np.ascontiguousarray(np.concatenate(parts, axis=1)), triangles


# ------------------------------------------------------------------------------------------
# The render thread.


class RenderThread(threading.Thread):
    """Renders the latest submitted state at most `fps` times a second into one slot."""

    def __init__(self, deliver: Callable[[], None], mode: str, bits: int, fps: float, *,
                 link_ready: Callable[[], bool] | None = None) -> None:
        super().__init__(name="termphong-render", daemon=True)
        self._deliver = deliver  # called (from this thread) when the slot gets a frame
        self._encoder = HalfBlockEncoder(mode, bits, dither=dithered(mode, bits))
        self._period = 1.0 / fps
        self._link_ready = link_ready  # False: the link is behind, skip this frame
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._state: ViewState | None = None
        self._slot: Frame | None = None
        self._taken = True
        self._stopping = False

    def submit(self, state: ViewState) -> None:
        with self._lock:
            self._state = state
        self._wake.set()

    def take(self) -> Frame | None:
        """The newest frame, if one is waiting; lets the thread render the next."""
        with self._lock:
            frame, self._slot, self._taken = self._slot, None, True
        self._wake.set()
        return frame

    def stop(self) -> None:
        self._stopping = True
        self._wake.set()
        if self.is_alive():
            self.join(timeout=5.0)

    def run(self) -> None:
        done: int | None = None  # version last rendered
        failed = False
        due = 0.0
        while not self._stopping:
            self._wake.clear()
            with self._lock:
                state, taken = self._state, self._taken
            if state is None or not taken or min(state.cells) < 1:
                self._wake.wait()
                continue
            fresh = state.version != done
            if not fresh and (failed or not state.clock.playing or not state.moving):
                self._wake.wait()  # nothing moves: sleep until an edit arrives
                continue
            now = time.monotonic()
            if not fresh and now < due:
                self._wake.wait(due - now)
                continue
            if self._link_ready is not None and not self._link_ready():
                self._wake.wait(min(self._period, LINK_POLL))  # skipped, never queued
                continue
            # A steady cadence (the cap is on frames begun): a frame that starts a little late
            # does not push every later one back, but a long stall is not made up in a burst.
            due = max(due, now - self._period) + self._period
            frame = self._render(state)
            done, failed = state.version, frame.failure is not None
            with self._lock:
                if self._slot is not None:  # never taken: its changed rows still need sending
                    frame.changed |= self._slot.changed
                self._slot, self._taken = frame, False
            self._deliver()

    def _render(self, state: ViewState) -> Frame:
        t = state.clock.now()
        t0 = time.perf_counter()
        try:
            rgb8, triangles = render_state(state, t)
        except ShaderFailed as exc:
            return Frame(state, t, failure=(exc.index, str(exc)))
        t1 = time.perf_counter()
        strips = self._encoder.encode(rgb8)
        changed = set(self._encoder.changed_rows)
        t2 = time.perf_counter()
        return Frame(state, t, strips, changed, (t1 - t0) * 1e3, (t2 - t1) * 1e3, triangles)


# ------------------------------------------------------------------------------------------
# The widget.


def pixel_aspect_of_tty(fd: int) -> float:
    """Width / height of a half-block pixel from the tty's reported pixel size (1.0 if none)."""
    import fcntl
    import struct
    import termios

    try:
        rows, cols, xpix, ypix = struct.unpack(
            "HHHH", fcntl.ioctl(fd, termios.TIOCGWINSZ, b"\0" * 8))
    except OSError:
        return 1.0
    if not (rows and cols and xpix and ypix):
        return 1.0
    aspect = (xpix / cols) / (ypix / rows / 2.0)
    return aspect if 0.25 <= aspect <= 4.0 else 1.0


class ShadedView(Widget, can_focus=True):
    """The frame as `▀` cells. Attributes down (`show`, `paused`), messages up."""

    BINDINGS = [Binding("tab", "app.next_shader", "Next shader", show=False)]

    class FrameShown(Message):
        def __init__(self, frame: Frame) -> None:
            super().__init__()
            self.frame = frame

    class Failed(Message):
        """A shader raised or produced NaN: the app restores the previous one."""

        def __init__(self, index: int, shader: str, error: str) -> None:
            super().__init__()
            self.index, self.shader, self.error = index, shader, error

    class Orbit(Message):
        def __init__(self, dx: float, dy: float) -> None:
            super().__init__()
            self.dx, self.dy = dx, dy

    class Zoom(Message):
        def __init__(self, steps: int) -> None:
            super().__init__()
            self.steps = steps

    class Ready(Message, bubble=False):
        """Posted by the render thread: the slot holds a frame."""

    def __init__(self, *, mode: str = "truecolor", bits: int = 8, fps: float = 60.0,
                 clock: Clock | None = None, aspect: Callable[[], float] | None = None,
                 link_ready: Callable[[], bool] | None = None, id: str | None = None) -> None:
        super().__init__(id=id)
        self._thread = RenderThread(lambda: self.post_message(self.Ready()), mode, bits, fps,
                                    link_ready=link_ready)
        self._clock = clock or Clock(0.0, time.monotonic(), True)
        self._aspect = aspect or (lambda: 1.0)
        self._scene: Scene | None = None
        self._shaders: tuple[ShadingModel, ...] = ()
        self._version = 0
        self._strips: list[Strip] = []
        self._drag: tuple[int, int] | None = None
        self.frame: Frame | None = None
        self.message = "loading shading kernels… (a first run compiles them: up to a minute)"

    # attributes down ---------------------------------------------------------------------

    def show(self, scene: Scene, shaders: tuple[ShadingModel, ...]) -> None:
        """Render `scene` (copied now, so later edits cannot race the thread) from now on."""
        import copy

        self._scene = copy.deepcopy(scene)
        self._shaders = shaders
        self._submit()

    @property
    def up_to_date(self) -> bool:
        """True once the frame shown was rendered from the latest `show` (tests wait on it)."""
        return self.frame is not None and self.frame.state.version == self._version

    @property
    def paused(self) -> bool:
        return not self._clock.playing

    @paused.setter
    def paused(self, value: bool) -> None:
        self._clock = self._clock.set_playing(not value)
        self._submit()

    def _submit(self) -> None:
        if self._scene is None or not self._shaders:
            return
        self._version += 1
        cells = (self.size.width, self.size.height)
        self._thread.submit(ViewState(self._scene, self._shaders, self._clock, cells,
                                      self._aspect(), self._version))

    # lifecycle -----------------------------------------------------------------------------

    def on_mount(self) -> None:
        self._thread.start()

    def on_unmount(self) -> None:
        self._thread.stop()

    def on_resize(self, event: events.Resize) -> None:
        self._submit()

    def on_shaded_view_ready(self, message: Ready) -> None:
        frame = self._thread.take()
        if frame is None:
            return
        if frame.failure is not None:
            index, error = frame.failure
            self.post_message(self.Failed(index, frame.state.shaders[index].name, error))
            return
        if frame.state.cells != (self.size.width, self.size.height):
            return  # rendered for a size we no longer have; a new one is on its way
        full = bool(self.message) or self.frame is None or self.frame.state.cells != (
            frame.state.cells)
        self._strips, self.frame, self.message = frame.strips, frame, ""
        if should_send(frame.changed, forced=full):  # an unchanged frame sends nothing
            if full:
                self.refresh()
            else:
                self._refresh_rows(sorted(frame.changed))
        self.post_message(self.FrameShown(frame))

    def _refresh_rows(self, rows: list[int]) -> None:
        """One region per run of consecutive changed rows: unchanged rows are never re-sent."""
        width = self.size.width
        start = prev = None
        for r in [*rows, None]:
            if start is not None and (r is None or r != prev + 1):
                self.refresh(Region(0, start, width, prev - start + 1))
                start = None
            if r is not None and start is None:
                start = r
            prev = r

    # drawing -------------------------------------------------------------------------------

    def get_line_filters(self):
        """None: the strips are final colours (the app's ANSI filter would rebuild them)."""
        return ()

    def render_line(self, y: int) -> Strip:
        width = self.size.width
        if self.message:
            return self._message_line(y, width)
        if y < len(self._strips):
            strip = self._strips[y]
            return strip if strip.cell_length == width else strip.crop_extend(0, width, None)
        return Strip.blank(width)

    def _message_line(self, y: int, width: int) -> Strip:
        lines = _wrap(self.message, max(width - 2, 8))
        top = (self.size.height - len(lines)) // 2
        text = lines[y - top] if 0 <= y - top < len(lines) else ""
        return Strip([Segment(text.center(width)[:width], self.rich_style)], width)

    # mouse -----------------------------------------------------------------------------

    def on_mouse_down(self, event: events.MouseDown) -> None:
        if event.button == 1:
            self._drag = (event.screen_x, event.screen_y)
            self.capture_mouse()

    def on_mouse_move(self, event: events.MouseMove) -> None:
        if self._drag is None:
            return
        dx, dy = event.screen_x - self._drag[0], event.screen_y - self._drag[1]
        if dx or dy:
            self._drag = (event.screen_x, event.screen_y)
            self.post_message(self.Orbit(dx, dy))

    def on_mouse_up(self, event: events.MouseUp) -> None:
        if self._drag is not None:
            self._drag = None
            self.release_mouse()

    def on_mouse_scroll_up(self, event: events.MouseScrollUp) -> None:
        self.post_message(self.Zoom(-1))

    def on_mouse_scroll_down(self, event: events.MouseScrollDown) -> None:
        self.post_message(self.Zoom(1))


def _wrap(text: str, width: int) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [""]


# ------------------------------------------------------------------------------------------
# Frame statistics (UI thread).


@dataclass
class Stats:
    """Frames shown and their costs: for the status bar and the --exit-after JSON line."""

    frames: int = 0
    first: float | None = None
    last: float = 0.0
    render_ms: list[float] = field(default_factory=list)
    encode_ms: list[float] = field(default_factory=list)
    triangles: list[int] = field(default_factory=list)
    recent: list[float] = field(default_factory=list)  # monotonic times of recent frames

    def add(self, frame: Frame) -> None:
        now = time.monotonic()
        if self.first is None:
            self.first = now
        self.frames += 1
        self.last = now
        self.render_ms.append(frame.render_ms)
        self.encode_ms.append(frame.encode_ms)
        self.triangles.append(frame.triangles)
        self.recent.append(now)
        if len(self.recent) > 240:
            del self.recent[:120]

    def fps(self, window: float = 1.0) -> float:
        now = time.monotonic()
        times = [t for t in self.recent if now - t <= window]
        return len(times) / window if times else 0.0

    def summary(self, written: int, end: float | None = None) -> dict[str, float | int]:
        """The DESIGN.md stats line: seconds run from the first frame shown."""
        seconds = max((end or time.monotonic()) - (self.first or time.monotonic()), 1e-9)
        return {
            "frames": self.frames,
            "seconds": round(seconds, 3),
            "fps": round(self.frames / seconds, 2),
            "render_ms": round(_median(self.render_ms), 3),
            "encode_ms": round(_median(self.encode_ms), 3),
            "bytes": written,
            "bytes_per_frame": round(written / self.frames) if self.frames else 0,
            "triangles": round(_median(self.triangles)),
        }


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else 0.0
