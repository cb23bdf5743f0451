"""The real viewer on a pseudo-terminal (ptyterm + pyte) and inside tmux: keys in, screen out.

The size tests (issue 8) read every cell of the view back and compare it with ``render()`` at
the view's size, after start-up, a resize and the side panel opening and closing: 100% of the
pixels, on a scene where nothing moves (so any time gives the same frame).
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

import termphong
from ptyterm import PaneCapture, spawn
from test_ssh_viewer import (
    START_TIMEOUT,
    Expected,
    quit_viewer,
    require_viewer,
    still_scene,
    view_width,
    viewer_argv,
    wait_render,
    wait_view,
    warm_kernels,
)

ARGV = [sys.executable, "-m", "termphong"]  # the termphong this test imports, not one on PATH


def view_colours(s) -> list:
    return [s.half_block(x, y) for y in range(0, 27, 2) for x in range(0, 120, 2)]


@pytest.fixture(scope="module")
def still(tmp_path_factory) -> tuple[Path, Expected]:
    require_viewer()
    warm_kernels()
    path = still_scene(tmp_path_factory.mktemp("still"))
    return path, Expected(termphong.load_scene(path), "blinn")


def test_the_binary_draws_switches_shaders_and_restores_the_terminal(warm_shaders):
    # --exit-after only asks for the stats line: long enough never to end the test first
    with spawn([*ARGV, "--exit-after", "600"], 120, 30, env={"COLORTERM": "truecolor"}) as s:
        # a complete frame, not "triangles": the status bar's last figure, the first to fall
        # off when the link is behind (a loaded machine decodes the pty slowly)
        wait_view(s, START_TIMEOUT, what="the first frame")
        s.wait_for_text("truecolor: COLORTERM=truecolor", timeout=10)
        s.send_key("p")  # pause: the screen holds still
        s.wait_for_text("PAUSED", timeout=10)
        before = view_colours(s)
        assert any(top != (51, 76, 76) for top, _ in before)  # objects, not only background
        s.send_key("1")  # flat
        s.wait_for(lambda t: "flat" in t.screen_text()[-2] and view_colours(t) != before, 20)
        s.send_key("c")
        s.wait_for_text("◀ Flat", timeout=20)  # compare: flat (kept) | its partner
        s.wait_for_text("flat | phong", timeout=10)
        s.send("?")
        s.wait_for_text("Pick a shader", timeout=10)
        s.send_key("escape")  # alone: "escape q" in one read would be alt+q
        s.wait_for(lambda t: "Pick a shader" not in t.text(), 10)
        s.send_key("q")
        assert s.wait_exit(20) == 0
        assert s.terminal_restored()
        raw = s.raw().decode()
        stats = json.loads(raw[raw.rindex('{"frames"'):].split("}")[0] + "}")
        assert stats["frames"] >= 1 and stats["bytes"] > 0


@pytest.mark.parametrize("env, message", [({"TERM": "dumb"}, "TERM=dumb")])
def test_no_terminal_gives_one_clear_message(env, message):
    with spawn(ARGV, 80, 24, env=env) as s:
        assert s.wait_exit(30) == 2
        assert message in s.text() and "termphong render" in s.text()


def test_pty_view_is_render_at_its_size(still):
    """A plain pty at 120x40: start-up, a resize to 100x30, the panel open and closed."""
    path, want = still
    argv = viewer_argv("--colors", "truecolor", scene=path)
    with spawn(argv, 120, 40, env={"COLORTERM": "truecolor"}) as s:
        wait_render(s, want, "the first frame at 120x38", timeout=START_TIMEOUT)
        s.resize(100, 30)
        wait_render(s, want, "the frame at 100x28")
        s.send_key("f2")
        wait_render(s, want, "the frame beside the panel", panel=True)
        assert view_width(s) < 100
        s.send_key("f2")
        wait_render(s, want, "the full-width frame again")
        assert quit_viewer(s) == 0
        assert s.terminal_restored()


class Tmux:
    """A private tmux server (its own socket, no config) with one session, ``t``."""

    def __init__(self, command: str, cols: int, rows: int) -> None:
        self.argv = ["tmux", "-L", f"termphong-{uuid.uuid4().hex[:8]}", "-f", "/dev/null"]
        self.env = {k: v for k, v in os.environ.items() if k not in ("TMUX", "NO_COLOR")}
        self.run("new-session", "-d", "-x", str(cols), "-y", str(rows), "-s", "t",
                 "-e", "TERM=tmux-256color", "-e", "COLORTERM=truecolor", command)

    def run(self, *args: str) -> str:
        return subprocess.run([*self.argv, *args], env=self.env, check=True, timeout=20,
                              capture_output=True, text=True).stdout

    def pane_size(self) -> tuple[int, int]:
        cols, rows = self.run("display-message", "-p", "-t", "t",
                              "#{pane_width} #{pane_height}").split()
        return int(cols), int(rows)

    def capture(self) -> PaneCapture:
        """The pane as tmux holds it (-N keeps trailing spaces and their colours)."""
        cols, rows = self.pane_size()
        data = subprocess.run([*self.argv, "capture-pane", "-t", "t", "-e", "-p", "-N"],
                              env=self.env, check=True, timeout=20, capture_output=True).stdout
        return PaneCapture(data, cols, rows)

    def wait_render(self, want: Expected, what: str, size: tuple[int, int],
                    panel: bool = False, timeout: float = 20.0) -> PaneCapture:
        """Poll the pane until it has ``size`` and its view is render() at its size."""
        deadline = time.monotonic() + timeout
        best = 0.0
        while True:
            if self.pane_size() == size:
                screen = self.capture()
                best = want.match(screen, panel)
                if best == 1.0:
                    return screen
            if time.monotonic() > deadline:
                pytest.fail(f"{what}: after {timeout}s the view matches render() at its size "
                            f"in {best:.1%} of pixels; pane {self.pane_size()}:\n"
                            f"{self.capture().text()}")
            time.sleep(0.2)  # the poll interval of a condition wait

    def close(self) -> None:
        subprocess.run([*self.argv, "kill-server"], env=self.env, capture_output=True,
                       timeout=20)


@pytest.mark.evidence
@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")
def test_tmux_view_is_render_at_its_size(still):
    """tmux at 120x40 with a client attached, so its status line takes a row (the pane is
    120x39, the view 120x37); then resize-window, then the panel open and closed."""
    path, want = still
    command = " ".join(map(shlex.quote, viewer_argv("--colors", "truecolor", scene=path)))
    tmux = Tmux(command + "; echo EXIT=$?; sleep 60", 120, 40)
    client = None
    try:
        client = spawn([*tmux.argv, "attach", "-t", "t"], 120, 40, env=tmux.env)
        screen = tmux.wait_render(want, "the first frame", (120, 39), timeout=START_TIMEOUT)
        assert "blinn" in screen.screen_text()[-2]  # the status bar, right above the footer
        tmux.run("resize-window", "-t", "t", "-x", "100", "-y", "30")
        tmux.wait_render(want, "the frame after resize-window", (100, 30))
        tmux.run("send-keys", "-t", "t", "F2")
        tmux.wait_render(want, "the frame beside the panel", (100, 30), panel=True)
        tmux.run("send-keys", "-t", "t", "F2")
        tmux.wait_render(want, "the full-width frame again", (100, 30))
        tmux.run("send-keys", "-t", "t", "q")
        client.wait_for(lambda _: "EXIT=" in tmux.capture().text(), 20, interval=0.2,
                        what="the viewer's exit")
        assert "EXIT=0" in tmux.capture().text()
    finally:
        if client is not None:
            client.close()
        tmux.close()
