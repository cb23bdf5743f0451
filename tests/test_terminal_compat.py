"""Terminal compatibility (issue 5, part 3): each case reads the decoded screen.

Local pseudo-terminals (tests/ptyterm.py, pyte) except where a real multiplexer matters (tmux).
Resizing through SSH is tested in test_ssh_viewer.py. Skips while the viewer is not built.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

import termphong
from ptyterm import TermSession, spawn
from scene_files import dark_scene
from termphong.terminal.quantize import decode, quantize
from test_quantize import kept
from test_ssh_viewer import (
    FRAME_TIMEOUT,
    SEED,
    START_TIMEOUT,
    background_rgb,
    palette_only,
    quit_viewer,
    require_viewer,
    status_line,
    view_pixels,
    view_rows,
    viewer_argv,
    wait_quiet,
    wait_view,
    warm_kernels,
)

COLS, ROWS = 100, 30
NO_COLOURS = {"COLORTERM": None, "NO_COLOR": None, "TEXTUAL_COLOR_SYSTEM": None,
              "FORCE_COLOR": None, "TMUX": None}
MONO_CHARS = set(" ░▒▓█▀▄")


@pytest.fixture(scope="module")
def seed():
    require_viewer()
    warm_kernels()
    return termphong.load_scene(SEED)


def _view_cells(s: TermSession) -> list[tuple[int, int]]:
    return [(x, y) for y in range(view_rows(s)) for x in range(s.cols)]


def _run(env: dict, term: str, *args: str) -> TermSession:
    return spawn(viewer_argv(*args), COLS, ROWS, env={**NO_COLOURS, **env}, term=term)


def _finish(s: TermSession) -> None:
    assert quit_viewer(s) == 0
    assert s.terminal_restored(), s.mode_events[-12:]


def test_truecolor(seed):
    with _run({"COLORTERM": "truecolor"}, "xterm-256color") as s:
        pixels = wait_view(s, START_TIMEOUT)
        assert "truecolor: COLORTERM=truecolor" in status_line(s)
        background = background_rgb(seed)
        assert np.all(pixels == background, axis=2).mean() > 0.3  # exact scene background
        assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50  # smooth shading
        _finish(s)


def test_256_colours(seed):
    with _run({}, "xterm-256color") as s:
        pixels = wait_view(s, START_TIMEOUT)
        assert "256 colours: COLORTERM not set" in status_line(s)
        assert palette_only(s, _view_cells(s), "256")
        assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 8
        _finish(s)


def test_256_colours_still_view_settles_to_the_diffused_frame(seed, tmp_path: Path):
    """Issue 22: a still view in 256 colours (the dark scene, 100x28 cells of view, where the
    ordered dither kept 93.7% of the 4x4-cell block means) is drawn once more when edits stop,
    error-diffused, exactly as quantize draws it: every block mean kept; then nothing is sent."""
    path = dark_scene(tmp_path)
    scene = termphong.load_scene(path)
    rows = ROWS - 2  # status bar and footer
    rgb8 = termphong.to_rgb8(termphong.render(scene, COLS, 2 * rows), scene.gamma)
    want = decode(quantize(rgb8, "256", diffuse=True), "256")
    assert kept(want, rgb8) >= 0.95 > kept(decode(quantize(rgb8, "256"), "256"), rgb8)
    with spawn(viewer_argv(scene=path), COLS, ROWS, env=NO_COLOURS, term="xterm-256color") as s:
        def settled(ss: TermSession) -> bool:
            pixels = view_pixels(ss)
            return pixels is not None and np.array_equal(pixels, want)

        s.wait_for(settled, START_TIMEOUT, what="the diffused frame")
        wait_quiet(s, 1.5, 3 * FRAME_TIMEOUT)  # no frame after it (the rate settles to 0 KB/s)
        assert settled(s) and "still" in status_line(s)
        _finish(s)


def test_16_colours(seed):
    with _run({}, "xterm") as s:
        pixels = wait_view(s, START_TIMEOUT)
        assert "16 colours" in status_line(s)
        assert palette_only(s, _view_cells(s), "16")
        assert len(np.unique(pixels.reshape(-1, 3), axis=0)) >= 3  # the shape is visible
        _finish(s)


def test_no_color(seed):
    """NO_COLOR: not one colour code in the view; the shape shows as shade characters."""
    with _run({"NO_COLOR": "1", "COLORTERM": "truecolor"}, "xterm-256color") as s:
        def mono_view(ss: TermSession) -> bool:
            chars = [ss.raw_cell(x, y) for x, y in _view_cells(ss)]
            drawn = sum(c.data != " " for c in chars)
            return (all(c.data in MONO_CHARS for c in chars)
                    and drawn > 0.05 * len(chars)
                    and "no colour" in status_line(ss))
        s.wait_for(mono_view, START_TIMEOUT, what="a shaded mono view")
        # a frame may still be on its way (the loading message's rows below it): pause and
        # wait for the paused frame to be written in full before reading every cell
        s.send("p")
        s.wait_for(lambda ss: "PAUSED" in status_line(ss), FRAME_TIMEOUT, what="PAUSED")
        wait_quiet(s, 0.5)
        assert mono_view(s)
        for x, y in _view_cells(s):
            cell = s.raw_cell(x, y)
            assert (cell.fg, cell.bg) == ("default", "default"), (x, y, cell)
        assert b"38;2;" not in s.raw() and b"48;2;" not in s.raw()
        _finish(s)


def test_term_dumb_one_clear_message():
    require_viewer()
    with spawn(viewer_argv(), COLS, ROWS, env=NO_COLOURS, term="dumb") as s:
        assert s.wait_exit(60) == 2
        raw = s.raw().decode("utf-8", "replace")
        lines = [line for line in raw.splitlines() if line.strip()]  # unwrapped by the pty
        assert len(lines) == 1, lines
        assert "TERM=dumb" in lines[0] and "termphong render" in lines[0]
        assert not s.entered_alt_screen


def test_stdout_not_a_tty(tmp_path: Path):
    require_viewer()
    out = tmp_path / "out.txt"
    with out.open("w") as fh:
        proc = subprocess.run(viewer_argv("--exit-after", "1"), stdout=fh,
                              stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
                              timeout=60, env={**os.environ, "TERM": "xterm-256color"})
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert "not a TTY" in lines[0] and "termphong render" in lines[0]
    assert out.read_text() == ""


@pytest.mark.evidence
@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")
def test_inside_tmux(seed, tmp_path: Path):
    """tmux as the terminal: its TERM, colours through tmux, q restores the pane."""
    socket = f"termphong-{uuid.uuid4().hex[:8]}"
    tmux = ["tmux", "-L", socket, "-f", "/dev/null"]
    env = {k: v for k, v in os.environ.items() if k not in ("TMUX", "COLORTERM", "NO_COLOR")}
    # the pane lives on after the viewer (a dead pane reports no cursor): sleep, then read it
    command = " ".join(shlex.quote(a) for a in viewer_argv()) + "; echo EXIT=$?; sleep 60"
    try:
        subprocess.run([*tmux, "new-session", "-d", "-x", "100", "-y", "30", "-s", "t",
                        "-e", "TERM=tmux-256color", command], env=env, check=True, timeout=20)

        def capture(escapes: bool = True) -> str:
            args = [*tmux, "capture-pane", "-t", "t", "-p"] + (["-e"] if escapes else [])
            return subprocess.run(args, env=env, capture_output=True, text=True,
                                  timeout=10).stdout

        deadline = time.monotonic() + START_TIMEOUT
        screen = ""
        while time.monotonic() < deadline:
            screen = capture()
            if screen.count("▀") + screen.count("▄") > 50 and "256 colours" in screen:
                break
            time.sleep(0.3)
        else:
            pytest.fail(f"no frame in tmux:\n{capture(False)}")
        assert "tmux, COLORTERM not set" in screen
        assert "\x1b[38;5;" in screen and "\x1b[48;5;" in screen  # palette colour SGRs
        subprocess.run([*tmux, "send-keys", "-t", "t", "q"], env=env, timeout=10)

        def pane(fmt: str) -> str:
            return subprocess.run([*tmux, "display-message", "-p", "-t", "t", fmt], env=env,
                                  capture_output=True, text=True, timeout=10).stdout.strip()

        deadline = time.monotonic() + 20
        while "EXIT=" not in capture(False) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert "EXIT=0" in capture(False)
        # back on the main screen, cursor shown, no mouse reporting, bracketed paste off
        assert pane("#{alternate_on} #{cursor_flag} #{mouse_any_flag}") == "0 1 0"
    finally:
        subprocess.run([*tmux, "kill-server"], env=env, capture_output=True, timeout=10)


CRASHY = textwrap.dedent('''
    """A shading plugin that raises inside its shading function."""
    from numba import njit

    from termphong.shading import ShadingModel, Stage


    @njit
    def illuminate(position, normal, view, material, lights):
        if normal[0] > -2.0:
            raise ValueError("crashy plugin: shading failed on purpose")
        return 0.0, 0.0, 0.0


    model = ShadingModel(name="crashy", title="Crashy", stage=Stage.PIXEL,
                         illuminate=illuminate, description="raises on every pixel")
''')


def _crashy_path(tmp_path: Path) -> dict:
    (tmp_path / "crashy_plugin.py").write_text(CRASHY)
    info = tmp_path / "crashy-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: crashy\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[termphong.shading]\ncrashy = crashy_plugin:model\n")
    path = os.pathsep.join(p for p in (str(tmp_path), os.environ.get("PYTHONPATH")) if p)
    return {"PYTHONPATH": path}


def test_plugin_crash_leaves_terminal_restored(seed, tmp_path: Path):
    """A plugin that raises: the viewer notifies and keeps running (or exits cleanly); either
    way the cursor and terminal modes are restored."""
    env = {**_crashy_path(tmp_path), "COLORTERM": "truecolor"}
    check = subprocess.run([sys.executable, "-m", "termphong", "shaders"], capture_output=True,
                           text=True, env={**os.environ, **env}, timeout=60)
    assert "crashy" in check.stdout, check.stdout + check.stderr
    with _run(env, "xterm-256color", "--shader", "crashy") as s:
        def settled(ss: TermSession) -> bool:
            return ss.exit_status() is not None or "crashy" in ss.text().lower() and (
                "fail" in ss.text().lower() or "error" in ss.text().lower())
        s.wait_for(settled, START_TIMEOUT, what="a notification or a clean exit")
        if s.exit_status() is None:
            # still running: it must still draw (another shader) and quit normally
            wait_view(s, START_TIMEOUT, what="a frame after the failure")
            assert view_pixels(s) is not None
            _finish(s)
        else:
            assert s.wait_exit(10) in (0, 1, 2)
            assert s.terminal_restored(), s.mode_events[-12:]
        assert "Traceback" not in s.raw().decode("utf-8", "replace")
