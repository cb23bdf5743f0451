"""The kitty graphics presenter: its escapes decoded back (tests/graphics_decode.py), and the
real viewer in a real kitty under Xvfb, whose screenshot must equal `render()` at the view's
pixel size (issue 9's goal: 99% of the view's pixels within 2/255).

The Xvfb tests use tests/xvfb.py (the colour work's X display helper) and skip, saying why,
where it, Xvfb, kitty, xdotool or Pillow's XCB screenshots are missing.
"""

from __future__ import annotations

import base64
import os
import shlex
import subprocess
import sys

import numpy as np
import pytest

import termphong
from graphics_decode import APC, kitty_events
from termphong.terminal import kitty
from termphong.terminal.presenters import Kitty
from xvfb import read_tty_size, tty_size_command

RNG = np.random.default_rng(9)


def _noise(height: int, width: int) -> np.ndarray:
    return RNG.integers(0, 256, (height, width, 3), dtype=np.uint8)


def test_direct_transmission_is_chunked_zlib_rgb():
    image = _noise(90, 120)  # noise: ~32 KB that zlib cannot shrink, so several chunks
    raw = kitty.transmit(image, 5, (15, 6)).encode()
    chunks = list(APC.finditer(raw))
    assert len(chunks) > 2
    assert all(len(m.group(2) or b"") <= 4096 for m in chunks)
    flags = [dict(kv.split("=") for kv in m.group(1).decode().split(","))["m"] for m in chunks]
    assert flags == ["1"] * (len(chunks) - 1) + ["0"]
    (event,) = kitty_events(raw)
    keys = event.keys
    assert (keys["a"], keys["q"], keys["i"], keys["f"], keys["o"]) == ("T", "2", "5", "24", "z")
    assert (keys["c"], keys["r"], keys["C"]) == ("15", "6", "1")
    assert np.array_equal(event.image, image)


def test_file_transmission_leaves_the_file_to_the_terminal():
    image = _noise(10, 12)
    escape, path = kitty.transmit_file(image, 5, (3, 1))
    (event,) = kitty_events(escape.encode())
    assert event.keys["t"] == "t" and np.array_equal(event.image, image)  # read, then deleted
    assert not os.path.exists(path)


def test_unread_files_are_removed_and_the_session_goes_inline():
    presenter = Kitty(medium="file")
    first = presenter.encode(_noise(8, 8), (1, 1)).graphics
    path = base64.b64decode(APC.search(first.encode()).group(2)).decode()
    assert os.path.exists(path)  # nobody read it
    second = presenter.encode(_noise(8, 8), (1, 1)).graphics
    assert not os.path.exists(path) and presenter.medium == "direct"
    assert kitty_events(second.encode())[0].keys["o"] == "z"


def test_hide_place_delete():
    assert kitty_events(kitty.hide(5).encode())[0].keys == {"a": "d", "d": "i", "q": "2",
                                                            "i": "5"}
    assert kitty_events(kitty.delete(5).encode())[0].keys["d"] == "I"  # frees the pixels too
    assert kitty_events(kitty.place(5, (4, 2)).encode())[0].keys["a"] == "p"


def test_presenter_sends_a_frame_only_when_it_changed():
    presenter = Kitty()
    image = _noise(32, 40)
    assert presenter.resolution((5, 2), (8, 16)) == (40, 32)
    first = presenter.encode(image, (5, 2)).graphics
    assert first and np.array_equal(kitty_events(first.encode())[0].image, image)
    assert presenter.encode(image.copy(), (5, 2)).graphics is None
    assert presenter.encode(image, (6, 2)).graphics is not None  # the cell box changed
    assert presenter.restore() == kitty.place(presenter.image_id, (6, 2))


# -- real kitty under Xvfb ---------------------------------------------------------------------

WINDOW = (1000, 600)  # kitty's window, in screen pixels


@pytest.fixture(scope="module")
def xdisplay():
    try:
        import xvfb
    except ImportError:
        pytest.skip("tests/xvfb.py (the X display helper of the colour work) is not in this "
                    "tree yet")
    reason = xvfb.skip_reason("kitty", "xdotool")
    if reason:
        pytest.skip(reason)
    with xvfb.XDisplay() as display:
        yield display


def _start_kitty(x, command: str, env: dict | None = None):
    return x.run(["kitty", "--config", "NONE", "-o", "font_size=10",
                  "-o", f"initial_window_width={WINDOW[0]}",
                  "-o", f"initial_window_height={WINDOW[1]}",
                  "-o", "remember_window_size=no", "sh", "-c", command], env)


def _share(shot: np.ndarray, expected: np.ndarray, dx: int, dy: int) -> float:
    """The share of `expected`'s pixels within 2/255 of the screenshot's at (dx, dy)."""
    h, w = expected.shape[:2]
    part = shot[dy:dy + h, dx:dx + w].astype(np.int16)
    if part.shape != expected.shape:
        return 0.0
    return float((np.abs(part - expected).max(axis=2) <= 2).mean())


def _best_match(shot: np.ndarray, expected: np.ndarray, search: int = 8):
    """(share, dx, dy) of `expected` at its best offset near the screen's corner (kitty's
    window border)."""
    return max((_share(shot, expected, dx, dy), dx, dy)
               for dy in range(search) for dx in range(search))


@pytest.mark.parametrize("how", ["file", "direct"])
def test_real_kitty_shows_render_pixel_for_pixel(xdisplay, still_seed, tmp_path, how):
    path, scene = still_seed
    size_file = tmp_path / "size"
    ssh = "SSH_CONNECTION='127.0.0.1 1 127.0.0.1 22' " if how == "direct" else ""
    viewer = shlex.join([sys.executable, "-m", "termphong", str(path), "--exit-after", "40"])
    command = f"{tty_size_command(size_file)}; {ssh}{viewer}"
    kitty_proc = _start_kitty(xdisplay, command, {"PYTHONPATH": os.environ.get("PYTHONPATH")})
    try:
        cols, rows, cw, ch = read_tty_size(size_file)
        view = (cols * cw, (rows - 2) * ch)  # every row but the status bar and the footer
        expected = termphong.to_rgb8(termphong.render(scene, *view, shader=scene.shader),
                                     scene.gamma).astype(np.int16)
        share, dx, dy = xdisplay.wait_for(
            lambda shot: (m := _best_match(shot, expected))[0] >= 0.99 and m, 90,
            what=f"the {view[0]}x{view[1]} view")
        assert share >= 0.99
        # ? brings up the help screen: the image must not hide it
        _key(xdisplay, "question")
        xdisplay.wait_for(lambda shot: _share(shot, expected, dx, dy) < 0.9, 20,
                          what="the help screen over the view")
        _key(xdisplay, "Escape")
        xdisplay.wait_for(lambda shot: _share(shot, expected, dx, dy) >= 0.99, 20,
                          what="the view back after the help screen")
    finally:
        kitty_proc.terminate()
        kitty_proc.wait(10)
        xdisplay.children.remove(kitty_proc)


def _key(x, key: str) -> None:
    subprocess.run(["xdotool", "key", key], env=x.env(), check=True, timeout=10)
