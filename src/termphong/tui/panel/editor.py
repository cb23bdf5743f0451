"""What every editor of the side panel shares: its two messages, showing the scene silently,
and the one handler that applies a scalar slider's change through the table (scalars.py).
Editors post `SceneEdited` only for a user's edit, never on mount or while they show the
scene, and every handler compares its control's current value with the scene, so a message
left over from before a sync cannot write stale values back.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from textual import on
from textual.containers import Vertical
from textual.message import Message
from textual.widgets import Checkbox, RadioButton, RadioSet, Select

from termphong.scene import RGB, Scene
from termphong.tui.color_editor import ColorEditor
from termphong.tui.panel.scalars import SCALARS, Scalar, position_limit
from termphong.tui.slider import Slider

LABEL_WIDTH = 5  # cells for the panel's slider labels, so their bars line up
NO_ITEM = -1  # the picker value when a scene has no objects or no lights


class SceneEdited(Message, namespace="panel"):
    """Posted (bubbling) after any in-place edit of the scene."""

    def __init__(self, what: str) -> None:
        super().__init__()
        self.what: str = what
        """A short description of the edit, such as "cube: diffuse" or "light 2 added"."""


class ShaderPicked(Message, namespace="panel"):
    """Posted when the user picks a shader in the panel."""

    def __init__(self, name: str) -> None:
        super().__init__()
        self.name: str = name
        """The picked shader's `ShadingModel.name`."""


class PresenterPicked(Message, namespace="panel"):
    """Posted when the user picks how the view is drawn: real pixels or half-blocks."""

    def __init__(self, pixels: bool) -> None:
        super().__init__()
        self.pixels: bool = pixels
        """True: the terminal's pixel presenter (kitty, sixel); False: half-blocks."""


def merge_colour(edited: RGB, model: RGB) -> RGB:
    """The edited colour, keeping the model's exact value in channels the edit left alone.

    A ColorEditor shows channels clamped to [0, 1] (light colours may be brighter): an edit of
    one channel must not clamp the others.
    """
    merged = [m if e == min(max(m, 0.0), 1.0) else e for e, m in zip(edited, model, strict=True)]
    return (merged[0], merged[1], merged[2])


class Choice(RadioSet):
    """A RadioSet of named buttons whose choice can also be set from code, silently."""

    def show(self, name: str) -> None:
        """Press the button called `name` and put the keyboard cursor on it; posts nothing."""
        for index, button in enumerate(self.query(RadioButton)):
            if button.name == name:
                if not button.value:
                    # The set un-presses the other button when it gets this RadioButton.Changed;
                    # the message carries the prevention, so the set posts no Changed for it.
                    with self.prevent(RadioSet.Changed):
                        button.value = True
                self._selected = index  # RadioSet's cursor; it has no public setter

    @property
    def choice(self) -> str | None:
        """The name of the pressed button."""
        pressed = self.pressed_button
        return pressed.name if pressed is not None else None


class Memo:
    """Per-item memory keyed by identity (the scene's dataclasses are mutable, unhashable)."""

    def __init__(self) -> None:
        self._items: dict[int, tuple[object, dict[str, Any]]] = {}

    def of(self, owner: object) -> dict[str, Any]:
        entry = self._items.get(id(owner))
        if entry is None or entry[0] is not owner:
            entry = (owner, {})  # holding `owner` keeps its id from being reused
            self._items[id(owner)] = entry
        return entry[1]

    def clear(self) -> None:
        self._items.clear()


class Editor(Vertical):
    """A part of the side panel that edits `scene` in place and says so with SceneEdited.

    Subclasses compose their controls, show the scene in them (`show`, called silently) and
    name the `subject` their scalar sliders edit.
    """

    def __init__(self, scene: Scene, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.scene = scene
        self.memo = Memo()  # what an item held before a mode switch, for as long as it is shown
        self.limit = position_limit(scene)  # position sliders span +-limit
        self._shown_options: dict[str, list[tuple[str, int]]] = {}

    @property
    def subject(self) -> Any | None:
        """What this editor's scalar sliders read and write; None: nothing to edit."""
        return self.scene

    def describe(self, what: str) -> str:
        """The SceneEdited text for an edit of the subject."""
        return what

    def show(self) -> None:
        """Show the scene in the controls (called with their messages prevented)."""

    def sync_from_scene(self, scene: Scene) -> None:
        """Show `scene` (a new one, or the same one edited elsewhere) without posting anything."""
        if scene is not self.scene:
            self.scene = scene
            self.memo.clear()
            self.limit = position_limit(scene)
        else:
            self.limit = max(self.limit, position_limit(scene))
        if self.is_mounted:
            with self.syncing():
                self.show()

    def on_mount(self) -> None:
        with self.syncing():
            self.show()

    @contextmanager
    def syncing(self) -> Iterator[None]:
        """Set controls from code: the child widgets' messages are not posted."""
        with self.prevent(Slider.Changed, Select.Changed, RadioSet.Changed, Checkbox.Changed,
                          ColorEditor.Changed):
            yield

    def edited(self, what: str) -> None:
        self.post_message(SceneEdited(what))

    # -- the scalar sliders ---------------------------------------------------------------------

    def scalar_slider(self, row: Scalar) -> Slider:
        """A slider for a table row (its range and value are set when the scene is shown)."""
        return Slider(label=row.label, format=row.format, label_width=LABEL_WIDTH, id=row.id)

    def show_scalars(self) -> None:
        """Show the subject's value, with a range holding it, on every table slider here."""
        subject = self.subject
        if subject is None:
            return
        for slider in self.query(Slider):
            row = SCALARS.get(slider.id or "")
            value = row.get(subject) if row is not None else None
            if row is None or value is None:
                continue
            slider.min, slider.max, slider.step = row.bounds(value, self.scene, self.limit)
            slider.value = value
            slider.refresh()  # the range may have changed and the value not

    @on(Slider.Changed)
    def _scalar_changed(self, event: Slider.Changed) -> None:
        event.stop()
        slider, subject = event.slider, self.subject
        row = SCALARS.get(slider.id or "")
        if row is None or subject is None:
            return
        old = row.get(subject)
        if old is not None and slider.value != slider.validate_value(old):
            row.set(subject, slider.value)
            self.edited(self.describe(row.what))

    # -- pickers ----------------------------------------------------------------------------------

    def picker(self, id: str, options: list[tuple[str, int]], value: int) -> Select[int]:
        """A Select of the scene's objects or lights, remembered for `set_options`."""
        self._shown_options[id] = options
        return Select(options, value=value, allow_blank=False, compact=True, id=id)

    @staticmethod
    def set_select(select: Select[Any], value: Any) -> None:
        if select.value != value:
            select.value = value

    def set_options(self, select: Select[Any], options: list[tuple[str, int]],
                    value: int) -> None:
        """Give a picker new options (only if they changed) and pick `value`."""
        key = select.id or ""
        if self._shown_options.get(key) != options:
            select.set_options(options)
            self._shown_options[key] = options
        self.set_select(select, value)
