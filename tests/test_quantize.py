"""The indexed-colour quantiser (issue 14): the mean of a small area is the true colour."""

from __future__ import annotations

import numpy as np
import pytest

import termphong
from screen import bytes_written
from termphong.terminal.encode import HalfBlockEncoder
from termphong.terminal.quantize import PALETTE_256, decode, quantize, tetrahedra

SCENES = termphong.scene.scenes_dir()
COLS, ROWS = 120, 40  # cells; half-block pixels are COLS x 2*ROWS


def cell_blocks(rgb: np.ndarray) -> np.ndarray:
    """Mean colour of each 4x4-cell block (4 pixels wide, 8 half-block pixels tall)."""
    h, w, _ = rgb.shape
    a = rgb[: h // 8 * 8, : w // 4 * 4].astype(np.float64)
    return a.reshape(h // 8, 8, w // 4, 4, 3).mean(axis=(1, 3))


def frame(name: str, t: float) -> np.ndarray:
    scene = termphong.load_scene(SCENES / f"{name}.toml")
    return termphong.to_rgb8(termphong.render(scene, COLS, 2 * ROWS, time=t), scene.gamma)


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
