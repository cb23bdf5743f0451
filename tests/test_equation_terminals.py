"""The equation on screen in real terminals (issue 20): the probe's numbers, its arrows and the
wireframe, in a tmux pane (half-blocks read back with `capture-pane -e -p`) and in kitty under
Xvfb (a screenshot), each against `inspect_pixel` / `render_composition` at the view's size.

A pixel aspect is what the viewer computes from its tty: the pane's command asks
`pixel_aspect_of_tty` on that tty before the viewer starts. The scene holds still, so any time
gives the same frame.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import xvfb
from termphong.renderer import pipeline
from termphong.renderer.compose import Composition, render_composition
from termphong.renderer.inspection import inspect_pixel
from termphong.renderer.overlay import ARROW, ARROWS, Overlays, scene_size
from termphong.shading.registry import get_shader
from termphong.tui.live_occlusion import LiveOcclusion
from termphong.tui.probe import describe
from test_kitty import _best_match, _key, _start_kitty
from test_ssh_viewer import (
    CHROME_ROWS,
    START_TIMEOUT,
    Expected,
    view_pixels,
    view_width,
    viewer_argv,
)
from test_terminal_tmux import Tmux

xdisplay = xvfb.xdisplay_fixture("kitty", "xdotool")


def expected(scene, size: tuple[int, int], aspect: float, **overlays) -> np.ndarray:
    """The frame the view should show: render_composition at the view's pixel size."""
    c = Composition(scene, (get_shader(scene.shader),), size, aspect,
                    overlays=Overlays(**overlays))
    rgb8, _ = render_composition(c, 0.0, [LiveOcclusion()])
    return rgb8


def probe_target(scene, size: tuple[int, int], aspect: float) -> tuple[int, int]:
    """The lit pixel nearest the view's centre (where `i` pins the probe) whose 7x7 square
    is one triangle: away from edges, so its arrows start on the object."""
    w, h = size
    setup = pipeline.prepare(scene, w, h, get_shader(scene.shader), 0.0, aspect)
    _, tri, _ = pipeline.rasterize(setup, pipeline.pack(setup.items))
    inside = np.zeros((h, w), bool)
    inside[3:-3, 3:-3] = tri[3:-3, 3:-3] >= 0
    for dy in range(-3, 4):
        for dx in range(-3, 4):
            inside[3:-3, 3:-3] &= tri[3 + dy:h - 3 + dy, 3 + dx:w - 3 + dx] == tri[3:-3, 3:-3]
    ys, xs = np.nonzero(inside)
    assert len(xs), "no object in the view"
    k = np.argmin(np.abs(xs - w // 2) + np.abs(ys - h // 2))
    return int(xs[k]), int(ys[k])


def arrow_tips(scene, size: tuple[int, int], aspect: float, report: dict) -> list:
    """(pixel x, y, colour) where the camera projects P + 0.1 s D for the probe's N, each L
    (its light's diffuse colour), H or R and V (s: the scene's size), in float64 here."""
    w, h = size
    setup = pipeline.prepare(scene, w, h, get_shader(scene.shader), 0.0, aspect)
    mvp = setup.proj @ setup.view
    p, reach = np.array(report["position"]), ARROW * scene_size(setup)
    key = "H" if report["shader"] == "blinn" else "R"
    named = [(report["normal"], ARROWS["N"]), (report["view"], ARROWS["V"])]
    for light, colour in zip(report["lights"], scene.lights, strict=True):
        named += [(light["L"], tuple(round(255 * min(max(c, 0.0), 1.0))
                                     for c in colour.diffuse)), (light[key], ARROWS[key])]
    tips = []
    for direction, colour in named:
        clip = mvp @ np.array([*(p + reach * np.array(direction)), 1.0])
        tips.append(((clip[0] / clip[3] + 1) * 0.5 * w, (1 - clip[1] / clip[3]) * 0.5 * h,
                     colour))
    return tips


def near_tip(shown: np.ndarray, x: float, y: float, colour, within: int = 0) -> bool:
    """Whether a pixel within one of the tip (x, y) has the arrow's colour (to `within`/255)."""
    cx, cy = int(np.floor(x)), int(np.floor(y))
    box = shown[max(cy - 1, 0):cy + 2, max(cx - 1, 0):cx + 2].astype(np.int16)
    return bool((np.abs(box - np.array(colour)) <= within).all(axis=2).any())


SCROLLBAR = " ▁▂▃▄▅▆▇█"  # the panel's scrollbar, in its last column, and the spaces before it


def panel_rows(screen, view_cols: int, rows: int) -> list[str]:
    """The rows of the panel's Probe section, from its first line ("pixel X,Y ...") on."""
    text = [line[view_cols:] for line in screen.screen_text()[:rows]]
    start = next(i for i, line in enumerate(text) if "▼ Probe" in line) + 1
    column = text[start].index("pixel ")
    out = []
    for line in text[start:]:
        if "▔" in line:  # the next section's top edge
            break
        out.append(line[column:].rstrip(SCROLLBAR))
    while out and not out[-1]:
        out.pop()
    return out


def check_panel(rows: list[str], want: str) -> None:
    """The panel shows `want` line for line: a line wider than the panel is wrapped over rows
    (at spaces), so each line's first row starts it exactly and its rows hold its words."""
    i = 0
    for line in want.split("\n"):
        assert i < len(rows) and line.startswith(rows[i]) and rows[i], (line, rows[i:])
        words = rows[i].split()
        i += 1
        while len(words) < len(line.split()) and i < len(rows):
            words += rows[i].split()
            i += 1
        assert words == line.split(), (line, words)
    assert i == len(rows), rows[i:]


def wait_pane(tmux: Tmux, check: Callable, what: str, timeout: float = 30.0):
    """Poll the pane until `check(screen)` is truthy; return that value."""
    deadline = time.monotonic() + timeout
    while True:
        found = check(tmux.capture())
        if found:
            return found
        if time.monotonic() > deadline:
            pytest.fail(f"{what}: not on the pane after {timeout}s:\n{tmux.capture().text()}")
        time.sleep(0.2)  # the poll interval of a condition wait


def aspect_command(path: Path) -> str:
    """A shell command that writes the viewer's pixel aspect for its own tty to `path`."""
    code = ("import os; from termphong.terminal.env import pixel_aspect_of_tty; "
            f"open({str(path)!r} + '.part', 'w').write(repr(pixel_aspect_of_tty(1))); "
            f"os.replace({str(path)!r} + '.part', {str(path)!r})")
    return shlex.join([sys.executable, "-c", code])


def read_when_there(path: Path, timeout: float = 30.0) -> str:
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert time.monotonic() < deadline, f"{path} never written"
        time.sleep(0.1)
    return path.read_text()


COLS, ROWS = 160, 60  # tmux's pane: the view 118x58 cells beside the panel, its text in full


@pytest.mark.evidence
@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")
def test_tmux_probe_numbers_arrows_and_wireframe(still_seed, tmp_path):
    path, scene = still_seed
    aspect_file = tmp_path / "aspect"
    viewer = " ".join(map(shlex.quote, viewer_argv("--colors", "truecolor", scene=path)))
    tmux = Tmux(f"{aspect_command(aspect_file)}; {viewer}; echo EXIT=$?; sleep 60", COLS, ROWS)
    try:
        aspect = float(read_when_there(aspect_file))
        rows = ROWS - CHROME_ROWS
        tmux.wait_render(Expected(scene, scene.shader), "the first frame", (COLS, ROWS),
                         timeout=START_TIMEOUT)
        tmux.run("send-keys", "-t", "t", "F2")
        screen = tmux.wait_render(Expected(scene, scene.shader), "the view beside the panel",
                                  (COLS, ROWS), panel=True)
        size = (view_width(screen), 2 * rows)

        def shows(want: np.ndarray) -> Callable:
            def check(s):
                shown = view_pixels(s, size[0])
                return [shown] if shown is not None and np.array_equal(shown, want) else None
            return check

        plain = view_pixels(screen, size[0])
        x, y = probe_target(scene, size, aspect)
        tmux.run("send-keys", "-t", "t", "i")
        wait_pane(tmux, lambda s: f"pixel {size[0] // 2},{size[1] // 2}" in s.text(),
                  "the probe pinned at the centre")
        for key, steps in (("Right", x - size[0] // 2), ("Left", size[0] // 2 - x),
                           ("Down", y - size[1] // 2), ("Up", size[1] // 2 - y)):
            if steps > 0:
                tmux.run("send-keys", "-t", "t", "-N", str(steps), key)
        report = inspect_pixel(scene, *size, x, y, get_shader(scene.shader), 0.0,
                               pixel_aspect=aspect)
        assert report["object"] is not None
        want = describe(report)
        def panel_shows(s):
            if f"pixel {x},{y} " not in s.text():
                return None
            try:
                check_panel(panel_rows(s, size[0], rows), want)
            except AssertionError:
                return None  # still scrolling or drawing: look again
            return s

        screen = wait_pane(tmux, panel_shows, f"the panel's numbers for pixel {x},{y}")
        check_panel(panel_rows(screen, size[0], rows), want)
        [probed] = wait_pane(tmux, shows(expected(scene, size, aspect, probe=(x, y))),
                             "the probe's arrows as render_composition draws them")
        for tx, ty, colour in arrow_tips(scene, size, aspect, report):
            if 0 <= tx < size[0] and 0 <= ty < size[1]:
                assert near_tip(probed, tx, ty, colour), (tx, ty, colour)
        assert (probed != plain).any(axis=2).sum() > 20
        tmux.run("send-keys", "-t", "t", "f")
        wait_pane(tmux, shows(expected(scene, size, aspect, probe=(x, y), wireframe=True)),
                  "the wireframe and the arrows")
        tmux.run("send-keys", "-t", "t", "i")
        wait_pane(tmux, shows(expected(scene, size, aspect, wireframe=True)),
                  "the wireframe alone, the probe freed")
        tmux.run("send-keys", "-t", "t", "q")
        wait_pane(tmux, lambda s: "EXIT=" in s.text(), "the viewer's exit")
        assert "EXIT=0" in tmux.capture().text()
    finally:
        tmux.close()


def test_check_panel_reads_wrapped_lines_and_fails_on_a_changed_number():
    want = "pixel 1,2 · blinn (pixel)\n N.L 0.8581  R.V 0.4188  N.H 0.8073\nshown #000000"
    rows = ["pixel 1,2 · blinn (pixel)", " N.L 0.8581  R.V 0.4188", "N.H 0.8073",
            "shown #000000"]
    check_panel(rows, want)
    with pytest.raises(AssertionError):
        check_panel([*rows[:2], "N.H 0.8074", rows[3]], want)
    with pytest.raises(AssertionError):
        check_panel(rows[:3], want)


def test_kitty_wireframe_and_probe_match_render_composition(xdisplay, still_seed, tmp_path):
    """kitty at test_kitty's window size, --graphics kitty: f, then i and the arrow keys to a
    lit pixel; the screenshot's view against render_composition with those overlays, over the
    whole view and over the overlay's own pixels (each >= 99% within 2/255)."""
    path, scene = still_seed
    size_file = tmp_path / "size"
    viewer = shlex.join(viewer_argv("--graphics", "kitty", scene=path))
    proc = _start_kitty(xdisplay, f"{xvfb.tty_size_command(size_file)}; {viewer}",
                        {"PYTHONPATH": os.environ.get("PYTHONPATH")})
    try:
        cols, rows, cw, ch = xvfb.read_tty_size(size_file)
        size = (cols * cw, (rows - CHROME_ROWS) * ch)  # real pixels are square: aspect 1
        plain = expected(scene, size, 1.0)
        _, dx, dy = xdisplay.wait_for(
            lambda shot: (m := _best_match(shot, plain.astype(np.int16)))[0] >= 0.99 and m,
            90, what=f"the {size[0]}x{size[1]} view")

        def shows(want: np.ndarray, drawn: np.ndarray, what: str) -> np.ndarray:
            """Wait for `want` at the view's place, `drawn` (the overlay's pixels) too."""
            def check(shot):
                part = shot[dy:dy + size[1], dx:dx + size[0]].astype(np.int16)
                close = np.abs(part - want).max(axis=2) <= 2
                return [part] if close.mean() >= 0.99 and close[drawn].mean() >= 0.99 else None
            return xdisplay.wait_for(check, 60, what=what)[0]

        _key(xdisplay, "f")
        wired = expected(scene, size, 1.0, wireframe=True)
        wire = (wired != plain).any(axis=2)
        assert wire.mean() > 0.005
        shows(wired, wire, "the wireframe")
        x, y = probe_target(scene, size, 1.0)
        _key(xdisplay, "i")
        for key, steps in (("Right", x - size[0] // 2), ("Left", size[0] // 2 - x),
                           ("Down", y - size[1] // 2), ("Up", size[1] // 2 - y)):
            if steps > 0:
                subprocess.run(["xdotool", "key", "--repeat", str(steps), "--delay", "15", key],
                               env=xdisplay.env(), check=True, timeout=60)
        both = expected(scene, size, 1.0, wireframe=True, probe=(x, y))
        arrows = (both != wired).any(axis=2)
        assert arrows.sum() > 50  # the arrows are there to be matched
        shot = shows(both, arrows, f"the wireframe and the probe's arrows at {x},{y}")
        report = inspect_pixel(scene, *size, x, y, get_shader(scene.shader), 0.0)
        tips = [t for t in arrow_tips(scene, size, 1.0, report)
                if 0 <= t[0] < size[0] and 0 <= t[1] < size[1]]
        assert tips and all(near_tip(shot, *t, within=2) for t in tips), tips
    finally:
        proc.terminate()
        proc.wait(10)
        xdisplay.children.remove(proc)
