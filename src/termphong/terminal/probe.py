"""Ask the terminal what it can draw, once, before Textual takes stdin.

OpenSSH forwards TERM but not COLORTERM, so over SSH the environment says "256 colours" for a
terminal that draws 24-bit colour; the terminal itself knows. All questions go out at once and
then DA1 (``CSI c``), which every terminal answers, so its reply means "done answering". Inside
tmux, which answers DA1 itself, tmux is asked for its client's features instead.
"""

from __future__ import annotations

import dataclasses
import os
import re
import select
import subprocess
import termios
import time
import tty
from collections.abc import Mapping
from dataclasses import dataclass

from termphong.terminal.env import plausible_cell, window_size

# Seconds for the first reply to all questions together. Every terminal answers DA1 at once, so
# this is only ever waited out in full by something that is not a terminal (a bare pty, a pipe);
# a real one over SSH needs a round trip, plus a busy machine's scheduling, well above 0.25 s.
TIMEOUT = 1.0
LATE = 1.0  # seconds to wait for the DA1 reply once the terminal has begun to answer
TMUX_TIMEOUT = 1.0

SGR_PROBE = "38;2;1;2;3"
KITTY_ID = 31
COLOUR_QUERIES = (
    f"\x1b[{SGR_PROBE}m\x1bP$qm\x1b\\\x1b[0m"  # DECRQSS: the SGR in force
    "\x1bP+q524742\x1b\\"  # XTGETTCAP RGB
    "\x1bP+q5463\x1b\\"  # XTGETTCAP Tc
)
GRAPHICS_QUERIES = (
    f"\x1b_Gi={KITTY_ID},s=1,v=1,a=q,t=d,f=24;AAAA\x1b\\"  # kitty graphics: supported?
    "\x1b[16t"  # cell size in pixels
)
END = "\x1b[c"  # DA1: every terminal answers; the end of the replies
QUERIES = COLOUR_QUERIES + GRAPHICS_QUERIES + END

# The replies' patterns recognise every answer, well formed or not (typed_ahead takes them all
# out of the keys). A terminal (or whatever answers in its place) may send anything, so
# parse_replies reads numbers of at most 5 digits (one of 5000 is past int()'s limit) and hex
# in whole pairs (an odd count is no valid answer): no answer can make parsing fail.
_DA1 = re.compile(rb"\x1b\[\?([\d;]*)c")
_DECRQSS = re.compile(rb"\x1bP([01])\$r([\d;:]*)m\x1b\\")
_TCAP = re.compile(rb"\x1bP([01])\+r([0-9A-Fa-f]*)(?:=([0-9A-Fa-f]*))?\x1b\\")
_KITTY = re.compile(rb"\x1b_Gi=" + str(KITTY_ID).encode() + rb"[^;\x1b]*;([^\x1b]*)\x1b\\")
_CELL = re.compile(rb"\x1b\[6;(\d+);(\d+)t")
_TRUE_SGR = re.compile(r"(?:^|;)38[:;]2[:;](?:\d*[:;])?1[:;]2[:;]3(?:;|$)")


@dataclass(frozen=True)
class TerminalReport:
    """What the terminal said. ``truecolor`` is None when it did not say (unknown)."""

    truecolor: bool | None = None
    why: str = "no answer"  # for the status bar: "the terminal says so", "tmux says so"
    answered: bool = False  # the DA1 reply arrived (the terminal is listening)
    attributes: tuple[int, ...] = ()  # DA1 parameters
    kitty_graphics: bool | None = None
    cell_pixels: tuple[int, int] | None = None  # (width, height) of one cell
    typed: bytes = b""  # what came back that is no answer: keys typed during the probe

    @property
    def sixel(self) -> bool:
        return 4 in self.attributes


def _direct_colour_sgr(params: str) -> bool:
    return bool(_TRUE_SGR.search(params))


def parse_replies(data: bytes) -> TerminalReport:
    """The report for the bytes a terminal sent back to QUERIES (in any order, any subset).

    DECRQSS on the truecolor SGR: a terminal that keeps 24-bit colour answers with it
    (``DCS 1 $ r ... 38:2::1:2:3 m ST``, xterm), one that maps it to a palette with ``38;5;n``.
    A valid XTGETTCAP answer (``DCS 1 + r``) for ``RGB`` or ``Tc`` means direct colour.
    """
    da1 = _DA1.search(data)
    attributes = tuple(int(p) for p in da1.group(1).split(b";")
                       if 0 < len(p) <= 5) if da1 else ()
    truecolor: bool | None = None
    why = "no answer"
    sgr = _DECRQSS.search(data)
    if sgr is not None:
        truecolor = sgr.group(1) == b"1" and _direct_colour_sgr(sgr.group(2).decode())
        why = "the terminal says so" if truecolor else "the terminal maps 24-bit colour"
    for valid, name, _value in _TCAP.findall(data):
        if valid == b"1" and name.upper() in (b"524742", b"5463"):  # hex of RGB, Tc
            truecolor, why = True, "the terminal says so"
    kitty = _KITTY.search(data)
    cell = _CELL.search(data)
    cell_pixels = None
    if cell and len(cell.group(1)) <= 5 and len(cell.group(2)) <= 5:
        # the reply is height; width. A cell no screen has is no answer (env.py)
        cell_pixels = plausible_cell(int(cell.group(2)), int(cell.group(1)))
    return TerminalReport(
        truecolor=truecolor, why=why, answered=da1 is not None, attributes=attributes,
        kitty_graphics=None if kitty is None else kitty.group(1) == b"OK",
        cell_pixels=cell_pixels,
    )


_ANSWERS = (_DA1, _DECRQSS, _TCAP, _KITTY, _CELL)


def typed_ahead(data: bytes) -> bytes:
    """What is left of ``data`` once every answer to QUERIES is taken out: the user's keys,
    typed while the probe waited, which the viewer must still act upon, in order."""
    for answer in _ANSWERS:
        data = answer.sub(b"", data)
    return data


def exchange(fd_in: int, fd_out: int, queries: str = QUERIES,
             timeout: float = TIMEOUT) -> bytes:
    """Write ``queries`` to fd_out with fd_in in raw mode; return what came back until the DA1
    reply or ``timeout``. The tty's settings are restored whatever happens.

    A terminal that has begun to answer gets up to LATE seconds to finish (a slow link): a reply
    that arrived after Textual took stdin would be read as key presses."""
    saved = termios.tcgetattr(fd_in)
    data = b""
    when = termios.TCSAFLUSH  # no DA1 yet: a late answer must not be read as keys
    try:
        tty.setraw(fd_in, termios.TCSANOW)
        os.write(fd_out, queries.encode())
        start = time.monotonic()
        while not _DA1.search(data):
            left = start + (LATE if data else timeout) - time.monotonic()
            if left <= 0 or not select.select([fd_in], [], [], left)[0]:
                break
            chunk = os.read(fd_in, 4096)
            if not chunk:
                break
            data += chunk
        if _DA1.search(data):  # the last answer is in: what follows is the user's typing
            when = termios.TCSADRAIN
    finally:
        termios.tcsetattr(fd_in, when, saved)
    return data


def ask_tmux(env: Mapping[str, str], timeout: float = TMUX_TIMEOUT) -> TerminalReport:
    """Inside tmux: does the attached client's terminal get 24-bit colour from tmux?"""
    def tmux(*args: str) -> str:
        try:
            done = subprocess.run(["tmux", *args], capture_output=True, text=True,
                                  timeout=timeout, env=dict(env), stdin=subprocess.DEVNULL)
        except (OSError, subprocess.SubprocessError):
            return ""
        return done.stdout if done.returncode == 0 else ""

    features = tmux("display", "-p", "#{client_termfeatures}")
    if "RGB" in features.replace(" ", ",").split(","):
        return TerminalReport(truecolor=True, why="tmux says so", answered=True)
    settings = tmux("show", "-gv", "terminal-features") + tmux("show", "-gv",
                                                               "terminal-overrides")
    if re.search(r":(RGB|Tc)\b", settings):
        return TerminalReport(truecolor=True, why="tmux says so", answered=True)
    return TerminalReport(truecolor=None, why="tmux does not say", answered=bool(features))


def probe_terminal(fd_in: int, fd_out: int, env: Mapping[str, str],
                   timeout: float = TIMEOUT, colour: bool = True,
                   graphics: bool = True) -> TerminalReport:
    """Ask tmux (inside tmux) or the terminal the `colour` and/or `graphics` questions; never
    raises, never blocks past the timeout. (NO_COLOR or --colors decided: no colour escape.)"""
    if env.get("TMUX"):
        return ask_tmux(env) if colour else TerminalReport()
    queries = (COLOUR_QUERIES if colour else "") + (GRAPHICS_QUERIES if graphics else "") + END
    try:
        data = exchange(fd_in, fd_out, queries, timeout=timeout)
        report = dataclasses.replace(parse_replies(data), typed=typed_ahead(data))
    except (OSError, termios.error, ValueError):  # ValueError: parse_replies should not
        return TerminalReport()
    size = window_size(fd_out)
    if report.cell_pixels is not None and size is not None and size[0] and size[1]:
        cell = plausible_cell(*report.cell_pixels, (size[1], size[0]))  # the whole window
        report = dataclasses.replace(report, cell_pixels=cell)
    return report
