"""The termphong viewer app: owns the Scene, turns keys into edits, hands copies to the view.

Data flows one way: keys, mouse and the side panel edit `self.scene` on the UI thread; the
app then gives the view a fresh copy (`ShadedView.show`), and the render thread draws that.
How it runs (colour mode, fps cap, export folder, ...) comes in one `ViewerOptions`.
"""

from __future__ import annotations

import asyncio
import copy
import dataclasses
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from textual import on, work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer, Label, Static
from textual.worker import WorkerCancelled, get_current_worker

from termphong import occlusion
from termphong.mesh import MeshError, load_file, lod
from termphong.renderer import pipeline, warmup
from termphong.renderer.image import MAX_ANIMATION_BYTES, save_animation, save_image, to_rgb8
from termphong.scene import MESH_EXTENSIONS, Camera, Scene, SceneError, save_scene
from termphong.scene.camera import FOV_RANGE, fly, orbit, turntable, zoom
from termphong.shading import ShadingModel, expect_model
from termphong.shading.registry import ShaderError, discover
from termphong.terminal.colors import ColorMode
from termphong.terminal.link import LinkMeter, StatusGate, format_rate
from termphong.terminal.presenters import HALFBLOCKS as HALF_BLOCKS
from termphong.tui.help import ConfirmQuit, HelpScreen
from termphong.tui.options import ViewerOptions
from termphong.tui.panel import Panel, PresenterPicked, SceneEdited, ShaderPicked
from termphong.tui.recovery import RecoverScreen, Recovery
from termphong.tui.view import (
    LINK_POLL,
    WATCH_PERIOD,
    Clock,
    Frame,
    ShadedView,
    Stats,
    ViewState,
    export_size,
    render_part,
    shown_gamma,
)
from termphong.util.signals import TERMINATING
from termphong.util.text import safe_text

MIN_SIZE = (30, 10)  # terminal columns, rows below which the view gives way to a message
ORBIT_STEP = 5.0  # degrees per arrow press
DRAG_DEGREES = (1.0, 2.0)  # degrees per cell dragged (x, y: cells are about twice as tall)
COMPARE_DEFAULT = ("phong", "blinn")  # the report's Figure 3.1
STATUS_PERIOD = 0.5  # seconds between status bar refreshes (each costs bytes only on a change)
BEHIND = 0.25  # "link behind" once frames waited for the link this share of the time
EXIT_GRACE = 5.0  # seconds after quitting before a thread stuck in a plugin is left behind
FIRST_FRAME_GRACE = 60.0  # seconds --exit-after waits for a first frame before it counts anyway
TURNTABLE_FPS = 30.0  # the turntable GIF's frame rate (render's default --fps)
SIGNAL_GRACE = 10.0  # seconds a signalled viewer has to exit before it is ended by force
# What Textual's driver sends on exit, for the forced end: kitty keys, mouse, focus and paste
# reports off, the main screen back, the cursor shown.
RESTORE_TERMINAL = ("\x1b[<u\x1b[?1000l\x1b[?1002l\x1b[?1003l\x1b[?1015l\x1b[?1006l"
                    "\x1b[?1004l\x1b[?2004l\x1b[?1049l\x1b[?25h")


def _use_color_system(console: Console, mode: str) -> None:
    """Make `console` downgrade styles to the view's colour mode.

    Textual downgrades every style to its console's colour system, per colour and slowly: as
    the view's mode, the view's already-quantised colours pass untouched. Neither has a public
    way to do it: Rich's `Console.color_system` is read-only, and Textual builds its console
    from TEXTUAL_COLOR_SYSTEM, read when textual is imported (usually too early to set).
    """
    console._color_system = ColorMode(mode).system  # noqa: SLF001


# ------------------------------------------------------------------------------------------
# Where files go.


def save_target(scene: Scene, fallback: Path) -> Path:
    """A scene file saves in place; a mesh gets a new file beside it, a bundled scene (or none)
    a new file in `fallback`, the export folder."""
    from termphong.scene import scenes_dir

    path = scene.path
    if path is None:
        return _free(fallback / "scene.toml")
    if path.suffix.lower() in MESH_EXTENSIONS:
        return _free(path.with_suffix(".toml"))
    if path.parent == scenes_dir().resolve():
        return _free(fallback / path.name)
    return path


def _free(path: Path, taken: Collection[Path] = ()) -> Path:
    """`path`, or `stem-2.toml`, `stem-3.toml`, ... if it exists or is in `taken`."""
    n = 2
    candidate = path
    while candidate.exists() or candidate in taken:
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
        n += 1
    return candidate


def export_names(folder: Path, size: tuple[int, int], now: datetime | None = None,
                 taken: Collection[Path] = ()) -> tuple[Path, Path]:
    stamp = (now or datetime.now()).strftime("termphong-%Y%m%d-%H%M%S")
    view = _free(folder / f"{stamp}.png", taken)
    return view, _free(folder / f"{view.stem}-{size[0]}x{size[1]}.png", taken)


_claimed: set[Path] = set()  # names of exports being written: taken, though not on disk yet
_claim_lock = threading.Lock()


@contextmanager
def claimed(pick: Callable[[Collection[Path]], tuple[Path, ...]]) -> Iterator[tuple[Path, ...]]:
    """The names `pick(taken)` chooses, kept from every other export until the block ends.

    Exports run in threads, and a name is only on disk once its file is written: five quick
    presses of `e` would otherwise all pick the one name that was free when they started.
    """
    with _claim_lock:
        paths = pick(set(_claimed))
        _claimed.update(paths)
    try:
        yield paths
    finally:
        with _claim_lock:
            _claimed.difference_update(paths)


def mesh_problem(scene: Scene) -> str | None:
    """Why a mesh file of `scene` cannot be drawn now ("path: reason"), or None.

    The loader checked each file, but a file can be edited or removed while the viewer runs:
    that is no shader's fault, and trying other shaders on it would never end.
    """
    for obj in scene.objects:
        if obj.mesh_path is not None:
            try:
                load_file(obj.mesh_path, obj.smooth)
            except MeshError as exc:
                return str(exc)
    return None


def _tty_attrs(fd: int | None) -> list[Any] | None:
    """The terminal's settings as they were, for a forced end to put back (None: no tty)."""
    if fd is None:
        return None
    import termios

    try:
        return termios.tcgetattr(fd)
    except (termios.error, OSError):
        return None


def _export_occlusion(scene: Scene) -> occlusion.Occlusion | None:
    """The scene's AO for an export, fresh (None when off, or its method is unknown: the
    view drew it without, and said so)."""
    try:
        return pipeline.scene_occlusion(scene)
    except SceneError:
        return None


def _check(check, failed: list[BaseException]) -> None:
    """A warm-up compile check, its failure kept for the warm-up to report."""
    try:
        warmup.compile_check(check)
    except (ShaderError, ImportError, OSError) as exc:
        failed.append(exc)


# ------------------------------------------------------------------------------------------
# The app.


def triangles_text(frame: Frame) -> str:
    """The status bar's triangles drawn, out of those in the mesh files (as the render thread
    counted them), and a detail chain's progress."""
    text = f"{frame.triangles:,} triangles"
    if frame.file_triangles:
        text = f"{frame.triangles:,}/{frame.file_triangles:,} triangles"
    building = lod.progress()
    if building:
        text += " (detail " + ", ".join(f"{name} {100 * f:.0f}%" for name, f in building) + ")"
    return text


class _ViewerScreen(Screen):
    """The default screen; it sees Resize (the App never does: Textual stops it there), so it
    gives way to a message when the terminal is too small for the view."""

    def on_resize(self) -> None:
        self.check_size()

    def check_size(self) -> None:
        width, height = self.app.size
        small = width < MIN_SIZE[0] or height < MIN_SIZE[1]
        self.set_class(small, "-too-small")
        if small:
            self.query_one("#too-small", Static).update(
                f"The terminal is too small for the view: {width}x{height}; "
                f"it needs at least {MIN_SIZE[0]}x{MIN_SIZE[1]}. Make it larger, or press q.")


class TermphongApp(App[int]):
    """`termphong [SCENE]`: the live view, the side panel, compare mode and export."""

    CSS_PATH = "app.tcss"
    ENABLE_COMMAND_PALETTE = False  # its ctrl+p and footer space are better spent on the view
    TITLE = "termphong"
    _building_detail = False  # a mesh's detail chain was being built at the last status look
    BINDINGS = [
        Binding("q", "quit", "Quit"),
        Binding("question_mark", "help", "Help", key_display="?"),
        *[Binding(str(i), f"shader({i - 1})", f"Shader {i}", show=False) for i in range(1, 10)],
        Binding("left_square_bracket", "right_shader(-1)", "Right half: previous shader",
                show=False, key_display="["),
        Binding("right_square_bracket", "right_shader(1)", "Right half: next shader",
                show=False, key_display="]"),
        Binding("w,W", "fly(0, 1, 0)", "Move up", show=False),
        Binding("s,S", "fly(0, -1, 0)", "Move down", show=False),
        Binding("a,A", "fly(-1, 0, 0)", "Move left", show=False),
        Binding("d,D", "fly(1, 0, 0)", "Move right", show=False),
        Binding("space", "fly(0, 0, 1)", "Move forward", show=False),
        Binding("x,X,shift+space", "fly(0, 0, -1)", "Move back", show=False),
        Binding("left", f"orbit({-ORBIT_STEP}, 0)", "Orbit left", show=False),
        Binding("right", f"orbit({ORBIT_STEP}, 0)", "Orbit right", show=False),
        Binding("up", f"orbit(0, {ORBIT_STEP})", "Orbit up", show=False),
        Binding("down", f"orbit(0, {-ORBIT_STEP})", "Orbit down", show=False),
        Binding("plus,equals_sign", "zoom(-1)", "Zoom in", show=False, key_display="+"),
        Binding("minus", "zoom(1)", "Zoom out", show=False, key_display="-"),
        Binding("r", "reset_view", "Reset"),
        Binding("p", "pause", "Pause"),
        Binding("c", "compare", "Compare"),
        Binding("e", "export", "Export"),
        Binding("E,shift+e", "turntable", "Export a turntable GIF", show=False, key_display="E"),
        Binding("ctrl+s", "save", "Save"),
        Binding("f2,backslash", "toggle_panel", "Panel"),
        Binding("g", "graphics", "Pixels or half-blocks", show=False),
        Binding("o", "occlusion_method", "Ambient occlusion: next method", show=False),
        Binding("O,shift+o", "occlusion_only", "Ambient occlusion term alone (grey)",
                show=False, key_display="O"),
        Binding("escape", "focus_view", "Focus the view", show=False),
    ]
    EXTRA_HELP = [  # bindings that live on the view, and the mouse
        ("tab", "Next shader (left half in compare mode)"),
        ("mouse drag", "Orbit the target"),
        ("mouse wheel", f"Zoom (field of view {FOV_RANGE[0]:g}-{FOV_RANGE[1]:g} degrees)"),
    ]

    def __init__(self, scene: Scene, options: ViewerOptions | None = None, *,
                 recovery: Recovery | None = None, **kwargs: Any) -> None:
        """`recovery`: where unsaved edits go when a signal ends the session, and what the
        start offers to restore (None: neither). `kwargs` go to Textual's App (run.py passes
        its metered `driver_class`)."""
        super().__init__(**kwargs)
        self.recovery = recovery
        self.ended_by: int | None = None  # the signal that ended the session
        self.exit_note = ""  # what run.py prints once the terminal is restored
        options = options or ViewerOptions()
        self.options = options
        _use_color_system(self.console, options.color_mode)
        self.scene = scene
        models = options.models
        self.models = models if models is not None else list(discover()[0].values())
        if not self.models:
            raise SceneError("no shading plugins are installed (termphong shaders lists them)")
        # The models the view draws (left, right): resolved here, at the edge (run.py resolves
        # --shader); from here down only ShadingModels travel.
        shader = options.shader
        left = expect_model(shader) if shader is not None else self._model(scene.shader)
        self.drawing = [left, self._compare_partner(left)]
        self._good = list(self.drawing)  # the last models that drew a frame
        self.compare = False
        self.dirty = False
        self.color_mode, self.color_reason = options.color_mode, options.color_label
        # The status bar shows "29/30 fps: SSH session" (the cap, and why when it is not the
        # local default)
        self.fps_cap = options.fps
        self.fps_reason = options.fps_reason.partition(": ")[2]
        # Without a meter nothing is measured, and the link is never behind.
        self.meter = options.meter or LinkMeter(options.fps)
        self._status_gate = StatusGate()
        self._skips = (time.monotonic(), 0)  # (when, meter.skipped) at the last look
        self._behind = False
        self.exit_after = options.exit_after
        self.export_dir = Path(options.export_dir)
        self.export_size = options.export_size
        self.turntable_frames = options.turntable_frames
        self.turntable_size = options.turntable_size
        self.stats = Stats()
        self.stopped_at: float | None = None
        self._initial_camera = copy.deepcopy(scene.camera)
        self._show_panel = options.show_panel
        self._tty_fd = options.tty_fd
        self._tty_attrs = _tty_attrs(options.tty_fd)  # before the driver makes it raw
        self._failing: set[str] = set()  # shaders that failed since the last frame drawn
        # markup=False here and in the labels below: they show plugin and file names, whose
        # "[" must stay a "[" (Textual would parse "[bold]" as a style and drop it)
        self.status = Static(id="status", markup=False)
        self.titles = (Label(id="left-label", markup=False),  # the shaders' titles, compare mode
                       Label(id="right-label", markup=False))
        self._ao_error: str | None = None  # the AO plugin failure last told
        self.view = ShadedView(id="view", mode=options.color_mode, bits=options.bits,
                               fps=options.fps,
                               clock=Clock(options.start_time, time.monotonic(),
                                           not options.paused),
                               aspect=self._pixel_aspect, link_ready=self.meter.ready,
                               graphics=options.graphics, cell_pixels=self._cell_pixels)
        self.panel = Panel(scene, self.models, shader=self.shaders[0], id="panel",
                           pixels=None if options.graphics.name == HALF_BLOCKS
                           else options.graphics.label)

    # layout --------------------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        with Horizontal(id="main"):
            with Vertical(id="viewport"):
                with Horizontal(id="compare-bar"):
                    yield from self.titles
                yield self.view
            yield self.panel
        yield self.status
        yield Static(id="too-small")
        yield Footer()

    def on_mount(self) -> None:
        self.view.focus()
        self.set_class(self._show_panel, "-panel")
        if isinstance(self.screen, _ViewerScreen):
            self.screen.check_size()
        self._redraw()
        self.set_interval(STATUS_PERIOD, self._update_status)
        self._update_status()
        for error in discover()[1]:
            self.notify(safe_text(error), title="shading plugin", severity="warning", timeout=8,
                        markup=False)
        if self.exit_after is not None:  # counted from the first frame (see _frame_shown)
            self._exit_timer = self.set_timer(self.exit_after + FIRST_FRAME_GRACE, self._stop)
        self._warm_kernels()
        self._check_occlusion()
        if self.recovery is not None and self.recovery.exists():
            self.push_screen(RecoverScreen(self.recovery.describe()), self._recover)

    @work(thread=True, exclusive=True, group="warm")
    def _warm_kernels(self) -> None:
        """Load (or compile) every shader's kernels now, so a later key press is instant;
        the current shader first, as the render thread needs it for the first frame.

        Each check runs in a daemon thread of its own, holding only its own pass's lock: a
        plugin that never returns is given up on after `hang_seconds` of running (compiling
        apart), reported, and left to spin; this worker always ends, so quitting never waits
        on it (Textual's thread workers are joined at exit, daemon threads are not)."""
        from termphong.renderer.kernels import current_run, pass_for

        worker = get_current_worker()
        for model in sorted(self.models, key=lambda m: m is not self.drawing[0]):
            check = pass_for(model)  # each model's own (illuminate, stage) pass
            if check.checked or check.broken is not None:
                continue
            failed: list[BaseException] = []
            thread = threading.Thread(target=_check, args=(check, failed), daemon=True,
                                      name=f"termphong-check-{model.name}")
            thread.start()
            while thread.is_alive() and not worker.is_cancelled:
                thread.join(WATCH_PERIOD)
                run = current_run(thread)
                if run is not None and run[0] >= self.view.hang_seconds:
                    failed.append(ShaderError(str(check.mark_hung(self.view.hang_seconds))))
                    break
            if worker.is_cancelled:
                return
            for exc in failed:  # notify is thread-safe and never waits on a closing app
                self.notify(safe_text(exc), title="shading plugin", severity="warning",
                            timeout=8, markup=False)

    def _check_occlusion(self) -> None:
        """Say once why the scene's AO method is not drawn (unknown, or a broken plugin);
        the scene keeps its value, so saving does not drop it."""
        for error in occlusion.discover()[1]:
            self.notify(safe_text(error), title="occlusion plugin", severity="warning",
                        timeout=8, markup=False)
        try:
            occlusion.get_method(self.scene.ambient_occlusion.method)
        except SceneError as exc:
            self.notify(f"{safe_text(exc)}; drawn without it", title="ambient occlusion",
                        severity="warning", timeout=8, markup=False)

    def _pixel_aspect(self) -> float:
        if self.is_headless or self._tty_fd is None:
            return 1.0
        from termphong.tui.view import pixel_aspect_of_tty

        return pixel_aspect_of_tty(self._tty_fd)

    def _cell_pixels(self) -> tuple[int, int] | None:
        from termphong.terminal.presenters import cell_pixels_of_tty

        return None if self.is_headless else cell_pixels_of_tty(self._tty_fd)

    def get_default_screen(self) -> Screen:
        return _ViewerScreen()

    # shaders -------------------------------------------------------------------------------

    @property
    def shaders(self) -> list[str]:
        """The names of the models drawn (left, right): for labels, the panel and saving."""
        return [m.name for m in self.drawing]

    def _model(self, name: str) -> ShadingModel:
        """The offered model called `name` (a name picked in the panel or saved in the scene);
        the first offered one if this installation lacks it."""
        return next((m for m in self.models if m.name == name), self.models[0])

    def _compare_partner(self, left: ShadingModel) -> ShadingModel:
        names = [m.name for m in self.models]
        for name in (COMPARE_DEFAULT[1], COMPARE_DEFAULT[0], *names):
            if name in names and name != left.name:
                return self._model(name)
        return left

    def _redraw(self) -> None:
        """Hand the view a copy of the scene as it is now (nothing once the app has closed: a
        status tick may still come, when some detail chain gets ready)."""
        if not self.view.is_attached:
            return
        shown = self.drawing if self.compare else self.drawing[:1]
        self.view.show(self.scene, tuple(shown))
        left, right = self.titles
        left.update(f"◀ {safe_text(self.drawing[0].title)}")
        right.update(f"{safe_text(self.drawing[1].title)} ▶")
        self._update_status()

    def set_shader(self, model: ShadingModel, index: int = 0) -> None:
        self.drawing[index] = model
        if index == 0 and self.drawing[1].name == self.drawing[0].name and not self.compare:
            self.drawing[1] = self._compare_partner(self.drawing[0])
        self._redraw()
        self.panel.show_shader(self.shaders[0])

    def action_shader(self, index: int) -> None:
        """1..9 pick a shader in `termphong shaders` order (the left half in compare mode)."""
        if index < len(self.models):
            self.set_shader(self.models[index])

    def action_next_shader(self, step: int = 1) -> None:
        self._cycle(0, step)

    def action_right_shader(self, step: int) -> None:
        if not self.compare:
            self.action_compare()
        self._cycle(1, step)

    def _cycle(self, index: int, step: int) -> None:
        names = [m.name for m in self.models]
        name = self.drawing[index].name
        i = names.index(name) if name in names else 0
        self.set_shader(self.models[(i + step) % len(names)], index)

    def action_compare(self) -> None:
        self.compare = not self.compare
        if self.compare and set(self.shaders[:1]) <= set(COMPARE_DEFAULT) and all(
                n in [m.name for m in self.models] for n in COMPARE_DEFAULT):
            self.drawing = [self._model(n) for n in COMPARE_DEFAULT]  # Phong | Blinn, as the report
        self.query_one("#viewport").set_class(self.compare, "-compare")
        self._redraw()
        self.panel.show_shader(self.shaders[0])

    @on(ShadedView.Failed)
    def _shader_failed(self, message: ShadedView.Failed) -> None:
        problem = mesh_problem(self.scene)
        if problem is not None:  # no shader draws a broken file: keep this one, say which file
            self.notify(safe_text(problem), title="mesh failed", severity="error", timeout=8,
                        markup=False)
            return
        self._failing.add(message.shader)
        fallback = self._good[message.index]
        if fallback.name in self._failing:  # never back to one that failed since: no ping-pong
            fallback = next((m for m in self.models if m.name not in self._failing), fallback)
        if fallback.name in self._failing:
            self.notify(safe_text(f"{message.shader}: {message.error}. No shader draws this "
                                  "scene."), title="shader failed", severity="error", timeout=8,
                        markup=False)
            return
        self.notify(safe_text(f"{message.shader}: {message.error}. Back to {fallback.name}."),
                    title="shader failed", severity="error", timeout=8, markup=False)
        self.drawing[message.index] = fallback
        self._redraw()
        self.panel.show_shader(self.shaders[0])

    @on(ShadedView.FrameShown)
    def _frame_shown(self, message: ShadedView.FrameShown) -> None:
        if self.exit_after is not None and not self.stats.frames:
            # --exit-after S runs S seconds of frames, however long a cold start or a busy
            # machine took to show the first one
            self._exit_timer.stop()
            self._exit_timer = self.set_timer(self.exit_after, self._stop)
        self.stats.add(message.frame)
        error = message.frame.ao_error
        if error is not None and error != self._ao_error:  # said once per failure
            self.notify(f"{safe_text(error)}; drawn without AO", title="ambient occlusion",
                        severity="error", timeout=8, markup=False)
        self._ao_error = error
        self._failing.clear()
        for i, model in enumerate(message.frame.state.shaders):
            self._good[i] = model

    # camera --------------------------------------------------------------------------------

    def _camera(self, cam: Camera) -> None:
        self.scene.camera = cam
        self._redraw()
        if self._show_panel:  # a hidden panel catches up when it is shown
            self.panel.sync_from_scene(self.scene)

    def action_fly(self, right: float, up: float, forward: float) -> None:
        self._camera(fly(self.scene.camera, right, up, forward))

    def action_orbit(self, yaw: float, pitch: float) -> None:
        self._camera(orbit(self.scene.camera, yaw, pitch))

    def action_zoom(self, steps: int) -> None:
        self._camera(zoom(self.scene.camera, steps))

    @on(ShadedView.Orbit)
    def _drag(self, message: ShadedView.Orbit) -> None:
        # The scene follows the mouse, so the eye moves the other way.
        self.action_orbit(-message.dx * DRAG_DEGREES[0], message.dy * DRAG_DEGREES[1])

    @on(ShadedView.Zoom)
    def _wheel(self, message: ShadedView.Zoom) -> None:
        self.action_zoom(message.steps)

    def action_reset_view(self) -> None:
        self._camera(copy.deepcopy(self._initial_camera))

    def action_pause(self) -> None:
        self.view.paused = not self.view.paused
        self._update_status()

    def action_graphics(self) -> None:
        """g: between the pixel presenter chosen at start and half-blocks; the link's byte
        budget follows (over SSH 4 MB/s for pixels, 1 MB/s or 300 KB/s for half-blocks)."""
        from termphong.terminal.presenters import HALFBLOCKS, GraphicsChoice

        start = self.options.graphics
        if start.name == HALFBLOCKS:
            self.notify(safe_text(f"half-blocks only: {start.reason}"), title="graphics",
                        markup=False)
            return
        pixels = self.view.graphics.name != HALFBLOCKS
        choice = (GraphicsChoice(HALFBLOCKS, "g", budget=self.options.halfblocks_budget)
                  if pixels else start)
        self.meter.set_budget(choice.budget)
        self.view.set_graphics(choice)
        self.panel.show_presenter(not pixels)
        self._update_status()

    def action_focus_view(self) -> None:
        self.view.focus()

    # ambient occlusion ---------------------------------------------------------------------

    def action_occlusion_method(self) -> None:
        """o: the next ambient occlusion method ("off", then the plugins'), as the panel's
        AO section picks it (an edit: ctrl+s saves it)."""
        names = occlusion.names()
        method = self.scene.ambient_occlusion.method
        i = names.index(method) if method in names else -1
        self.scene.ambient_occlusion.method = names[(i + 1) % len(names)]
        self.panel.sync_from_scene(self.scene)
        self.scene_edited()

    def action_occlusion_only(self) -> None:
        """O: the ambient occlusion term alone, as grey (white: open), or the picture again."""
        self.view.ao_only = not self.view.ao_only
        if self.view.ao_only and self.scene.ambient_occlusion.method == "off":
            self.notify("ambient occlusion is off: o picks a method", title="AO term")
        self._update_status()

    # the side panel ------------------------------------------------------------------------

    def action_toggle_panel(self) -> None:
        self._show_panel = not self._show_panel
        self.set_class(self._show_panel, "-panel")
        if self._show_panel:
            self.panel.sync_from_scene(self.scene)
        else:
            self.view.focus()

    @on(SceneEdited)
    def _panel_edited(self) -> None:
        self.scene_edited()

    @on(ShaderPicked)
    def _panel_picked(self, message: ShaderPicked) -> None:
        self.set_shader(self._model(message.name))

    @on(PresenterPicked)
    def _panel_presenter(self, message: PresenterPicked) -> None:
        if message.pixels != (self.view.graphics.name != HALF_BLOCKS):
            self.action_graphics()  # what g does

    def scene_edited(self) -> None:
        """Call after editing `self.scene` in place (what the panel's SceneEdited says)."""
        self.dirty = True
        self._redraw()

    # export and save -----------------------------------------------------------------------

    def action_export(self) -> None:
        frame = self.view.frame
        if frame is None:
            self.notify("nothing to export yet: no frame has been drawn", severity="warning")
            return
        self._export(frame)

    @work(thread=True, exclusive=False, group="export")
    def _export(self, frame: Frame) -> None:
        """Render the shown state again (left shader), at view size and at --export-size,
        with the scene's ambient occlusion refined to its goal (raytraced: the reference)."""
        state = frame.state
        with claimed(lambda taken: export_names(self.export_dir, self.export_size,
                                                taken=taken)) as (small, large):
            written: list[Path] = []
            try:  # both rendered before either is written: a failure leaves neither file
                images = [self._export_image(state, frame.time, w, h)
                          for w, h in (export_size(state), self.export_size)]
                for path, image in zip((small, large), images, strict=True):
                    save_image(image, path, shown_gamma(state))
                    written.append(path)
            except Exception as exc:  # a full disk or a bad folder must not end the session
                for path in written:
                    path.unlink(missing_ok=True)
                self.notify(f"export failed, nothing written: {safe_text(exc)}",
                            severity="error", markup=False)
                return
        self.notify(f"{safe_text(small)}\n{safe_text(large)}", title="exported", markup=False)

    def _export_image(self, state: ViewState, t: float, width: int,
                      height: int) -> np.ndarray:
        """One exported image of `state`, its AO converged; a converging method's progress
        is shown (notify is thread-safe) every quarter of its goal."""
        ao = _export_occlusion(state.scene)
        said = [-1]  # the last quarter of the goal told: the first step is told at once

        def progress(done: int, goal: int) -> None:
            quarter = 4 * done // max(goal, 1)
            if quarter > said[0] and done < goal:
                said[0] = quarter
                self.notify(f"{width}x{height}: AO {done}/{goal} spp", title="exporting",
                            timeout=2)

        return render_part(state.scene, width, height, state.shaders[0], t, ao=ao,
                           ao_only=state.ao_only, converged=True, progress=progress)[0]

    def action_turntable(self) -> None:
        frame = self.view.frame
        if frame is None:
            self.notify("nothing to export yet: no frame has been drawn", severity="warning")
            return
        w, h = self.turntable_size or export_size(frame.state)
        if self.turntable_frames * w * h * 3 > MAX_ANIMATION_BYTES:
            self.notify(f"{self.turntable_frames} frames at {w}x{h} exceed "
                        f"{MAX_ANIMATION_BYTES / 1e9:g} GB", title="no turntable", severity="error")
            return
        self._export_turntable(frame, (w, h))

    @work(thread=True, exclusive=False, group="export")
    def _export_turntable(self, frame: Frame, size: tuple[int, int]) -> None:
        """One camera turn of the shown state (left shader) as a looping GIF, which plays
        anywhere; scene time steps at TURNTABLE_FPS if the view is playing, else stands."""
        name = datetime.now().strftime("termphong-%Y%m%d-%H%M%S.gif")
        with claimed(lambda taken: (_free(self.export_dir / name, taken),)) as (path,):
            self._write_turntable(frame, size, path)

    def _write_turntable(self, frame: Frame, size: tuple[int, int], path: Path) -> None:
        """Render and write the turntable to `path`, a name claimed for it."""
        state, n, worker = frame.state, self.turntable_frames, get_current_worker()
        step = 1.0 / TURNTABLE_FPS if state.clock.playing else 0.0
        # notify is thread-safe, and unlike call_from_thread never waits on a closing app
        self.notify(f"{n} frames at {size[0]}x{size[1]}: {safe_text(path.name)}",
                    title="turntable", markup=False)

        ao = _export_occlusion(state.scene)  # one for every frame: a BVH is built once

        def frames():
            for i in range(n):
                if worker.is_cancelled:  # the app is closing: stop, leave no file
                    raise WorkerCancelled()
                scene = dataclasses.replace(state.scene,
                                            camera=turntable(state.scene.camera, i / n))
                image, _ = render_part(scene, *size, state.shaders[0], frame.time + i * step,
                                       ao=ao, ao_only=state.ao_only, converged=True)
                yield to_rgb8(image, shown_gamma(state))
                if (i + 1) % max(1, n // 4) == 0 and i + 1 < n:
                    self.notify(f"frame {i + 1}/{n}", title="turntable", timeout=2)

        try:
            save_animation(frames(), path, TURNTABLE_FPS)
        except WorkerCancelled:
            return
        except Exception as exc:  # a full disk or a bad folder must not end the session
            self.notify(f"turntable failed: {safe_text(exc)}", severity="error", markup=False)
            return
        self.notify(safe_text(path), title="exported", markup=False)

    def action_save(self) -> None:
        target = save_target(self.scene, self.export_dir)
        scene = dataclasses.replace(self.scene, shader=self.shaders[0])
        try:
            save_scene(scene, target)
        except SceneError as exc:
            self.notify(safe_text(exc), title="not saved", severity="error", timeout=8,
                        markup=False)
            return
        self.scene.path = target.resolve()
        self.scene.shader = self.shaders[0]
        self.dirty = False
        self.notify(safe_text(target), title="saved", markup=False)

    # quitting ------------------------------------------------------------------------------

    async def action_quit(self) -> None:
        if not self.dirty:
            self._stop()
            return

        def answer(choice: str | None) -> None:
            if choice == "save":
                self.action_save()
                if not self.dirty:
                    self._stop()
            elif choice == "quit":
                self._stop()

        self.push_screen(ConfirmQuit(), answer)

    def action_help(self) -> None:
        self.push_screen(HelpScreen(self.help_rows()))

    def help_rows(self) -> list[tuple[str, str]]:
        rows = []
        for b in self.BINDINGS:
            assert isinstance(b, Binding)
            keys = b.key_display or ", ".join(
                self.get_key_display(Binding(k, "")) for k in b.key.split(","))
            if b.action.startswith("shader("):
                if b.key == "1":
                    names = safe_text(", ".join(f"{i + 1} {m.name}"
                                                for i, m in enumerate(self.models[:9])))
                    rows.append(("1 .. 9", f"Pick a shader ({names})"))
            else:
                rows.append((keys, b.description))
        return rows + list(self.EXTRA_HELP)

    def _stop(self) -> None:
        self.stopped_at = time.monotonic()
        threading.Thread(target=self._exit_if_stuck, daemon=True, name="termphong-exit").start()
        self.exit(0)

    # signals and recovery ------------------------------------------------------------------

    def on_load(self) -> None:
        """Catch the signals that end a process before the terminal enters application mode:
        their default action would leave it in the alternate screen, cursor hidden, mouse on."""
        loop = asyncio.get_running_loop()
        for signum in (signal.SIGINT, *TERMINATING):
            try:
                loop.add_signal_handler(signum, self.end_by_signal, signum)
            except (ValueError, RuntimeError):  # not the main thread: Python cannot catch them
                return

    def end_by_signal(self, signum: int) -> None:
        """End the session as `q` would, without the unsaved-edits question: the edits go to
        the recovery file instead (never silently over the scene). Exit status 128 + signum."""
        if self.ended_by is not None:
            return
        self.ended_by = signum
        self.exit_note = f"termphong: stopped by {signal.Signals(signum).name}"
        if self.dirty:
            self.exit_note += "; " + self._keep_edits()
        if not self.is_headless:
            watchdog = threading.Timer(SIGNAL_GRACE, self._force_end, (128 + signum,))
            watchdog.daemon = True
            watchdog.start()
        self.stopped_at = time.monotonic()
        self.exit(128 + signum, return_code=128 + signum)

    def _keep_edits(self) -> str:
        if self.recovery is None:
            return "the unsaved edits are lost (no recovery file in this session)"
        try:
            self.recovery.keep(dataclasses.replace(self.scene, shader=self.shaders[0]))
        except (SceneError, OSError) as exc:
            return f"the unsaved edits are lost: {exc}"
        where = self.recovery.origin or "the default scene"
        return (f"the unsaved edits are kept in {self.recovery.path}; the next start on "
                f"{where} offers them")

    def _force_end(self, status: int) -> None:
        """The last resort when a signalled session does not end (a plugin that never returns
        holds it): restore the terminal by hand and leave."""
        if self._tty_fd is not None:
            try:
                os.write(self._tty_fd, RESTORE_TERMINAL.encode())
                if self._tty_attrs is not None:
                    import termios

                    termios.tcsetattr(self._tty_fd, termios.TCSANOW, self._tty_attrs)
            except OSError:  # the terminal is gone (SIGHUP): nothing left to restore
                pass
        try:
            os.write(2, f"{self.exit_note} (forced after {SIGNAL_GRACE:g} s)\n".encode())
        except OSError:
            pass
        os._exit(status)

    def _recover(self, restore: bool | None) -> None:
        """The start-up answer about kept edits: restore them into the scene, or discard them."""
        assert self.recovery is not None
        if restore:
            try:
                kept = self.recovery.load()
            except SceneError as exc:  # the file stays where it is, for a look by hand
                self.notify(safe_text(exc), title="edits not restored", severity="error",
                            timeout=8, markup=False)
                return
            for f in dataclasses.fields(Scene):  # in place: the panel edits this very object
                setattr(self.scene, f.name, getattr(kept, f.name))
            self.set_shader(self._model(kept.shader))
            self.panel.sync_from_scene(self.scene)
            self.scene_edited()
            self.notify("ctrl+s saves them", title="edits restored")
        self.recovery.discard()

    def _exit_if_stuck(self) -> None:
        """`q` always exits. Python waits at exit for every Textual thread worker (an export,
        say), and one stuck in a plugin kernel never ends: EXIT_GRACE after quitting, once the
        terminal is restored, end the process if such a thread is still there."""
        from termphong.renderer.kernels import current_run

        done = threading.Event()
        done.wait(EXIT_GRACE)
        while self.is_running:
            done.wait(WATCH_PERIOD)
        runs = [current_run(t) for t in threading.enumerate() if not t.daemon]
        if any(run is not None and run[0] >= self.view.hang_seconds for run in runs):
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(self.return_code or 0)

    # status bar ----------------------------------------------------------------------------

    def status_text(self) -> str:
        """Shader, fps and its cap, output rate, colour mode, then the last frame's costs.

        Every figure settles while the view is idle (paused shows "PAUSED", not a falling fps;
        the rate is in whole KB/s), so an idle status line stops changing.
        """
        frame = self.view.frame
        names = safe_text(" | ".join(self.shaders if self.compare else self.shaders[:1]))
        if self.view.paused:
            fps = "PAUSED"
        elif frame is not None and not frame.state.moving:
            fps = "still (nothing spins: drawn once per change)"
        else:
            fps = f"{self.stats.fps():.0f}/{self.fps_cap:g} fps"
            fps += f": {self.fps_reason}" if self.fps_reason else ""
        parts = [names, fps, self._link_text(), self.color_reason]
        if frame is not None and frame.ao_status:
            parts.append(frame.ao_status + (" (term alone)" if frame.state.ao_only else ""))
        if self.dirty:
            parts.append("edited")
        if frame is not None:  # last: the first to be cut off in a narrow terminal
            parts += [f"render {frame.render_ms:.1f} ms", f"encode {frame.encode_ms:.1f} ms",
                      triangles_text(frame)]
        parts.append(self.view.presenter_label)  # "kitty 960x640: why"
        return safe_text(" │ ".join(parts))  # mesh file names (detail), reasons from the env

    def _link_text(self) -> str:
        """The measured output rate, and "(link behind)" while the render thread spent more
        than BEHIND of the time since the last look waiting for the link. (LinkMeter.status
        flags any byte still in flight, which every frame is for a moment: it would flicker.)
        """
        now = time.monotonic()
        then, before = self._skips
        if now - then >= STATUS_PERIOD:
            waited = (self.meter.skipped - before) * LINK_POLL  # one poll per skip
            self._behind = waited > BEHIND * (now - then)
            self._skips = (now, self.meter.skipped)
        rate = format_rate(self.meter.rate(now))
        return f"{rate} (link behind)" if self._behind else rate

    def _update_status(self) -> None:
        """Repaint the status bar only when its text changed: each repaint costs bytes.
        (It also notices a mesh's detail chain becoming ready: a still view is redrawn.)"""
        building = bool(lod.progress())
        if self._building_detail and not building:
            self._building_detail = False
            self._redraw()  # which comes back here
            return
        self._building_detail = building
        text = self.status_text()
        if self._status_gate.changed(text):
            self.status.update(text)
