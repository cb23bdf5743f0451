"""Half-block encoder: an RGB frame to Textual ``Strip``s, two pixels per terminal cell.

Each cell shows an upper and a lower pixel. Textual writes every segment as
``ESC[<colours>m text ESC[0m`` (~40 bytes of escapes in truecolor), so the cost of a frame is
mostly the number of segments. The encoder therefore packs as many cells as it can into each
segment. A segment has at most two colours, X (foreground) and Y (background), and any cell whose
two pixels are among them fits, drawn with one of four characters:

    ``▀`` upper X, lower Y      ``▄`` upper Y, lower X
    ``█`` both X                ``" "`` both Y (a space: 1 byte instead of 3)

A segment with a single colour is spaces with only a background colour. With ``merge=False`` the
encoder emits plain runs instead: one segment per run of equal (upper, lower) pairs, using only
``▀`` and spaces (for terminals whose fonts draw ``▄`` and ``█`` badly).

To read colours back (tests, the view's tests), use :func:`cell_colors` on a cell's character and
style, and :func:`read_screen_cell` to get both from a running Textual screen.

``mono`` mode emits no colour: each cell is a character from a shade ramp, one unstyled segment
per row, so NO_COLOR users still see the shape.
"""

from __future__ import annotations

from io import StringIO
from itertools import repeat
from typing import TYPE_CHECKING

import numpy as np
from numba import njit
from rich.color import Color, ColorTriplet, ColorType
from rich.console import Console
from rich.segment import Segment
from rich.style import Style
from textual.geometry import Region
from textual.strip import Strip

from .quantize import MODES, MONO_LEVELS, PALETTE_256, quantize

if TYPE_CHECKING:
    from textual.screen import Screen

NONE = 0xFFFFFFFF  # "no colour" in a segment's packed (fg, bg) key
CACHE_LIMIT = 65536  # styles kept across frames before the cache is cleared
UPPER, LOWER, FULL, SPACE = "▀", "▄", "█", " "
MONO_RAMP = " ░▒▓█"  # coverage 0, 1/4, 1/2, 3/4, 1 for levels 0..MONO_LEVELS-1
# Solid cells that pay for a segment of their own: ~ bytes of a background-only escape / 2.
LONG_RUN = {"truecolor": 10, "256": 7, "16": 4, "mono": 0}
_COLOR_SYSTEMS = {"truecolor": "truecolor", "256": "256", "16": "standard", "mono": "standard"}


@njit(cache=True)
def _segment_kernel(top, bot, merge, long_run, chars, row_start, bounds, seg_fg, seg_bg):
    """Split each row of cells into segments of at most two colours (greedy, left to right).

    A run of at least ``long_run`` solid cells (both pixels one colour) in a colour the segment
    does not have yet starts a new segment: as spaces with a background only it costs 1 byte a
    cell, where merged as ``█`` it would cost 3, more than a new segment's escape codes.

    top, bot: (R, W) uint32 codes of the upper and lower pixels. Writes each cell's character
    into chars, and per segment its [start, end) offsets into the frame's characters (bounds)
    and its fg and bg codes (0xFFFFFFFF: no colour).
    row_start[r] is the index of row r's first segment. Returns the number of segments.
    """
    none = np.uint32(0xFFFFFFFF)
    rows, width = top.shape
    solid = np.zeros(width + 1, dtype=np.int64)  # length of the solid run starting at each cell
    n = 0
    for r in range(rows):
        row_start[r] = n
        for k in range(width - 1, -1, -1):
            if top[r, k] != bot[r, k]:
                solid[k] = 0
            elif k + 1 < width and solid[k + 1] > 0 and top[r, k + 1] == top[r, k]:
                solid[k] = solid[k + 1] + 1
            else:
                solid[k] = 1
        i = 0
        while i < width:
            start = i
            c0 = none  # the segment's colours, in order of appearance
            c1 = none
            while i < width:
                u = top[r, i]
                lo = bot[r, i]
                if not merge:
                    if i > start and (u != top[r, start] or lo != bot[r, start]):
                        break
                    c0 = u
                    c1 = lo if lo != u else none
                elif u == lo:
                    if u != c0 and u != c1:
                        if i > start and solid[i] >= long_run:
                            break
                        if c0 == none:
                            c0 = u
                        elif c1 == none:
                            c1 = u
                        else:
                            break
                else:
                    missing = (u != c0 and u != c1) + (lo != c0 and lo != c1)
                    free = (c0 == none) + (c1 == none)
                    if missing > free:
                        break
                    for c in (u, lo):
                        if c != c0 and c != c1:
                            if c0 == none:
                                c0 = c
                            else:
                                c1 = c
                i += 1
            # Choose fg/bg: the colour with more solid cells becomes the background (spaces).
            if c1 == none:
                fg = none
                bg = c0
            elif merge:
                solid0 = 0
                solid1 = 0
                for k in range(start, i):
                    if top[r, k] == bot[r, k]:
                        if top[r, k] == c0:
                            solid0 += 1
                        else:
                            solid1 += 1
                fg, bg = (c1, c0) if solid0 > solid1 else (c0, c1)  # tie: ▀
            else:
                fg = c0
                bg = c1
            for k in range(start, i):
                u = top[r, k]
                lo = bot[r, k]
                if u == lo:
                    chars[r, k] = 0x20 if u == bg else 0x2588  # space / full block
                else:
                    chars[r, k] = 0x2580 if u == fg else 0x2584  # upper / lower half
            bounds[0, n] = r * width + start  # offsets into the frame's characters
            bounds[1, n] = r * width + i
            seg_fg[n] = fg
            seg_bg[n] = bg
            n += 1
    row_start[rows] = n
    return n


@njit(cache=True)
def _mono_kernel(top, bot, chars):
    """Shade characters for luminance level pairs; a strong vertical edge gets a half block."""
    rows, width = top.shape
    for r in range(rows):
        for k in range(width):
            u = np.int64(top[r, k])
            lo = np.int64(bot[r, k])
            if u - lo >= 3:
                chars[r, k] = 0x2580
            elif lo - u >= 3:
                chars[r, k] = 0x2584
            else:
                chars[r, k] = (u + lo + ((r + k) & 1)) >> 1  # level; checkerboard rounding


class HalfBlockEncoder:
    """Encode (2R, W, 3) uint8 frames into R Strips of W half-block cells.

    Keeps the previous frame's codes and strips: rows whose codes did not change are returned
    as the same Strip objects (Textual keeps their rendered escapes cached) and are left out of
    ``changed_rows``. Style objects are cached across frames, keyed by the packed (fg, bg) codes.
    Make a new encoder to change mode or bits.
    """

    def __init__(
        self, mode: str = "truecolor", bits: int = 8, dither: bool = True, merge: bool = True
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown colour mode {mode!r}; expected one of {', '.join(MODES)}")
        if not 4 <= bits <= 8:
            raise ValueError(f"bits must be in 4..8, got {bits}")
        self.mode = mode
        self.bits = bits
        self.dither = dither
        self.merge = merge
        self.changed_rows: list[int] = []
        self._styles: dict[int, Style] = {}
        self._colors: dict[int, Color] = {}
        self._codes: np.ndarray | None = None
        self._strips: list[Strip] = []

    def reset(self) -> None:
        """Forget the previous frame (after a resize): the next encode reports every row."""
        self._codes = None
        self._strips = []

    def encode(self, rgb8: np.ndarray) -> list[Strip]:
        """Encode a frame; an odd number of pixel rows is padded with a black row at the bottom."""
        if rgb8.ndim != 3 or rgb8.shape[2] != 3:
            raise ValueError(f"expected an (H, W, 3) uint8 frame, got shape {rgb8.shape}")
        if rgb8.shape[0] % 2:
            rgb8 = np.concatenate([rgb8, np.zeros_like(rgb8[:1])], axis=0)
        codes = quantize(rgb8, self.mode, self.bits, self.dither)
        rows, width = codes.shape[0] // 2, codes.shape[1]
        prev = self._codes
        if prev is None or prev.shape != codes.shape:
            changed = np.arange(rows)
            self._strips = [Strip([], 0)] * rows
        else:
            pairs = (codes != prev).reshape(rows, 2 * width)
            changed = np.flatnonzero(pairs.any(axis=1))
        self._codes = codes
        self.changed_rows = changed.tolist()
        if self.changed_rows:
            top = np.ascontiguousarray(codes[0::2][changed])
            bot = np.ascontiguousarray(codes[1::2][changed])
            build = self._build_mono if self.mode == "mono" else self._build_colour
            for r, strip in zip(self.changed_rows, build(top, bot), strict=True):
                self._strips[r] = strip
        return list(self._strips)

    def _build_mono(self, top: np.ndarray, bot: np.ndarray) -> list[Strip]:
        chars = np.empty(top.shape, dtype=np.uint32)
        _mono_kernel(top, bot, chars)
        ramp = np.array([ord(c) for c in MONO_RAMP], dtype=np.uint32)
        levels = chars < MONO_LEVELS
        chars[levels] = ramp[chars[levels]]
        width = top.shape[1]
        text = chars.tobytes().decode("utf-32-le")
        return [
            Strip([Segment(text[r * width : (r + 1) * width])], width) for r in range(top.shape[0])
        ]

    def _build_colour(self, top: np.ndarray, bot: np.ndarray) -> list[Strip]:
        rows, width = top.shape
        chars = np.empty(top.shape, dtype=np.uint32)
        row_start = np.empty(rows + 1, dtype=np.int64)
        bounds = np.empty((2, rows * width), dtype=np.int64)
        seg_fg = np.empty(rows * width, dtype=np.uint32)
        seg_bg = np.empty(rows * width, dtype=np.uint32)
        n = _segment_kernel(
            top, bot, self.merge, LONG_RUN[self.mode], chars, row_start, bounds, seg_fg, seg_bg
        )
        keys = ((seg_fg[:n].astype(np.uint64) << np.uint64(32)) | seg_bg[:n]).tolist()
        if len(self._styles) > CACHE_LIMIT:
            self._styles.clear()
            self._colors.clear()
        styles = self._styles
        for key in set(keys).difference(styles):
            styles[key] = self._make_style(key)
        # From here on every loop runs in C (map/zip), not in Python bytecode: this is the
        # part of the frame that scales with the number of segments.
        text = chars.tobytes().decode("utf-32-le")  # the whole frame's characters in one go
        texts = map(text.__getitem__, map(slice, bounds[0, :n].tolist(), bounds[1, :n].tolist()))
        pairs = zip(texts, map(styles.__getitem__, keys), repeat(None))
        segments = list(map(tuple.__new__, repeat(Segment), pairs))  # Segment(text, style, None)
        starts = row_start.tolist()
        return [Strip(segments[starts[r] : starts[r + 1]], width) for r in range(rows)]

    def _make_style(self, key: int) -> Style:
        fg, bg = key >> 32, key & NONE
        return Style.from_color(self._color(fg), self._color(bg))

    def _color(self, code: int) -> Color | None:
        """A Rich colour for a code; Color.from_triplet is avoided (~7 us a call, lru-cached)."""
        if code == NONE:
            return None
        color = self._colors.get(code)
        if color is None:
            if self.mode == "truecolor":
                triplet = ColorTriplet(code >> 16, (code >> 8) & 0xFF, code & 0xFF)
                color = Color(f"#{code:06x}", ColorType.TRUECOLOR, None, triplet)
            else:
                color = Color.from_ansi(code)
            self._colors[code] = color
        return color

    @property
    def style_cache_size(self) -> int:
        """Number of cached Style objects (bounded by CACHE_LIMIT)."""
        return len(self._styles)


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
        file=StringIO(), force_terminal=True, color_system=_COLOR_SYSTEMS[mode], width=1000
    )
    fresh = (Strip(list(strip), strip.cell_length) for strip in strips)  # no cached renders
    return sum(len(strip.render(console).encode()) for strip in fresh)
