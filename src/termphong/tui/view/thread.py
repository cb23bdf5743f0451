"""The render thread: it renders the latest submitted state and leaves at most one finished
`Frame` in a slot, replaced (never queued) while the UI has not taken it, so a slow terminal
slows the renderer instead of piling up work. It also holds a finished frame while the link
is behind, and encodes in the thread, so the UI thread only swaps strips.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import replace

from termphong.mesh import MeshError
from termphong.renderer import pipeline
from termphong.renderer.compose import ShaderFailed, render_composition
from termphong.scene import Scene
from termphong.terminal.colors import dithered
from termphong.terminal.presenters import Presenter, make_presenter
from termphong.tui.live_occlusion import LiveOcclusion, status
from termphong.tui.view.state import Frame, ViewState
from termphong.util import hang

LINK_POLL = 0.002  # seconds between looks at a link that is behind
# A spinning pixel view renders smaller (the terminal scales it up) when a full-size frame
# takes longer than the cap allows, but never for more than ADAPT_FPS: above that, resolution
# is worth more than frames. A still or paused view is always rendered at full size.
ADAPT_FPS = 30.0
MIN_SCALE = 0.25
REFINE_DELAY = 0.15  # seconds after an edit before a still view's AO samples accumulate
# Cheap while anything moves, exact once it stops: for SETTLE seconds after an edit (a key
# held repeats every 30-50 ms, a drag moves every few) a mesh file is drawn by the motion rule,
# then once more exactly. Above a key's repeat interval, below what reads as a wait.
SETTLE = 0.3


def _carry(older: Frame, frame: Frame) -> None:
    """`frame` replaces `older`, which was never shown: its changed rows, and its picture
    when `frame` has none of its own, go with `frame`."""
    frame.changed |= older.changed
    if frame.graphics is None:
        frame.graphics = older.graphics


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
        self.settle = SETTLE  # seconds an edit keeps the view in motion
        self._settle_at = 0.0  # monotonic time until which the view is in motion
        self._owed = False  # the last frame was drawn coarser in motion: an exact one is owed
        self.waiting = False  # asleep until an edit: nothing to render (tests wait on it)

    def submit(self, state: ViewState) -> None:
        with self._lock:
            self._state = state
        self.wake()

    def wake(self) -> None:
        """Have the thread look again: it renders only if there is something new to draw."""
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
        if wait and self.is_alive() and hang.current(self) is None:
            self.join(timeout=5.0)

    @property
    def in_motion(self) -> bool:
        """An edit came less than SETTLE seconds ago: the view is moving."""
        return time.monotonic() < self._settle_at

    @property
    def refining(self) -> bool:
        """The view has stopped moving and its exact frame is still to come."""
        return self._owed and not self.in_motion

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
            if not fresh and (failed or state.still) and not self._owed and not (
                    self._refining(state) and not failed):
                self.waiting = True  # nothing moves, AO converged: sleep until an edit
                self._wake.wait()
                self.waiting = False
                continue
            now = time.monotonic()
            start = max(due, self._refine_at) if state.still else due
            if self._owed and not fresh:  # the exact frame, once the edits have paused
                start = max(start, self._settle_at)
            if not fresh and now < start:
                self._wake.wait(start - now)
                continue
            if fresh:  # an edit: AO samples accumulate once edits pause (no flicker while
                self._refine_at = now + REFINE_DELAY  # a key repeats or the mouse drags)
                self._settle_at = now + self.settle
            # A steady cadence (the cap is on frames begun): a frame that starts a little late
            # does not push every later one back, but a long stall is not made up in a burst.
            # An edit is drawn at once and starts the cadence again: edits faster than the cap
            # (a glide, a drag) must not push the frame that follows them seconds out.
            due = (now if fresh else max(due, now - self._period)) + self._period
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
            self._owed = (frame.state.motion or frame.unsettled) and not failed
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
        if self.in_motion and state.composition.coarser_in_motion():
            state = replace(state, motion=True)
        shown = state.resolution
        adapting = shown is not None and (state.motion or state.clock.playing and state.moving)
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
            while len(self._occlusions) < len(state.shaders):  # one per part, kept
                self._occlusions.append(LiveOcclusion())
            rgb8, triangles = render_composition(state.composition, t, self._occlusions,
                                                 cheap=moved)
        except ShaderFailed as exc:
            return Frame(state, t, failure=(exc.index, str(exc)))
        parts = self._occlusions[:len(state.shaders)]
        progress = [o.progress for o in parts if o.progress is not None]
        goal = max((g for _, g in progress), default=0)
        ao_progress = (min(min(d for d, _ in progress), goal), goal) if progress else None
        t1 = time.perf_counter()
        with self._lock:
            presenter = self._presenter
        settled = state.still and not self.in_motion  # the frame stays: 256 colours diffuse
        out = presenter.encode(rgb8, state.cells, shown, settled=settled)
        t2 = time.perf_counter()
        return Frame(state, t, out.strips, out.changed, (t1 - t0) * 1e3, (t2 - t1) * 1e3,
                     triangles, self._file_triangles(state.scene), graphics=out.graphics,
                     unsettled=state.still and presenter.settles and not settled,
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
