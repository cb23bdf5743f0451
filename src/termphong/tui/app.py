"""The termphong viewer app: owns the Scene, turns keys into edits, hands copies to the view.

Data flows one way: keys, mouse and the side panel edit `self.scene` on the UI thread; the
app then gives the view a fresh copy (`ShadedView.show`), and the render thread draws that.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from datetime import datetime
from pathlib import Path

import numpy as np
from pyglm import glm
from textual import on, work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer, Label, Static

from termphong.image import save_image
from termphong.plugins import discover
from termphong.scene import MESH_EXTENSIONS, Camera, Scene, SceneError, save_scene
from termphong.shading import ShadingModel
from termphong.terminal.colors import ColorMode
from termphong.terminal.link import LinkMeter, StatusGate, format_rate
from termphong.tui.help import ConfirmQuit, HelpScreen
from termphong.tui.view import (
    LINK_POLL,
    Clock,
    Frame,
    ShadedView,
    Stats,
    export_size,
    render_part,
)

try:  # the side panel is built in parallel; the app runs without it
    from termphong.tui.panel import Panel
except ImportError:  # pragma: no cover - depends on the checkout
    Panel = None  # type: ignore[assignment,misc]

MIN_SIZE = (30, 10)  # terminal columns, rows below which the view gives way to a message
FOV_RANGE = (5.0, 120.0)  # degrees: always renders, never inside-out
ORBIT_STEP = 5.0  # degrees per arrow press
DRAG_DEGREES = (1.0, 2.0)  # degrees per cell dragged (x, y: cells are about twice as tall)
COMPARE_DEFAULT = ("phong", "blinn")  # the report's Figure 3.1
STATUS_PERIOD = 0.5  # seconds between status bar refreshes (each costs bytes only on a change)
BEHIND = 0.25  # "link behind" once frames waited for the link this share of the time


# ------------------------------------------------------------------------------------------
# Camera navigation: pure functions on the Camera dataclass.


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


def _basis(cam: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, forward) unit vectors of the camera."""
    forward = _unit(np.subtract(cam.target, cam.position))
    right = _unit(np.cross(forward, cam.up))
    return right, np.cross(right, forward), forward


def _rotate(v: np.ndarray, axis: np.ndarray, degrees: float) -> np.ndarray:
    """v rotated about a unit axis (pyglm's rotate)."""
    r = glm.rotate(glm.dvec3(*v), math.radians(degrees), glm.dvec3(*axis))
    return np.array([r.x, r.y, r.z])


def _vec(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def fly(cam: Camera, right: float, up: float, forward: float) -> Camera:
    """Move eye and target together along the camera's axes (the original demo's keys)."""
    r, u, f = _basis(cam)
    distance = float(np.linalg.norm(np.subtract(cam.target, cam.position)))
    step = max(0.05, 0.04 * distance)
    d = step * (right * r + up * u + forward * f)
    return dataclasses.replace(cam, position=_vec(np.add(cam.position, d)),
                               target=_vec(np.add(cam.target, d)))


def orbit(cam: Camera, yaw: float, pitch: float) -> Camera:
    """Move the eye about the target: positive yaw to the right, positive pitch up (within
    +-89 degrees, so lookAt never degenerates)."""
    world_up = _unit(np.asarray(cam.up, dtype=float))
    offset = np.subtract(cam.position, cam.target)
    offset = _rotate(offset, world_up, yaw)
    length = float(np.linalg.norm(offset))
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, np.dot(offset, world_up) / length))))
    new = max(-89.0, min(89.0, elevation + pitch))
    axis = _unit(np.cross(world_up, offset))
    if np.linalg.norm(axis) > 0.5:
        offset = _rotate(offset, axis, -(new - elevation))
    return dataclasses.replace(cam, position=_vec(np.add(cam.target, offset)))


def zoom(cam: Camera, steps: int) -> Camera:
    """Each wheel step narrows (negative) or widens the field of view by 10 %, clamped."""
    fov = cam.fov * (1.1 ** steps)
    return dataclasses.replace(cam, fov=float(min(max(fov, FOV_RANGE[0]), FOV_RANGE[1])))


# ------------------------------------------------------------------------------------------
# Where files go.


def save_target(scene: Scene, fallback: Path) -> Path:
    """A scene file saves in place; a mesh (or a bundled scene) gets a new file beside it."""
    import termphong

    path = scene.path
    bundled = Path(termphong.__file__).parent / "scenes"
    if path is None:
        return _free(fallback / "scene.toml")
    if path.suffix.lower() in MESH_EXTENSIONS:
        return _free(path.with_suffix(".toml"))
    if path.parent == bundled.resolve():
        return _free(fallback / path.name)
    return path


def _free(path: Path) -> Path:
    """`path`, or `stem-2.toml`, `stem-3.toml`, ... if it is taken."""
    n = 2
    candidate = path
    while candidate.exists():
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
        n += 1
    return candidate


def export_names(folder: Path, size: tuple[int, int], now: datetime | None = None
                 ) -> tuple[Path, Path]:
    stamp = (now or datetime.now()).strftime("termphong-%Y%m%d-%H%M%S")
    view = _free(folder / f"{stamp}.png")
    return view, _free(folder / f"{view.stem}-{size[0]}x{size[1]}.png")


# ------------------------------------------------------------------------------------------
# The app.


class _ViewerScreen(Screen):
    """The default screen; the App never sees Resize (Textual stops it), the screen does."""

    def on_resize(self) -> None:
        self.app._check_size()


class TermphongApp(App[int]):
    """`termphong [SCENE]`: the live view, the side panel, compare mode and export."""

    CSS_PATH = "app.tcss"
    ENABLE_COMMAND_PALETTE = False  # its ctrl+p and footer space are better spent on the view
    TITLE = "termphong"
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
        Binding("ctrl+s", "save", "Save"),
        Binding("f2,backslash", "toggle_panel", "Panel"),
        Binding("escape", "focus_view", "Focus the view", show=False),
    ]
    EXTRA_HELP = [  # bindings that live on the view, and the mouse
        ("tab", "Next shader (left half in compare mode)"),
        ("mouse drag", "Orbit the target"),
        ("mouse wheel", f"Zoom (field of view {FOV_RANGE[0]:g}-{FOV_RANGE[1]:g} degrees)"),
    ]

    def __init__(self, scene: Scene, *, models: list[ShadingModel] | None = None,
                 shader: str | None = None, color_mode: str = "truecolor",
                 color_reason: str = "", bits: int = 8, fps: float = 60.0,
                 fps_reason: str = "", meter: LinkMeter | None = None,
                 exit_after: float | None = None, export_dir: str | Path = ".",
                 export_size: tuple[int, int] = (1920, 1080), paused: bool = False,
                 start_time: float = 0.0, show_panel: bool = False, tty_fd: int | None = None,
                 **kwargs) -> None:
        super().__init__(**kwargs)
        # Textual downgrades every style to its console's colour system, per colour and slowly:
        # make it the view's mode, so the view's already-quantised colours pass untouched.
        # (TEXTUAL_COLOR_SYSTEM is read when textual is imported, usually too early to set.)
        self.console._color_system = ColorMode(color_mode).system
        self.scene = scene
        self.models = models if models is not None else list(discover()[0].values())
        if not self.models:
            raise SceneError("no shading plugins are installed (termphong shaders lists them)")
        self.shaders = [self._model(shader or scene.shader).name, ""]
        self.shaders[1] = self._compare_partner(self.shaders[0])
        self._good = list(self.shaders)  # the last shaders that drew a frame
        self.compare = False
        self.dirty = False
        self.color_mode, self.color_reason = color_mode, color_reason or color_mode
        if color_mode == "truecolor" and bits < 8:
            self.color_reason += f", {bits} bits"
        # default_fps's reason, "30 fps cap: SSH session": the status bar shows "29/30 fps: SSH
        # session" (the cap, and why when it is not the local default)
        self.fps_cap = fps
        self.fps_reason = fps_reason.partition(": ")[2]
        # The output meter (run.py wires it into the driver); without one, nothing is measured
        # and the link is never behind.
        self.meter = meter or LinkMeter(fps)
        self._status_gate = StatusGate()
        self._skips = (time.monotonic(), 0)  # (when, meter.skipped) at the last look
        self._behind = False
        self.exit_after = exit_after
        self.export_dir = Path(export_dir)
        self.export_size = export_size
        self.stats = Stats()
        self.stopped_at: float | None = None
        self._initial_camera = copy.deepcopy(scene.camera)
        self._show_panel = show_panel and Panel is not None
        self._tty_fd = tty_fd
        self.status = Static(id="status")
        self.view = ShadedView(id="view", mode=color_mode, bits=bits, fps=fps,
                               clock=Clock(start_time, time.monotonic(), not paused),
                               aspect=self._pixel_aspect, link_ready=self.meter.ready)

    # layout --------------------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        with Horizontal(id="main"):
            with Vertical(id="viewport"):
                with Horizontal(id="compare-bar"):
                    yield Label(id="left-label")
                    yield Label(id="right-label")
                yield self.view
            if Panel is not None:
                yield Panel(self.scene, self.models, shader=self.shaders[0], id="panel")
        yield self.status
        yield Static(id="too-small")
        yield Footer()

    def on_mount(self) -> None:
        self.view.focus()
        self.set_class(self._show_panel, "-panel")
        self._check_size()
        self._redraw()
        self.set_interval(STATUS_PERIOD, self._update_status)
        self._update_status()
        for error in discover()[1]:
            self.notify(str(error), title="shading plugin", severity="warning", timeout=8)
        if self.exit_after is not None:
            self.set_timer(self.exit_after, self._stop)
        self._warm_kernels()

    @work(thread=True, exclusive=True, group="warm")
    def _warm_kernels(self) -> None:
        """Load (or compile) every shader's kernels now, so a later key press is instant;
        the current shader first, as the render thread needs it for the first frame."""
        from termphong.kernels import compile_check
        from termphong.plugins import UnknownShader

        for model in sorted(self.models, key=lambda m: m.name != self.shaders[0]):
            try:
                compile_check(model)
            except (UnknownShader, ImportError, OSError) as exc:
                self.call_from_thread(self.notify, str(exc), title="shading plugin",
                                      severity="warning", timeout=8)


    def _pixel_aspect(self) -> float:
        if self.is_headless or self._tty_fd is None:
            return 1.0
        from termphong.tui.view import pixel_aspect_of_tty

        return pixel_aspect_of_tty(self._tty_fd)

    def get_default_screen(self) -> Screen:
        return _ViewerScreen()

    def _check_size(self) -> None:
        width, height = self.size
        small = width < MIN_SIZE[0] or height < MIN_SIZE[1]
        self.screen.set_class(small, "-too-small")
        if small:
            self.query_one("#too-small", Static).update(
                f"The terminal is too small for the view: {width}x{height}; "
                f"it needs at least {MIN_SIZE[0]}x{MIN_SIZE[1]}. Make it larger, or press q.")

    # shaders -------------------------------------------------------------------------------

    def _model(self, name: str) -> ShadingModel:
        for m in self.models:
            if m.name == name:
                return m
        return self.models[0]

    def _compare_partner(self, left: str) -> str:
        names = [m.name for m in self.models]
        for name in (COMPARE_DEFAULT[1], COMPARE_DEFAULT[0], *names):
            if name in names and name != left:
                return name
        return left

    def _redraw(self) -> None:
        """Hand the view a copy of the scene as it is now."""
        shown = self.shaders if self.compare else self.shaders[:1]
        self.view.show(self.scene, tuple(self._model(n) for n in shown))
        self.query_one("#left-label", Label).update(f"◀ {self._model(self.shaders[0]).title}")
        self.query_one("#right-label", Label).update(f"{self._model(self.shaders[1]).title} ▶")
        self._update_status()

    def set_shader(self, name: str, index: int = 0) -> None:
        self.shaders[index] = self._model(name).name
        if index == 0 and self.shaders[1] == self.shaders[0] and not self.compare:
            self.shaders[1] = self._compare_partner(self.shaders[0])
        self._redraw()
        self._panel_call("show_shader", self.shaders[0])

    def action_shader(self, index: int) -> None:
        """1..9 pick a shader in `termphong shaders` order (the left half in compare mode)."""
        if index < len(self.models):
            self.set_shader(self.models[index].name)

    def action_next_shader(self, step: int = 1) -> None:
        self._cycle(0, step)

    def action_right_shader(self, step: int) -> None:
        if not self.compare:
            self.action_compare()
        self._cycle(1, step)

    def _cycle(self, index: int, step: int) -> None:
        names = [m.name for m in self.models]
        i = names.index(self.shaders[index]) if self.shaders[index] in names else 0
        self.set_shader(names[(i + step) % len(names)], index)

    def action_compare(self) -> None:
        self.compare = not self.compare
        if self.compare and set(self.shaders[:1]) <= set(COMPARE_DEFAULT) and all(
                n in [m.name for m in self.models] for n in COMPARE_DEFAULT):
            self.shaders = list(COMPARE_DEFAULT)  # opens as Phong | Blinn, as the report
        self.query_one("#viewport").set_class(self.compare, "-compare")
        self._redraw()
        self._panel_call("show_shader", self.shaders[0])

    @on(ShadedView.Failed)
    def _shader_failed(self, message: ShadedView.Failed) -> None:
        fallback = self._good[message.index]
        if fallback == message.shader:
            fallback = next((m.name for m in self.models if m.name != message.shader),
                            message.shader)
        self.notify(f"{message.shader}: {message.error}. Back to {fallback}.",
                    title="shader failed", severity="error", timeout=8)
        if fallback != message.shader:
            self.shaders[message.index] = fallback
            self._redraw()
            self._panel_call("show_shader", self.shaders[0])

    @on(ShadedView.FrameShown)
    def _frame_shown(self, message: ShadedView.FrameShown) -> None:
        self.stats.add(message.frame)
        for i, model in enumerate(message.frame.state.shaders):
            self._good[i] = model.name

    # camera --------------------------------------------------------------------------------

    def _camera(self, cam: Camera) -> None:
        self.scene.camera = cam
        self._redraw()
        if self._show_panel:  # a hidden panel catches up when it is shown
            self._panel_call("sync_from_scene", self.scene)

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

    def action_focus_view(self) -> None:
        self.view.focus()

    # the side panel ------------------------------------------------------------------------

    def action_toggle_panel(self) -> None:
        self._show_panel = Panel is not None and not self._show_panel
        self.set_class(self._show_panel, "-panel")
        if Panel is None:
            self.notify("the side panel is not installed in this build", severity="warning")
        elif self._show_panel:
            self._panel_call("sync_from_scene", self.scene)
        else:
            self.view.focus()

    def _panel_call(self, method: str, *args) -> None:
        if Panel is None:
            return
        for panel in self.query("#panel"):
            getattr(panel, method, lambda *a: None)(*args)

    def on_panel_scene_edited(self, message) -> None:
        self.dirty = True
        self._redraw()

    def on_panel_shader_picked(self, message) -> None:
        self.set_shader(message.name)

    def scene_edited(self) -> None:
        """Call after editing `self.scene` in place from code (what the panel's message does)."""
        self.on_panel_scene_edited(None)

    # export and save -----------------------------------------------------------------------

    def action_export(self) -> None:
        frame = self.view.frame
        if frame is None:
            self.notify("nothing to export yet: no frame has been drawn", severity="warning")
            return
        self._export(frame)

    @work(thread=True, exclusive=False, group="export")
    def _export(self, frame: Frame) -> None:
        """Render the shown state again (left shader), at view size and at --export-size."""
        state = frame.state
        small, large = export_names(self.export_dir, self.export_size)
        try:
            for path, (w, h) in ((small, export_size(state)), (large, self.export_size)):
                image, _ = render_part(state.scene, w, h, state.shaders[0], frame.time)
                save_image(image, path, state.scene.gamma)
        except Exception as exc:  # a full disk or a bad folder must not end the session
            self.call_from_thread(self.notify, f"export failed: {exc}", severity="error")
            return
        self.call_from_thread(self.notify, f"{small}\n{large}", title="exported")

    def action_save(self) -> None:
        target = save_target(self.scene, self.export_dir)
        scene = dataclasses.replace(self.scene, shader=self.shaders[0])
        try:
            save_scene(scene, target)
        except SceneError as exc:
            self.notify(str(exc), title="not saved", severity="error", timeout=8)
            return
        self.scene.path = target.resolve()
        self.scene.shader = self.shaders[0]
        self.dirty = False
        self.notify(str(target), title="saved")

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
                    names = ", ".join(f"{i + 1} {m.name}" for i, m in enumerate(self.models[:9]))
                    rows.append(("1 .. 9", f"Pick a shader ({names})"))
            else:
                rows.append((keys, b.description))
        return rows + list(self.EXTRA_HELP)

    def _stop(self) -> None:
        self.stopped_at = time.monotonic()
        self.exit(0)

    # status bar ----------------------------------------------------------------------------

    def status_text(self) -> str:
        """Shader, fps and its cap, output rate, colour mode, then the last frame's costs.

        Every figure settles while the view is idle (paused shows "PAUSED", not a falling fps;
        the rate is in whole KB/s), so an idle status line stops changing.
        """
        frame = self.view.frame
        names = " | ".join(self.shaders if self.compare else self.shaders[:1])
        if self.view.paused:
            fps = "PAUSED"
        elif frame is not None and not frame.state.moving:
            fps = "still (nothing spins: drawn once per change)"
        else:
            fps = f"{self.stats.fps():.0f}/{self.fps_cap:g} fps"
            fps += f": {self.fps_reason}" if self.fps_reason else ""
        parts = [names, fps, self._link_text(), self.color_reason]
        if self.dirty:
            parts.append("edited")
        if frame is not None:  # last: the first to be cut off in a narrow terminal
            parts += [f"render {frame.render_ms:.1f} ms", f"encode {frame.encode_ms:.1f} ms",
                      f"{frame.triangles:,} triangles"]
        return " │ ".join(parts)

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
        """Repaint the status bar only when its text changed: each repaint costs bytes."""
        text = self.status_text()
        if self._status_gate.changed(text):
            self.status.update(text)
