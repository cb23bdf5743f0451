"""The termphong viewer app: owns the Scene, turns keys into edits, hands copies to the view.

Data flows one way: keys, mouse and the side panel edit `self.scene` on the UI thread; the
app then gives the view a fresh copy (`ShadedView.show`), and the render thread draws that.
The actions live here; each other job has its module (shaders, export, status, lifecycle).
"""

from __future__ import annotations

import copy
import dataclasses
import time
from typing import Any

from textual import on
from textual.app import App, ComposeResult
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.timer import Timer
from textual.widgets import Footer, Static

from termphong import occlusion
from termphong.mesh import lod
from termphong.scene import Camera, Scene
from termphong.scene.camera import fly, orbit, zoom
from termphong.shading import ShadingModel
from termphong.shading.registry import discover
from termphong.terminal.link import LinkMeter
from termphong.terminal.presenters import HALFBLOCKS
from termphong.tui.equation import EquationActions
from termphong.tui.export import Exports
from termphong.tui.glide import TICK, Glide
from termphong.tui.help import HelpScreen
from termphong.tui.keys import KEYS, help_rows
from termphong.tui.lifecycle import Lifecycle
from termphong.tui.options import ViewerOptions
from termphong.tui.panel import Panel, PresenterPicked, SceneEdited, ShaderPicked
from termphong.tui.recovery import RecoverScreen, Recovery
from termphong.tui.screen import (
    CompareBar,
    ViewerScreen,
    cell_pixels,
    other_graphics,
    pixel_aspect,
    use_color_system,
)
from termphong.tui.shaders import ShaderChoice, shader_failed
from termphong.tui.status import STATUS_PERIOD, StatusBar
from termphong.tui.view import Clock, ShadedView, Stats
from termphong.tui.warmup import warm_up
from termphong.util.text import safe_text

DRAG_DEGREES = (1.0, 2.0)  # degrees per cell dragged (x, y: cells are about twice as tall)


class TermphongApp(EquationActions, App[int]):
    """`termphong [SCENE]`: the live view, the side panel, compare mode and export."""

    CSS_PATH = "app.tcss"
    ENABLE_COMMAND_PALETTE = False  # its ctrl+p and footer space are better spent on the view
    TITLE = "termphong"
    _building_detail = False  # a mesh's detail chain was being built at the last status look
    BINDINGS = KEYS

    def __init__(self, scene: Scene, options: ViewerOptions | None = None, *,
                 recovery: Recovery | None = None, **kwargs: Any) -> None:
        """`recovery`: where unsaved edits go when a signal ends the session, and what the
        start offers to restore (None: neither). `kwargs` go to Textual's App (run.py passes
        its metered `driver_class`)."""
        super().__init__(**kwargs)
        options = options or ViewerOptions()
        self.options = options
        self.color_mode = options.color_mode
        use_color_system(self.console, options.color_mode)
        self.scene = scene
        models = options.models
        self.choice = ShaderChoice(models if models is not None else
                                   list(discover()[0].values()), options.shader, scene.shader)
        self.dirty = False
        # Without a meter nothing is measured, and the link is never behind.
        self.meter = options.meter or LinkMeter(options.fps)
        self.stats = Stats()
        self._initial_camera = copy.deepcopy(scene.camera)
        self._moved_lights: dict[int, tuple[float, float, float]] = {}  # r puts them back
        self.glide = Glide()  # the orbit keys' turn still to make
        self._glide_timer: Timer | None = None
        self._show_panel = options.show_panel
        self._tty_fd = options.tty_fd
        self.lifecycle = Lifecycle(self, recovery=recovery, tty_fd=options.tty_fd,
                                   unsaved=self._unsaved, save=self._save,
                                   hang_seconds=lambda: self.view.hang_seconds)
        self.exports = Exports(self, options)
        # "29/30 fps: SSH session": the cap, and why when it is not the local default
        self.status = StatusBar(self.meter, fps_cap=options.fps,
                                fps_reason=options.fps_reason.partition(": ")[2],
                                colours=options.color_label, id="status")
        self.titles = CompareBar(id="compare-bar")
        self._ao_error: str | None = None  # the AO plugin failure last told
        self.view = ShadedView(id="view", mode=options.color_mode, bits=options.bits,
                               fps=options.fps,
                               clock=Clock(options.start_time, time.monotonic(),
                                           not options.paused),
                               aspect=lambda: pixel_aspect(self.is_headless, self._tty_fd),
                               link_ready=self.meter.ready, graphics=options.graphics,
                               cell_pixels=lambda: cell_pixels(self.is_headless, self._tty_fd,
                                                               options.graphics.reported_cell))
        self.panel = Panel(scene, self.models, shader=self.shaders[0], id="panel",
                           pixels=None if options.graphics.name == HALFBLOCKS
                           else options.graphics.label)

    # layout --------------------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        with Horizontal(id="main"):
            with Vertical(id="viewport"):
                yield self.titles
                yield self.view
            yield self.panel
        yield self.status
        yield Static(id="too-small")
        yield Footer()

    def on_load(self) -> None:
        self.lifecycle.catch_signals()

    def on_mount(self) -> None:
        self.view.focus()
        self.set_class(self._show_panel, "-panel")
        if isinstance(self.screen, ViewerScreen):
            self.screen.check_size()
        self._redraw()
        self.set_interval(STATUS_PERIOD, self.update_status)
        self.update_status()
        self.lifecycle.end_after(self.options.exit_after)
        warm_up(self, self.models, self.choice.drawing[0], self.view, self.scene)
        recovery = self.lifecycle.recovery
        if recovery is not None and recovery.exists():
            self.push_screen(RecoverScreen(recovery.describe()), self._recover)

    def get_default_screen(self) -> Screen:
        return ViewerScreen()

    # shaders -------------------------------------------------------------------------------

    @property
    def models(self) -> list[ShadingModel]:
        """The shading models offered, in `termphong shaders` order."""
        return self.choice.models

    @property
    def shaders(self) -> list[str]:
        """The names of the models drawn (left, right): for labels, the panel and saving."""
        return self.choice.names

    def _redraw(self) -> None:
        """Hand the view a copy of the scene as it is now (nothing once the app has closed: a
        status tick may still come, when some detail chain gets ready)."""
        if not self.view.is_attached:
            return
        self.view.show(self.scene, self.choice.shown)
        self.titles.show(self.choice.drawing[0].title, self.choice.drawing[1].title)
        self.update_status()

    def set_shader(self, model: ShadingModel, index: int = 0) -> None:
        self.choice.pick(model, index)
        self._redraw()
        self.panel.show_shader(self.shaders[0])

    def action_shader(self, index: int) -> None:
        """1..9 pick a shader in `termphong shaders` order (the left half in compare mode)."""
        if index < len(self.models):
            self.set_shader(self.models[index])

    def action_next_shader(self, step: int = 1) -> None:
        self.set_shader(self.choice.step(0, step), 0)

    def action_right_shader(self, step: int) -> None:
        if not self.choice.compare:
            self.action_compare()
        self.set_shader(self.choice.step(1, step), 1)

    def action_compare(self) -> None:
        self.choice.toggle_compare()
        self.query_one("#viewport").set_class(self.choice.compare, "-compare")
        self._redraw()
        self.panel.show_shader(self.shaders[0])

    @on(ShadedView.Failed)
    def _shader_failed(self, message: ShadedView.Failed) -> None:
        if shader_failed(self, self.choice, self.scene, message.index, message.shader,
                         message.error):
            self._redraw()
            self.panel.show_shader(self.shaders[0])

    @on(ShadedView.FrameShown)
    def _frame_shown(self, message: ShadedView.FrameShown) -> None:
        self.lifecycle.frame_shown(first=not self.stats.frames)
        self.stats.add(message.frame)
        error = message.frame.ao_error
        if error is not None and error != self._ao_error:  # said once per failure
            self.notify(f"{safe_text(error)}; drawn without AO", title="ambient occlusion",
                        severity="error", timeout=8, markup=False)
        self._ao_error = error
        self.choice.drew(message.frame.state.shaders)

    # camera --------------------------------------------------------------------------------

    def _camera(self, cam: Camera) -> None:
        self.scene.camera = cam
        self._redraw()
        if self._show_panel:  # a hidden panel catches up when it is shown
            self.panel.sync_from_scene(self.scene)

    def action_fly(self, right: float, up: float, forward: float) -> None:
        self._camera(fly(self.scene.camera, right, up, forward))

    def action_orbit(self, yaw: float, pitch: float) -> None:
        if self.pinned is not None and self.view.frame is not None:  # the arrows move the probe
            self.pinned = self.pinned.moved((yaw > 0) - (yaw < 0), (pitch < 0) - (pitch > 0),
                                            self.view.frame.state.pixels)
            self._inspect()
            return
        self.glide.add(yaw, pitch)
        self._glide_step()
        if self.glide.active and self._glide_timer is None:
            self._glide_timer = self.set_interval(TICK, self._glide_step)

    def _glide_step(self) -> None:
        """One display tick of the orbit keys' turn (tui/glide.py)."""
        yaw, pitch = self.glide.step()
        if yaw or pitch:
            self._camera(orbit(self.scene.camera, yaw, pitch))
        if not self.glide.active and self._glide_timer is not None:
            self._glide_timer.stop()
            self._glide_timer = None
        self.view.gliding = self.glide.active

    def action_zoom(self, steps: int) -> None:
        self._camera(zoom(self.scene.camera, steps))

    @on(ShadedView.Orbit)
    def _drag(self, message: ShadedView.Orbit) -> None:
        yaw, pitch = -message.dx * DRAG_DEGREES[0], message.dy * DRAG_DEGREES[1]
        if message.ctrl or self.light_drag:
            self._move_light(-yaw, -pitch)  # the light follows the mouse
            return
        # The scene follows the mouse, so the eye moves the other way.
        self.action_orbit(yaw, pitch)

    @on(ShadedView.Zoom)
    def _wheel(self, message: ShadedView.Zoom) -> None:
        self.action_zoom(message.steps)

    def action_reset_view(self) -> None:
        """r: the camera as it started, and the lights dragged put back."""
        self.glide.stop()
        for index, position in self._moved_lights.items():
            if index < len(self.scene.lights):
                self.scene.lights[index].position = position
        if self._moved_lights:
            self._moved_lights = {}
            self.panel.sync_from_scene(self.scene)
        self._camera(copy.deepcopy(self._initial_camera))

    def action_pause(self) -> None:
        self.view.paused = not self.view.paused
        self.update_status()

    def action_graphics(self) -> None:
        """g: between the pixel presenter chosen at start and half-blocks; the link's byte
        budget follows (over SSH 4 MB/s for pixels, 1 MB/s or 300 KB/s for half-blocks)."""
        start = self.options.graphics
        if start.name == HALFBLOCKS:
            self.notify(safe_text(f"half-blocks only: {start.reason}"), title="graphics",
                        markup=False)
            return
        choice = other_graphics(start, self.view.graphics, self.options.halfblocks_budget)
        self.meter.set_budget(choice.budget)
        self.view.set_graphics(choice)
        self.panel.show_presenter(choice.name != HALFBLOCKS)
        self.update_status()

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
        self.update_status()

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
        self.set_shader(self.choice.named(message.name))

    @on(PresenterPicked)
    def _panel_presenter(self, message: PresenterPicked) -> None:
        if message.pixels != (self.view.graphics.name != HALFBLOCKS):
            self.action_graphics()  # what g does

    def scene_edited(self) -> None:
        """Call after editing `self.scene` in place (what the panel's SceneEdited says)."""
        self.dirty = True
        self._redraw()

    # export and save -----------------------------------------------------------------------

    def action_export(self) -> None:
        self.exports.still(self.view.frame)

    def action_turntable(self) -> None:
        self.exports.turntable(self.view.frame)

    def action_save(self) -> None:
        self._save()

    def _save(self) -> bool:
        """Ctrl+s; True once nothing is left unsaved."""
        if self.exports.save(self.scene, self.shaders[0]):
            self.dirty = False
        return not self.dirty

    def _unsaved(self) -> Scene | None:
        """The scene as ctrl+s would save it, if it has unsaved edits."""
        return dataclasses.replace(self.scene, shader=self.shaders[0]) if self.dirty else None

    # quitting ------------------------------------------------------------------------------

    async def action_quit(self) -> None:
        self.lifecycle.quit()

    def action_help(self) -> None:
        self.push_screen(HelpScreen(help_rows(self, self.models)))

    def _recover(self, restore: bool | None) -> None:
        """The start-up answer about kept edits: restore them into the scene, or discard them."""
        kept = self.lifecycle.kept_edits(restore)
        if kept is None:
            return
        for f in dataclasses.fields(Scene):  # in place: the panel edits this very object
            setattr(self.scene, f.name, getattr(kept, f.name))
        self.set_shader(self.choice.named(kept.shader))
        self.panel.sync_from_scene(self.scene)
        self.scene_edited()
        self.notify("ctrl+s saves them", title="edits restored")

    # status bar ----------------------------------------------------------------------------

    def update_status(self) -> None:
        """Show the status bar what the app knows now (each entry repaints only on a change).
        It also notices a mesh's detail chain becoming ready: a still view is redrawn."""
        if self.probe_is_stale():
            self._inspect()  # the frame changed under the probe
        building = bool(lod.progress())
        if self._building_detail and not building:
            self._building_detail = False
            self._redraw()  # which comes back here
            return
        self._building_detail = building
        self.status.show(shaders=" | ".join(m.name for m in self.choice.shown),
                         paused=self.view.paused, fps=self.stats.fps(), frame=self.view.frame,
                         edited=self.dirty, presenter=self.view.presenter_label,
                         activity=self.view.activity, showing=self._showing())

