"""Behaviour of ColorEditor: sliders, hex field and swatch stay in sync; one Changed per edit."""

from __future__ import annotations

import asyncio
import functools
from collections.abc import Callable, Coroutine
from typing import Any

import pytest
from textual.app import App, ComposeResult
from textual.widgets import Input

from termphong.tui.color_editor import RGB, ColorEditor, parse_hex, to_hex
from termphong.tui.slider import Slider


def run_async(test: Callable[..., Coroutine[Any, Any, None]]) -> Callable[..., None]:
    """Run an async test with asyncio.run (no pytest-asyncio plugin is installed)."""

    @functools.wraps(test)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        asyncio.run(test(*args, **kwargs))

    return wrapper


class EditorApp(App[None]):
    CSS = "ColorEditor { width: 36; }"

    def __init__(self, rgb: RGB = (0.8, 0.4, 0.2)) -> None:
        super().__init__()
        self.initial = rgb
        self.changes: list[tuple[str | None, RGB]] = []
        self.leaked: list[object] = []

    def compose(self) -> ComposeResult:
        yield ColorEditor(self.initial, label="diffuse", id="diffuse")

    def on_color_editor_changed(self, event: ColorEditor.Changed) -> None:
        self.changes.append((event.control.id, event.rgb))

    def on_slider_changed(self, event: Slider.Changed) -> None:
        self.leaked.append(event)

    def on_input_changed(self, event: Input.Changed) -> None:
        self.leaked.append(event)

    @property
    def editor(self) -> ColorEditor:
        return self.query_one(ColorEditor)

    @property
    def hex_input(self) -> Input:
        return self.editor.query_one(Input)

    def slider_values(self) -> list[float]:
        return [self.editor.query_one(f"#{c}", Slider).value for c in ("red", "green", "blue")]

    def swatch_rgb(self) -> tuple[int, int, int]:
        """The background colour actually painted on screen at the swatch."""
        x, y = self.editor.query_one(".color-editor--swatch").region.offset
        bgcolor = self.screen.get_style_at(x, y).bgcolor
        assert bgcolor is not None
        return tuple(bgcolor.get_truecolor())  # type: ignore[return-value]


async def type_hex(pilot: Any, app: EditorApp, text: str) -> None:
    """Clear the hex field and type `text` key by key, as a user would."""
    app.hex_input.focus()
    await pilot.press("end", *["backspace"] * 7, *text)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("#ff8000", (1.0, 128 / 255, 0.0)),
        ("ff8000", (1.0, 128 / 255, 0.0)),
        ("#F80", (1.0, 136 / 255, 0.0)),
        ("f80", (1.0, 136 / 255, 0.0)),
        (" #000000 ", (0.0, 0.0, 0.0)),
    ],
)
def test_parse_hex_accepts_3_and_6_digits_with_or_without_hash(text: str, expected: RGB) -> None:
    assert parse_hex(text) == pytest.approx(expected)


@pytest.mark.parametrize("text", ["", "#", "#ff80", "#ff80000", "ggg", "#12 345", "0xff8000"])
def test_parse_hex_rejects_non_colours(text: str) -> None:
    assert parse_hex(text) is None


def test_to_hex_rounds_and_clamps() -> None:
    assert to_hex((1.0, 0.5, 0.0)) == "#ff8000"
    assert to_hex((2.0, -1.0, 0.2)) == "#ff0033"


@run_async
async def test_mount_shows_colour_and_posts_nothing() -> None:
    app = EditorApp((0.8, 0.4, 0.2))
    async with app.run_test() as pilot:
        await pilot.pause()
        assert app.changes == []
        assert app.leaked == []
        assert app.hex_input.value == "#cc6633"
        assert app.swatch_rgb() == (0xCC, 0x66, 0x33)
        assert app.slider_values() == pytest.approx([0.8, 0.4, 0.2], abs=1 / 255)
        assert app.editor.rgb == (0.8, 0.4, 0.2)


@run_async
async def test_slider_edit_updates_hex_swatch_and_posts_once() -> None:
    app = EditorApp((0.8, 0.4, 0.2))
    async with app.run_test() as pilot:
        app.editor.query_one("#green", Slider).focus()
        await pilot.press("right")
        green = 0x67 / 255
        assert app.editor.rgb == (0.8, pytest.approx(green), 0.2)
        assert app.hex_input.value == "#cc6733"
        assert app.swatch_rgb() == (0xCC, 0x67, 0x33)
        assert app.changes == [("diffuse", (0.8, pytest.approx(green), 0.2))]
        assert app.leaked == []
        await pilot.press("end")
        assert app.hex_input.value == "#ccff33"
        assert app.changes[-1] == ("diffuse", (0.8, 1.0, 0.2))
        assert len(app.changes) == 2


@run_async
async def test_slider_drag_posts_rgb_for_each_move() -> None:
    app = EditorApp((0.0, 0.0, 0.0))
    async with app.run_test() as pilot:
        red = app.editor.query_one("#red", Slider)
        bar_end = red._bar_start + red._bar_width - 1
        await pilot.mouse_down(red, offset=(bar_end, 0))
        await pilot.mouse_up(red, offset=(red._bar_start, 0))
        assert [rgb for _, rgb in app.changes] == [(1.0, 0.0, 0.0), (0.0, 0.0, 0.0)]
        assert app.hex_input.value == "#000000"


@run_async
async def test_valid_hex_updates_sliders_and_swatch() -> None:
    app = EditorApp((0.8, 0.4, 0.2))
    async with app.run_test() as pilot:
        await type_hex(pilot, app, "#00ff80")
        assert app.editor.rgb == pytest.approx((0.0, 1.0, 128 / 255))
        assert app.slider_values() == pytest.approx([0.0, 1.0, 128 / 255])
        assert app.swatch_rgb() == (0x00, 0xFF, 0x80)
        assert not app.hex_input.has_class("-invalid")
        # One message for the whole typed code: the valid prefix "#00f" is not applied.
        assert app.changes == [("diffuse", pytest.approx((0.0, 1.0, 128 / 255)))]
        assert app.leaked == []


@run_async
async def test_hex_without_hash_applies_live() -> None:
    app = EditorApp((0.8, 0.4, 0.2))
    async with app.run_test() as pilot:
        await type_hex(pilot, app, "336699")
        assert app.hex_input.value == "336699"  # the text being typed is not rewritten
        assert app.swatch_rgb() == (0x33, 0x66, 0x99)
        assert len(app.changes) == 1


@run_async
async def test_short_hex_applies_on_enter() -> None:
    app = EditorApp((0.8, 0.4, 0.2))
    async with app.run_test() as pilot:
        await type_hex(pilot, app, "fff")
        assert not app.hex_input.has_class("-invalid")
        assert app.changes == []
        await pilot.press("enter")
        assert app.editor.rgb == (1.0, 1.0, 1.0)
        assert app.swatch_rgb() == (255, 255, 255)
        assert app.slider_values() == [1.0, 1.0, 1.0]
        assert app.changes == [("diffuse", (1.0, 1.0, 1.0))]


@run_async
async def test_short_hex_applies_on_blur() -> None:
    app = EditorApp((0.8, 0.4, 0.2))
    async with app.run_test() as pilot:
        await type_hex(pilot, app, "#0f0")
        app.editor.query_one("#red", Slider).focus()
        await pilot.pause()
        assert app.editor.rgb == (0.0, 1.0, 0.0)
        assert app.changes == [("diffuse", (0.0, 1.0, 0.0))]


@run_async
async def test_invalid_hex_keeps_colour_and_marks_field() -> None:
    app = EditorApp((0.8, 0.4, 0.2))
    async with app.run_test() as pilot:
        for text in ("#12345", "zz", "#12345g"):
            await type_hex(pilot, app, text)
            await pilot.press("enter")
            assert app.hex_input.has_class("-invalid"), text
            assert app.editor.rgb == (0.8, 0.4, 0.2)
            assert app.swatch_rgb() == (0xCC, 0x66, 0x33)
            assert app.slider_values() == pytest.approx([0.8, 0.4, 0.2], abs=1 / 255)
        assert app.hex_input.value == "#12345g"  # kept for the user to fix, not dropped
        assert app.changes == []
        # A slider edit rewrites the field with the real colour and clears the mark.
        app.editor.query_one("#red", Slider).focus()
        await pilot.press("home")
        assert app.hex_input.value == "#006633"
        assert not app.hex_input.has_class("-invalid")
        assert app.changes == [("diffuse", (0.0, 0.4, 0.2))]


@run_async
async def test_setting_rgb_from_code_syncs_without_posting() -> None:
    app = EditorApp((0.8, 0.4, 0.2))
    async with app.run_test() as pilot:
        app.editor.rgb = (0.7, 0.0, 1.0)
        await pilot.pause()
        assert app.changes == []
        assert app.leaked == []
        assert app.editor.rgb == (0.7, 0.0, 1.0)  # exact, not snapped to hex precision
        assert app.hex_input.value == to_hex((0.7, 0.0, 1.0))
        assert app.swatch_rgb() == (round(0.7 * 255), 0, 255)
        assert app.slider_values() == pytest.approx([0.7, 0.0, 1.0], abs=1 / 255)
        # Editing one channel leaves the others' exact values alone.
        app.editor.query_one("#blue", Slider).focus()
        await pilot.press("left")
        assert app.changes == [("diffuse", (0.7, 0.0, pytest.approx(254 / 255)))]
