"""A compact RGB colour editor for the side panel: a swatch, a hex field and three channel
sliders in four lines. The editor owns the colour and its children are views of it, so a
user's edit posts exactly one message and setting the colour from code posts none.
"""

from __future__ import annotations

import re
from typing import ClassVar

from textual import on
from textual.app import ComposeResult
from textual.color import Color
from textual.containers import Horizontal
from textual.message import Message
from textual.reactive import reactive
from textual.validation import Function
from textual.widget import Widget
from textual.widgets import Input, Label, Static

from termphong.tui.slider import Slider

__all__ = ["RGB", "ColorEditor", "parse_hex", "to_hex"]

RGB = tuple[float, float, float]
"""A colour as three floats in [0, 1]."""

CHANNELS = ("red", "green", "blue")

_HEX = re.compile(r"#?([0-9a-fA-F]{3}|[0-9a-fA-F]{6})")


def parse_hex(text: str) -> RGB | None:
    """Parse `#rrggbb`, `rrggbb`, `#rgb` or `rgb`; `None` if it is not a colour."""
    match = _HEX.fullmatch(text.strip())
    if match is None:
        return None
    digits = match.group(1)
    if len(digits) == 3:
        digits = "".join(c * 2 for c in digits)
    r, g, b = (int(digits[i : i + 2], 16) / 255 for i in (0, 2, 4))
    return (r, g, b)


def clamp(c: float) -> float:
    """A channel in [0, 1]; NaN (which every comparison lets through) is 0. Loaders refuse
    NaN colours by file and key: this keeps one that slips by from raising in `round`."""
    return min(max(float(c), 0.0), 1.0) if c == c else 0.0


def to_hex(rgb: RGB) -> str:
    """Format a colour as `#rrggbb`, clamping channels to [0, 1]."""
    return "#" + "".join(f"{round(clamp(c) * 255):02x}" for c in rgb)


class ColorEditor(Widget):
    """Edit an RGB colour with sliders or a hex code, kept in sync both ways::

        diffuse              ████ #cc6633
        R ━━━━━━━━━━━━━━━━━━━━━●───── 0.800
        G ━━━━━━━━━━━●─────────────── 0.400
        B ━━━━━●───────────────────── 0.200

    The editor owns the colour (`rgb`); user edits post one `ColorEditor.Changed` and the
    children's own messages stop here; setting `rgb` from code updates the children and posts
    nothing. A 6-digit hex code applies as it is typed, a 3-digit one on enter or blur; an
    invalid code is kept in the field, marked `-invalid`, and changes nothing.
    """

    DEFAULT_CSS = """
    ColorEditor {
        width: 1fr;
        height: auto;

        & > Horizontal { height: 1; }
        & .color-editor--label { width: 1fr; color: $foreground; text-style: bold; }
        & .color-editor--swatch { width: 4; margin-right: 1; }
        & .color-editor--hex { width: 8; }
        & #red > .slider--filled { color: #e05252; }
        & #green > .slider--filled { color: #52c152; }
        & #blue > .slider--filled { color: #5b8def; }
    }
    """

    rgb: reactive[RGB] = reactive((0.0, 0.0, 0.0), init=False)
    """The colour. Setting it updates sliders, hex and swatch without posting `Changed`."""

    class Changed(Message):
        """Posted once per user edit of the colour (never on mount or for `rgb = ...`)."""

        def __init__(self, editor: ColorEditor, rgb: RGB) -> None:
            super().__init__()
            self.editor: ColorEditor = editor
            """The editor that changed."""
            self.rgb: RGB = rgb
            """The new colour."""

        @property
        def control(self) -> ColorEditor:
            """Alias for `self.editor`, so that selectors in `@on` work."""
            return self.editor

    # Step of one hex unit, so slider positions and hex codes map exactly.
    STEP: ClassVar[float] = 1 / 255

    def __init__(
        self,
        rgb: RGB = (0.0, 0.0, 0.0),
        *,
        label: str = "",
        name: str | None = None,
        id: str | None = None,
        classes: str | None = None,
        disabled: bool = False,
    ) -> None:
        """Initialise the editor.

        Args:
            rgb: Initial colour, channels in [0, 1].
            label: Title shown left of the swatch.
            name: The name of the widget.
            id: The ID of the widget in the DOM.
            classes: The CSS classes of the widget.
            disabled: Whether the widget is disabled.
        """
        super().__init__(name=name, id=id, classes=classes, disabled=disabled)
        self.label = label
        self.set_reactive(ColorEditor.rgb, self.validate_rgb(rgb))

    def validate_rgb(self, rgb: RGB) -> RGB:
        """Clamp channels to [0, 1] so the sliders can always show the colour."""
        r, g, b = (clamp(c) for c in rgb)
        return (r, g, b)

    def compose(self) -> ComposeResult:
        with Horizontal():
            yield Label(self.label, classes="color-editor--label")
            yield Static(classes="color-editor--swatch")
            yield Input(
                to_hex(self.rgb),
                max_length=7,
                validators=[Function(lambda text: parse_hex(text) is not None, "Not a colour")],
                compact=True,
                classes="color-editor--hex",
            )
        for channel, value in zip(CHANNELS, self.rgb, strict=True):
            yield Slider(
                value, step=self.STEP, label=channel[0].upper(), format="{:.3f}", id=channel
            )

    def on_mount(self) -> None:
        self._show_swatch()

    def watch_rgb(self, rgb: RGB) -> None:
        """Push the colour down to the children without them posting messages."""
        if not self.is_mounted:
            return  # compose() will build the children from `self.rgb`.
        self._show_swatch()
        hex_input = self.query_one(Input)
        with self.prevent(Slider.Changed, Input.Changed):
            for channel, value in zip(CHANNELS, rgb, strict=True):
                self.query_one(f"#{channel}", Slider).value = value
            # Leave the text alone if it already says this colour (e.g. "#fff" being typed).
            shown = parse_hex(hex_input.value)
            if shown is None or to_hex(shown) != to_hex(rgb):
                hex_input.value = to_hex(rgb)

    def _show_swatch(self) -> None:
        swatch = self.query_one(".color-editor--swatch", Static)
        swatch.styles.background = Color(*(round(c * 255) for c in self.rgb))

    def _edit(self, rgb: RGB) -> None:
        """Apply a user edit: update everything and post `Changed` once."""
        rgb = self.validate_rgb(rgb)
        if rgb != self.rgb:
            self.rgb = rgb
            self.post_message(self.Changed(self, rgb))

    @on(Slider.Changed)
    def _slider_changed(self, event: Slider.Changed) -> None:
        event.stop()
        slider = event.slider
        channel = CHANNELS.index(slider.id or "")
        # Read the slider rather than the message, so a message queued before an
        # `rgb = ...` from code cannot undo it; the slider then shows that colour.
        if slider.value != slider.validate_value(self.rgb[channel]):
            rgb = list(self.rgb)
            rgb[channel] = slider.value
            self._edit((rgb[0], rgb[1], rgb[2]))

    @on(Input.Changed)
    def _hex_changed(self, event: Input.Changed) -> None:
        """Apply a complete `#rrggbb` live; an invalid entry is marked by the Input."""
        event.stop()
        # A 3-digit code waits for enter or blur, so typing "#123456" does not
        # flash "#112233" on the way.
        if len(event.value.strip().lstrip("#")) == 6:
            self._apply_hex(event.value)

    @on(Input.Submitted)
    @on(Input.Blurred)
    def _hex_committed(self, event: Input.Submitted | Input.Blurred) -> None:
        event.stop()
        self._apply_hex(event.value)

    def _apply_hex(self, text: str) -> None:
        parsed = parse_hex(text)
        # Compare at hex precision so that an unchanged code keeps the exact floats.
        if parsed is not None and to_hex(parsed) != to_hex(self.rgb):
            self._edit(parsed)
