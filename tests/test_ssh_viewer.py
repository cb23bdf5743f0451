"""The viewer end to end through a REAL OpenSSH session (issue 5, part 1).

A throw-away sshd on 127.0.0.1 (tests/sshbox.py) runs ``termphong`` on the remote end of
``ssh -tt``; the local pty's bytes are decoded by pyte (tests/ptyterm.py). The tests read the
decoded half-block cells back and compare them with ``termphong.render`` of the same state.

The scene spins from the moment the app starts, so the tests press ``p`` first and then find
the scene time it stopped at: the time whose ``render`` matches the screen best (the search
is bounded by the wall time since the session started). Every later comparison in the same
session (shader keys, camera keys, resize) is then exact against that time.

The helpers here are shared with test_terminal_compat.py and benchmarks/bench_ssh.py.
"""

from __future__ import annotations

import json
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

import termphong
from ptyterm import COLOUR_NAMES, TermSession
from sshbox import ssh_server_fixture
from termphong.terminal.quantize import decode, quantize
from test_quantize import kept

SEED = termphong.scene.scenes_dir() / "seed.toml"
CHROME_ROWS = 2  # the status bar and the footer below the view
START_TIMEOUT = 90.0  # the first start may compile kernels
FRAME_TIMEOUT = 20.0
ORDER = ("flat", "gouraud", "phong", "blinn")  # `termphong shaders` order: keys 1..4

ssh_server = ssh_server_fixture()


# -- helpers shared with the compatibility tests and the benchmark ------------------------------


def viewer_missing() -> str | None:
    """Why the viewer cannot run yet, or None."""
    try:
        from termphong.tui.run import run_viewer  # noqa: F401
    except ImportError as exc:
        return f"viewer not built yet ({exc})"
    return None


def require_viewer() -> None:
    reason = viewer_missing()
    if reason:
        pytest.skip(reason)


def warm_kernels() -> None:
    """Compile (or load) every discovered shader's kernels in this process: the numba cache
    is shared, so the viewer's first start does not spend the test's time compiling."""
    scene = termphong.load_scene(SEED)
    for name in termphong.shaders():
        termphong.render(scene, 16, 12, shader=name)


def viewer_argv(*args: str, scene: Path | str = SEED) -> list[str]:
    return [sys.executable, "-m", "termphong", str(scene), *args]


def view_rows(session: TermSession) -> int:
    return session.rows - CHROME_ROWS


def view_pixels(session: TermSession, cols: int | None = None,
                rows: int | None = None) -> np.ndarray | None:
    """The view's pixels as (2 * rows, cols, 3) uint8, or None while some cell of it is not a
    coloured half block (loading message, a toast, a frame half drawn)."""
    cols = session.cols if cols is None else cols
    rows = view_rows(session) if rows is None else rows
    out = np.empty((2 * rows, cols, 3), dtype=np.uint8)
    for y in range(rows):
        for x in range(cols):
            try:
                top, bottom = session.half_block(x, y)
            except ValueError:
                return None
            if top is None or bottom is None:
                return None
            out[2 * y, x], out[2 * y + 1, x] = top, bottom
    return out


def wait_view(session: TermSession, timeout: float = FRAME_TIMEOUT, what: str = "a frame",
              differs_from: np.ndarray | None = None) -> np.ndarray:
    """Wait for a complete view (different from ``differs_from`` if given) and return it."""
    def check(s: TermSession) -> list[np.ndarray] | None:
        pixels = view_pixels(s)
        if pixels is None:
            return None
        if differs_from is not None and pixels.shape == differs_from.shape \
                and np.array_equal(pixels, differs_from):
            return None
        return [pixels]  # a list: wait_for tests the result's truth
    return session.wait_for(check, timeout, what=what)[0]


def wait_stable(session: TermSession, timeout: float = FRAME_TIMEOUT,
                quiet: float = 0.4) -> np.ndarray:
    """Wait until the view stops changing for ``quiet`` seconds (paused: the last frame is in)."""
    deadline = time.monotonic() + timeout
    last = wait_view(session, timeout)
    since = time.monotonic()
    while time.monotonic() < deadline:
        time.sleep(0.05)
        now = view_pixels(session)
        if now is None or now.shape != last.shape or not np.array_equal(now, last):
            if now is not None:
                last = now
            since = time.monotonic()
        elif time.monotonic() - since >= quiet:
            return last
    raise TimeoutError(f"the view kept changing for {timeout}s:\n{session.text()}")


def wait_quiet(session: TermSession, quiet: float, timeout: float = FRAME_TIMEOUT) -> None:
    """Wait until no byte has arrived for ``quiet`` seconds."""
    def calm(s: TermSession) -> bool:
        chunks = s.chunks()
        return not chunks or time.monotonic() - chunks[-1][0] >= quiet
    session.wait_for(calm, timeout, what=f"{quiet} s without output")


def bytes_within(session: TermSession, seconds: float) -> bytes:
    """The first output to arrive within ``seconds`` (b"" if none: the wait times out)."""
    start = session.bytes_received
    try:
        session.wait_for(lambda s: s.bytes_received > start, seconds)
    except TimeoutError:
        return b""
    return session.raw_since(start)


def status_line(session: TermSession) -> str:
    return session.screen_text()[session.rows - CHROME_ROWS]


def expected_pixels(scene, cols: int, rows: int, shader: str, t: float,
                    mode: str = "truecolor") -> np.ndarray:
    """What the view should show for ``cols`` x ``rows`` cells: render, 8-bit, the mode's
    colours (with the encoder's ordered dithering, which depends only on pixel position)."""
    rgb8 = termphong.to_rgb8(termphong.render(scene, cols, 2 * rows, shader=shader, time=t),
                             scene.gamma)
    if mode == "truecolor":
        return rgb8
    return decode(quantize(rgb8, mode), mode)


def match(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels whose three channels are equal."""
    return float(np.all(a == b, axis=2).mean())


def fit_time(pixels: np.ndarray, scene, shader: str, t_max: float,
             mode: str = "truecolor", settled: bool = False) -> tuple[float, float]:
    """The scene time in [0, t_max] whose render matches ``pixels`` best, and the match.

    ``settled``: a paused 256-colour view, error-diffused once it settles (issue 22), whose
    pattern follows every pixel before it: the match is the share of 4x4-cell blocks whose
    mean is within 6/255 of the truecolor render's."""
    rows, cols = pixels.shape[0] // 2, pixels.shape[1]

    def score(t: float) -> float:
        if settled:
            return kept(pixels, expected_pixels(scene, cols, rows, shader, t))
        return match(expected_pixels(scene, cols, rows, shader, t, mode), pixels)

    step = 1 / 30
    coarse = sorted(((score(t), t) for t in np.arange(0.0, t_max + step, step)), reverse=True)
    best = max(coarse[:3])
    for span in (step, step / 10, step / 100):
        candidates = [best]
        for _, centre in ([best] if span < step else coarse[:3]):
            candidates += [(score(t), t) for t in
                           np.linspace(max(centre - span, 0.0), centre + span, 21)]
        best = max(candidates)
    return best[1], best[0]


def still_scene(folder: Path) -> Path:
    """The seed scene with nothing moving (no spin, no lamp cubes), saved in ``folder``: every
    frame of it is ``render(scene, w, h)`` at any time, so a screen compares cell for cell."""
    scene = termphong.load_scene(SEED)
    for obj in scene.objects:
        obj.spin = 0.0
    for light in scene.lights:
        light.lamp = 0.0
    path = folder / "still.toml"
    termphong.save_scene(scene, path)
    return path


def view_width(screen) -> int:
    """Columns of the view: up to the first column, in any view row, that is not a half block
    (the side panel's border when it is open)."""
    width = screen.cols
    for y in range(view_rows(screen)):
        for x in range(width):
            if screen.raw_cell(x, y).data not in "▀▄█ ":
                width = x
                break
    return width


class Expected:
    """``render()`` of one scene and shader at the size a screen's view has, cached by size."""

    def __init__(self, scene, shader: str, mode: str = "truecolor") -> None:
        self.scene, self.shader, self.mode = scene, shader, mode
        self._frames: dict[tuple[int, int], np.ndarray] = {}

    def at(self, cols: int, rows: int) -> np.ndarray:
        if (cols, rows) not in self._frames:
            self._frames[cols, rows] = expected_pixels(self.scene, cols, rows, self.shader, 0.0,
                                                       self.mode)
        return self._frames[cols, rows]

    def match(self, screen, panel: bool = False) -> float:
        """Share of the view's pixels equal to render() at the view's size (0 while the
        view is not a complete picture, or is as wide as the screen with the panel open)."""
        cols = view_width(screen)
        if panel == (cols == screen.cols) or cols < 1:
            return 0.0
        shown = view_pixels(screen, cols)
        return 0.0 if shown is None else match(shown, self.at(cols, view_rows(screen)))


def wait_render(session: TermSession, want: Expected, what: str, panel: bool = False,
                timeout: float = FRAME_TIMEOUT) -> None:
    """Wait until the view is render() at its size, pixel for pixel."""
    session.wait_for(lambda s: want.match(s, panel) == 1.0, timeout, what=what)


def background_rgb(scene) -> tuple[int, int, int]:
    bg = np.asarray(scene.background, dtype=np.float32).reshape(1, 1, 3)
    return tuple(int(v) for v in termphong.to_rgb8(bg, scene.gamma)[0, 0])


def start_paused(session: TermSession, timeout: float = START_TIMEOUT) -> tuple[np.ndarray, float]:
    """Wait for the first frame, press p, wait for the paused frame; (pixels, t upper bound)."""
    wait_view(session, timeout, what="the first frame")
    session.send("p")
    t_max = time.monotonic() - session.started_at + 0.5
    # The paused frame may be held back a while by the link pacing on a loaded machine, and a
    # view that merely looks still for a moment would then be the last moving frame: wait for
    # PAUSED with the link caught up, and for the bytes to stop, before calling it still.
    session.wait_for(lambda ss: "PAUSED" in status_line(ss)
                     and "link behind" not in status_line(ss), timeout, what="PAUSED")
    wait_quiet(session, 0.6, timeout)
    return wait_stable(session, quiet=0.6), t_max


def quit_viewer(session: TermSession, timeout: float = 20.0) -> int:
    """Press q (and q again if it asks about unsaved edits); return the exit status."""
    session.send("q")
    deadline = time.monotonic() + timeout
    while session.exit_status() is None and time.monotonic() < deadline:
        if "unsaved edits" in session.text():
            session.send("q")
        time.sleep(0.1)
    return session.wait_exit(max(deadline - time.monotonic(), 1.0))


def stats_line(raw: bytes) -> dict | None:
    """The last --exit-after JSON stats line in a session's raw bytes (stderr merges in)."""
    found = None
    for m in re.finditer(rb'\{"frames"[^{}]*\}', raw):
        try:
            found = json.loads(m.group().decode())
        except ValueError:
            continue
    return found


def palette_only(session: TermSession, cells: Sequence[tuple[int, int]], kind: str) -> bool:
    """True if every listed cell's colours are 256-palette hex values (kind "256") or one of
    the 16 named colours (kind "16"), as pyte reports indexed colours."""
    from ptyterm import palette_rgb

    hexes = {"{:02x}{:02x}{:02x}".format(*palette_rgb(i)) for i in range(16, 256)}
    for x, y in cells:
        char = session.raw_cell(x, y)
        for value in (char.fg, char.bg):
            if value == "default":
                continue
            if kind == "16" and value not in COLOUR_NAMES:
                return False
            if kind == "256" and value not in hexes and value not in COLOUR_NAMES:
                return False
    return True


# -- fixtures -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def seed():
    require_viewer()
    warm_kernels()
    return termphong.load_scene(SEED)


@pytest.fixture(scope="module")
def still(tmp_path_factory) -> tuple[Path, Expected]:
    require_viewer()
    warm_kernels()
    path = still_scene(tmp_path_factory.mktemp("still"))
    return path, Expected(termphong.load_scene(path), "blinn")


COLS, ROWS = 100, 32
QUIET = 1.5  # seconds without output: three status periods with nothing to repaint


def _truecolor_session(ssh_server) -> TermSession:
    return ssh_server.session(viewer_argv("--colors", "truecolor"), COLS, ROWS,
                              env={"COLORTERM": "truecolor"})


# -- the tests ------------------------------------------------------------------------------


def test_truecolor_frame_matches_render_and_keys_work(ssh_server, seed):
    s = _truecolor_session(ssh_server)
    try:
        shown, t_max = start_paused(s)
        assert shown.shape == (2 * (ROWS - CHROME_ROWS), COLS, 3)
        t, score = fit_time(shown, seed, "blinn", t_max)
        rows = ROWS - CHROME_ROWS
        want = expected_pixels(seed, COLS, rows, "blinn", t)
        assert score > 0.995, f"best scene time {t:.4f} s matches only {score:.1%} of pixels"
        background = background_rgb(seed)
        is_bg = np.all(want == background, axis=2)
        assert is_bg.mean() > 0.3
        assert np.all(shown[is_bg] == background) or match(shown[is_bg], want[is_bg]) > 0.999
        assert "truecolor" in status_line(s)

        # 1 = flat: the picture changes; 4 = blinn: exactly the paused blinn frame again
        s.send("1")
        flat = wait_view(s, differs_from=shown, what="the flat frame")
        flat = wait_stable(s)
        # the paused instant is only known to the fit's precision, and flat's facets move
        # more per microsecond than Blinn's highlight: fit it on the flat frame again
        t_flat, flat_score = fit_time(flat, seed, "flat", t_max)
        assert flat_score > 0.995, f"flat at {t_flat:.4f} s matches {flat_score:.1%}"
        assert "flat" in status_line(s)
        s.send("4")
        back = wait_view(s, differs_from=flat, what="the blinn frame again")
        back = wait_stable(s)
        assert match(back, shown) > 0.999

        # the camera: an orbit key and a fly key change the picture, r brings it back
        s.send_key("left")
        wait_view(s, differs_from=back, what="an orbited frame")
        orbited = wait_stable(s)
        s.send("w")
        wait_view(s, differs_from=orbited, what="a frame after w")
        s.send("r")
        s.wait_for(lambda ss: (p := view_pixels(ss)) is not None and match(p, shown) > 0.999,
                   FRAME_TIMEOUT, what="the reset view")
        assert not np.array_equal(orbited, shown)

        assert quit_viewer(s) == 0
        assert s.terminal_restored(), s.mode_events[-12:]
    finally:
        s.close()


def test_256_colours_as_ssh_delivers(ssh_server, seed):
    """TERM=xterm-256color and no COLORTERM (OpenSSH does not forward it): palette colours,
    paused and settled (error-diffused) keeping the scene's block means."""
    s = ssh_server.session(viewer_argv(), COLS, ROWS, env={}, term="xterm-256color")
    try:
        shown, t_max = start_paused(s)
        assert "256 colours" in status_line(s), status_line(s)
        rows = ROWS - CHROME_ROWS
        cells = [(x, y) for y in range(rows) for x in range(COLS)]
        assert palette_only(s, cells, "256")
        t, score = fit_time(shown, seed, "blinn", t_max, mode="256", settled=True)
        assert score > 0.95, f"best scene time {t:.4f} s keeps only {score:.1%} of block means"
        assert quit_viewer(s) == 0
        assert s.terminal_restored()
    finally:
        s.close()


def test_resize_through_ssh_rerenders(ssh_server, still):
    """SIGWINCH travels as an SSH window-change; the view re-renders at the new size: after
    start-up, two resizes and the panel open and closed, it is render() at its size, 100%."""
    path, want = still
    s = ssh_server.session(viewer_argv("--colors", "truecolor", scene=path), COLS, ROWS,
                           env={"COLORTERM": "truecolor"})
    try:
        wait_render(s, want, f"the first frame at {COLS}x{ROWS}", timeout=START_TIMEOUT)
        for cols, rows in ((80, 24), (120, 36)):
            s.resize(cols, rows)
            wait_render(s, want, f"the frame re-rendered at {cols}x{rows}")
        s.send_key("f2")
        wait_render(s, want, "the frame beside the panel", panel=True)
        s.send_key("f2")
        wait_render(s, want, "the full-width frame again")
        assert quit_viewer(s) == 0
        assert s.terminal_restored()
    finally:
        s.close()


def test_ssh_defaults_cap_fps_and_report_rate(ssh_server, seed):
    """Over SSH the default cap is 30 fps; the status bar shows the output rate."""
    s = ssh_server.session(viewer_argv("--colors", "truecolor", "--exit-after", "6"), 120, 40,
                           env={"COLORTERM": "truecolor"})
    try:
        wait_view(s, START_TIMEOUT, what="the first frame")
        s.wait_for(lambda ss: re.search(r"\d+(\.\d)? [KM]B/s", status_line(ss)),
                   FRAME_TIMEOUT, what="an output rate in the status bar")
        assert s.wait_exit(30) == 0
        stats = stats_line(s.raw())
        assert stats is not None, "no JSON stats line after --exit-after"
        assert stats["fps"] <= 31.0, stats
        assert stats["bytes"] / stats["seconds"] <= 1_000_000, stats
        assert s.terminal_restored()
    finally:
        s.close()


def test_paused_view_sends_nothing(ssh_server, seed):
    """An idle view costs zero bytes per second once paused and settled.

    Pausing changes the status bar itself ("PAUSED", then the output rate falling to
    "0 KB/s", at most one repaint per status period), and the paused frame itself may be held
    back by the link pacing: on a loaded machine a write that blocked makes the meter pace
    frames at the throughput it measured, for up to ten seconds. So the test waits for the
    idle text and a quiet link, listens for 3 s, and if a late frame (and the status change it
    causes) arrived, settles and listens again: a view that keeps sending never gets 3 s of
    silence.
    """
    def idle(ss: TermSession) -> bool:
        line = status_line(ss)
        return "PAUSED" in line and " 0 KB/s" in line and "link behind" not in line

    s = _truecolor_session(ssh_server)
    try:
        start_paused(s)
        heard = []
        for _ in range(3):
            s.wait_for(idle, 3 * FRAME_TIMEOUT, what="the idle status bar")
            wait_quiet(s, QUIET, 3 * FRAME_TIMEOUT)
            sent = bytes_within(s, 3.0)
            if not sent:
                break
            heard.append(sent)
        assert not sent, f"a paused view never fell silent; it sent {[len(b) for b in heard]} " \
                         f"bytes, the last: {heard[-1][:200]!r}"
        assert quit_viewer(s) == 0
    finally:
        s.close()
