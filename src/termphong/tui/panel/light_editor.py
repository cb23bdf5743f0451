"""The Lights section of the side panel: pick, add and remove lights, and edit a light's
position, colours and lamp. Its sliders come from the one table of scalars (scalars.py);
what is its own is the list of lights, its buttons, the colour editors and the lamp.
"""

from __future__ import annotations

from textual import on
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Button, Checkbox, Select, Static

from termphong.scene import Light, Scene
from termphong.tui.color_editor import ColorEditor
from termphong.tui.panel.editor import NO_ITEM, Editor, merge_colour
from termphong.tui.panel.scalars import LIGHT_SCALARS, position_limit

PARTS = ("ambient", "diffuse", "specular")


class LightEditor(Editor):
    """The Lights section of the side panel. "Only this light" posts Solo: the view (not the
    scene) then shows the picked light's share of the equation alone."""

    class Solo(Message):
        def __init__(self, index: int | None) -> None:
            super().__init__()
            self.index = index  # None: every light

    def __init__(self, scene: Scene, *, id: str | None = "light-editors") -> None:
        super().__init__(scene, id=id)
        self.index = 0 if scene.lights else NO_ITEM

    @property
    def subject(self) -> Light | None:
        """The picked light, if the scene has any."""
        lights = self.scene.lights
        return lights[self.index] if 0 <= self.index < len(lights) else None

    def describe(self, what: str) -> str:
        return f"light {self.index + 1}: {what}"

    def sync_from_scene(self, scene: Scene) -> None:
        """Show `scene`; the picked light stays picked where it still exists."""
        self.index = min(max(self.index, 0), len(scene.lights) - 1)
        super().sync_from_scene(scene)

    def compose(self) -> ComposeResult:
        with Horizontal(classes="row"):
            yield self.picker("light", self._options(), self.index)
            yield Button("+ add", compact=True, id="add-light")
            yield Button("− remove", compact=True, id="remove-light")
        with Vertical(id="light-editor"):
            yield Static("position", classes="field")
            for row in LIGHT_SCALARS:
                yield self.scalar_slider(row)
            for part in PARTS:
                yield ColorEditor(label=part, id=f"light-{part}")
            yield Checkbox("show the lamp", compact=True, id="lamp")
            yield Checkbox("view only this light", compact=True, id="solo")
        yield Static("No lights: only the background shows.", classes="note", id="no-lights")

    def _options(self) -> list[tuple[str, int]]:
        return [(f"light {i + 1}", i) for i in range(len(self.scene.lights))] or [
            ("no lights", NO_ITEM)]

    def show(self) -> None:
        self.set_options(self.query_one("#light", Select), self._options(), self.index)
        light = self.subject
        self.query_one("#light-editor").display = light is not None
        self.query_one("#no-lights").display = light is None
        self.query_one("#remove-light", Button).disabled = light is None
        if light is None:
            return
        self.show_scalars()
        for part in PARTS:
            self.query_one(f"#light-{part}", ColorEditor).rgb = getattr(light, part)
        self.query_one("#lamp", Checkbox).value = light.lamp > 0

    @on(Select.Changed, "#light")
    def _light_picked(self, event: Select.Changed) -> None:
        event.stop()
        index = event.select.value
        if isinstance(index, int) and index != NO_ITEM and index != self.index:
            self.index = index
            with self.syncing():
                self.show()
            self._post_solo()

    @on(Checkbox.Changed, "#solo")
    def _solo_toggled(self, event: Checkbox.Changed) -> None:
        event.stop()
        self._post_solo()

    def _post_solo(self) -> None:
        solo = self.query_one("#solo", Checkbox).value and self.subject is not None
        self.post_message(self.Solo(self.index if solo else None))

    @on(Button.Pressed, "#add-light")
    def _add(self, event: Button.Pressed) -> None:
        event.stop()
        self.scene.lights.append(Light())
        self.index = len(self.scene.lights) - 1
        self.limit = max(self.limit, position_limit(self.scene))
        with self.syncing():
            self.show()
        self.edited(f"light {self.index + 1} added")

    @on(Button.Pressed, "#remove-light")
    def _remove(self, event: Button.Pressed) -> None:
        event.stop()
        if self.subject is None:
            return
        removed = self.index
        del self.scene.lights[removed]
        self.index = min(removed, len(self.scene.lights) - 1)
        with self.syncing():
            self.show()
        self.edited(f"light {removed + 1} removed")

    @on(ColorEditor.Changed, "#light-ambient, #light-diffuse, #light-specular")
    def _colour_changed(self, event: ColorEditor.Changed) -> None:
        event.stop()
        light, editor = self.subject, event.editor
        part = (editor.id or "").removeprefix("light-")
        if light is None:
            return
        old = getattr(light, part)
        new = merge_colour(editor.rgb, old)
        if new != old:
            setattr(light, part, new)
            self.edited(self.describe(part))

    @on(Checkbox.Changed, "#lamp")
    def _lamp_toggled(self, event: Checkbox.Changed) -> None:
        event.stop()
        light, shown = self.subject, event.checkbox.value
        if light is None or shown == (light.lamp > 0):
            return
        memo = self.memo.of(light)
        if shown:
            light.lamp = memo.get("lamp", Light().lamp)  # the size it had, or the default
        else:
            memo["lamp"] = light.lamp
            light.lamp = 0.0
        self.edited(self.describe("lamp on" if shown else "lamp off"))
