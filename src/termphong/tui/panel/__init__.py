"""The side panel: pick the shader and edit materials, lights, the view and ambient occlusion,
live. The editors change the `Scene` they were given in place (data flows one way: panel ->
scene -> next frame) and only the panel's own messages leave it, so the app needs to know
nothing of the editors inside.
"""

from __future__ import annotations

from collections.abc import Sequence

from textual import on
from textual.app import ComposeResult
from textual.containers import VerticalScroll
from textual.widgets import Collapsible

from termphong.scene import Scene
from termphong.shading import ShadingModel
from termphong.tui.panel.editor import (
    Choice,
    PresenterPicked,
    SceneEdited,
    ShaderPicked,
    merge_colour,
)
from termphong.tui.panel.light_editor import LightEditor
from termphong.tui.panel.material_editor import MaterialEditor, nearest_preset
from termphong.tui.panel.occlusion_settings import OcclusionSettings
from termphong.tui.panel.scalars import SCALARS, position_limit
from termphong.tui.panel.shader_list import ShaderList
from termphong.tui.panel.view_settings import ViewSettings
from termphong.tui.probe import ProbeReport

__all__ = [
    "SCALARS",
    "Choice",
    "LightEditor",
    "MaterialEditor",
    "OcclusionSettings",
    "Panel",
    "PresenterPicked",
    "SceneEdited",
    "ShaderList",
    "ShaderPicked",
    "ViewSettings",
    "merge_colour",
    "nearest_preset",
    "position_limit",
]


class Panel(VerticalScroll, can_focus=False):
    """A vertically scrolling column of editors for a Scene: shader, object, lights, scene,
    ambient occlusion.

    Every edit posts `SceneEdited`, so the app can render again. Picking a shader posts
    `ShaderPicked`; the app owns the current shader and reports changes made elsewhere back
    with `show_shader`. Where the terminal draws pixels, picking the presenter posts
    `PresenterPicked` (`show_presenter` reports a switch made with g). The child widgets' own
    messages stop in the editor that holds them.
    """

    DEFAULT_CSS = """
    Panel {
        width: 40;
        height: 1fr;
        background: $surface;
        scrollbar-size-vertical: 1;
        scrollbar-gutter: stable;

        & > Collapsible {
            padding: 0;
            & > Contents { padding: 0 1 1 1; }
        }
        & .field {
            width: 1fr;
            margin-top: 1;
            color: $foreground-muted;
        }
        & .note { width: 1fr; color: $text-warning; }
        & Vertical { height: auto; }
        & .row { height: auto; width: 1fr; }
        & Select { width: 1fr; }
        & .row > Button { width: auto; min-width: 3; margin-left: 1; }
        & RadioSet.inline {
            layout: horizontal;
            & > RadioButton { width: auto; margin-right: 1; }
        }
        & RadioSet#kind {  /* a mesh file's fourth mode, "file", goes on a second row */
            layout: grid;
            grid-size: 3;
            grid-columns: 12 9 12;  /* as the one row of preset, mix and custom was */
            grid-rows: 1;
            height: auto;
        }
        & ColorEditor { margin-top: 1; }
        & ContentSwitcher { height: auto; }
        & #lamp { width: auto; }
        & #shininess { margin-top: 1; }
    }
    """

    SceneEdited = SceneEdited
    ShaderPicked = ShaderPicked
    PresenterPicked = PresenterPicked

    def __init__(
        self,
        scene: Scene,
        models: Sequence[ShadingModel],
        *,
        shader: str,
        pixels: str | None = None,
        id: str | None = "panel",
        classes: str | None = None,
    ) -> None:
        """Initialise the panel.

        Args:
            scene: The scene to edit in place.
            models: The shading models to offer, in `termphong shaders` order.
            shader: The name of the shader in use.
            pixels: The terminal's pixel presenter ("kitty", "sixel"), in use at first;
                None: half-blocks only, and no presenter choice.
            id: The ID of the widget in the DOM.
            classes: The CSS classes of the widget.
        """
        super().__init__(id=id, classes=classes)
        self.scene = scene
        self.shader_list = ShaderList(models, shader)
        self.material_editor = MaterialEditor(scene)
        self.light_editor = LightEditor(scene)
        self.view_settings = ViewSettings(scene, pixels=pixels)
        self.occlusion_settings = OcclusionSettings(scene)
        self.probe_report = ProbeReport()
        self._probed_pixel: tuple[int, int] | None = None
        self._probe_section = Collapsible(title="Probe", collapsed=False, id="probe-section")
        self._probe_section.display = False  # i or a click shows it

    @property
    def shader(self) -> str:
        """The name of the shader marked as in use."""
        return self.shader_list.current

    def sync_from_scene(self, scene: Scene) -> None:
        """Show `scene` (a new one, or the same one edited elsewhere) without posting anything.

        The picked object and light stay picked where they still exist.
        """
        self.scene = scene
        for editor in (self.material_editor, self.light_editor, self.view_settings,
                       self.occlusion_settings):
            editor.sync_from_scene(scene)
        self._show_lights_title()

    def show_shader(self, name: str) -> None:
        """Mark `name` as the shader in use (picked elsewhere) without posting ShaderPicked."""
        self.shader_list.current = name

    def show_probe(self, report: dict | None) -> None:
        """The numbers behind the pinned pixel, in a section at the top that shows only while a
        probe is pinned (scrolled into view when it lands on a new pixel), or none."""
        self.probe_report.show(report)
        pixel = None if report is None else tuple(report["pixel"])
        moved, self._probed_pixel = pixel != self._probed_pixel, pixel
        section = self._probe_section  # kept, not queried: a report may come as the app closes
        section.display = report is not None  # no probe: no room taken from the editors
        if report is not None and moved and self.is_mounted:
            self.call_after_refresh(section.scroll_visible, animate=False, top=True)

    def show_presenter(self, pixels: bool) -> None:
        """Mark pixels or half-blocks as in use (g) without posting PresenterPicked."""
        self.view_settings.show_presenter(pixels)

    def compose(self) -> ComposeResult:
        with self._probe_section:
            yield self.probe_report
        with Collapsible(title="Shader", collapsed=False, id="shader-section"):
            yield self.shader_list
        with Collapsible(title="Object", collapsed=False, id="object-section"):
            yield self.material_editor
        with Collapsible(title=self._lights_title(), collapsed=False, id="lights-section"):
            yield self.light_editor
        with Collapsible(title="Scene", collapsed=False, id="scene-section"):
            yield self.view_settings
        with Collapsible(title="Ambient occlusion", collapsed=False, id="occlusion-section"):
            yield self.occlusion_settings

    def _lights_title(self) -> str:
        return f"Lights ({len(self.scene.lights)})"

    def _show_lights_title(self) -> None:
        if self.is_mounted:
            self.query_one("#lights-section", Collapsible).title = self._lights_title()

    @on(SceneEdited)
    def _scene_edited(self) -> None:
        self._show_lights_title()  # a light may have come or gone; the message goes on up

    # The sections' own messages stay inside the panel too.
    @on(Collapsible.Toggled)
    def _section_toggled(self, event: Collapsible.Toggled) -> None:
        event.stop()
