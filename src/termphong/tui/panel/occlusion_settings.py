"""The ambient occlusion section: the method ("off" and every discovered plugin), its radius
and samples. Edits change the scene's `[ambient_occlusion]` in place, so the view picks them
up with the next frame and ctrl+s saves them."""

from __future__ import annotations

from textual import on
from textual.app import ComposeResult
from textual.content import Content
from textual.widgets import RadioButton, RadioSet, Static

from termphong import occlusion
from termphong.scene import Scene
from termphong.scene.model import AO_OFF
from termphong.tui.panel.editor import Choice, Editor
from termphong.tui.panel.scalars import OCCLUSION_SCALARS
from termphong.util.text import safe_text


def method_label(name: str) -> Content:
    """"Screen-space · ssao": a plugin's title and name, shown literally (no markup)."""
    if name == AO_OFF:
        return Content("Off")
    method = occlusion.discover()[0][name]
    return Content(f"{safe_text(method.title)} · {safe_text(name)}")


class OcclusionSettings(Editor):
    """The Ambient occlusion section of the side panel; its subject is the scene."""

    def __init__(self, scene: Scene, *, id: str | None = None) -> None:
        super().__init__(scene, id=id)
        self.methods = occlusion.names()  # "off", then the plugins', in listing order

    def compose(self) -> ComposeResult:
        with Choice(compact=True, id="ao-method"):
            for name in self.methods:
                yield RadioButton(method_label(name), name=name)
        yield Static(id="ao-note", classes="note")
        yield Static("radius r (world units), samples", classes="field")
        for row in OCCLUSION_SCALARS:
            yield self.scalar_slider(row)

    def show(self) -> None:
        method = self.scene.ambient_occlusion.method
        self.query_one("#ao-method", Choice).show(method)
        note = self.query_one("#ao-note", Static)
        known = method in self.methods
        note.update(Content("") if known else Content(
            f"{safe_text(method)}: no such method here; drawn without AO"))
        note.display = not known
        self.show_scalars()

    @on(RadioSet.Changed, "#ao-method")
    def _method_picked(self, event: RadioSet.Changed) -> None:
        event.stop()
        name = event.pressed.name
        if name in self.methods and name != self.scene.ambient_occlusion.method:
            self.scene.ambient_occlusion.method = name
            with self.syncing():
                self.show()  # the note of an unknown method goes
            self.edited(f"AO method {name}")
