"""A one-line numeric slider, driven by keyboard and mouse. Textual ships none, and the side
panel edits many continuous values live (colours, light positions, shininess, field of view),
so this is a small widget in the style of Textual's own `Switch` and `ProgressBar`.
"""

from __future__ import annotations

from typing import ClassVar

from rich.text import Text
from textual import events
from textual.app import RenderResult
from textual.binding import Binding, BindingType
from textual.geometry import Size, clamp
from textual.message import Message
from textual.reactive import reactive
from textual.widget import Widget

__all__ = ["Slider"]

FILLED = "━"
TRACK = "─"
KNOB = "●"


class Slider(Widget, can_focus=True):
    """A horizontal slider for a float value in `[min, max]`, snapped to `step`.

    Renders on one line as `label ━━━━●──── value`. The bar takes whatever
    width is left over by the label and the value text.

    Setting `value` from code posts `Slider.Changed` like a user edit does. To set it
    silently, use Textual's message prevention::

        with slider.prevent(Slider.Changed):
            slider.value = 0.5
    """

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("left,h", "step(-1)", "Decrease", show=False),
        Binding("right,l", "step(1)", "Increase", show=False),
        Binding("shift+left,pagedown", "step(-10)", "Decrease x10", show=False),
        Binding("shift+right,pageup", "step(10)", "Increase x10", show=False),
        Binding("home", "to_min", "Minimum", show=False),
        Binding("end", "to_max", "Maximum", show=False),
    ]
    """
    | Key(s) | Description |
    | :- | :- |
    | left, h | Decrease by one step. |
    | right, l | Increase by one step. |
    | shift+left, pagedown | Decrease by ten steps. |
    | shift+right, pageup | Increase by ten steps. |
    | home | Set to the minimum. |
    | end | Set to the maximum. |
    """

    COMPONENT_CLASSES: ClassVar[set[str]] = {
        "slider--label",
        "slider--filled",
        "slider--track",
        "slider--knob",
        "slider--value",
    }
    """
    | Class | Description |
    | :- | :- |
    | `slider--label` | The label on the left. |
    | `slider--filled` | The bar between the minimum and the knob. |
    | `slider--track` | The bar between the knob and the maximum. |
    | `slider--knob` | The knob marking the value. |
    | `slider--value` | The value text on the right. |
    """

    ALLOW_SELECT = False

    DEFAULT_CSS = """
    Slider {
        width: 1fr;
        height: 1;
        pointer: pointer;

        & > .slider--label { color: $foreground-muted; }
        & > .slider--filled { color: $primary; }
        & > .slider--track { color: $foreground 30%; }
        & > .slider--knob { color: $foreground; }
        & > .slider--value { color: $foreground; }

        &:focus {
            background-tint: $foreground 5%;
            & > .slider--label { color: $foreground; }
            & > .slider--filled { color: $accent; }
            & > .slider--knob { color: $accent; text-style: bold; }
        }
        &:disabled > .slider--filled { color: $foreground 40%; }
    }
    """

    value: reactive[float] = reactive(0.0, init=False)
    """The current value, always clamped to `[min, max]` and snapped to `step`."""

    class Changed(Message):
        """Posted when the value really changes (never on mount).

        Can be handled using `on_slider_changed` or `@on(Slider.Changed, "#id")`.
        """

        def __init__(self, slider: Slider, value: float) -> None:
            super().__init__()
            self.slider: Slider = slider
            """The slider that changed."""
            self.value: float = value
            """The new value."""

        @property
        def control(self) -> Slider:
            """Alias for `self.slider`, so that selectors in `@on` work."""
            return self.slider

    def __init__(
        self,
        value: float = 0.0,
        min: float = 0.0,
        max: float = 1.0,
        step: float = 0.01,
        *,
        label: str = "",
        format: str = "{:.2f}",
        label_width: int | None = None,
        name: str | None = None,
        id: str | None = None,
        classes: str | None = None,
        disabled: bool = False,
    ) -> None:
        """Initialise the slider.

        Args:
            value: Initial value (clamped and snapped; no message is posted).
            min: Smallest value.
            max: Largest value.
            step: Granularity of the value and of one key press.
            label: Text shown left of the bar.
            format: `str.format` template for the value text.
            label_width: Cells reserved for the label, to line up the bars of
                several sliders; defaults to the label's own length.
            name: The name of the widget.
            id: The ID of the widget in the DOM.
            classes: The CSS classes of the widget.
            disabled: Whether the widget is disabled.
        """
        if max < min:
            raise ValueError(f"max ({max}) must not be less than min ({min})")
        if step <= 0:
            raise ValueError(f"step must be positive, not {step}")
        super().__init__(name=name, id=id, classes=classes, disabled=disabled)
        self.min = float(min)
        self.max = float(max)
        self.step = float(step)
        self.label = label
        self.value_format = format
        self.label_width = len(label) if label_width is None else label_width
        self._dragging = False
        self.set_reactive(Slider.value, self.validate_value(value))

    # -- value -----------------------------------------------------------------

    def validate_value(self, value: float) -> float:
        """Clamp to the range and snap to the nearest step from `min` (or to `max`)."""
        value = float(value)
        if value >= self.max:
            return self.max
        if value <= self.min:
            return self.min
        snapped = self.min + round((value - self.min) / self.step) * self.step
        if self.max - value < abs(snapped - value):
            return self.max  # max is a stop even when off the step grid
        # Round away float noise such as 0.30000000000000004.
        return clamp(round(snapped, 12), self.min, self.max)

    def watch_value(self, value: float) -> None:
        self.post_message(self.Changed(self, value))

    @property
    def fraction(self) -> float:
        """Position of the value within the range, from 0 to 1."""
        span = self.max - self.min
        return (self.value - self.min) / span if span else 0.0

    # -- layout ----------------------------------------------------------------

    @property
    def _value_width(self) -> int:
        """Width of the value text, fixed so the bar does not jump as the text changes."""
        return max(len(self.value_format.format(v)) for v in (self.min, self.max, self.value))

    @property
    def _bar_start(self) -> int:
        return self.label_width + 1 if self.label_width else 0

    @property
    def _bar_width(self) -> int:
        return max(1, self.size.width - self._bar_start - self._value_width - 1)

    def _value_at(self, x: int) -> float:
        """The value under content column `x`, clamped to the ends of the bar."""
        cells = self._bar_width - 1
        fraction = clamp((x - self._bar_start) / cells, 0.0, 1.0) if cells else 0.0
        return self.min + fraction * (self.max - self.min)

    def render(self) -> RenderResult:
        style = self.get_component_rich_style
        bar_width = self._bar_width
        knob = round(self.fraction * (bar_width - 1))
        text = Text(no_wrap=True, overflow="crop", end="")
        if self.label_width:
            label = self.label[: self.label_width].ljust(self.label_width)
            text.append(label, style("slider--label"))
            text.append(" ")
        text.append(FILLED * knob, style("slider--filled"))
        text.append(KNOB, style("slider--knob"))
        text.append(TRACK * (bar_width - knob - 1), style("slider--track"))
        text.append(" ")
        value_text = self.value_format.format(self.value).rjust(self._value_width)
        text.append(value_text, style("slider--value"))
        return text

    def get_content_height(self, container: Size, viewport: Size, width: int) -> int:
        return 1

    # -- input -----------------------------------------------------------------

    def action_step(self, steps: int) -> None:
        """Move the value by a number of steps."""
        self.value = self.value + steps * self.step

    def action_to_min(self) -> None:
        self.value = self.min

    def action_to_max(self) -> None:
        self.value = self.max

    def _on_mouse_down(self, event: events.MouseDown) -> None:
        offset = event.get_content_offset(self)
        if offset is None or event.button != 1 or offset.x < self._bar_start:
            return
        event.stop()
        self._dragging = True
        self.capture_mouse()
        self.value = self._value_at(offset.x)

    def _on_mouse_move(self, event: events.MouseMove) -> None:
        if self._dragging:
            event.stop()
            self.value = self._value_at(event.get_content_offset_capture(self).x)

    def _on_mouse_up(self, event: events.MouseUp) -> None:
        if self._dragging:
            event.stop()
            self.release_mouse()

    def _on_mouse_release(self, event: events.MouseRelease) -> None:
        self._dragging = False
