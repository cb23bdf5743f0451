"""Issue 22, the second hostile probe: what a terminal answers is bounded. A cell size no
screen has is no answer (it made a 69 TiB frame); no reply, however malformed, makes the
probe fail (an odd-length hex string, a DA1 of 5000 digits)."""

from __future__ import annotations

import fcntl
import os
import struct
import sys
import termios
import threading

import pytest

from ptyterm import TermSession
from termphong.terminal.env import MAX_CELL_PIXELS, cell_pixels_of_tty
from termphong.terminal.presenters import choose_graphics
from termphong.terminal.probe import parse_replies, probe_terminal

DA1 = b"\x1b[?62;4c"


@pytest.mark.parametrize("reply", [
    b"\x1bP1+r5\x1b\\",  # odd-length hex
    b"\x1bP1+r" + b"5" * 20001 + b"\x1b\\",
    b"\x1bP1+r52474=zz\x1b\\",
    b"\x1b[?" + b"9" * 5000 + b"c",  # past int()'s 4300 digits
    b"\x1b[?" + b"1;" * 3000 + b"c",
    b"\x1b[6;" + b"7" * 5000 + b";" + b"7" * 5000 + b"t",
    b"\x1bP1$r" + b"3" * 5000 + b"m\x1b\\",
])
def test_a_malformed_reply_is_no_answer_not_a_failure(reply):
    report = parse_replies(reply + DA1)
    assert report.answered and report.cell_pixels is None
    assert report.truecolor in (None, False)


@pytest.mark.parametrize("cell, expected", [
    (b"6;60000;60000", None), (b"6;0;10", None), (b"6;20;0", None),
    (b"6;%d;%d" % (MAX_CELL_PIXELS[1] + 1, 8), None), (b"6;20;10", (10, 20)),
    (b"6;%d;%d" % (MAX_CELL_PIXELS[1], MAX_CELL_PIXELS[0]), MAX_CELL_PIXELS),
])
def test_the_cell_size_answer_is_bounded(cell, expected):
    assert parse_replies(b"\x1b[" + cell + b"t" + DA1).cell_pixels == expected


def pty_of(rows: int, cols: int, xpix: int, ypix: int) -> tuple[int, int]:
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, xpix, ypix))
    return master, slave


@pytest.mark.parametrize("size, expected", [
    ((60, 200, 2000, 1200), (10, 20)),
    ((60, 200, 65535, 65535), None),  # 327x1092 pixel cells
    ((1, 1, 64, 128), (64, 128)),
    ((1, 1, 65535, 65535), None),
    ((100, 400, 60000, 12000), None),  # plausible cells, a 60000-pixel window
])
def test_the_ttys_pixel_size_is_bounded(size, expected):
    master, slave = pty_of(*size)
    try:
        assert cell_pixels_of_tty(slave) == expected
    finally:
        os.close(master)
        os.close(slave)


def answering(master: int, reply: bytes) -> threading.Thread:
    """A terminal on `master` that sends `reply` once it has been asked everything."""
    def terminal() -> None:
        asked = b""
        while not asked.endswith(b"\x1b[c"):
            asked += os.read(master, 4096)
        os.write(master, reply)

    thread = threading.Thread(target=terminal, daemon=True)
    thread.start()
    return thread


@pytest.mark.parametrize("columns, reply", [
    (200, b"\x1b_Gi=31;OK\x1b\\\x1b[6;60000;60000t\x1bP1+r5\x1b\\\x1b[?" + b"9" * 5000 + b"c"),
    (400, b"\x1b_Gi=31;OK\x1b\\\x1b[6;100;50t" + DA1),  # plausible cells, a 20000-px window
])
def test_a_hostile_terminal_gets_no_pixel_presenter(columns, reply):
    master, slave = pty_of(60, columns, 0, 0)  # the tty reports no pixel size: the probe says
    thread = answering(master, reply)
    try:
        report = probe_terminal(slave, slave, {"TERM": "xterm-256color"}, timeout=30.0)
    finally:
        thread.join(30)
        os.close(master)
        os.close(slave)
    assert report.answered and report.kitty_graphics is True and report.cell_pixels is None
    choice = choose_graphics("auto", {"TERM": "xterm-256color"}, report)
    assert choice.name == "halfblocks" and "no pixel size" in choice.reason


def test_a_sane_terminal_keeps_its_pixel_presenter():
    master, slave = pty_of(60, 200, 0, 0)
    thread = answering(master, b"\x1b_Gi=31;OK\x1b\\\x1b[6;20;10t" + DA1)
    try:
        report = probe_terminal(slave, slave, {"TERM": "xterm-256color"}, timeout=30.0)
    finally:
        thread.join(30)
        os.close(master)
        os.close(slave)
    assert report.cell_pixels == (10, 20)
    assert choose_graphics("auto", {"TERM": "xterm-256color"}, report).name == "kitty"


HOSTILE = (b"\x1b_Gi=31;OK\x1b\\\x1b[6;60000;60000t\x1bP1+r5\x1b\\\x1bP1$r" + b"3" * 5000
           + b"m\x1b\\\x1b[?" + b"9" * 5000 + b"c")


class HostileTerm(TermSession):
    """A pty terminal that answers the start-up probe with HOSTILE (kitty graphics, a
    60000-pixel cell, an odd-length hex string, a 5000-digit DA1) and nothing else."""

    def _ingest(self, data: bytes) -> None:
        with self._lock:
            if b"\x1b[c" in data:
                self.send(HOSTILE)
                data = data.replace(b"\x1b[c", b"")
        super()._ingest(data)


def test_the_viewer_starts_and_draws_half_blocks_for_a_hostile_terminal():
    from ptyterm import child_env
    from test_ssh_viewer import START_TIMEOUT, quit_viewer

    env = child_env({"COLORTERM": None, "TMUX": None, "STY": None, "KITTY_WINDOW_ID": None,
                     "SSH_CONNECTION": None, "SSH_CLIENT": None, "SSH_TTY": None,
                     "NO_COLOR": None, "TERM_PROGRAM": None})
    argv = [sys.executable, "-m", "termphong", "seed"]
    with HostileTerm(argv, 60, 16, env, answer_queries=False) as s:
        s.wait_for(lambda t: any(c in t.text() for c in "▀▄"), START_TIMEOUT,
                   what="a half-block frame")
        assert quit_viewer(s) == 0, s.text()
        assert b"\x1b_Ga=T" not in s.raw()  # no kitty frame of 60000-pixel cells


def test_a_malformed_answer_is_never_handed_on_as_typed_keys():
    from termphong.terminal.probe import typed_ahead

    assert typed_ahead(b"p" + HOSTILE + b"q") == b"pq"
    assert typed_ahead(b"\x1b[6;" + b"1" * 9000 + b";2t" + DA1 + b" ") == b" "
