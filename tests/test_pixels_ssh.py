"""Real pixels through a REAL OpenSSH session (issue 9, part 5): the byte budget and a stall.

A throw-away sshd on 127.0.0.1 (tests/sshbox.py) runs the viewer on the remote end of
``ssh -tt``; the remote child first gives its pty a pixel size (as test_presenter.py does), and
this side answers the kitty graphics query like kitty would (`SSHKittyTerm`), so the viewer
picks kitty and sends its frames inline (zlib, base64), the way it must over SSH. The tests
decode the APCs and compare them with `render()`, measure the bytes per second that arrive,
and stop the ssh client (SIGSTOP) to stall the link.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

import termphong
from graphics_decode import GraphicsStripper, kitty_events
from ptyterm import TermSession
from sshbox import ssh_server_fixture
from test_presenter import PixelTerm
from test_ssh_viewer import (
    START_TIMEOUT,
    quit_viewer,
    require_viewer,
    stats_line,
    still_scene,
    wait_quiet,
    warm_kernels,
)

CELL = (8, 16)
COLS, ROWS = 120, 40  # the SSH goal: 120x40 cells of 8x16 pixels
VIEW = (COLS * CELL[0], (ROWS - 2) * CELL[1])
ENV = {"COLORTERM": "truecolor"}
STATUS_ALLOWANCE = 20_000  # bytes/s the status bar and footer may add to a pixel budget
FRAME_WAIT = 180.0  # s for a spinning view's frames (a busy machine once showed 3 in 4 s)

ssh_server = ssh_server_fixture()


class SSHKittyTerm(PixelTerm):
    """PixelTerm (answers kitty's query, hides the APCs from pyte) in sshbox's session shape."""

    def __init__(self, argv, cols, rows, env) -> None:
        self.answer = "kitty"
        self.stripper = GraphicsStripper()
        TermSession.__init__(self, argv, cols, rows, env, answer_queries=True)


def _argv(scene: Path | str, *args: str) -> list[str]:
    """The viewer, started by a remote child that first gives sshd's pty a pixel size."""
    boot = ("import fcntl, os, struct, sys, termios; "
            f"fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack('HHHH', {ROWS}, {COLS}, "
            f"{COLS * CELL[0]}, {ROWS * CELL[1]})); "
            "os.execv(sys.executable, [sys.executable] + sys.argv[1:])")
    return [sys.executable, "-c", boot, "-m", "termphong", str(scene), "--colors", "truecolor",
            *args]


def _session(ssh_server, scene, *args: str) -> SSHKittyTerm:
    return ssh_server.session(_argv(scene, *args), COLS, ROWS, env=ENV,
                              session_class=SSHKittyTerm)


def _images(raw: bytes) -> list:
    return [e for e in kitty_events(raw) if e.image is not None]


def _rate(s: TermSession, seconds: float) -> float:
    """Bytes per second that arrive over the next ``seconds`` (waits on the clock, not sleep)."""
    start = time.monotonic()
    s.wait_for(lambda t: time.monotonic() - start >= seconds, seconds + 5, what="the window")
    return s.byte_rate(start, start + seconds)


def _arrival(s: TermSession, offset: int) -> float:
    """When (monotonic) the byte just before stream position ``offset`` arrived: its read."""
    total = 0
    for when, n in s.chunks():
        total += n
        if total >= offset:
            return when
    raise ValueError(f"byte {offset} has not arrived ({total} so far)")


def _spin_rate(s: TermSession, frames: int, span: float) -> tuple[int, float]:
    """Wait, however slowly they come, for ``frames`` kitty frames after the first one to end
    from now, spanning at least ``span`` s; return how many came and the bytes/s from the first
    one's last byte to the last one's.

    A condition, not a window: a slow machine only makes the wait longer, a viewer that stops
    sending fails it (FRAME_WAIT). ``span`` is a least length, never a deadline: the window is
    frame-aligned, and the meter may start a frame one frame interval early (LinkMeter.ready),
    so a short window could read above a budget that is kept; over 4 s that is under 1 %."""
    ends: list[int] = []  # stream positions where frames ended
    cursor = s.bytes_received

    def enough(t: TermSession) -> bool:
        nonlocal cursor
        new = _images(t.raw_since(cursor))  # each frame decoded once, not on every poll
        if new:
            ends.extend(cursor + e.offset for e in new)
            cursor = ends[-1]
        return len(ends) > frames and _arrival(t, ends[-1]) - _arrival(t, ends[0]) >= span

    s.wait_for(enough, FRAME_WAIT, what=f"{frames} kitty frames over {span} s")
    seconds = _arrival(s, ends[-1]) - _arrival(s, ends[0])
    return len(ends) - 1, (ends[-1] - ends[0]) / seconds


def test_kitty_through_ssh_decodes_to_render(ssh_server, tmp_path):
    require_viewer()
    warm_kernels()
    path = still_scene(tmp_path)
    scene = termphong.load_scene(path)
    s = _session(ssh_server, path)
    try:
        first = s.wait_for(lambda t: _images(t.raw()), START_TIMEOUT, what="a kitty image")[0]
        s.send("p")
        assert first.keys.get("t", "d") == "d" and first.keys.get("o") == "z"  # inline, zlib
        assert first.image.shape == (VIEW[1], VIEW[0], 3)
        want = termphong.to_rgb8(termphong.render(scene, *VIEW, shader=scene.shader),
                                 scene.gamma)
        assert np.array_equal(first.image, want)  # every pixel, exactly
        assert quit_viewer(s) == 0
        assert kitty_events(s.raw())[-1].keys.get("d") == "I"  # removed on exit
        assert s.terminal_restored()
    finally:
        s.close()


def _spinning_within(ssh_server, budget: float, *args: str) -> None:
    s = _session(ssh_server, "seed", *args)
    try:
        s.wait_for(lambda t: _images(t.raw()), START_TIMEOUT, what="a kitty image")
        shown, rate = _spin_rate(s, frames=8, span=4.0)  # it spins: frames keep coming
        assert rate <= budget + STATUS_ALLOWANCE, (
            f"{rate / 1e3:.0f} KB/s over {budget / 1e3:.0f} ({shown} frames)")
        s.send("p")  # paused: the last frame, the status bar settles, then nothing at all
        s.wait_for(lambda t: "PAUSED" in t.text(), 20, what="PAUSED")
        for _ in range(3):  # a late frame paced by the budget may still come: settle again
            wait_quiet(s, 1.5, 60)
            if _rate(s, 3.0) == 0:
                break
        assert _rate(s, 3.0) == 0.0, "a paused view kept sending"
        paused = _images(s.raw())[-1]
        assert paused.image.shape == (VIEW[1], VIEW[0], 3)  # full resolution when paused
        assert quit_viewer(s) == 0
    finally:
        s.close()


def test_spinning_kitty_stays_within_a_given_bandwidth(ssh_server):
    """--bandwidth 300K binds (the seed's 960x640 frames are ~35 KB: 30 fps would be 1 MB/s)."""
    require_viewer()
    _spinning_within(ssh_server, 300_000, "--bandwidth", "300K")


def test_spinning_kitty_stays_within_the_ssh_default(ssh_server):
    require_viewer()
    _spinning_within(ssh_server, 4_000_000)


def test_stalled_link_skips_frames_and_q_quits_at_once(ssh_server):
    """The ssh client stops reading (SIGSTOP) for 8 s: every buffer on the way fills, the
    viewer's writes block. Frames rendered meanwhile must be skipped, not queued: once the
    client reads again, what arrives is bounded by the buffers (the SSH window, 2 MB, and the
    ptys), not by 8 s of frames; keys are answered and q quits within a few seconds.

    (Textual's writer queue holds at most 30 writes, so even a viewer that queued would be
    bounded; the bounds here are the buffers', and the stats line shows the skipped frames.)"""
    require_viewer()
    s = _session(ssh_server, "seed", "--fps", "30", "--exit-after", "60")
    try:
        s.wait_for(lambda t: len(_images(t.raw())) >= 3, START_TIMEOUT, what="kitty frames")
        mark = len(s.raw())
        os.kill(s.proc.pid, signal.SIGSTOP)
        try:
            stopped = time.monotonic()
            s.wait_for(lambda t: time.monotonic() - stopped >= 8.0, 15, what="the stall")
        finally:
            os.kill(s.proc.pid, signal.SIGCONT)
        resumed = time.monotonic()
        s.wait_for(lambda t: time.monotonic() - resumed >= 1.0, 5, what="the backlog")
        backlog = s.byte_rate(stopped, resumed + 1.0) * (resumed + 1.0 - stopped)
        frames = len(_images(s.raw_since(mark)))
        # what the buffers held (measured: ~1 MB, ~50 frames), not 8 s of frames at 30 fps
        assert backlog < 3_000_000, f"{backlog / 1e6:.1f} MB came after the stall"
        assert frames < 0.5 * 30 * 8, f"{frames} frames came after the stall"
        mark = len(s.raw())
        s.send("3")  # keys still answered: phong, a new frame
        s.wait_for(lambda t: _images(t.raw_since(mark)), 20, what="a frame after a key")
        assert quit_viewer(s, timeout=5) == 0  # at once: nothing queued to wait for
        stats = stats_line(s.raw())  # frames shown: the stalled seconds' frames were skipped
        assert stats["frames"] < 0.5 * 30 * stats["seconds"], stats
        assert s.terminal_restored()
    finally:
        s.close()
