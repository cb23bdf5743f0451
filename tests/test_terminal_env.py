"""The environment checks (termphong.terminal.env): SSH, a multiplexer, the tty's size."""

from __future__ import annotations

import fcntl
import os
import struct
import termios

import pytest

from termphong.terminal.env import (
    cell_pixels_of_tty,
    in_multiplexer,
    is_ssh,
    pixel_aspect_of_tty,
    window_size,
)


@pytest.mark.parametrize("env, expected", [
    ({}, False),
    ({"SSH_CONNECTION": "1 2 3 4"}, True),
    ({"SSH_TTY": "/dev/pts/0"}, True),
    ({"SSH_CLIENT": "1 2 3"}, True),
    ({"SSH_CONNECTION": ""}, False),
    ({"TERM": "xterm", "SSH_AUTH_SOCK": "/tmp/agent"}, False),  # an agent is no SSH session
])
def test_is_ssh(env, expected):
    assert is_ssh(env) is expected


@pytest.mark.parametrize("env, expected", [
    ({}, None),
    ({"TERM": "xterm-256color"}, None),
    ({"TMUX": "/tmp/tmux-0/default,1,0", "TERM": "xterm-256color"}, "tmux"),
    ({"TERM": "tmux-256color"}, "tmux"),
    ({"TERM": "screen-256color", "TMUX": "/tmp/tmux-0/default,1,0"}, "tmux"),  # tmux's TERM
    ({"TERM": "screen"}, "screen"),
    ({"STY": "1234.pts-0.host", "TERM": "xterm-256color"}, "screen"),  # screen's own variable
    ({"TMUX": "", "STY": ""}, None),
])
def test_in_multiplexer(env, expected):
    assert in_multiplexer(env) == expected


@pytest.fixture
def pty_fd():
    """A pty whose window size the test sets, as a terminal would."""
    leader, follower = os.openpty()
    yield follower
    os.close(follower)
    os.close(leader)


def set_size(fd: int, rows: int, cols: int, xpix: int, ypix: int) -> None:
    fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, xpix, ypix))


def test_the_tty_size_as_the_terminal_reports_it(pty_fd):
    set_size(pty_fd, 40, 100, 800, 640)
    assert window_size(pty_fd) == (40, 100, 800, 640)
    assert cell_pixels_of_tty(pty_fd) == (8, 16)
    assert pixel_aspect_of_tty(pty_fd) == 1.0  # 8 x 8 pixels per half-block
    set_size(pty_fd, 40, 100, 1000, 640)
    assert cell_pixels_of_tty(pty_fd) == (10, 16)
    assert pixel_aspect_of_tty(pty_fd) == 1.25


def test_a_tty_without_pixels_or_no_tty_gives_the_defaults(pty_fd, tmp_path):
    set_size(pty_fd, 40, 100, 0, 0)  # most terminals over a plain pty: no pixel size
    assert cell_pixels_of_tty(pty_fd) is None and pixel_aspect_of_tty(pty_fd) == 1.0
    set_size(pty_fd, 40, 100, 50, 640)  # fewer pixels than columns: no cell size
    assert cell_pixels_of_tty(pty_fd) is None
    set_size(pty_fd, 40, 100, 8000, 640)  # an aspect beyond 4: not believed
    assert pixel_aspect_of_tty(pty_fd) == 1.0
    with open(tmp_path / "file", "wb") as file:  # not a tty
        assert window_size(file.fileno()) is None
        assert cell_pixels_of_tty(file.fileno()) is None
        assert pixel_aspect_of_tty(file.fileno()) == 1.0
    assert cell_pixels_of_tty(None) is None
