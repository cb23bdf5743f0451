"""What the environment says about the link and the screen: SSH, a multiplexer, the tty's size.

The frame cap, the byte budget, the colour reason, the graphics choice and the help's hints all
ask the same questions; one answer each here keeps them from disagreeing. Stdlib only, so the
colour mode can be decided before Textual is imported.
"""

from __future__ import annotations

import fcntl
import struct
import termios
from collections.abc import Mapping

SSH_VARIABLES = ("SSH_CONNECTION", "SSH_TTY", "SSH_CLIENT")


def is_ssh(env: Mapping[str, str]) -> bool:
    """True inside an SSH session (OpenSSH sets SSH_CONNECTION, SSH_CLIENT and, with a pty,
    SSH_TTY)."""
    return any(env.get(name) for name in SSH_VARIABLES)


def in_multiplexer(env: Mapping[str, str]) -> str | None:
    """"tmux" or "screen" when running inside one (it eats graphics escapes and is the usual
    reason truecolor is lost); None otherwise."""
    term = env.get("TERM", "")
    if env.get("TMUX") or term.startswith("tmux"):
        return "tmux"
    if env.get("STY") or term.startswith("screen"):
        return "screen"
    return None


def window_size(fd: int) -> tuple[int, int, int, int] | None:
    """(rows, columns, width in pixels, height in pixels) from TIOCGWINSZ; None if ``fd`` is no
    tty. The pixel sizes are 0 where the terminal reports none."""
    try:
        rows, cols, xpix, ypix = struct.unpack(
            "HHHH", fcntl.ioctl(fd, termios.TIOCGWINSZ, b"\0" * 8))
    except OSError:
        return None
    return rows, cols, xpix, ypix


# The largest cell a screen shows (a 48 pt font on a 4K display), and the largest window side:
# a terminal's answer beyond them (`CSI 6;60000;60000t`) would make frames of terabytes.
MAX_CELL_PIXELS = (64, 128)
MAX_WINDOW_PIXELS = 16384


def plausible_cell(width: int, height: int, cells: tuple[int, int] | None = None
                   ) -> tuple[int, int] | None:
    """(width, height) of a cell if a real screen could show it, the window of `cells`
    (columns, rows) included; None (the terminal reports no pixel size) otherwise."""
    if not (1 <= width <= MAX_CELL_PIXELS[0] and 1 <= height <= MAX_CELL_PIXELS[1]):
        return None
    if cells is not None and max(cells[0] * width, cells[1] * height) > MAX_WINDOW_PIXELS:
        return None
    return width, height


def _cell_length(count: int, pixels: int, reported: int | None) -> int | None:
    """One axis of `fit_cell`: `count` cells over `pixels`, and the terminal's own answer."""
    measured = pixels // count if count and pixels >= count else None
    if reported is None or reported <= 0:
        return measured
    if measured is None:
        return reported
    if pixels == count * measured:  # the cell area exactly, as now (the font changed since)
        return measured
    if count * reported <= pixels:  # the rest is the terminal's border, counted in
        return reported
    return measured


def fit_cell(size: tuple[int, int, int, int] | None,
             reported: tuple[int, int] | None = None) -> tuple[int, int] | None:
    """(width, height) of one cell in pixels, the size the terminal draws it at, from
    TIOCGWINSZ's (rows, columns, xpix, ypix) and `reported`, the terminal's answer to
    ``CSI 16 t`` at start-up. Some terminals count their border in the tty's pixels (xterm:
    4 px more each way), so xpix // columns is too big once the border reaches a pixel per
    cell; their own answer is exact then. Pixels that divide exactly win (the live size). A
    size no screen has (plausible_cell) is no answer."""
    rows, cols, xpix, ypix = size or (0, 0, 0, 0)
    rw, rh = reported or (None, None)
    width, height = _cell_length(cols, xpix, rw), _cell_length(rows, ypix, rh)
    if not (width and height):
        return None
    return plausible_cell(width, height, (cols, rows) if cols and rows else None)


def cell_pixels_of_tty(fd: int | None, reported: tuple[int, int] | None = None
                       ) -> tuple[int, int] | None:
    """(width, height) of one cell in pixels (`fit_cell`) from the tty's size and the
    terminal's own answer; None if neither says."""
    return fit_cell(None if fd is None else window_size(fd), reported)


def pixel_aspect_of_tty(fd: int) -> float:
    """Width / height of a half-block pixel from the tty's reported pixel size (1.0 if none)."""
    size = window_size(fd)
    if size is None:
        return 1.0
    rows, cols, xpix, ypix = size
    if not (rows and cols and xpix and ypix):
        return 1.0
    aspect = (xpix / cols) / (ypix / rows / 2.0)
    return aspect if 0.25 <= aspect <= 4.0 else 1.0
