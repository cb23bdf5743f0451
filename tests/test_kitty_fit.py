"""The picture fills the view's cells exactly, rendered at the size the terminal draws them.

The cell size comes from the tty (TIOCGWINSZ) and the terminal's own answer to ``CSI 16 t``
(`terminal.env.fit_cell`): some terminals count their border in the tty's pixels (xterm: 2 px
each side, more with ``-b``), so ``xpix // columns`` overshoots once the border reaches a pixel
per cell. The real-terminal tests compare the screen with `render()` at the view's size, the
cell size taken from the terminal's own answer, at window sizes that are no multiple of a cell
(kitty centres the cells in the window) and after a resize; they skip, saying why, where Xvfb,
kitty, xterm, xdotool or Pillow's XCB screenshots are missing.
"""

from __future__ import annotations

import fcntl
import os
import shlex
import struct
import subprocess
import sys
import termios
from pathlib import Path

import numpy as np
import pytest

import termphong
from termphong.terminal.env import cell_pixels_of_tty, fit_cell
from termphong.terminal.presenters import KITTY, choose_graphics
from termphong.terminal.probe import TerminalReport

# -- the cell-size decision, offline -----------------------------------------------------------


@pytest.mark.parametrize("size, reported, cell", [
    ((46, 159, 1272, 782), None, (8, 17)),  # kitty at 1278x782: its cell area, exactly
    ((46, 159, 1272, 782), (8, 17), (8, 17)),
    ((14, 100, 640, 222), None, (6, 15)),  # xterm -b 20: 40 px of border; 222 // 14 = 15
    ((14, 100, 640, 222), (6, 13), (6, 13)),  # ... its own answer is the cell it draws
    ((40, 120, 724, 524), (6, 13), (6, 13)),  # xterm's usual 2 px border: the same either way
    ((36, 128, 1280, 792), (8, 17), (10, 22)),  # exact again: the font grew since start-up
    ((46, 159, 1272, 782), (60000, 60000), (8, 17)),  # an answer the tty's pixels rule out
    ((46, 159, 0, 0), (8, 17), (8, 17)),  # a tty with no pixel size: the terminal's answer
    ((46, 159, 100, 20), (8, 17), (8, 17)),  # fewer pixels than cells: not a size
    ((46, 159, 0, 0), None, None),
    (None, (8, 17), (8, 17)),  # no tty
    (None, None, None),
    ((46, 159, 1272, 782), (0, 17), (8, 17)),  # a zero in the answer: the tty's
])
def test_the_cell_is_the_one_the_terminal_draws(size, reported, cell):
    assert fit_cell(size, reported) == cell


def test_the_tty_and_the_answer_meet_in_cell_pixels_of_tty():
    master, slave = os.openpty()
    try:  # xterm -b 20 at 100x14: the tty counts 2 x 20 px of border each way
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 14, 100, 640, 222))
        assert cell_pixels_of_tty(slave) == (6, 15)
        assert cell_pixels_of_tty(slave, (6, 13)) == (6, 13)
        assert cell_pixels_of_tty(None, (6, 13)) == (6, 13)
    finally:
        os.close(master)
        os.close(slave)


def test_the_choice_keeps_the_terminals_answer():
    report = TerminalReport(answered=True, kitty_graphics=True, cell_pixels=(6, 13))
    choice = choose_graphics("auto", {}, report, (6, 15))
    assert choice.name == KITTY and choice.reported_cell == (6, 13)
    assert choose_graphics("kitty", {}, None, (8, 16)).reported_cell is None


# -- real terminals under Xvfb -----------------------------------------------------------------


@pytest.fixture(scope="module")
def xscreen():
    """An X display larger than the windows tried (1301x799 does not fit 1280x800)."""
    import xvfb

    reason = xvfb.skip_reason()
    if reason:
        pytest.skip(reason)
    with xvfb.XDisplay(1400, 900) as display:
        yield display


def _require(*tools: str) -> None:
    import xvfb

    gone = [t for t in xvfb.missing(*tools) if t != "Xvfb"]
    if gone:
        pytest.skip(f"not installed: {', '.join(gone)}")


def _cell_command(path: Path) -> str:
    """A shell command that writes "columns rows cell_width cell_height" to `path`: the tty's
    columns and rows, and the cell size the terminal itself answers to ``CSI 16 t`` (renamed
    into place, so a reader never sees it half written)."""
    probe = (
        "import fcntl, os, re, select, struct, termios, time, tty\n"
        "r, c = struct.unpack('HHHH', fcntl.ioctl(1, termios.TIOCGWINSZ, b'0' * 8))[:2]\n"
        "saved = termios.tcgetattr(0); tty.setraw(0); os.write(1, b'\\x1b[16t\\x1b[c')\n"
        "data, end = b'', time.monotonic() + 10\n"
        "while not re.search(rb'\\x1b\\[\\?[\\d;]*c', data) and time.monotonic() < end:\n"
        "    data += os.read(0, 1024) if select.select([0], [], [], 1)[0] else b''\n"
        "termios.tcsetattr(0, termios.TCSANOW, saved)\n"
        "h, w = re.search(rb'\\x1b\\[6;(\\d+);(\\d+)t', data).groups()\n"
        f"open({str(path)!r} + '.part', 'w').write(f'{{c}} {{r}} {{int(w)}} {{int(h)}}')\n"
        f"os.replace({str(path)!r} + '.part', {str(path)!r})\n")
    return shlex.join([sys.executable, "-c", probe])


def _tty_of(terminal: subprocess.Popen) -> tuple[int, int]:
    """(columns, rows) of the tty the terminal's child runs on, now."""
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as stat:
                ppid = int(stat.read().rpartition(")")[2].split()[1])
            pts = os.readlink(f"/proc/{pid}/fd/0")
        except OSError:
            continue
        if ppid == terminal.pid and pts.startswith("/dev/pts/"):
            fd = os.open(pts, os.O_RDWR | os.O_NOCTTY)
            try:
                rows, cols = struct.unpack("HHHH", fcntl.ioctl(fd, termios.TIOCGWINSZ,
                                                              b"0" * 8))[:2]
            finally:
                os.close(fd)
            return cols, rows
    raise AssertionError("the terminal's shell is gone")


class Match:
    """`render()` of a scene at one view size, and where on a screenshot it shows."""

    def __init__(self, scene, view: tuple[int, int], cell: tuple[int, int]) -> None:
        self.view, self.cell = view, cell
        self.expected = termphong.to_rgb8(termphong.render(scene, *view, shader=scene.shader),
                                          scene.gamma).astype(np.int16)
        # the object: every pixel not the background's colour (the corner's)
        self.mask = np.abs(self.expected - self.expected[0, 0]).max(axis=2) > 2

    def shares(self, shot: np.ndarray, dx: int, dy: int, within: int) -> tuple[float, float]:
        """(share of the object's pixels, share of all) within `within`/255 at (dx, dy)."""
        h, w = self.expected.shape[:2]
        part = shot[dy:dy + h, dx:dx + w].astype(np.int16)
        if part.shape != self.expected.shape:
            return 0.0, 0.0
        near = np.abs(part - self.expected).max(axis=2) <= within
        return float(near[self.mask].mean()), float(near.mean())

    def best(self, shot: np.ndarray, within: int, border: int = 0):
        """((object share, all share), dx, dy) at the best offset: the cells sit anywhere
        within one cell (plus `border`) of the window's corner."""
        sub = self.expected[::4, ::4]
        h, w = self.expected.shape[:2]

        def rough(dx: int, dy: int) -> float:
            part = shot[dy:dy + h:4, dx:dx + w:4].astype(np.int16)
            return -1.0 if part.shape != sub.shape else -float(np.abs(part - sub).mean())

        offsets = [(dx, dy) for dy in range(self.cell[1] + border)
                   for dx in range(self.cell[0] + border)]
        dx, dy = max(offsets, key=lambda o: rough(*o))
        return self.shares(shot, dx, dy, within), dx, dy


def _wait_match(x, match: Match, within: int = 2, goal: float = 0.99, border: int = 0):
    return x.wait_for(lambda shot: (m := match.best(shot, within, border))[0][0] >= goal
                      and m[0][1] >= goal and m, 90,
                      what=f"render() at {match.view[0]}x{match.view[1]}")


def _kitty(x, command: str, window: tuple[int, int], font: int) -> subprocess.Popen:
    _require("kitty", "xdotool")
    return x.run(["kitty", "--config", "NONE", "-o", f"font_size={font}",
                  "-o", f"initial_window_width={window[0]}",
                  "-o", f"initial_window_height={window[1]}",
                  "-o", "remember_window_size=no", "sh", "-c", command],
                 {"PYTHONPATH": os.environ.get("PYTHONPATH")})


def _viewer(path: Path) -> str:
    return shlex.join([sys.executable, "-m", "termphong", str(path), "--exit-after", "60"])


def _stop(x, proc: subprocess.Popen) -> None:
    proc.terminate()
    proc.wait(10)
    x.children.remove(proc)


@pytest.mark.parametrize("window, font", [((1278, 782), 10), ((1301, 799), 14)])
def test_kitty_at_an_awkward_window_size_shows_render_exactly(xscreen, still_seed, tmp_path,
                                                              window, font):
    """1278 px is 159 cells of 8 and 6 px over; at font 14 (11x23) 1301x799 leaves 3 and 17:
    the object's pixels on the screen are render()'s at the view's size, 99% within 2/255."""
    path, scene = still_seed
    size_file = tmp_path / "cells"
    proc = _kitty(xscreen, f"{_cell_command(size_file)}; {_viewer(path)}", window, font)
    try:
        from xvfb import read_tty_size

        cols, rows, cw, ch = read_tty_size(size_file)
        assert (cols * cw, rows * ch) != window  # the window is no whole number of cells
        match = Match(scene, (cols * cw, (rows - 2) * ch), (cw, ch))
        (obj, whole), dx, dy = _wait_match(xscreen, match)
        assert obj >= 0.99 and whole >= 0.99
        assert 0 <= dx < cw and 0 <= dy < ch  # the cells' own offset, nothing more
    finally:
        _stop(xscreen, proc)


def test_kitty_resized_to_an_awkward_size_shows_render_exactly(xscreen, still_seed, tmp_path):
    """Started at a whole number of cells, then resized to 1278x782 and 1301x799: each new
    view is render() at its size, over exactly its cells."""
    path, scene = still_seed
    size_file = tmp_path / "cells"
    proc = _kitty(xscreen, f"{_cell_command(size_file)}; {_viewer(path)}", (1200, 714), 10)
    try:
        from xvfb import read_tty_size

        cols, rows, cw, ch = read_tty_size(size_file)
        _wait_match(xscreen, Match(scene, (cols * cw, (rows - 2) * ch), (cw, ch)))
        window = subprocess.run(["xdotool", "search", "--sync", "--pid", str(proc.pid)],
                                env=xscreen.env(), capture_output=True, text=True,
                                timeout=20).stdout.split()[0]
        for width, height in ((1278, 782), (1301, 799)):
            subprocess.run(["xdotool", "windowsize", window, str(width), str(height)],
                           env=xscreen.env(), check=True, timeout=10)
            cols, rows = xscreen.wait_for(
                lambda _, before=(cols, rows): (c := _tty_of(proc)) != before and c, 20,
                what="the tty's new size")
            (obj, whole), dx, dy = _wait_match(
                xscreen, Match(scene, (cols * cw, (rows - 2) * ch), (cw, ch)))
            assert obj >= 0.99 and whole >= 0.99 and 0 <= dx < cw and 0 <= dy < ch
    finally:
        _stop(xscreen, proc)


def test_xterm_with_a_wide_border_shows_sixel_at_the_cells_size(xscreen, still_seed, tmp_path):
    """xterm -b 20 counts 40 px of border in the tty's pixels: at 100x14 cells of 6x13 the tty
    says 640x222 (15 px a row). Sixel shares the cell-size decision: the picture is render()
    at 600x156 (12 rows of 13 px), not 600x180 running over the status bar."""
    _require("xterm")
    path, scene = still_seed
    size_file = tmp_path / "cells"
    proc = xscreen.run(["xterm", "-ti", "vt340", "-xrm", "XTerm*allowWindowOps: true",
                        "-b", "20", "-geometry", "100x14+0+0", "-e", "sh", "-c",
                        f"{_cell_command(size_file)}; {_viewer(path)}"],
                       {"COLORTERM": "truecolor", "PYTHONPATH": os.environ.get("PYTHONPATH")})
    try:
        from xvfb import read_tty_size

        cols, rows, cw, ch = read_tty_size(size_file)
        match = Match(scene, (cols * cw, (rows - 2) * ch), (cw, ch))
        # sixel's 256 colours: within 4/255 (test_sixel's mean-error goal, per pixel here)
        (obj, whole), dx, dy = _wait_match(xscreen, match, within=4, goal=0.95, border=24)
        assert obj >= 0.95 and whole >= 0.95
    finally:
        _stop(xscreen, proc)
