"""The view settings: background colour, gamma and the camera's field of view."""

from __future__ import annotations

from textual import on
from textual.app import ComposeResult
from textual.widgets import RadioButton, RadioSet, Static

from termphong.scene import GAMMAS
from termphong.tui.color_editor import ColorEditor
from termphong.tui.panel.editor import Choice, Editor, merge_colour
from termphong.tui.panel.scalars import VIEW_SCALARS

GAMMA_LABELS: dict[str, str] = {"srgb": "sRGB"}
"""How gammas are shown where the scene's spelling is not the usual one."""


def gamma_label(gamma: str) -> str:
    return GAMMA_LABELS.get(gamma, gamma)


class ViewSettings(Editor):
    """The Scene section of the side panel; its subject is the scene itself."""

    def compose(self) -> ComposeResult:
        yield ColorEditor(label="background", id="background")
        yield Static("gamma", classes="field")
        with Choice(compact=True, classes="inline", id="gamma"):
            for gamma in GAMMAS:
                yield RadioButton(gamma_label(gamma), name=gamma)
        yield Static("camera", classes="field")
        for row in VIEW_SCALARS:
            yield self.scalar_slider(row)

    def show(self) -> None:
        self.query_one("#background", ColorEditor).rgb = self.scene.background
        self.query_one("#gamma", Choice).show(self.scene.gamma)
        self.show_scalars()

    @on(ColorEditor.Changed, "#background")
    def _background_changed(self, event: ColorEditor.Changed) -> None:
        event.stop()
        new = merge_colour(event.editor.rgb, self.scene.background)
        if new != self.scene.background:
            self.scene.background = new
            self.edited("background")

    @on(RadioSet.Changed, "#gamma")
    def _gamma_picked(self, event: RadioSet.Changed) -> None:
        event.stop()
        gamma = event.pressed.name
        if gamma in GAMMAS and gamma != self.scene.gamma:
            self.scene.gamma = gamma
            self.edited(f"gamma {gamma_label(gamma)}")
