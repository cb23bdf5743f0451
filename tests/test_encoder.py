"""Half-block encoder and quantiser: exact round trips, run merging, dithering, Textual output."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from rich.color import ColorType
from textual.app import App, ComposeResult
from textual.strip import Strip
from textual.widget import Widget

from screen import bytes_written, cell_colors, read_screen_cell, strip_cells
from termphong.terminal import HalfBlockEncoder
from termphong.terminal import encode as encode_module
from termphong.terminal.quantize import PALETTE_256, decode, quantize

RED, BLUE, TEAL = (200, 30, 40), (20, 40, 220), (51, 77, 77)


def flat(h: int, w: int, rgb: tuple[int, int, int]) -> np.ndarray:
    return np.full((h, w, 3), rgb, dtype=np.uint8)


def gradient(h: int = 40, w: int = 64) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([x * 255 // (w - 1), y * 255 // (h - 1), (x + y) * 2 % 256], -1).astype(
        np.uint8
    )


def cached_styles(enc: HalfBlockEncoder) -> int:
    """Style objects the encoder keeps across frames (bounded by CACHE_LIMIT)."""
    return len(enc._styles)


def cached_segments(enc: HalfBlockEncoder) -> int:
    """Segments it keeps, this frame's long ones included (bounded by CACHE_LIMIT)."""
    return len(enc._segments)


def noise(h: int = 30, w: int = 50, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def edge(h: int = 20, w: int = 30) -> np.ndarray:
    """Red on the left, blue on the right, and a horizontal edge falling inside cell row 2."""
    frame = flat(h, w, RED)
    frame[:, w // 2 :] = BLUE
    frame[5, :] = TEAL
    return frame


def decode_strips(strips: list[Strip]) -> np.ndarray:
    """Strips back to a (2R, W, 3) frame, using only the public read-back helpers."""
    rows = []
    for strip in strips:
        pairs = [cell_colors(char, style) for char, style in strip_cells(strip)]
        rows.append([p[0] for p in pairs])
        rows.append([p[1] for p in pairs])
    return np.array(rows, dtype=np.uint8)


def run_count(frame: np.ndarray) -> int:
    """Number of runs of equal (upper, lower) pixel pairs over all cell rows."""
    pairs = np.concatenate([frame[0::2], frame[1::2]], axis=-1)
    return int(pairs.shape[0] + np.any(pairs[:, 1:] != pairs[:, :-1], axis=-1).sum())


FRAMES = {"gradient": gradient(), "noise": noise(), "flat": flat(8, 10, TEAL), "edge": edge()}


@pytest.mark.parametrize("name", FRAMES)
@pytest.mark.parametrize("merge", [True, False])
def test_truecolor_round_trip_is_exact(name, merge):
    frame = FRAMES[name]
    strips = HalfBlockEncoder("truecolor", 8, merge=merge).encode(frame)
    assert len(strips) == frame.shape[0] // 2
    assert all(strip.cell_length == frame.shape[1] for strip in strips)
    np.testing.assert_array_equal(decode_strips(strips), frame)


def test_odd_height_is_padded_with_black():
    frame = gradient(7, 9)
    strips = HalfBlockEncoder().encode(frame)
    assert len(strips) == 4
    decoded = decode_strips(strips)
    np.testing.assert_array_equal(decoded[:7], frame)
    np.testing.assert_array_equal(decoded[7], 0)


def test_flat_rows_are_one_segment_of_spaces():
    strips = HalfBlockEncoder().encode(flat(6, 40, TEAL))
    for strip in strips:
        segments = list(strip)
        assert len(segments) == 1
        text, style, _ = segments[0]
        assert text == " " * 40
        assert style.color is None and tuple(style.bgcolor.triplet) == TEAL


def test_two_colour_rows_merge_into_one_segment():
    stripes = flat(2, 12, RED)
    stripes[:, 2::4] = BLUE
    stripes[:, 3::4] = BLUE
    checker = flat(2, 12, RED)
    checker[0, 1::2] = BLUE
    checker[1, 0::2] = BLUE
    for frame, text in [(stripes, "██  ██  ██  "), (checker, "▀▄" * 6)]:
        (merged,) = HalfBlockEncoder(merge=True).encode(frame)
        (runs,) = HalfBlockEncoder(merge=False).encode(frame)
        assert len(list(merged)) == 1 and merged.text == text
        assert len(list(runs)) == (6 if frame is stripes else 12)
        assert {char for char, _ in strip_cells(runs)} <= {"▀", " "}  # plain runs: ▀ and spaces


def test_long_solid_runs_keep_their_own_segment():
    # Red | blue, 15 cells each: two runs of spaces are fewer bytes than one run of "█" + " ".
    strips = HalfBlockEncoder().encode(edge())
    assert [segment.text for segment in strips[0]] == [" " * 15] * 2
    # The edge inside cell row 2 gives red/teal then blue/teal: two ▀ runs.
    assert [segment.text for segment in strips[2]] == ["▀" * 15] * 2


def test_merging_never_makes_more_segments_than_runs():
    for frame in FRAMES.values():
        merged = sum(len(list(s)) for s in HalfBlockEncoder(merge=True).encode(frame))
        runs = sum(len(list(s)) for s in HalfBlockEncoder(merge=False).encode(frame))
        assert merged <= runs == run_count(frame)


@settings(max_examples=60, deadline=None)
@given(
    frame=arrays(
        np.uint8,
        st.tuples(st.integers(1, 9), st.integers(1, 12), st.just(3)),
        elements=st.sampled_from([0, 7, 128, 255]),  # few values, so runs and merges happen
    ),
    merge=st.booleans(),
)
def test_property_truecolor_round_trip(frame, merge):
    strips = HalfBlockEncoder("truecolor", 8, merge=merge).encode(frame)
    decoded = decode_strips(strips)
    np.testing.assert_array_equal(decoded[: frame.shape[0]], frame)
    assert sum(len(list(s)) for s in strips) <= run_count(
        np.concatenate([frame, np.zeros_like(frame[:1])])[: 2 * len(strips)]
    )


@pytest.mark.parametrize(
    ("mode", "pixel_bound", "block_bound"),
    # Measured on this gradient: 256 17.3 / 1.1, 16 56.6 / 2.8 (mean abs error per channel, of
    # pixels and of 8x8-block means). Dithering trades pixel error for a faithful local mean.
    [("256", 18.0, 1.5), ("16", 60.0, 3.5)],
)
def test_palette_modes_are_close_to_the_input(mode, pixel_bound, block_bound):
    frame = gradient(64, 64)
    strips = HalfBlockEncoder(mode).encode(frame)
    out = decode_strips(strips).astype(float)
    inp = frame.astype(float)
    assert np.abs(out - inp).mean() < pixel_bound

    def blocks(a):
        return a.reshape(8, 8, 8, 8, 3).mean(axis=(1, 3))

    assert np.abs(blocks(out) - blocks(inp)).mean() < block_bound


@pytest.mark.parametrize(
    ("mode", "bits", "tolerance"),
    # 16 colours: the noise penalty of the pair choice leaves shades below ~4 % black (measured
    # mean shift 0.8 of 22); nearest-colour quantisation turns the whole gradient black.
    [("256", 8, 0.5), ("16", 8, 1.0), ("truecolor", 4, 0.5)],
)
def test_dithering_keeps_dark_gradients_bright(mode, bits, tolerance):
    y, x = np.mgrid[0:32, 0:64]
    dark = np.repeat((x * 0.6 + y * 0.2)[..., None], 3, axis=-1).round().astype(np.uint8)
    dithered = decode(quantize(dark, mode, bits), mode).astype(float)
    nearest = decode(quantize(dark, mode, bits, dither=False), mode).astype(float)
    assert abs(dithered.mean() - dark.mean()) < tolerance
    # The encoded screen agrees with the quantiser.
    np.testing.assert_array_equal(
        decode_strips(HalfBlockEncoder(mode, bits).encode(dark)), dithered
    )
    if mode == "16":  # nearest colour maps every shade here to black: the crushing we avoid
        assert nearest.mean() == 0 < dark.mean() - 10


def test_dithering_is_position_based_and_deterministic():
    frame = gradient()
    for mode in ("truecolor", "256", "16", "mono"):
        a = quantize(frame, mode, 5)
        np.testing.assert_array_equal(a, quantize(frame.copy(), mode, 5))
        shifted = quantize(np.roll(frame, 8, axis=1), mode, 5)  # the Bayer tile is 8 wide
        np.testing.assert_array_equal(np.roll(a, 8, axis=1), shifted)
    first = [list(s) for s in HalfBlockEncoder("256").encode(frame)]
    second = [list(s) for s in HalfBlockEncoder("256").encode(frame)]
    assert first == second


def test_fewer_bits_mean_fewer_colours():
    frame = gradient(64, 64)
    full = quantize(frame, "truecolor", 8)
    five = quantize(frame, "truecolor", 5)
    channels = decode(five, "truecolor")
    assert len(np.unique(channels)) <= 32
    assert len(np.unique(five)) < len(np.unique(full)) // 2
    assert {0, 255} <= set(np.unique(channels).tolist())  # re-expanded to the full range


def test_256_uses_cube_and_grey_ramp_only():
    codes = quantize(noise(), "256")
    assert codes.min() >= 16 and codes.max() <= 255
    grey = quantize(flat(8, 8, (118, 118, 118)), "256")
    assert set(np.unique(grey).tolist()) == {243}  # 8 + 10 * 11 = 118 exactly
    np.testing.assert_array_equal(PALETTE_256[243], (118, 118, 118))


def test_changed_rows_reports_exactly_the_changed_rows():
    enc = HalfBlockEncoder()
    frame = gradient(16, 20)
    first = enc.encode(frame)
    assert enc.changed_rows == list(range(8))
    again = enc.encode(frame.copy())
    assert enc.changed_rows == []
    assert all(a is b for a, b in zip(first, again, strict=True))  # unchanged rows: same Strip
    frame2 = frame.copy()
    frame2[5, 3] = (1, 2, 3)  # pixel row 5 -> cell row 2
    frame2[15, 19] = (9, 9, 9)  # last pixel row -> cell row 7
    third = enc.encode(frame2)
    assert enc.changed_rows == [2, 7]
    assert third[0] is first[0] and third[2] is not first[2]
    np.testing.assert_array_equal(decode_strips(third), frame2)
    enc.reset()
    enc.encode(frame2)
    assert enc.changed_rows == list(range(8))
    enc.encode(frame2[:, :10])  # a resize reports every row, even without reset()
    assert enc.changed_rows == list(range(8))


def test_style_objects_are_reused_across_frames():
    enc = HalfBlockEncoder()
    first = enc.encode(FRAMES["gradient"])
    enc.reset()
    second = enc.encode(FRAMES["gradient"])
    for a, b in zip(first, second, strict=True):
        assert all(sa.style is sb.style for sa, sb in zip(a, b, strict=True))


def test_style_cache_is_bounded(monkeypatch):
    monkeypatch.setattr(encode_module, "CACHE_LIMIT", 100)
    enc = HalfBlockEncoder()
    for seed in range(4):
        enc.encode(noise(10, 20, seed))  # 100 new styles each frame
        assert cached_styles(enc) <= 200


def test_mono_draws_shapes_without_colour():
    frame = flat(4, 6, (0, 0, 0))
    frame[0:2, 0:3] = 255  # top-left cell row: white
    frame[2, :] = 255  # cell row 1: white over black
    strips = HalfBlockEncoder("mono").encode(frame)
    assert all(len(list(s)) == 1 and list(s)[0].style is None for s in strips)
    assert [list(s)[0].text for s in strips] == ["███   ", "▀▀▀▀▀▀"]
    assert cell_colors("▀", None) == ((255,) * 3, (0,) * 3)
    assert cell_colors("▒", None) == ((128,) * 3, (128,) * 3)


def test_bytes_written_counts_what_textual_writes():
    strips = HalfBlockEncoder().encode(flat(2, 30, TEAL))
    assert bytes_written(strips, "truecolor") == len("\x1b[48;2;51;77;77m" + " " * 30 + "\x1b[0m")
    for frame, mode, smaller in [(gradient(), "16", True), (edge(), "truecolor", False)]:
        merged = bytes_written(HalfBlockEncoder(mode).encode(frame), mode)
        runs = bytes_written(HalfBlockEncoder(mode, merge=False).encode(frame), mode)
        assert merged < runs if smaller else merged == runs


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="bits"):
        HalfBlockEncoder("truecolor", 3)
    with pytest.raises(ValueError, match="colour mode"):
        HalfBlockEncoder("rgb")
    with pytest.raises(ValueError, match="H, W, 3"):
        HalfBlockEncoder().encode(np.zeros((4, 4), dtype=np.uint8))


# --- through a real Textual screen -------------------------------------------------------------


class FrameView(Widget):
    """The smallest Line API view: one pre-encoded strip per line."""

    DEFAULT_CSS = "FrameView { width: 1fr; height: 1fr; }"

    def __init__(self, strips: list[Strip], keep_filters: bool) -> None:
        super().__init__()
        self.strips = strips
        self.keep_filters = keep_filters

    def render_line(self, y: int) -> Strip:
        return self.strips[y] if y < len(self.strips) else Strip.blank(self.size.width)

    def get_line_filters(self):
        # The real view drops the app-wide filters: its colours are already what it wants shown.
        return super().get_line_filters() if self.keep_filters else []


class FrameApp(App):
    def __init__(self, strips: list[Strip], keep_filters: bool = False) -> None:
        super().__init__()
        self.strips = strips
        self.keep_filters = keep_filters

    def compose(self) -> ComposeResult:
        yield FrameView(self.strips, self.keep_filters)


async def screen_frame(strips: list[Strip], w: int, keep_filters: bool):
    """Run the app headless and read every cell back as (upper, lower) RGB, plus the styles.

    (No pytest-asyncio here: the tests drive this coroutine with asyncio.run.)"""
    app = FrameApp(strips, keep_filters)
    async with app.run_test(size=(w, len(strips))):
        cells = [[read_screen_cell(app.screen, x, y) for x in range(w)] for y in range(len(strips))]
        styles = [[app.screen.get_style_at(x, y) for x in range(w)] for y in range(len(strips))]
    rows = []
    for line in cells:
        pairs = [cell_colors(char, style) for char, style in line]
        rows += [[p[0] for p in pairs], [p[1] for p in pairs]]
    return np.array(rows, dtype=np.uint8), cells, styles


@pytest.mark.parametrize("keep_filters", [False, True])
def test_truecolor_reaches_the_screen(keep_filters):
    frame = np.concatenate([edge(8, 12), gradient(8, 12)])
    strips = HalfBlockEncoder("truecolor").encode(frame)
    shown, cells, styles = asyncio.run(screen_frame(strips, 12, keep_filters))
    np.testing.assert_array_equal(shown, frame)  # the app's ANSIToTruecolor keeps truecolor as is
    assert all(
        cell[1] == style
        for line, sl in zip(cells, styles, strict=True)
        for cell, style in zip(line, sl, strict=True)
    )  # same style as get_style_at


def test_palette_colours_need_the_filter_dropped():
    frame = gradient(8, 16)
    strips = HalfBlockEncoder("16").encode(frame)
    expected = decode_strips(strips)
    shown, _, styles = asyncio.run(screen_frame(strips, 16, keep_filters=False))
    np.testing.assert_array_equal(shown, expected)
    assert {s.bgcolor.type for line in styles for s in line} == {ColorType.STANDARD}
    # With the app's filters, indexed colours are rewritten to the theme's truecolor values.
    _, _, filtered = asyncio.run(screen_frame(strips, 16, keep_filters=True))
    assert {s.bgcolor.type for line in filtered for s in line} == {ColorType.TRUECOLOR}


# --- speed machinery: preset ANSI codes, cached segments, lazy imports --------------------------


SYSTEMS = {"truecolor": "truecolor", "256": "256", "16": "standard"}


@pytest.mark.parametrize("mode", list(SYSTEMS))
def test_preset_ansi_codes_are_what_textual_would_write(mode):
    # The encoder presets Style._ansi; Textual would otherwise compute it (Strip.render_ansi).
    from io import StringIO

    from rich.console import Console
    from rich.segment import Segment
    from rich.style import Style

    console = Console(file=StringIO(), force_terminal=True, color_system=SYSTEMS[mode])
    frame = np.concatenate([gradient(), noise(40, 64), edge(40, 64)])
    strips = HalfBlockEncoder(mode).encode(frame)
    styles = {segment.style for strip in strips for segment in strip}
    assert len(styles) > 50
    compute = Strip.render_ansi.__wrapped__  # the uncached body, on a fresh equal style
    for style in styles:
        assert style._ansi == compute(
            Strip, Style.from_color(style.color, style.bgcolor), console._color_system
        )
    for strip in strips:  # and whole lines render the same as with fresh (un-preset) styles
        fresh = [Segment(t, Style.from_color(s.color, s.bgcolor)) for t, s, _ in strip]
        assert Strip(list(strip)).render(console) == Strip(fresh).render(console)


def _terminal_cells(text: str, width: int) -> list[tuple[str, str, str]]:
    """(character, fg, bg) of each cell after a terminal (pyte) takes `text`; a space's
    foreground is invisible and left out."""
    import pyte

    screen = pyte.Screen(width, 1)
    pyte.Stream(screen).feed(text)
    cells = [screen.buffer[0][x] for x in range(width)]
    return [(c.data, "" if c.data == " " else c.fg, c.bg) for c in cells]


@pytest.mark.parametrize("mode", list(SYSTEMS))
def test_the_rows_escapes_show_what_textual_would_write(mode):
    # The encoder fills each strip's render cache (Strip._render_cache, which Textual's
    # Strip.render returns as is): a terminal must show the same cells as with Textual's own
    # rendering of the segments, in fewer bytes, in every frame, ending in the reset state.
    from io import StringIO

    from rich.console import Console

    console = Console(file=StringIO(), force_terminal=True, color_system=SYSTEMS[mode])
    enc = HalfBlockEncoder(mode)
    frames = [np.concatenate([gradient(), noise(40, 64), edge(40, 64)]),
              np.concatenate([edge(40, 64), gradient(), noise(40, 64)])]
    frames[1][:, 20:] = frames[1][:, 20:21]  # long runs, other colours than frame one's
    ours = textual = 0
    for frame in frames:
        strips = enc.encode(frame)
        for r in enc.changed_rows:
            strip = strips[r]
            text = strip.render(console)
            fresh = Strip(list(strip), strip.cell_length).render(console)
            assert text.endswith("\x1b[0m") and strip._render_cache is text
            assert _terminal_cells(text, 64) == _terminal_cells(fresh, 64), r
            ours, textual = ours + len(text), textual + len(fresh)
    assert ours < 0.95 * textual  # noise; a close-up saves ~20%


def test_short_segments_are_reused_across_frames_and_long_ones_are_exact():
    enc = HalfBlockEncoder()
    frame = noise(20, 30)
    frame[:, 10:] = frame[:, 10:11]  # long runs of equal columns after the first ten
    first = enc.encode(frame)
    assert any(len(s.text) > encode_module.SHORT for strip in first for s in strip)
    second = enc.encode(frame[:, ::-1].copy())  # every row changes; the same segments recur
    np.testing.assert_array_equal(decode_strips(second), frame[:, ::-1])
    enc.reset()
    third = enc.encode(frame)
    np.testing.assert_array_equal(decode_strips(third), frame)
    for a, b in zip(first, third, strict=True):
        for sa, sb in zip(a, b, strict=True):
            assert sa == sb
            if len(sa.text) <= encode_module.SHORT:
                assert sa is sb  # the cached Segment itself


def test_segment_ids_cover_every_short_text():
    # Every pattern of up to SHORT cells has its own id and text.
    texts = encode_module.SHORT_TEXTS
    short = [texts[length << 6 | code] for length in range(1, 4) for code in range(4**length)]
    assert len(set(short)) == len(short) == 4 + 16 + 64
    assert all(set(t) <= set(encode_module.CELL_CHARS) for t in short)


def test_segment_cache_is_bounded(monkeypatch):
    monkeypatch.setattr(encode_module, "CACHE_LIMIT", 100)
    enc = HalfBlockEncoder()
    for seed in range(4):
        enc.encode(noise(10, 20, seed))  # ~100 new segments each frame
        assert cached_segments(enc) <= 100 + 100  # the limit plus one frame's cells
        np.testing.assert_array_equal(
            decode_strips(enc.encode(noise(10, 20, seed))), noise(10, 20, seed)
        )


def test_kernels_release_the_gil_and_are_cached():
    from termphong.terminal import quantize as quantize_module

    kernels = [
        obj
        for module in (encode_module, quantize_module)
        for obj in vars(module).values()
        if hasattr(obj, "targetoptions") and hasattr(obj, "py_func")
    ]
    assert len(kernels) >= 8
    for kernel in kernels:
        assert kernel.targetoptions.get("nogil") is True, kernel.__name__
        assert type(kernel._cache).__name__ != "NullCache", kernel.__name__


def test_colour_detection_does_not_import_textual():
    # So the CLI can set TEXTUAL_COLOR_SYSTEM before Textual reads it (at import time).
    import subprocess
    import sys

    code = (
        "import sys, termphong.terminal.colors, termphong.terminal.link\n"
        "assert 'textual' not in sys.modules, 'textual imported'\n"
        "from termphong.terminal import HalfBlockEncoder, detect_color_mode, quantize\n"
        "assert 'textual' in sys.modules and hasattr(quantize, 'quantize')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
