"""The sixel presenter: the numba encoder decoded back (tests/graphics_decode.py), and the real
viewer in a real `xterm -ti vt340` under Xvfb (issue 9's goal: mean error at most 4/255)."""

from __future__ import annotations

import shlex
import sys

import numpy as np

import termphong
from graphics_decode import sixel_images
from termphong.terminal import sixel
from termphong.terminal.presenters import Sixel
from test_kitty import _best_match
from xvfb import read_tty_size, tty_size_command, xdisplay_fixture

PERCENT = 2  # colours travel in whole percent: up to 1.3/255 off


def _roundtrip(image: np.ndarray) -> np.ndarray:
    (decoded,) = sixel_images(sixel.encode(image).encode())
    return decoded


def test_few_colours_come_back_exact_but_for_percent_rounding():
    rng = np.random.default_rng(1)
    palette = rng.integers(0, 256, (40, 3), dtype=np.uint8)
    image = palette[rng.integers(0, 40, (23, 31))]  # 23 rows: the last band is partial
    decoded = _roundtrip(image)
    assert decoded.shape == image.shape
    assert np.abs(decoded.astype(int) - image).max() <= PERCENT


def test_many_colours_get_at_most_256_and_stay_close():
    y, x = np.mgrid[0:120, 0:200]
    image = np.stack([x * 255 // 199, y * 255 // 119, (x + y) * 255 // 318], axis=2)
    image = image.astype(np.uint8)  # a smooth ramp: thousands of colours
    index, palette = sixel.palette_of(image)
    assert len(palette) <= 256 and index.max() < len(palette)
    assert np.abs(palette[index].astype(int) - image).mean() < 4.0
    assert np.abs(_roundtrip(image).astype(int) - image).mean() < 4.0


def test_runs_are_compressed():
    image = np.full((6, 300, 3), 200, dtype=np.uint8)
    body = sixel.encode(image)
    assert "!300~" in body and len(body) < 80


def test_presenter_sends_a_frame_only_when_it_changed():
    presenter = Sixel()
    image = np.full((12, 8, 3), 90, dtype=np.uint8)
    sent = presenter.encode(image, (1, 1)).graphics
    assert sent is not None and presenter.encode(image.copy(), (1, 1)).graphics is None
    assert presenter.restore() == sent  # Textual drew over it: the same picture again
    image[3, 3] = 10
    assert presenter.encode(image, (1, 1)).graphics is not None


def test_seed_render_mean_error():
    scene = termphong.load_scene("seed")
    rgb8 = termphong.to_rgb8(termphong.render(scene, 240, 160, shader="phong"), scene.gamma)
    assert np.abs(_roundtrip(rgb8).astype(int) - rgb8).mean() <= 1.0


# -- real xterm as a VT340 under Xvfb ---------------------------------------------------------

xdisplay = xdisplay_fixture("xterm")  # needs Xvfb and xterm, not kitty's xdotool


def test_real_xterm_sixel_mean_error(xdisplay, still_seed, tmp_path):
    path, scene = still_seed
    size_file = tmp_path / "size"
    viewer = shlex.join([sys.executable, "-m", "termphong", str(path), "--exit-after", "40"])
    command = f"{tty_size_command(size_file)}; {viewer}"
    proc = xdisplay.run(["xterm", "-ti", "vt340", "-geometry", "120x40+0+0", "-e", "sh", "-c",
                         command], {"COLORTERM": "truecolor"})
    try:
        cols, rows, cw, ch = read_tty_size(size_file)
        view = (cols * cw, (rows - 2) * ch)
        expected = termphong.to_rgb8(termphong.render(scene, *view, shader=scene.shader),
                                     scene.gamma).astype(np.int16)
        _, dx, dy = xdisplay.wait_for(lambda shot: (m := _best_match(shot, expected))[0] >= 0.9
                                      and m, 90, what=f"the {view[0]}x{view[1]} view")
        shot = xdisplay.screenshot()[dy:dy + view[1], dx:dx + view[0]].astype(np.int16)
        assert np.abs(shot - expected).mean() <= 4.0
    finally:
        proc.terminate()
        proc.wait(10)
        xdisplay.children.remove(proc)


def test_the_shared_digit_writer_writes_any_count_as_str_does():
    """terminal.digits.put_int: the numbers of sixel runs and half-block SGR colours."""
    from termphong.terminal.digits import put_int

    buf = np.zeros(32, dtype=np.uint8)
    for value in (*range(0, 1200), 9999, 10000, 123456, 2**31 - 1):
        end = put_int(buf, 3, value)
        assert buf[3:end].tobytes().decode() == str(value)
