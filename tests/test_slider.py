"""Behaviour of the Slider widget: keys, mouse, snapping and when it posts Changed."""

from __future__ import annotations

import asyncio
import functools
from collections.abc import Callable, Coroutine
from typing import Any

import pytest
from textual import on
from textual.app import App, ComposeResult
from textual.widgets import Label

from termphong.tui.slider import FILLED, KNOB, TRACK, Slider


def run_async(test: Callable[..., Coroutine[Any, Any, None]]) -> Callable[..., None]:
    """Run an async test with asyncio.run (no pytest-asyncio plugin is installed)."""

    @functools.wraps(test)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        asyncio.run(test(*args, **kwargs))

    return wrapper


# The percent slider is 25 cells wide with no label and a 3-cell value text
# ("100"), so its bar is 25 - 3 - 1 = 21 cells: bar cell c is the value 5 * c.
PERCENT_WIDTH = 25


class SliderApp(App[None]):
    CSS = f"""
    #percent {{ width: {PERCENT_WIDTH}; }}
    #labelled {{ width: 30; }}
    """

    def __init__(self, **slider_args: object) -> None:
        super().__init__()
        self.slider_args = slider_args
        self.changes: list[tuple[str | None, float]] = []
        self.percent_changes: list[float] = []

    def compose(self) -> ComposeResult:
        yield Slider(**self.slider_args, id="main")  # type: ignore[arg-type]
        yield Slider(50, 0, 100, 1, format="{:.0f}", id="percent")
        yield Slider(0.5, label="shin", id="labelled")
        yield Label("below")

    def on_slider_changed(self, event: Slider.Changed) -> None:
        self.changes.append((event.control.id, event.value))

    @on(Slider.Changed, "#percent")
    def percent_changed(self, event: Slider.Changed) -> None:
        self.percent_changes.append(event.value)


@pytest.mark.parametrize(
    ("given", "expected"),
    [(0.123, 0.1), (0.126, 0.15), (-3.0, 0.0), (5.0, 1.0), (0.3, 0.3)],
)
def test_value_is_clamped_and_snapped(given: float, expected: float) -> None:
    slider = Slider(given, step=0.05)
    assert slider.value == expected
    slider.value = given
    assert slider.value == expected


def test_max_reachable_off_the_step_grid() -> None:
    slider = Slider(0.0, 0.0, 1.0, 0.3)
    slider.value = 0.99
    assert slider.value == 1.0
    slider.value = 0.8
    assert slider.value == pytest.approx(0.9)


def test_invalid_range_rejected() -> None:
    with pytest.raises(ValueError):
        Slider(min=1.0, max=0.0)
    with pytest.raises(ValueError):
        Slider(step=0.0)


@run_async
async def test_no_changed_on_mount() -> None:
    app = SliderApp(value=0.5)
    async with app.run_test() as pilot:
        await pilot.pause()
        assert app.changes == []
        assert app.query_one("#main", Slider).value == 0.5


@run_async
async def test_keys_move_by_exact_steps_and_clamp() -> None:
    app = SliderApp(value=0.5, step=0.01)
    async with app.run_test() as pilot:
        slider = app.query_one("#main", Slider)
        slider.focus()
        await pilot.press("right")
        assert slider.value == 0.51
        await pilot.press("l", "l")
        assert slider.value == 0.53
        await pilot.press("left", "h")
        assert slider.value == 0.51
        await pilot.press("shift+right")
        assert slider.value == 0.61
        await pilot.press("pagedown", "pagedown")
        assert slider.value == 0.41
        await pilot.press("pageup")
        assert slider.value == 0.51
        await pilot.press("shift+left")
        assert slider.value == 0.41
        await pilot.press("end")
        assert slider.value == 1.0
        await pilot.press("right", "shift+right")  # clamped: no change, no message
        assert slider.value == 1.0
        await pilot.press("home")
        assert slider.value == 0.0
        await pilot.press("left", "pagedown")
        assert slider.value == 0.0
        assert [value for _, value in app.changes] == [
            0.51,
            0.52,
            0.53,
            0.52,
            0.51,
            0.61,
            0.51,
            0.41,
            0.51,
            0.41,
            1.0,
            0.0,
        ]


@run_async
async def test_click_sets_value_at_bar_position() -> None:
    app = SliderApp()
    async with app.run_test() as pilot:
        slider = app.query_one("#percent", Slider)
        await pilot.click("#percent", offset=(0, 0))
        assert slider.value == 0
        await pilot.click("#percent", offset=(4, 0))
        assert slider.value == 20
        await pilot.click("#percent", offset=(20, 0))
        assert slider.value == 100
        await pilot.click("#percent", offset=(23, 0))  # on the value text: clamps to max
        assert slider.value == 100
        assert app.percent_changes == [0, 20, 100]
        assert app.focused is slider


@run_async
async def test_click_on_label_only_focuses() -> None:
    app = SliderApp()
    async with app.run_test() as pilot:
        slider = app.query_one("#labelled", Slider)
        await pilot.click("#labelled", offset=(1, 0))
        assert app.focused is slider
        assert slider.value == 0.5
        # "shin " is 5 cells; the bar is 30 - 5 - 5 = 20 cells, so cell 5 is 0.0
        await pilot.click("#labelled", offset=(5, 0))
        assert slider.value == 0.0
        await pilot.click("#labelled", offset=(5 + 19, 0))
        assert slider.value == 1.0


@run_async
async def test_drag_follows_pointer_until_release() -> None:
    app = SliderApp()
    async with app.run_test() as pilot:
        slider = app.query_one("#percent", Slider)
        await pilot.mouse_down("#percent", offset=(2, 0))
        assert slider.value == 10
        assert app.mouse_captured is slider
        await pilot.hover("#percent", offset=(6, 0))
        assert slider.value == 30
        # Outside the widget (on the label below, and further right): still captured.
        await pilot.hover("Label", offset=(12, 0))
        assert slider.value == 60
        await pilot.hover("Label", offset=(40, 0))
        assert slider.value == 100
        await pilot.hover(None, offset=(0, 0))  # left of the bar clamps to min
        assert slider.value == 0
        await pilot.mouse_up("#percent", offset=(8, 0))
        assert slider.value == 40
        assert app.mouse_captured is None
        await pilot.hover("#percent", offset=(16, 0))  # not dragging any more
        assert slider.value == 40
        assert app.percent_changes == [10, 30, 60, 100, 0, 40]


@run_async
async def test_programmatic_set_posts_unless_prevented() -> None:
    app = SliderApp(value=0.2)
    async with app.run_test() as pilot:
        slider = app.query_one("#main", Slider)
        with slider.prevent(Slider.Changed):
            slider.value = 0.7
        await pilot.pause()
        assert slider.value == 0.7
        assert app.changes == []
        slider.value = 0.7  # same value: nothing to report
        await pilot.pause()
        assert app.changes == []
        slider.value = 0.8
        await pilot.pause()
        assert app.changes == [("main", 0.8)]


@run_async
async def test_render_shows_knob_at_value() -> None:
    app = SliderApp()
    async with app.run_test() as pilot:
        slider = app.query_one("#percent", Slider)
        assert str(slider.render()) == FILLED * 10 + KNOB + TRACK * 10 + "  50"
        slider.value = 0
        await pilot.pause()
        assert str(slider.render()) == KNOB + TRACK * 20 + "   0"
        labelled = app.query_one("#labelled", Slider)
        assert str(labelled.render()) == "shin " + FILLED * 10 + KNOB + TRACK * 9 + " 0.50"


@run_async
async def test_value_text_width_keeps_bar_steady() -> None:
    app = SliderApp()
    async with app.run_test() as pilot:
        slider = app.query_one("#percent", Slider)
        lengths = set()
        for value in (0, 5, 50, 100):
            slider.value = value
            await pilot.pause()
            lengths.add(len(str(slider.render())))
        assert lengths == {PERCENT_WIDTH}
