"""The View section of the side panel: background colour, gamma, the camera's field of view
and, where the terminal draws pixels, the presenter (pixels or half-blocks). These belong to
the scene or the view, not to an object, so they have a section of their own.
"""

from __future__ import annotations

from textual import on
from textual.app import ComposeResult
from textual.widgets import RadioButton, RadioSet, Static

from termphong.scene import GAMMAS, Scene
from termphong.tui.color_editor import ColorEditor
from termphong.tui.panel.editor import Choice, Editor, PresenterPicked, merge_colour
from termphong.tui.panel.scalars import VIEW_SCALARS

GAMMA_LABELS: dict[str, str] = {"srgb": "sRGB"}
"""How gammas are shown where the scene's spelling is not the usual one."""


def gamma_label(gamma: str) -> str:
    return GAMMA_LABELS.get(gamma, gamma)


PIXELS, HALFBLOCKS = "pixels", "halfblocks"


class ViewSettings(Editor):
    """The Scene section of the side panel; its subject is the scene itself.

    `pixels` names the terminal's pixel presenter ("kitty", "sixel"); only then is there a
    presenter choice (a terminal without one has nothing to choose). Picking posts
    PresenterPicked; the app switches and reports switches made elsewhere (g) back with
    `show_presenter`. It is no scene edit: it posts no SceneEdited.
    """

    def __init__(self, scene: Scene, *, pixels: str | None = None, id: str | None = None) -> None:
        super().__init__(scene, id=id)
        self.pixels = pixels
        self.presenter = PIXELS if pixels else HALFBLOCKS
        """The presenter shown as in use: PIXELS or HALFBLOCKS."""

    def compose(self) -> ComposeResult:
        if self.pixels:
            yield Static("drawn with", classes="field")
            with Choice(compact=True, classes="inline", id="presenter"):
                yield RadioButton(f"{self.pixels} pixels", name=PIXELS)
                yield RadioButton("half-blocks", name=HALFBLOCKS)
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
        if self.pixels:
            self.query_one("#presenter", Choice).show(self.presenter)

    def show_presenter(self, pixels: bool) -> None:
        """Mark the presenter in use (switched elsewhere) without posting PresenterPicked."""
        self.presenter = PIXELS if pixels else HALFBLOCKS
        if self.pixels and self.is_mounted:
            with self.syncing():
                self.query_one("#presenter", Choice).show(self.presenter)

    @on(RadioSet.Changed, "#presenter")
    def _presenter_picked(self, event: RadioSet.Changed) -> None:
        event.stop()
        picked = event.pressed.name
        if picked in (PIXELS, HALFBLOCKS) and picked != self.presenter:
            self.presenter = picked
            self.post_message(PresenterPicked(picked == PIXELS))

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
