"""The live view, a Textual widget: the render thread's frames as half-block cells (Textual's
Line API) or a pixel picture over them. Attributes go down (`show`, `paused`), messages up:
a frame shown, a shader that failed or hung (the app picks another), a drag or a wheel turn
(the app moves the camera).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rich.segment import Segment
from textual import events
from textual.binding import Binding
from textual.geometry import Region
from textual.message import Message
from textual.strip import Strip
from textual.widget import Widget

from termphong.renderer import kernels
from termphong.renderer.overlay import Overlays
from termphong.scene import Scene
from termphong.shading import ShadingModel
from termphong.terminal.colors import dithered
from termphong.terminal.link import should_send
from termphong.terminal.presenters import GraphicsChoice, make_presenter
from termphong.tui.view.picture import Picture
from termphong.tui.view.state import Clock, Frame, ViewState
from termphong.tui.view.thread import RenderThread
from termphong.tui.view.watch import WATCH_PERIOD, WatchedThread

COVER_POLL = 0.25  # seconds between looks at what covers a pixel view (a toast that left)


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
        """A drag by (dx, dy) cells; `ctrl`: with the control key held (moves a light)."""

        def __init__(self, dx: float, dy: float, ctrl: bool = False) -> None:
            super().__init__()
            self.dx, self.dy, self.ctrl = dx, dy, ctrl

    class Zoom(Message):
        def __init__(self, steps: int) -> None:
            super().__init__()
            self.steps = steps

    class Clicked(Message):
        """A click (no drag) on the view, at pixel (x, y) of the frame."""

        def __init__(self, x: int, y: int) -> None:
            super().__init__()
            self.x, self.y = x, y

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
        self._threads = WatchedThread(lambda: RenderThread(
            lambda: self.post_message(self.Ready()), mode, bits, fps, link_ready=link_ready,
            presenter=self._presenter))
        self._picture = Picture(self, lambda: self._presenter)
        self._clock = clock or Clock(0.0, time.monotonic(), True)
        self._aspect = aspect or (lambda: 1.0)
        self._scene: Scene | None = None
        self._shaders: tuple[ShadingModel, ...] = ()
        self._ao_only = False
        self._term: str | None = None
        self._light: int | None = None
        self._overlays = Overlays()
        self._cull = False
        self._version = 0
        self._strips: list[Strip] = []
        self._repaint = True  # the screen shows no frame: the next one is sent whole
        self._blank_style = mode != "mono"  # NO_COLOR: blank rows carry no colour either
        self._drag: tuple[int, int] | None = None
        self._dragged = False  # the button moved while down: a drag, not a click
        self.gliding = False  # the app is still turning the camera (tui/glide.py)
        self._ctrl = False  # the drag began with ctrl held
        self.frame: Frame | None = None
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
        self._picture.write(self._presenter.close())
        self.graphics = choice
        self._presenter = make_presenter(choice, self._mode, self._bits,
                                         dithered(self._mode, self._bits))
        self.render_thread.use(self._presenter)
        self._picture.clear()
        self._strips, self.frame = [], None
        self.refresh()
        self._submit()

    @property
    def up_to_date(self) -> bool:
        """True once the frame shown was rendered from the latest `show`, exactly (not by the
        motion rule while the view moved). Tests wait on it."""
        return (self.frame is not None and self.frame.state.version == self._version
                and not self.frame.state.motion)

    @property
    def activity(self) -> str:
        """"moving" (edits are coming, or something spins and plays), "refining" (the exact
        frame after a move is being drawn) or "still", for the status bar."""
        thread, frame = self.render_thread, self.frame
        if thread.refining:
            return "refining"
        if thread.in_motion or (frame is not None and frame.state.clock.playing
                                and frame.state.moving):
            return "moving"
        return "still"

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
    def term(self) -> str | None:
        """One term of the equation shown alone ("ambient", "diffuse", "specular"), or None."""
        return self._term

    @term.setter
    def term(self, value: str | None) -> None:
        self._term = value
        self._submit()

    @property
    def light(self) -> int | None:
        """Only this light's share is shown (an index into the scene's lights), or None."""
        return self._light

    @light.setter
    def light(self, value: int | None) -> None:
        self._light = value
        self._submit()

    @property
    def overlays(self) -> Overlays:
        """What is drawn over the picture: wireframe, vertex normals, the probe's vectors."""
        return self._overlays

    @overlays.setter
    def overlays(self, value: Overlays) -> None:
        if value != self._overlays:
            self._overlays = value
            self._submit()

    @property
    def cull(self) -> bool:
        """Whether back faces are culled."""
        return self._cull

    @cull.setter
    def cull(self, value: bool) -> None:
        self._cull = value
        self._submit()

    @property
    def hang_seconds(self) -> float:
        """How long a plugin call may run before it counts as hung (the warm-up's bound too)."""
        return self._threads.hangs.seconds

    @hang_seconds.setter
    def hang_seconds(self, seconds: float) -> None:
        self._threads.hangs.seconds = seconds

    @property
    def render_thread(self) -> RenderThread:
        """The thread drawing now: a fresh one replaces a thread stuck in a hung plugin."""
        return self._threads.thread

    @property
    def idle(self) -> bool:
        """True while the render thread sleeps until an edit: the frame shown is final (a
        converging AO method has met its goal). Tests wait on it."""
        return self.render_thread.waiting and self.up_to_date and not self.gliding

    def _submit(self) -> None:
        if self._scene is None or not self._shaders:
            return
        self._version += 1
        cells = (self.size.width, self.size.height)
        if self._presenter.pixels:  # real pixels are square
            aspect, resolution = 1.0, self._presenter.resolution(
                cells, self._cell_pixels() or self.graphics.cell_pixels)
        else:
            aspect, resolution = self._aspect(), None
        state = ViewState(self._scene, self._shaders, self._clock, cells, aspect,
                          self._version, resolution, self._presenter.name,
                          ao_only=self._ao_only, term=self._term, light=self._shown_light(),
                          overlays=self._overlays, cull=self._cull)
        self.render_thread.submit(state)

    def _shown_light(self) -> int | None:
        """The solo light, if the scene still has it (a removed light shows them all)."""
        light = self._light
        return light if light is not None and light < len(self._scene.lights) else None

    @property
    def presenter_label(self) -> str:
        """"kitty 960x640: the terminal answers kitty's query", for the status bar."""
        size = "x".join(map(str, self.frame.state.pixels)) if self.frame else ""
        label = f"{self.graphics.label} {size}".rstrip()
        return f"{label}: {self.graphics.reason}" if self.graphics.reason else label

    # lifecycle -----------------------------------------------------------------------------

    def on_mount(self) -> None:
        self.render_thread.start()
        self.set_interval(COVER_POLL, self._picture.check_cover)
        self.set_interval(WATCH_PERIOD, self._watch)

    def on_unmount(self) -> None:
        self.render_thread.stop()
        self._picture.write(self._presenter.close(), final=True)

    def _watch(self) -> None:
        """A hung shader is the app's to replace (Failed: it goes back to the last shader);
        after a hung AO method the fresh thread draws without it, its frames carrying the
        line the app tells."""
        hung = self._threads.check()
        if hung is None:
            return
        if isinstance(hung.call.plugin, kernels.ShadingPass):
            shaders = hung.state.shaders
            index = next((i for i, m in enumerate(shaders)
                          if kernels.pass_for(m) is hung.call.plugin), 0)
            self.post_message(self.Failed(index, shaders[index].name,
                                          f"it hung: {hung.report.error}"))
        else:
            self._submit()  # the fresh thread has no state yet (a Failed's redraw gives one)

    def on_resize(self, event: events.Resize) -> None:
        # Textual repaints the whole widget at its new size now, and render_line shows no
        # frame of the old size: the first frame for this size must be sent whole.
        self._repaint = True
        self._submit()

    def on_shaded_view_ready(self, message: Ready) -> None:
        frame = self.render_thread.take()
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
                self._picture.unsent = frame.graphics or self._picture.unsent
                self.refresh()
            elif frame.graphics is not None:
                self._picture.show(frame.graphics)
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
            self._picture.drawn_soon()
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
            self._dragged = False
            self._ctrl = event.ctrl  # held at the press: the whole drag moves the light
            self.capture_mouse()

    def on_mouse_move(self, event: events.MouseMove) -> None:
        if self._drag is None:
            return
        dx, dy = event.screen_x - self._drag[0], event.screen_y - self._drag[1]
        if dx or dy:
            self._drag = (event.screen_x, event.screen_y)
            self._dragged = True
            self.post_message(self.Orbit(dx, dy, self._ctrl or event.ctrl))

    def on_mouse_up(self, event: events.MouseUp) -> None:
        if self._drag is not None:
            self._drag = None
            self.release_mouse()
            if not self._dragged:
                self.post_message(self.Clicked(*self.pixel_at(event.x, event.y)))

    def pixel_at(self, column: int, row: int) -> tuple[int, int]:
        """The frame's pixel under cell (column, row): a half-block cell's upper pixel, or
        the middle of the pixels a cell covers."""
        w, h = self.frame.state.pixels if self.frame else (self.size.width, 2 * self.size.height)
        cols, rows = max(self.size.width, 1), max(self.size.height, 1)
        return (min(int((column + 0.5) * w / cols), w - 1),
                min(int(row * h / rows) if not self._presenter.pixels
                    else int((row + 0.5) * h / rows), h - 1))

    def on_mouse_scroll_up(self, event: events.MouseScrollUp) -> None:
        self.post_message(self.Zoom(-1))

    def on_mouse_scroll_down(self, event: events.MouseScrollDown) -> None:
        self.post_message(self.Zoom(1))



def _wrap(text: str, width: int) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [""]
