"""Half-block encoder: an RGB frame to Textual ``Strip``s, two pixels per terminal cell.

A frame's bytes are mostly escape codes, one set per segment, so the encoder packs as many cells
as it can into each two-colour segment, and writes each row's escapes itself in numba (a colour
only where it changes, one reset per row), which Textual sends as they are: the UI thread
renders no segment, and a close-up's thousands of segments cost little Python work.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import repeat
from typing import Any

import numpy as np
from numba import njit
from rich.color import Color, ColorSystem, ColorTriplet, ColorType
from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip

from .colors import ColorMode
from .digits import put_int
from .quantize import MODES, MONO_LEVELS, quantize

NONE = 0xFFFFFFFF  # "no colour" in the segment kernel's fg / bg codes
CACHE_LIMIT = 65536  # styles (and as many segments) kept across frames before both are cleared
# A segment has two colours, X (foreground) and Y (background); a cell whose pixels are among
# them is ▀ (upper X, lower Y), ▄ (upper Y, lower X), █ (both X) or a space (both Y: 1 byte, not 3).
UPPER, LOWER, FULL, SPACE = "▀", "▄", "█", " "
# Packed segment ids (see _ids_kernel). A colour code takes 25 bits: codes are below 2**24 in
# every mode, and 2**24 stands for "no colour".
NO_COLOR_25 = 1 << 24
SHORT = 3  # segments of up to this many cells are cached across frames
LONG_ID = 1 << 62  # ids LONG_ID + j: this frame's j-th longer segment
CELL_CHARS = (SPACE, UPPER, LOWER, FULL)  # 2-bit character codes in a short segment's id
# A short segment's text from the low 8 bits of its id (length << 6 | character codes).
SHORT_TEXTS = [
    "".join(CELL_CHARS[(low >> 2 * k) & 3] for k in range(low >> 6)) for low in range(256)
]
MONO_RAMP = " ░▒▓█"  # coverage 0, 1/4, 1/2, 3/4, 1 for levels 0..MONO_LEVELS-1


@njit(cache=True, nogil=True)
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


@njit(cache=True, nogil=True)
def _ids_kernel(chars, bounds, seg_fg, seg_bg, n, short, ids, long_keys, long_text):
    """One integer id per segment, for the encoder's segment cache.

    A segment of at most ``short`` cells gets
    ``style_key << 8 | length << 6 | character codes`` (2 bits a cell, index into CELL_CHARS),
    where ``style_key = fg25 << 25 | bg25`` (25-bit colour codes, 2**24: no colour), so equal
    segments get equal ids in every frame. The j-th longer segment gets ``LONG_ID + j``; its
    style key goes to long_keys[j] and its characters to long_text, each segment's followed by
    a newline. Returns (number of long segments, length of long_text used, without the last
    newline).
    """
    none = np.uint32(0xFFFFFFFF)
    no_color = np.uint64(1 << 24)
    flat = chars.reshape(-1)
    m = 0
    t = 0
    for s in range(n):
        fg = no_color if seg_fg[s] == none else np.uint64(seg_fg[s])
        bg = no_color if seg_bg[s] == none else np.uint64(seg_bg[s])
        key = (fg << np.uint64(25)) | bg
        start = bounds[0, s]
        length = bounds[1, s] - start
        if length <= short:
            code = np.uint64(0)
            for k in range(length):
                c = flat[start + k]
                two = 0 if c == 0x20 else (1 if c == 0x2580 else (2 if c == 0x2584 else 3))
                code |= np.uint64(two) << np.uint64(2 * k)
            ids[s] = (key << np.uint64(8)) | (np.uint64(length) << np.uint64(6)) | code
        else:
            ids[s] = np.uint64(1 << 62) + np.uint64(m)
            long_keys[m] = key
            for k in range(length):
                long_text[t] = flat[start + k]
                t += 1
            long_text[t] = 0x0A  # newline: the split point
            t += 1
            m += 1
    return m, max(t - 1, 0)


@njit(cache=True, nogil=True)
def _sgr(out, pos, code, truecolor, fg):
    """One colour's SGR parameters at pos: "38;2;r;g;b", "38;5;n", "3n", "9n" or, for NONE,
    "39" (the default colour); 4x/10x and "49" for the background."""
    if code == NONE:
        out[pos] = 0x33 if fg else 0x34  # 3 / 4
        out[pos + 1] = 0x39  # 9
        return pos + 2
    if truecolor or code >= 16:
        out[pos] = 0x33 if fg else 0x34  # 3 / 4
        out[pos + 1] = 0x38  # 8
        out[pos + 2] = 0x3B
        out[pos + 3] = 0x32 if truecolor else 0x35  # 2 / 5
        pos += 4
        parts = 3 if truecolor else 1
        for j in range(parts):
            out[pos] = 0x3B
            pos = put_int(out, pos + 1, (code >> (8 * (parts - 1 - j))) & 0xFF)
        return pos
    return put_int(out, pos, (30 if fg else 40) + code if code < 8 else (82 if fg else 92) + code)


@njit(cache=True, nogil=True)
def _escapes_kernel(chars, bounds, seg_fg, seg_bg, row_start, truecolor, out, row_end):
    """Each row's bytes as a terminal should get them: a colour is sent only when it differs
    from the one the terminal already has (a run of spaces needs no foreground), and only the
    row's end resets. Textual's own rendering resets after every segment and repeats both
    colours: ~20% more bytes in a close-up. UTF-8 into out; row r ends at row_end[r]."""
    none = np.uint32(0xFFFFFFFF)
    flat = chars.reshape(-1)
    pos = 0
    for r in range(row_start.shape[0] - 1):
        cf = none  # the terminal's colours (after the previous row's reset: none)
        cb = none
        for s in range(row_start[r], row_start[r + 1]):
            fg = seg_fg[s]
            bg = seg_bg[s]
            start = bounds[0, s]
            end = bounds[1, s]
            spaces = True
            for k in range(start, end):
                if flat[k] != 0x20:
                    spaces = False
                    break
            need_fg = not spaces and fg != cf
            need_bg = bg != cb
            if need_fg or need_bg:
                out[pos] = 0x1B
                out[pos + 1] = 0x5B  # [
                pos += 2
                if need_fg:
                    pos = _sgr(out, pos, fg, truecolor, True)
                    cf = fg
                if need_bg:
                    if need_fg:
                        out[pos] = 0x3B
                        pos += 1
                    pos = _sgr(out, pos, bg, truecolor, False)
                    cb = bg
                out[pos] = 0x6D  # m
                pos += 1
            for k in range(start, end):
                c = flat[k]
                if c < 0x80:
                    out[pos] = c
                    pos += 1
                else:  # the block characters U+2580..U+2588: three bytes
                    out[pos] = 0xE0 | (c >> 12)
                    out[pos + 1] = 0x80 | ((c >> 6) & 0x3F)
                    out[pos + 2] = 0x80 | (c & 0x3F)
                    pos += 3
        if cf != none or cb != none:
            out[pos] = 0x1B
            out[pos + 1] = 0x5B
            out[pos + 2] = 0x30
            out[pos + 3] = 0x6D  # ESC[0m
            pos += 4
        row_end[r] = pos
    return pos


@njit(cache=True, nogil=True)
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


class _Cache(dict):
    """A dict that builds a missing value with ``make(key)``; a hit runs no Python code."""

    def __init__(self, make: Callable[[int], Any]) -> None:
        super().__init__()
        self.make = make

    def __missing__(self, key: int) -> Any:
        value = self[key] = self.make(key)
        return value


class HalfBlockEncoder:
    """Encode (2R, W, 3) uint8 frames into R Strips of W half-block cells.

    Rows whose codes did not change are returned as the same Strip objects and left out of
    ``changed_rows``. Styles (with their ANSI codes preset) and Segments of up to SHORT cells
    are cached across frames under one integer id; longer ones are cut from one string.
    ``merge=False`` emits one segment per run of equal pixel pairs, with ``▀`` and spaces only
    (for fonts that draw ``▄`` and ``█`` badly); ``mono`` emits shade characters, no colour.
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
        self._system: ColorSystem = ColorMode(mode).system
        self._styles: dict[int, Style] = _Cache(self._make_style)
        self._segments: dict[int, Segment] = _Cache(self._make_segment)
        self._colors: dict[int, tuple[Color | None, str, str]] = _Cache(self._make_color)
        self._codes: np.ndarray | None = None
        self._strips: list[Strip] = []

    def reset(self) -> None:
        """Forget the previous frame (after a resize): the next encode reports every row."""
        self._codes = None
        self._strips = []

    @property
    def settles(self) -> bool:
        """Whether a settled frame (``encode(..., settled=True)``) is drawn differently: in 256
        colours with dithering, where it is error-diffused (see quantize)."""
        return self.dither and self.mode == "256"

    def encode(self, rgb8: np.ndarray, settled: bool = False) -> list[Strip]:
        """Encode a frame; an odd number of pixel rows is padded with a black row at the bottom.

        ``settled``: the frame stays on screen (nothing moves, no edit for a while), so 256
        colours may error-diffuse it: every area's mean colour kept, but a pattern that any
        change moves everywhere (every row resent), which a moving view cannot afford.
        """
        if rgb8.ndim != 3 or rgb8.shape[2] != 3:
            raise ValueError(f"expected an (H, W, 3) uint8 frame, got shape {rgb8.shape}")
        if rgb8.shape[0] % 2:
            rgb8 = np.concatenate([rgb8, np.zeros_like(rgb8[:1])], axis=0)
        diffuse = settled and self.settles
        codes = quantize(rgb8, self.mode, self.bits, self.dither, diffuse)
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
        cells = rows * width
        chars = np.empty(top.shape, dtype=np.uint32)
        row_start = np.empty(rows + 1, dtype=np.int64)
        bounds = np.empty((2, cells), dtype=np.int64)
        seg_fg = np.empty(cells, dtype=np.uint32)
        seg_bg = np.empty(cells, dtype=np.uint32)
        n = _segment_kernel(
            top, bot, self.merge, ColorMode(self.mode).long_run, chars, row_start, bounds, seg_fg,
            seg_bg,
        )
        ids = np.empty(n, dtype=np.uint64)
        long_keys = np.empty(n, dtype=np.uint64)
        long_text = np.empty(cells + n, dtype=np.uint32)
        m, used = _ids_kernel(chars, bounds, seg_fg, seg_bg, n, SHORT, ids, long_keys, long_text)
        if len(self._styles) > CACHE_LIMIT or len(self._segments) > CACHE_LIMIT:
            self._styles.clear()
            self._segments.clear()
            self._colors.clear()
        # From here on every loop runs in C (map/zip/split), not in Python bytecode: this is
        # the part of the frame that scales with the number of segments. Only cache misses
        # (new colour pairs) run Python code, in _make_style and _make_segment.
        segments = self._segments
        if m:  # this frame's longer segments go in under the ids LONG_ID + j
            texts = long_text[:used].tobytes().decode("utf-32-le").split("\n")
            styles = map(self._styles.__getitem__, long_keys[:m].tolist())
            pairs = zip(texts, styles, repeat(None))
            made = map(tuple.__new__, repeat(Segment), pairs)  # Segment(text, style, None)
            segments.update(zip(range(LONG_ID, LONG_ID + m), made, strict=True))
        row = list(map(segments.__getitem__, ids.tolist()))
        starts = row_start.tolist()
        out = np.empty(36 * n + 3 * cells + 4 * rows, dtype=np.uint8)
        row_end = np.empty(rows, dtype=np.int64)
        nbytes = _escapes_kernel(chars, bounds, seg_fg, seg_bg, row_start, self.mode == "truecolor",
                               out, row_end)
        raw = out[:nbytes].tobytes()
        ends = row_end.tolist()
        strips = []
        for r in range(rows):
            strip = Strip(row[starts[r] : starts[r + 1]], width)
            # Textual's Strip.render returns this as is: the UI thread joins no segment (a strip
            # the compositor must cut, under an overlay, is rendered from its segments).
            strip._render_cache = raw[ends[r - 1] if r else 0 : ends[r]].decode()  # noqa: SLF001
            strips.append(strip)
        return strips

    def _make_segment(self, sid: int) -> Segment:
        """The Segment for a short segment's id (see _ids_kernel)."""
        style = self._styles[sid >> 8]
        return tuple.__new__(Segment, (SHORT_TEXTS[sid & 0xFF], style, None))

    def _make_style(self, key: int) -> Style:
        """The Style for a packed (fg25 << 25 | bg25) key, with its ANSI codes preset.

        Textual's ``Strip.render`` uses a Style's ``_ansi`` when set and otherwise computes it
        (``Strip.render_ansi``, an lru_cache: a hash and an equality test per segment). The
        preset string is what that computes for the mode's colour system (tests check it).
        """
        colors = self._colors
        fg, fg_ansi, _ = colors[key >> 25]
        bg, _, bg_ansi = colors[key & (2 * NO_COLOR_25 - 1)]
        style = Style.from_color(fg, bg)
        style._ansi = f"{fg_ansi};{bg_ansi}" if fg_ansi and bg_ansi else fg_ansi or bg_ansi
        return style

    def _make_color(self, code: int) -> tuple[Color | None, str, str]:
        """(Rich colour, its foreground ANSI codes, its background ANSI codes) for a code.

        Truecolor builds the colour and Rich's codes directly: Color.from_triplet and
        Color.get_ansi_codes cost ~7 and ~5 us a call (lru caches far smaller than a frame's
        colours), so a frame of new colours took ~0.4 s.
        """
        if code in (NONE, NO_COLOR_25):
            return None, "", ""
        if self.mode == "truecolor":
            r, g, b = code >> 16, (code >> 8) & 0xFF, code & 0xFF
            triplet = tuple.__new__(ColorTriplet, (r, g, b))  # ColorTriplet(r, g, b)
            color = tuple.__new__(Color, (f"#{code:06x}", ColorType.TRUECOLOR, None, triplet))
            return color, f"38;2;{r};{g};{b}", f"48;2;{r};{g};{b}"
        color = Color.from_ansi(code)  # at most 256 of these
        shown = color.downgrade(self._system)  # as Strip.render_ansi does (a no-op here)
        return color, ";".join(shown.get_ansi_codes(True)), ";".join(shown.get_ansi_codes(False))
