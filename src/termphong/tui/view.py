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
off, the thread holds its one finished frame (rendered meanwhile, so rendering overlaps the
previous frame's way to the terminal) and renders nothing more; an edit arriving meanwhile
replaces the held frame. Key presses therefore never wait behind a queue of stale frames.

Pixels (kitty graphics, sixel; terminal/presenters.py): the thread renders at the view's own
pixel size and the presenter turns the frame into one escape string, which the view writes to
the terminal over its own cells (left blank for it), after Textual's drawing; while anything
covers the view (another screen, a toast) the picture is taken away and put back afterwards.

Ambient occlusion (live_occlusion.py): the thread keeps one `LiveOcclusion` per part of the
view across frames. A converging method (raytraced) is rendered again while the view is still,
without any edit, each frame adding its samples, until its goal is met; then the thread sleeps
like any still view. While the view moves, a frame shows the screen-space stand-in instead.

A plugin's kernel may never return, and the thread running it can never be stopped: the view
watches how long the thread has been inside a (compiled) plugin kernel, and past HANG_SECONDS
gives the shader up as hung (ShadedView.Failed), leaves that thread to spin and starts a fresh
one; the app then goes back to the previous shader. An ambient occlusion call past the same
bound (occlusion.current_call) is given up on the same way: the method is marked hung, and the
fresh thread draws without AO, its frames saying why in one line.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from rich.segment import Segment
from textual import events
from textual.app import App
from textual.binding import Binding
from textual.geometry import Region
from textual.message import Message
from textual.strip import Strip
from textual.widget import Widget

from termphong import occlusion
from termphong.mesh import MeshError
from termphong.occlusion import Occlusion
from termphong.renderer import kernels, pipeline
from termphong.renderer.image import to_rgb8
from termphong.scene import Scene
from termphong.shading import ShadingModel
from termphong.terminal.link import should_send
from termphong.terminal.presenters import (
    HALFBLOCKS,
    GraphicsChoice,
    Presenter,
    make_presenter,
)
from termphong.tui.live_occlusion import LiveOcclusion, OcclusionFailed, status

DIVIDER = np.array([24, 24, 24], dtype=np.uint8)  # the column between compare halves
LINK_POLL = 0.002  # seconds between looks at a link that is behind
COVER_POLL = 0.25  # seconds between looks at what covers a pixel view (a toast that left)
# A spinning pixel view renders smaller (the terminal scales it up) when a full-size frame
# takes longer than the cap allows, but never for more than ADAPT_FPS: above that, resolution
# is worth more than frames. A still or paused view is always rendered at full size.
ADAPT_FPS = 30.0
MIN_SCALE = 0.25
REFINE_DELAY = 0.15  # seconds after an edit before a still view's AO samples accumulate
HANG_SECONDS = 3.0  # a compiled plugin kernel running this long is hung (compiling apart)
# An AO call may take as long again per this many triangles: raytraced builds its BVH in the
# call (0.9 s for 280k triangles, 3.8 s for 1.1M on one core here), a still frame's rays
# are bounded (live_occlusion.FRAME_RAYS).
HANG_TRIANGLES = 100_000
WATCH_PERIOD = 0.25  # seconds between looks at the render thread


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
    resolution: tuple[int, int] | None = None  # pixel presenters: the render size
    presenter: str = HALFBLOCKS
    ao_only: bool = False  # show the ambient occlusion term alone, as grey

    @property
    def still(self) -> bool:
        """Nothing changes with time: a converging AO method may accumulate samples."""
        return not (self.clock.playing and self.moving)

    @property
    def pixels(self) -> tuple[int, int]:
        return self.resolution or (self.cells[0], 2 * self.cells[1])

    @cached_property
    def moving(self) -> bool:
        """Whether scene time changes the picture; a still scene is rendered once per edit."""
        return pipeline.animated(self.scene)

    def halves(self) -> list[tuple[ShadingModel, int]]:
        """(shader, pixel width) of each part, left to right; compare leaves a divider column."""
        width = self.pixels[0]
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
    file_triangles: int = 0  # in the scene's mesh files at full detail (pipeline.file_triangles)
    failure: tuple[int, str] | None = None  # (index of the failing shader, message)
    graphics: str | None = None  # pixel presenters: the escapes to write (None: unchanged)
    ao_status: str = ""  # the status bar's AO entry: "AO raytraced 128/256 spp"
    ao_progress: tuple[int, int] | None = None  # (samples done, goal) of a converging method
    ao_error: str | None = None  # the AO plugin failed: why (the app tells it once)


def export_size(state: ViewState) -> tuple[int, int]:
    """The view's own size in square pixels: what the view shows, as a PNG."""
    width, height = state.pixels
    return width, max(1, round(height / state.pixel_aspect))


def render_part(scene: Scene, width: int, height: int, model: ShadingModel, t: float,
                pixel_aspect: float = 1.0, lod_wait: bool = True,
                playing: bool = False, *,
                ao: Occlusion | None = None, ao_only: bool = False,
                converged: bool = False, progress: pipeline.Progress | None = None
                ) -> tuple[np.ndarray, int]:
    """The float frame of one part and its triangle count; = termphong.render when square
    (and, with `lod_wait=False`, once the mesh files' detail chains are built) and still
    (`playing`: scene time runs, a spinning mesh may be drawn at a coarser level). With `ao`
    the ambient term is occluded (refined to the method's goal when `converged`); `ao_only`
    gives the AO term itself as a grey frame (all white without `ao`), to be shown linear."""
    setup = pipeline.prepare(scene, width, height, model, t, pixel_aspect, lod_wait, playing)
    if not ao_only:
        return pipeline.render_setup(setup, model, ao, converged, progress), setup.triangles
    if ao is None:
        term = np.ones((height, width), np.float32)
    else:
        term = pipeline.occlusion_setup(setup, ao, converged, progress)
    return np.repeat(term[..., None], 3, axis=2), setup.triangles


def shown_gamma(state: ViewState) -> str:
    """How the frame is encoded: the scene's gamma, or linear for the AO term (a grey level
    of round(255 * AO), the number itself)."""
    return "linear" if state.ao_only else state.scene.gamma


class ShaderFailed(Exception):
    def __init__(self, index: int, message: str) -> None:
        super().__init__(message)
        self.index = index


def render_state(state: ViewState, t: float, occlusions: list[LiveOcclusion] | None = None,
                 cheap: bool = False) -> tuple[np.ndarray, int]:
    """The whole view as 8-bit RGB; raises ShaderFailed naming the part that broke.
    `occlusions` keeps each part's ambient occlusion across calls (grown as needed);
    without it each call starts afresh. `cheap`: a converging AO method shows its stand-in
    in this frame (live_occlusion.py)."""
    _, height = state.pixels
    parts: list[np.ndarray] = []
    triangles = 0
    occlusions = [] if occlusions is None else occlusions
    for index, (model, width) in enumerate(state.halves()):
        if len(occlusions) <= index:
            occlusions.append(LiveOcclusion())
        ao = occlusions[index].pick(state.scene.ambient_occlusion, state.still, cheap)
        try:
            try:
                frame, count = render_part(state.scene, max(width, 1), height, model, t,
                                           state.pixel_aspect, lod_wait=False,
                                           playing=state.clock.playing, ao=ao,
                                           ao_only=state.ao_only)
            except OcclusionFailed as exc:  # the AO plugin's fault: drawn without it
                occlusions[index].failed(exc)
                frame, count = render_part(state.scene, max(width, 1), height, model, t,
                                           state.pixel_aspect, lod_wait=False,
                                           playing=state.clock.playing,
                                           ao_only=state.ao_only)
        except Exception as exc:  # a plugin may raise anything, even while compiling
            raise ShaderFailed(index, f"{type(exc).__name__}: {exc}") from exc
        if not np.isfinite(frame).all():
            raise ShaderFailed(index, "it returned NaN or infinite colours")
        if index:
            parts.append(np.broadcast_to(DIVIDER, (height, 1, 3)))
        parts.append(to_rgb8(frame, shown_gamma(state))[:, :width])
        triangles = max(triangles, count)
    return np.ascontiguousarray(np.concatenate(parts, axis=1)), triangles


def _carry(older: Frame, frame: Frame) -> None:
    """`frame` replaces `older`, which was never shown: its changed rows, and its picture
    when `frame` has none of its own, go with `frame`."""
    frame.changed |= older.changed
    if frame.graphics is None:
        frame.graphics = older.graphics


# ------------------------------------------------------------------------------------------
# The render thread.


class RenderThread(threading.Thread):
    """Renders the latest submitted state at most `fps` times a second into one slot."""

    def __init__(self, deliver: Callable[[], None], mode: str, bits: int, fps: float, *,
                 link_ready: Callable[[], bool] | None = None,
                 presenter: Presenter | None = None) -> None:
        super().__init__(name="termphong-render", daemon=True)
        self._deliver = deliver  # called (from this thread) when the slot gets a frame
        self._presenter = presenter or make_presenter(None, mode, bits, dithered(mode, bits))
        self._target = max(1.0 / fps, 1.0 / ADAPT_FPS)  # seconds a pixel frame may take
        self.scale = 1.0  # of the pixel view's linear size, while it moves
        self._period = 1.0 / fps
        self._link_ready = link_ready  # False: the link is behind, skip this frame
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._state: ViewState | None = None
        self._slot: Frame | None = None
        self._taken = True
        self._stopping = False
        self._busy: ViewState | None = None
        self._counted: tuple[Scene | None, int] = (None, 0)  # file_triangles of the last scene
        self._occlusions: list[LiveOcclusion] = []  # per part, kept across frames
        self._framing: tuple | None = None  # camera and size of the last frame rendered
        self._refine_at = 0.0  # monotonic time before which AO samples do not accumulate
        self.waiting = False  # asleep until an edit: nothing to render (tests wait on it)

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

    def use(self, presenter: Presenter) -> None:
        """Encode with `presenter` from the next frame on (a frame in flight keeps the old)."""
        with self._lock:
            self._presenter = presenter
        self._wake.set()

    def stop(self, wait: bool = True) -> None:
        """Ask the thread to end; wait for it unless it is inside a plugin kernel, which may
        never return (the thread is a daemon: it does not keep the process alive)."""
        self._stopping = True
        self._wake.set()
        if (wait and self.is_alive() and kernels.current_run(self) is None
                and occlusion.current_call(self) is None):
            self.join(timeout=5.0)

    @property
    def rendering(self) -> ViewState | None:
        """The state whose frame is being rendered now, if any."""
        return self._busy

    def run(self) -> None:
        done: int | None = None  # version last rendered
        dropped: Frame | None = None  # a frame given up on while holding it for the link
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
            if not fresh and (failed or state.still) and not (self._refining(state)
                                                              and not failed):
                self.waiting = True  # nothing moves, AO converged: sleep until an edit
                self._wake.wait()
                self.waiting = False
                continue
            now = time.monotonic()
            start = max(due, self._refine_at) if state.still else due
            if not fresh and now < start:
                self._wake.wait(start - now)
                continue
            if fresh:  # an edit: AO samples accumulate once edits pause (no flicker while
                self._refine_at = now + REFINE_DELAY  # a key repeats or the mouse drags)
            # A steady cadence (the cap is on frames begun): a frame that starts a little late
            # does not push every later one back, but a long stall is not made up in a burst.
            due = max(due, now - self._period) + self._period
            self._busy = state
            try:
                frame = self._render(state)
            finally:
                self._busy = None
            if self._stopping:  # given up on (hung) while rendering: the frame goes nowhere
                break
            if dropped is not None and frame.failure is None:  # the encoder's last frame
                _carry(dropped, frame)  # was never shown: its rows (and picture) still need sending
                dropped = None
            if frame.failure is None and not self._link_caught_up(state):
                dropped = frame  # an edit arrived while the link was behind: render that
                continue
            if self._stopping:
                break
            done, failed = state.version, frame.failure is not None
            with self._lock:
                if self._slot is not None:  # never taken: its changed rows still need sending
                    _carry(self._slot, frame)
                self._slot, self._taken = frame, False
            self._deliver()

    def _refining(self, state: ViewState) -> bool:
        """Whether a converging AO method has yet to meet its goal on the last frame: a
        still view is rendered again (samples accumulate) until it has."""
        return any(o.refining for o in self._occlusions[:len(state.shaders)])

    def _link_caught_up(self, state: ViewState) -> bool:
        """Hold a finished frame until the link has taken the earlier ones' bytes.

        The frame was rendered while those bytes were still on their way (the render overlaps
        the previous frame's compositing and writing, instead of following it); it is handed
        over once the link is ready, or given up (False) when a newer state arrives meanwhile,
        so a key press never waits behind a stale frame."""
        while self._link_ready is not None and not self._link_ready():
            if self._stopping:
                return True
            self._wake.wait(min(self._period, LINK_POLL))  # skipped, never queued
            self._wake.clear()
            with self._lock:
                if self._state is not None and self._state.version != state.version:
                    return False
        return True

    def _render(self, state: ViewState) -> Frame:
        shown = state.resolution
        adapting = shown is not None and state.clock.playing and state.moving
        if adapting and self.scale < 1.0:
            state = replace(state, resolution=(max(1, round(shown[0] * self.scale)),
                                               max(1, round(shown[1] * self.scale))))
        frame = self._render_at(state, shown)
        if adapting and frame.failure is None:
            # the frame's cost: the CPU's, or the link's share of its byte budget if that is
            # more (the two overlap: the next frame renders while this one is on its way)
            with self._lock:
                link = getattr(self._presenter, "link_seconds", 0.0)
            self._adapt(max((frame.render_ms + frame.encode_ms) / 1e3, link))
        return frame

    def _adapt(self, cost: float) -> None:
        """Scale the next frame's pixel count by the share of the target this one used;
        grow back slowly, so the size does not swing from frame to frame."""
        if cost > self._target:
            self.scale = max(MIN_SCALE, self.scale * max(0.7, 0.95 * (self._target / cost) ** 0.5))
        elif cost < 0.6 * self._target:
            self.scale = min(1.0, self.scale * 1.05)

    def _render_at(self, state: ViewState, shown: tuple[int, int] | None) -> Frame:
        t = state.clock.now()
        t0 = time.perf_counter()
        try:
            framing = (state.scene.camera, state.pixels, state.pixel_aspect)
            moved, self._framing = framing != self._framing, framing
            rgb8, triangles = render_state(state, t, self._occlusions, cheap=moved)
        except ShaderFailed as exc:
            return Frame(state, t, failure=(exc.index, str(exc)))
        parts = self._occlusions[:len(state.shaders)]
        progress = [o.progress for o in parts if o.progress is not None]
        goal = max((g for _, g in progress), default=0)
        ao_progress = (min(min(d for d, _ in progress), goal), goal) if progress else None
        t1 = time.perf_counter()
        with self._lock:
            presenter = self._presenter
        out = presenter.encode(rgb8, state.cells, shown)
        t2 = time.perf_counter()
        return Frame(state, t, out.strips, out.changed, (t1 - t0) * 1e3, (t2 - t1) * 1e3,
                     triangles, self._file_triangles(state.scene), graphics=out.graphics,
                     ao_status=status(parts), ao_progress=ao_progress,
                     ao_error=next((o.error for o in parts if o.error), None))

    def _file_triangles(self, scene: Scene) -> int:
        """The status bar's "in the file", counted once per scene (a scene is never mutated
        once submitted), here where its meshes were just loaded: not by the UI, a stat per
        mesh file twice a second."""
        if self._counted[0] is not scene:
            try:
                count = pipeline.file_triangles(scene)
            except MeshError:  # the file broke since this frame loaded it: its notice says so
                count = 0
            self._counted = (scene, count)
        return self._counted[1]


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
                 link_ready: Callable[[], bool] | None = None, id: str | None = None,
                 graphics: GraphicsChoice | None = None,
                 cell_pixels: Callable[[], tuple[int, int] | None] | None = None) -> None:
        super().__init__(id=id)
        self.graphics = graphics or GraphicsChoice()
        self._mode, self._bits = mode, bits
        self._presenter = make_presenter(self.graphics, mode, bits, dithered(mode, bits))
        self._cell_pixels = cell_pixels or (lambda: self.graphics.cell_pixels)
        # A fresh thread replaces one stuck in a hung plugin (it keeps the presenter in use).
        self._make_thread = lambda: RenderThread(lambda: self.post_message(self.Ready()), mode,
                                                 bits, fps, link_ready=link_ready,
                                                 presenter=self._presenter)
        self._thread = self._make_thread()
        self._hidden = False  # pixel presenters: the picture is taken away (covered)
        self._unsent: str | None = None  # a picture that arrived while covered
        self._after_draw_due = False
        self._clock = clock or Clock(0.0, time.monotonic(), True)
        self._aspect = aspect or (lambda: 1.0)
        self._scene: Scene | None = None
        self._shaders: tuple[ShadingModel, ...] = ()
        self._ao_only = False
        self._version = 0
        self._strips: list[Strip] = []
        self._repaint = True  # the screen shows no frame: the next one is sent whole
        self._blank_style = mode != "mono"  # NO_COLOR: blank rows carry no colour either
        self._drag: tuple[int, int] | None = None
        self.frame: Frame | None = None
        self.hang_seconds = HANG_SECONDS  # the app's warm-up uses the same bound
        self._compiled_at = 0.0  # when the watchdog last saw numba compiling
        self.message = "loading shading kernels… (a first run compiles them: up to a minute)"

    # attributes down ---------------------------------------------------------------------

    def show(self, scene: Scene, shaders: tuple[ShadingModel, ...]) -> None:
        """Render `scene` (copied now, so later edits cannot race the thread) from now on."""
        import copy

        self._scene = copy.deepcopy(scene)
        self._shaders = shaders
        self._submit()

    def set_graphics(self, choice: GraphicsChoice) -> None:
        """Switch presenter (g in the app): the old picture is removed, the next frame drawn
        the new way from scratch."""
        if choice == self.graphics:
            return
        self._write(self._presenter.close())
        self.graphics = choice
        self._presenter = make_presenter(choice, self._mode, self._bits,
                                         dithered(self._mode, self._bits))
        self._thread.use(self._presenter)
        self._hidden, self._unsent, self._strips, self.frame = False, None, [], None
        self.refresh()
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

    @property
    def ao_only(self) -> bool:
        """Whether the view shows the ambient occlusion term alone, as grey (O in the app)."""
        return self._ao_only

    @ao_only.setter
    def ao_only(self, value: bool) -> None:
        self._ao_only = value
        self._submit()

    @property
    def idle(self) -> bool:
        """True while the render thread sleeps until an edit: the frame shown is final (a
        converging AO method has met its goal). Tests wait on it."""
        return self._thread.waiting and self.up_to_date

    def _submit(self) -> None:
        if self._scene is None or not self._shaders:
            return
        self._version += 1
        cells = (self.size.width, self.size.height)
        if self._presenter.pixels:  # real pixels are square
            resolution = self._presenter.resolution(cells, self._cell_pixels()
                                                    or self.graphics.cell_pixels)
            state = ViewState(self._scene, self._shaders, self._clock, cells, 1.0,
                              self._version, resolution, self._presenter.name, self._ao_only)
        else:
            state = ViewState(self._scene, self._shaders, self._clock, cells, self._aspect(),
                              self._version, ao_only=self._ao_only)
        self._thread.submit(state)

    @property
    def presenter_label(self) -> str:
        """"kitty 960x640: the terminal answers kitty's query", for the status bar."""
        size = "x".join(map(str, self.frame.state.pixels)) if self.frame else ""
        label = f"{self.graphics.label} {size}".rstrip()
        return f"{label}: {self.graphics.reason}" if self.graphics.reason else label

    # lifecycle -----------------------------------------------------------------------------

    def on_mount(self) -> None:
        self._thread.start()
        self.set_interval(COVER_POLL, self._check_cover)
        self.set_interval(WATCH_PERIOD, self._watch)

    def on_unmount(self) -> None:
        self._thread.stop()
        self._write(self._presenter.close(), final=True)

    def _watch(self) -> None:
        """Give up on a frame stuck in a plugin kernel: mark the shader hung, leave the thread
        spinning, start a fresh one, and tell the app (which goes back to the last shader)."""
        if self._occlusion_hung():
            return
        run, state = kernels.current_run(self._thread), self._thread.rendering
        # A frame's bands are filled inside the shading's timed pass: a raster kernel's first
        # use may compile there, which is not a hang.
        if run is None or state is None or \
                self._running_for(time.monotonic() - run[0]) < self.hang_seconds:
            return
        error = run[1].mark_hung(self.hang_seconds)
        self._fresh_thread()
        index = next((i for i, m in enumerate(state.shaders)
                      if kernels.pass_for(m) is run[1]), 0)
        self.post_message(self.Failed(index, state.shaders[index].name,
                                      f"it hung: {error.error}"))

    def _occlusion_hung(self) -> bool:
        """Give up on an AO call past the bound (longer on more triangles; time numba spends
        compiling, which a first call may do for a minute, apart): the method is marked hung,
        so the fresh thread draws without AO, its frames carrying the line the app tells."""
        call = occlusion.current_call(self._thread)
        if call is None:
            return False
        bound = self.hang_seconds * (1.0 + call[2] / HANG_TRIANGLES)
        if self._running_for(call[0]) < bound:
            return False
        occlusion.mark_hung(call[1], bound)
        self._fresh_thread()
        self._submit()  # the fresh thread has no state yet (a hung shader's redraw gives one)
        return True

    def _running_for(self, started: float) -> float:
        """Seconds since `started` (monotonic), or since numba was last seen compiling if that
        is later: a first call may compile for a minute, which no watch counts as a hang."""
        now = time.monotonic()
        if _compiling():
            self._compiled_at = now
        return now - max(started, self._compiled_at)

    def _fresh_thread(self) -> None:
        """Leave the stuck thread to spin (it ends if its call ever returns) and start anew."""
        self._thread.stop(wait=False)
        self._thread = self._make_thread()
        self._thread.start()

    def on_resize(self, event: events.Resize) -> None:
        # Textual repaints the whole widget at its new size now, and render_line shows no
        # frame of the old size: the first frame for this size must be sent whole.
        self._repaint = True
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
        if frame.state.presenter != self._presenter.name:
            return  # drawn for the presenter before a switch
        full = bool(self.message) or self._repaint or self.frame is None
        if self._presenter.pixels:
            self.frame, self.message = frame, ""
            self._repaint = False
            if full:  # blank the cells first; the picture goes on top once they are drawn
                self._unsent = frame.graphics or self._unsent
                self.refresh()
            elif frame.graphics is not None:
                self._show_picture(frame.graphics)
            self.post_message(self.FrameShown(frame))
            return
        self._strips, self.frame, self.message = frame.strips, frame, ""
        self._repaint = False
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

    # pixels --------------------------------------------------------------------------------

    def _covered(self) -> bool:
        """Whether Textual draws something over the view: another screen, or a toast."""
        return self.app.screen is not self.screen or bool(self.screen.query("Toast"))

    def _show_picture(self, graphics: str) -> None:
        if self._covered():
            self._unsent = graphics
            self._check_cover()
        else:
            self._unsent = None
            self._write(graphics)

    def _check_cover(self) -> None:
        """Take the picture away while the view is covered; put it back once it is not."""
        if not self._presenter.pixels:
            return
        covered = self._covered()
        if covered and not self._hidden:
            self._hidden = True
            self._write(self._presenter.hide())
        elif not covered and self._hidden:
            self._hidden = False
            self._restore()

    def _restore(self) -> None:
        if self._unsent is not None:
            graphics, self._unsent = self._unsent, None
            self._write(graphics)
        else:
            self._write(self._presenter.restore() or "")

    def _after_draw(self) -> None:
        """Textual has drawn the view's cells: the picture goes back over them."""
        self._after_draw_due = False
        if self._covered():
            self._check_cover()
        else:
            self._hidden = False
            self._restore()

    def _write(self, data: str, final: bool = False) -> None:
        """Write escapes at the view's top-left cell, in one synchronized update; once the
        app is exiting only the `final` removal (a late frame would land on the main screen)."""
        exiting = self.app.return_code is not None
        if not data or self.app.is_headless or (exiting and not final):
            return
        region = self.content_region
        write_raw(self.app, f"\x1b[?2026h\x1b7\x1b[{region.y + 1};{region.x + 1}H{data}"
                            "\x1b8\x1b[?2026l")

    # drawing -------------------------------------------------------------------------------

    def get_line_filters(self):
        """None: the strips are final colours (the app's ANSI filter would rebuild them)."""
        return ()

    def render_lines(self, crop: Region) -> list[Strip]:
        """The frame's own strips, handed to the compositor as they are.

        Textual's StylesCache would rebuild every row as a new Strip (padding, borders, tint,
        opacity: none of which the view has), so the escapes the encoder joined in the render
        thread (``Strip._render_cache``) would be thrown away and every segment rendered again
        on the UI thread. Anything else (a message, pixels, no frame yet, a styled view) goes
        Textual's usual way."""
        frame, styles, size = self.frame, self.styles, tuple(self.size)
        if (self.message or self._presenter.pixels or frame is None
                or frame.state.cells != size or tuple(self.outer_size) != size
                or len(self._strips) < crop.bottom or styles.tint.a or styles.opacity != 1.0
                or styles.text_opacity != 1.0):
            return super().render_lines(crop)
        strips = self._strips[crop.y:crop.bottom]
        if crop.column_span != (0, self.size.width):
            strips = [strip.crop(crop.x, crop.right) for strip in strips]
        return strips

    def render_line(self, y: int) -> Strip:
        """Row y of the frame, only if it was rendered for the view's current size: between a
        resize and the first frame for the new size the view is blank, never a cropped or
        padded frame of the old size (what is on screen is always render() at the view's size).
        """
        width, height = self.size
        if self.message:
            return self._message_line(y, width)
        if self._presenter.pixels:
            if not self._after_draw_due:
                self._after_draw_due = True
                self.call_after_refresh(self._after_draw)
            return Strip.blank(width)
        frame = self.frame
        if frame is None or frame.state.cells != (width, height) or y >= len(self._strips):
            return Strip.blank(width, self.rich_style if self._blank_style else None)
        return self._strips[y]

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


class _CompilerWatch:
    """How many threads are inside numba's compiler lock (compiling, loading cached code, or
    waiting to), heard through numba's documented event API ("numba:compiler_lock" events,
    numba >= 0.53) rather than read from the lock's private attributes."""

    def __init__(self) -> None:
        self.inside = 0
        self._lock = threading.Lock()
        self.listening = _listen(self)

    def entered(self) -> None:
        with self._lock:
            self.inside += 1

    def left(self) -> None:
        with self._lock:  # not below 0: a lock entered before the listener was, left after
            self.inside = max(0, self.inside - 1)

    def compiling(self) -> bool:
        return self.inside > 0


def _listen(watch: _CompilerWatch) -> bool:
    """Register `watch` for numba's compiler lock events; False on a numba without them (then
    compiling is never seen, and a first compile longer than the hang bound counts as one)."""
    try:
        from numba.core import event

        class Listener(event.Listener):
            def on_start(self, ev) -> None:
                watch.entered()

            def on_end(self, ev) -> None:
                watch.left()

        event.register("numba:compiler_lock", Listener())
    except Exception:  # no such module or event kind in this numba
        return False
    return True


_compiler = _CompilerWatch()  # at import: before the app starts any compile


def _compiling() -> bool:
    """Whether some thread is inside numba's compiler lock (compiling, or loading cached code)."""
    return _compiler.compiling()


def write_raw(app: App, data: str) -> None:
    """Send `data` to the terminal as it is, in order with Textual's own screen updates (its
    driver's `write` queues both for one writer thread, and run.py's meter counts them).

    The only place that touches Textual's private `App._driver`: Textual 8.2.8 has no public
    way to send raw bytes (`App.console` writes to a null file; Textual's own clipboard and
    cursor escapes go through `_driver.write` too). textual-image instead returns its kitty
    and sixel escapes as control segments in the strips of `render_lines`, which sends the
    whole picture again whenever Textual repaints those rows; the view sends it only when the
    picture changed, so it writes after Textual's drawing, here."""
    driver = app._driver  # noqa: SLF001
    if driver is not None:
        driver.write(data)
        driver.flush()


def _wrap(text: str, width: int) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [""]


# ------------------------------------------------------------------------------------------
# Frame statistics (UI thread).


@dataclass
class Stats:
    """Frames shown and their costs: for the status bar and the --exit-after JSON line."""

    frames: int = 0
    presenter: str = HALFBLOCKS
    resolution: tuple[int, int] = (0, 0)  # of the last frame shown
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
        self.presenter, self.resolution = frame.state.presenter, frame.state.pixels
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
        """The stats line (docs/cli.md): seconds run from the first frame shown."""
        seconds = max((end or time.monotonic()) - (self.first or time.monotonic()), 1e-9)
        return {
            "frames": self.frames,
            "seconds": round(seconds, 3),
            "fps": round(self.frames / seconds, 2),
            "render_ms": round(_median(self.render_ms), 3),
            "encode_ms": round(_median(self.encode_ms), 3),
            "bytes": written,
            "bytes_per_frame": round(written / self.frames) if self.frames else 0,
            "presenter": self.presenter,
            "resolution": "x".join(map(str, self.resolution)),
            "triangles": round(_median(self.triangles)),
        }


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else 0.0
