"""Reading colours back from the encoder's strips and from a running Textual screen (tests and
benchmarks only: the viewer never needs to decode its own output)."""

from __future__ import annotations

from io import StringIO

from rich.color import Color
from rich.console import Console
from rich.style import Style
from textual.geometry import Region
from textual.screen import Screen
from textual.strip import Strip

from termphong.terminal.colors import ColorMode
from termphong.terminal.encode import FULL, LOWER, MONO_RAMP, SPACE, UPPER
from termphong.terminal.quantize import MONO_LEVELS, PALETTE_256

RGB = tuple[int, int, int]


def color_rgb(color: Color | None) -> RGB | None:
    """A Rich colour as an RGB triple, using the standard xterm palette for indexed colours."""
    if color is None:
        return None
    if color.triplet is not None:
        return tuple(color.triplet)
    if color.number is not None:
        return tuple(int(v) for v in PALETTE_256[color.number])
    raise ValueError(f"colour {color!r} has no RGB value (default colour)")


_MONO_CELLS: dict[str, tuple[int, int]] = {
    **{c: (i, i) for i, c in enumerate(MONO_RAMP)},
    UPPER: (MONO_LEVELS - 1, 0),
    LOWER: (0, MONO_LEVELS - 1),
}


def cell_colors(char: str, style: Style | None) -> tuple[RGB, RGB]:
    """The (upper, lower) pixel colours a cell shows, from its character and style.

    ``▀``: (fg, bg); ``▄``: (bg, fg); ``█``: (fg, fg); space: (bg, bg). A cell with no colour
    (mono mode) gives the grey of its shade: ``░`` is (64, 64, 64) in both halves, and so on.
    Indexed colours (256/16 modes) decode with the standard xterm palette (PALETTE_256).
    """
    fg = color_rgb(style.color) if style is not None else None
    bg = color_rgb(style.bgcolor) if style is not None else None
    if fg is None and bg is None:
        top, bottom = _MONO_CELLS[char]
        grey = [(v * 255 + 2) // (MONO_LEVELS - 1) for v in (top, bottom)]
        return (grey[0],) * 3, (grey[1],) * 3
    if char == UPPER:
        pair = fg, bg
    elif char == LOWER:
        pair = bg, fg
    elif char == FULL:
        pair = fg, fg
    elif char == SPACE:
        pair = bg, bg
    else:
        raise ValueError(f"{char!r} is not a half-block cell")
    if pair[0] is None or pair[1] is None:
        raise ValueError(f"cell {char!r} with style {style} lacks a colour it needs")
    return pair


def strip_cells(strip: Strip) -> list[tuple[str, Style | None]]:
    """Each cell of a strip as (character, style); every half-block character is one cell wide."""
    return [(char, style) for text, style, _ in strip for char in text]


def read_screen_cell(screen: Screen, x: int, y: int) -> tuple[str, Style | None]:
    """The character and style shown at screen cell (x, y): ``get_style_at`` plus the character.

    Mirrors textual's ``Compositor.get_style_at`` (which gives only the style), so it sees what the
    screen shows after the widget's line filters.
    """
    widget, region = screen.get_widget_at(x, y)
    lines = widget.render_lines(Region(0, y - region.y, region.width, 1))
    cells = strip_cells(lines[0])
    return cells[x - region.x]


def bytes_written(strips: list[Strip], mode: str) -> int:
    """Bytes Textual writes to repaint these strips in ``mode`` (escapes + UTF-8 text).

    Renders each strip as Textual's compositor does (``Strip.render`` with a console of the
    matching colour system). Cursor moves (~8 bytes a line) are not counted.
    """
    console = Console(
        file=StringIO(), force_terminal=True, color_system=ColorMode(mode).system_name, width=1000
    )
    fresh = (Strip(list(strip), strip.cell_length) for strip in strips)  # no cached renders
    return sum(len(strip.render(console).encode()) for strip in fresh)
