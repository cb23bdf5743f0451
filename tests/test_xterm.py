"""Colour that survives SSH (issue 14), in a real xterm under Xvfb, logged in through a real sshd.

OpenSSH forwards TERM=xterm-256color but not COLORTERM; xterm answers a DECRQSS query for a
truecolor SGR, so termphong must pick truecolor by asking. The proof is on the screen: a
screenshot of xterm (7x14 cells: each half-block pixel is a 7x7 square) sampled at the centre of
each half cell equals ``render()`` of the same still scene, which 256 colours never could.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import termphong
from scene_files import dark_scene
from sshbox import SSHServer, ssh_server_fixture
from termphong.scene import save_scene
from termphong.terminal.quantize import decode, quantize
from test_quantize import kept
from xvfb import XDisplay, xdisplay_fixture

SEED = termphong.scene.scenes_dir() / "seed.toml"
CELL = (7, 14)  # xterm -fn 7x14: cell width, height in screen pixels
COLS, ROWS = 120, 40
CHROME_ROWS = 2  # status bar and footer
HOLD: list[str] = []
FONT = "-misc-fixed-medium-r-normal--14-130-75-75-c-70-iso10646-1"  # 7x14 with block elements
START_TIMEOUT = 90.0

ssh_server = ssh_server_fixture()
xdisplay = xdisplay_fixture("xterm")


def _xterm(x: XDisplay, argv: list[str], cols: int = COLS, rows: int = ROWS) -> None:
    """xterm at the screen's top-left, no borders, UTF-8, TERM as OpenSSH users have it."""
    x.run(["xterm", *HOLD, "-fn", FONT, "-u8", "-tn", "xterm-256color", "-geometry",
           f"{cols}x{rows}+0+0", "-b", "0", "-bw", "0", "-e", *argv],
          env={"COLORTERM": None, "LANG": "C.UTF-8"})


def _remote(srv: SSHServer, argv: list[str]) -> list[str]:
    """ssh running argv with this checkout's code (PYTHONPATH) and nothing else forwarded."""
    path = os.pathsep.join(os.path.abspath(p) for p in
                           os.environ.get("PYTHONPATH", "").split(os.pathsep) if p)
    return srv.ssh_argv(["env", f"PYTHONPATH={path}", *argv])


def _view(shot: np.ndarray, rows: int, cols: int = COLS) -> np.ndarray:
    """The half-block pixels of the top ``rows`` cell rows: the centre of each half cell."""
    w, h = CELL
    ys = np.repeat(np.arange(rows) * h, 2) + np.tile([h // 4, 3 * h // 4], rows)
    xs = np.arange(cols) * w + w // 2
    return shot[ys][:, xs]


@pytest.fixture(scope="module")
def still_scene(tmp_path_factory) -> Path:
    """The seed scene with nothing spinning (and no lamp cube, which turns with the clock), so
    one screenshot is one known frame."""
    scene = termphong.load_scene(SEED)
    objects = [dataclasses.replace(o, spin=0.0) for o in scene.objects]
    lights = [dataclasses.replace(light, lamp=0.0) for light in scene.lights]
    path = tmp_path_factory.mktemp("scene") / "still.toml"
    save_scene(dataclasses.replace(scene, objects=objects, lights=lights), path)
    return path


def test_xterm_over_ssh_answers_truecolor(ssh_server, xdisplay, tmp_path):
    out = tmp_path / "report.txt"
    code = ("import os; from termphong.terminal.probe import probe_terminal; "
            "from termphong.terminal.colors import detect_color_mode; "
            "r = probe_terminal(0, 1, os.environ); "
            "open(os.environ['OUT'], 'w').write(detect_color_mode(os.environ, 'auto', True, r)[1]"
            " + '|' + os.environ.get('COLORTERM', '-'))")
    _xterm(xdisplay, _remote(ssh_server, ["env", f"OUT={out}", sys.executable, "-c", code]))
    deadline = time.monotonic() + 30
    while not (out.exists() and "|" in out.read_text()) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert out.read_text() == "truecolor: the terminal says so|-"


def test_viewer_in_xterm_over_ssh_equals_render(ssh_server, xdisplay, still_scene):
    rows = ROWS - CHROME_ROWS
    scene = termphong.load_scene(still_scene)
    for name in termphong.shaders():  # warm the shared kernel cache
        termphong.render(scene, 16, 12, shader=name)
    want = termphong.to_rgb8(termphong.render(scene, COLS, 2 * rows, shader=scene.shader),
                             scene.gamma)
    _xterm(xdisplay, _remote(ssh_server, [sys.executable, "-m", "termphong",
                                          str(still_scene), "--exit-after", "60"]))

    def matches(shot: np.ndarray) -> bool:
        return bool(np.array_equal(_view(shot, rows), want))

    try:
        xdisplay.wait_for(matches, START_TIMEOUT, what="exactly the frame render() draws")
    finally:
        xdisplay.stop_children()


def test_256_colours_in_xterm_over_ssh_settle_on_the_dark_scene(ssh_server, xdisplay, tmp_path):
    """Issue 22, where it was measured: real xterm through sshd, 256 colours, the dark still
    scene at 100x28 view cells (93.7% of its 4x4-cell blocks within 6/255 of the truecolor
    picture, ordered). The view ends on exactly the settled (diffused) frame: >= 95%."""
    cols, rows = 100, 28
    path = dark_scene(tmp_path)
    scene = termphong.load_scene(path)
    rgb8 = termphong.to_rgb8(termphong.render(scene, cols, 2 * rows), scene.gamma)
    want = decode(quantize(rgb8, "256", diffuse=True), "256")
    _xterm(xdisplay, _remote(ssh_server, [sys.executable, "-m", "termphong", str(path),
                                          "--colors", "256", "--exit-after", "60"]),
           cols, rows + CHROME_ROWS)
    try:
        shot = xdisplay.wait_for(lambda s: np.array_equal(_view(s, rows, cols), want) and [s],
                                 START_TIMEOUT, what="the settled 256-colour frame")
        assert kept(_view(shot[0], rows, cols), rgb8) >= 0.95
    finally:
        xdisplay.stop_children()
