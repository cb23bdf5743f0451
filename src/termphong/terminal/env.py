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


def cell_pixels_of_tty(fd: int | None) -> tuple[int, int] | None:
    """(width, height) of one cell in pixels from TIOCGWINSZ; None if the tty reports none
    (or a size no screen has: plausible_cell)."""
    size = None if fd is None else window_size(fd)
    if size is None:
        return None
    rows, cols, xpix, ypix = size
    if not (rows and cols and xpix >= cols and ypix >= rows):
        return None
    return plausible_cell(xpix // cols, ypix // rows, (cols, rows))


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
