"""The indexed-colour quantiser (issue 14): the mean of a small area is the true colour.

Issue 22: a settled 256-colour frame (nothing moves) is error-diffused, which keeps the means
where the ordered dither cannot (issue 22's dark scene, `scene_files.DARK_SCENE`).
"""

from __future__ import annotations

from io import StringIO

import numpy as np
import pytest
from rich.console import Console

import termphong
from ptyterm import PaneCapture
from scene_files import dark_scene
from screen import bytes_written
from termphong.terminal.encode import HalfBlockEncoder
from termphong.terminal.quantize import PALETTE_256, decode, quantize, tetrahedra

SCENES = termphong.scene.scenes_dir()
COLS, ROWS = 120, 40  # cells; half-block pixels are COLS x 2*ROWS
# Block grids shifted by (rows, columns) of half-block pixels: a mean kept at one grid only
# would be a pattern fitted to the measure, not a faithful picture.
OFFSETS = [(0, 0), (4, 2), (2, 1), (6, 3)]


def cell_blocks(rgb: np.ndarray) -> np.ndarray:
    """Mean colour of each 4x4-cell block (4 pixels wide, 8 half-block pixels tall)."""
    h, w, _ = rgb.shape
    a = rgb[: h // 8 * 8, : w // 4 * 4].astype(np.float64)
    return a.reshape(h // 8, 8, w // 4, 4, 3).mean(axis=(1, 3))


def frame(name: str, t: float, cols: int = COLS, rows: int = ROWS) -> np.ndarray:
    scene = termphong.load_scene(SCENES / f"{name}.toml")
    return termphong.to_rgb8(termphong.render(scene, cols, 2 * rows, time=t), scene.gamma)


def kept(shown: np.ndarray, rgb: np.ndarray, dy: int = 0, dx: int = 0) -> float:
    """The share of 4x4-cell blocks (grid shifted by dy, dx pixels) whose mean colour is within
    6/255 of the true one in every channel (issue 22's measure)."""
    err = np.abs(cell_blocks(shown[dy:, dx:]) - cell_blocks(rgb[dy:, dx:])).max(axis=2)
    return float((err <= 6).mean())


def on_screen(strips, cols: int, rows: int) -> np.ndarray:
    """The pixels a terminal shows for these strips: Textual's bytes for them (Strip.render in
    256 colours) fed to pyte, each cell's half-block colours read back in xterm's palette."""
    console = Console(file=StringIO(), force_terminal=True, color_system="256", width=1000)
    data = b"\n".join(strip.render(console).encode() for strip in strips)
    screen = PaneCapture(data, cols, rows)
    return np.array([[screen.half_block(x, y)[half] for x in range(cols)]
                     for y in range(rows) for half in (0, 1)], dtype=np.uint8)


@pytest.fixture(scope="module")
def dark(tmp_path_factory) -> termphong.Scene:
    return termphong.load_scene(dark_scene(tmp_path_factory.mktemp("dark")))


@pytest.mark.parametrize("name", ["seed", "mix", "lights", "materials"])
@pytest.mark.parametrize("t", [0.0, 0.7, 2.3])
def test_256_colour_blocks_keep_their_mean(name, t):
    rgb = frame(name, t)
    shown = decode(quantize(rgb, "256"), "256")
    err = np.abs(cell_blocks(shown) - cell_blocks(rgb)).max(axis=2)
    assert (err <= 6).mean() >= 0.95


def test_flat_colours_mix_to_themselves():
    rng = np.random.default_rng(3)
    for colour in rng.integers(0, 256, (300, 3)):
        tile = np.broadcast_to(colour.astype(np.uint8), (8, 8, 3)).copy()
        mean = decode(quantize(tile, "256"), "256").reshape(-1, 3).mean(axis=0)
        assert np.abs(mean - colour).max() <= 4.0, colour


def test_the_reports_teal_stays_teal():
    """(51, 76, 76) went grey (68, 68, 68) with a nearest match; now green and blue stay ahead."""
    tile = np.full((8, 8, 3), (51, 76, 76), dtype=np.uint8)
    codes = quantize(tile, "256")
    mean = decode(codes, "256").reshape(-1, 3).mean(axis=0)
    assert np.abs(mean - (51, 76, 76)).max() <= 3.0
    assert mean[1] - mean[0] > 20
    assert len(np.unique(codes)) == 2  # a two-colour dither keeps the encoder's runs long
    assert np.all(codes >= 16)  # never the theme-dependent system colours


def test_dither_has_no_vertical_stripes():
    """In a flat colour's 8x8 tile, every band of two pixel columns holds nearly the same mix
    (within a fifth of the widest palette step mixed); a finer alternation is invisible."""
    rng = np.random.default_rng(4)
    for colour in rng.integers(0, 256, (200, 3)):
        tile = np.broadcast_to(colour.astype(np.uint8), (8, 8, 3)).copy()
        shown = decode(quantize(tile, "256"), "256").astype(float)
        step = np.ptp(shown.reshape(-1, 3), axis=0).max()
        bands = shown.reshape(8, 4, 2, 3).mean(axis=(0, 2))  # (4 bands, 3)
        assert np.ptp(bands, axis=0).max() <= step / 5, colour


def test_still_frames_encode_to_identical_bytes():
    rgb = frame("seed", 1.0)
    for mode in ("256", "16"):
        a = HalfBlockEncoder(mode).encode(rgb)
        b = HalfBlockEncoder(mode).encode(rgb.copy())
        assert [list(s) for s in a] == [list(s) for s in b]
        enc = HalfBlockEncoder(mode)
        enc.encode(rgb)
        enc.encode(rgb.copy())
        assert enc.changed_rows == []  # nothing to send for a still scene
        assert bytes_written(a, mode) == bytes_written(b, mode)


def test_tetrahedra_cover_the_cube_and_hold_every_colour():
    t = tetrahedra("256")
    assert np.array_equal(t.colors, PALETTE_256[16:].astype(float))
    assert np.all(t.start >= 0)
    assert np.all(np.abs(np.linalg.det(t.inverse)) > 0)  # no flat tetrahedron


def test_16_colours_keep_most_means():
    """16 colours as well as they allow: colours outside their hull (pure blue) cannot be mixed."""
    rgb = frame("seed", 0.7)
    shown = decode(quantize(rgb, "16"), "16")
    err = np.abs(cell_blocks(shown) - cell_blocks(rgb)).max(axis=2)
    assert (err <= 6).mean() >= 0.9


@pytest.mark.parametrize(("cols", "rows"), [(100, 28), (120, 40)])
def test_dark_scene_settled_keeps_block_means(dark, cols, rows):
    """Issue 22: ordered, 93.7% of the dark scene's blocks at 100x28 cells were within 6/255
    (its blue background lies 50-100 levels from every entry: a mix cut by an edge misses its
    mean by up to 9); settled (diffused), at least 95% at every grid offset, read off a screen."""
    rgb = termphong.to_rgb8(termphong.render(dark, cols, 2 * rows), dark.gamma)
    shown = on_screen(HalfBlockEncoder("256").encode(rgb, settled=True), cols, rows)
    assert np.array_equal(shown, decode(quantize(rgb, "256", diffuse=True), "256"))
    for dy, dx in OFFSETS:
        assert kept(shown, rgb, dy, dx) >= 0.95, (dy, dx)


@pytest.mark.parametrize("name", ["seed", "mix", "lights", "materials", "spot"])
@pytest.mark.parametrize(("cols", "rows"), [(100, 28), (120, 40)])
def test_settled_bundled_scenes_keep_means_no_worse(name, cols, rows):
    """Settled, each bundled scene keeps at least as many block means as ordered (measured:
    95.3-100% ordered, 98.7-100% settled) and at least 97% at every grid offset."""
    rgb = frame(name, 0.7, cols, rows)
    settled = decode(quantize(rgb, "256", diffuse=True), "256")
    assert kept(settled, rgb) >= kept(decode(quantize(rgb, "256"), "256"), rgb)
    for dy, dx in OFFSETS:
        assert kept(settled, rgb, dy, dx) >= 0.97, (dy, dx)


def test_settled_frame_is_drawn_once_and_only_in_256_colours(dark):
    """A settled frame is the same every time (a still view sends nothing more); it differs
    from the moving one in 256 colours only: truecolor, 16 colours and mono are unchanged."""
    rgb = termphong.to_rgb8(termphong.render(dark, 60, 40), dark.gamma)
    enc = HalfBlockEncoder("256")
    moving = [list(s) for s in enc.encode(rgb)]
    settled = [list(s) for s in enc.encode(rgb, settled=True)]
    assert settled != moving and enc.changed_rows
    enc.encode(rgb.copy(), settled=True)
    assert enc.changed_rows == []
    for mode in ("truecolor", "16", "mono"):
        plain = HalfBlockEncoder(mode)
        assert not plain.settles
        assert ([list(s) for s in plain.encode(rgb)]
                == [list(s) for s in HalfBlockEncoder(mode).encode(rgb, settled=True)])
    assert HalfBlockEncoder("256").settles and not HalfBlockEncoder("256", dither=False).settles
