"""Ambient occlusion in the viewer, headless: the panel's method switch, the AO-only key, the
raytraced accumulation while paused, and the saved settings.

A box on a floor (no spin, no lamp cube: a still scene): the floor beside the box is darker
with AO than without. What reaches the screen is compared with termphong.render /
occlusion_term of the same scene at the view's size.
"""

from __future__ import annotations

import asyncio
import contextlib
import copy
import functools
import re
import sys
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from PIL import Image
from textual.widgets import RadioButton

import termphong
from screen import cell_colors, read_screen_cell
from termphong.occlusion import raytrace
from termphong.renderer import pipeline
from termphong.tui import live_occlusion
from termphong.tui.app import TermphongApp
from termphong.tui.keys import help_rows
from termphong.tui.options import ViewerOptions
from termphong.tui.panel import Choice
from termphong.tui.slider import Slider
from termphong.util import hang

SIZE = (110, 24)  # with the 40-column panel: a 70x21-cell view (70x42 pixels)
BOX_ON_FLOOR = """
title = "box on a floor"
background = [0.1, 0.1, 0.1]
shader = "phong"

[camera]
position = [0.0, 2.5, 4.0]
target = [0.0, 0.3, 0.0]
fov = 45.0

[[lights]]
position = [2.0, 4.0, 3.0]
ambient = [0.6, 0.6, 0.6]
diffuse = [0.5, 0.5, 0.5]
specular = [0.0, 0.0, 0.0]
lamp = 0.0

[[objects]]
name = "floor"
mesh = "plane"
material = "pearl"
scale = [8.0, 1.0, 8.0]

[[objects]]
name = "box"
mesh = "cube"
material = "pearl"
position = [0.0, 0.5, 0.0]
"""
BESIDE_THE_BOX = (0.62, 0.0, 0.3)  # a floor point 0.12 from the box's side


def run_async(test):
    @functools.wraps(test)
    def wrapper(*args, **kwargs):
        asyncio.run(test(*args, **kwargs))

    return wrapper


@pytest.fixture(autouse=True)
def _warm(warm_shaders):
    return warm_shaders


@pytest.fixture
def add_method() -> Iterator[Callable[[termphong.occlusion.OcclusionMethod], None]]:
    """`add_method(method)`: `method` discovered as if installed, until the test ends."""
    with contextlib.ExitStack() as stack:
        yield lambda method: stack.enter_context(termphong.occlusion.api.METHODS.added(method))


@pytest.fixture
def box_scene(tmp_path) -> termphong.Scene:
    path = tmp_path / "box.toml"
    path.write_text(BOX_ON_FLOOR)
    return termphong.load_scene(path)


def make_app(scene: termphong.Scene, **kw) -> TermphongApp:
    kw.setdefault("paused", True)
    kw.setdefault("color_reason", "truecolor: test")
    kw.setdefault("show_panel", True)
    return TermphongApp(scene, ViewerOptions(**kw))


async def wait_for(pilot, condition, what: str, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while not condition() and time.monotonic() < end:
        await pilot.pause(0.02)
    assert condition(), what


async def settle(pilot, app: TermphongApp) -> None:
    """Until the frame on screen is final: the latest state's, its AO converged."""
    await wait_for(pilot, lambda: app.view.idle, "no final frame arrived")
    await pilot.pause(0.05)


def screen_pixels(app: TermphongApp) -> np.ndarray:
    """The view's cells as read back from the screen: (2 * rows, columns, 3) uint8."""
    region = app.view.region
    out = np.zeros((2 * region.height, region.width, 3), np.uint8)
    for y in range(region.height):
        for x in range(region.width):
            char, style = read_screen_cell(app.screen, region.x + x, region.y + y)
            out[2 * y, x], out[2 * y + 1, x] = cell_colors(char, style)
    return out


def view_size(app: TermphongApp) -> tuple[int, int]:
    w, rows = app.view.size
    return w, 2 * rows


def pixel_of(scene: termphong.Scene, point, width: int, height: int) -> tuple[int, int]:
    """(row, column) where a world point shows."""
    view, proj = pipeline.camera_matrices(scene, width, height)
    clip = proj @ view @ np.array([*point, 1.0])
    x, y = clip[:2] / clip[3]
    return int((1.0 - y) / 2.0 * height), int((x + 1.0) / 2.0 * width)


def status(app: TermphongApp) -> str:
    """The status bar as it is now (it refreshes itself every STATUS_PERIOD)."""
    app.update_status()
    return app.status.text


async def pick_method(pilot, app: TermphongApp, name: str) -> None:
    """Click the method's radio button in the panel's AO section, as a user would."""
    button = next(b for b in app.panel.query_one("#ao-method", Choice).query(RadioButton)
                  if b.name == name)
    button.scroll_visible(animate=False, immediate=True)
    await pilot.pause()
    assert await pilot.click(button)
    await pilot.pause()


@run_async
async def test_panel_method_switch_darkens_the_floor_beside_the_box(box_scene):
    app = make_app(box_scene)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        w, h = view_size(app)
        off = screen_pixels(app)
        want = termphong.to_rgb8(termphong.render(app.scene, w, h))
        np.testing.assert_array_equal(off, want)
        labels = [str(b.label) for b in app.panel.query_one("#ao-method").query(RadioButton)]
        assert labels[:3] == ["Off", "Screen-space · ssao", "Ray-traced · raytraced"]

        await pick_method(pilot, app, "ssao")
        assert app.scene.ambient_occlusion.method == "ssao" and app.dirty
        await settle(pilot, app)
        ssao = screen_pixels(app)
        np.testing.assert_array_equal(ssao, termphong.to_rgb8(termphong.render(app.scene, w, h)))
        y, x = pixel_of(app.scene, BESIDE_THE_BOX, w, h)
        assert ssao[y, x].sum() < off[y, x].sum() - 10  # the floor by the box is darker
        assert "AO ssao" in status(app)

        slider = app.panel.query_one("#ao-radius", Slider)  # the radius applies live too
        slider.focus()
        await pilot.press("shift+right")
        assert app.scene.ambient_occlusion.radius == pytest.approx(1.5)
        await settle(pilot, app)
        np.testing.assert_array_equal(screen_pixels(app),
                                      termphong.to_rgb8(termphong.render(app.scene, w, h)))


@run_async
async def test_the_ao_key_shows_the_term_alone_as_grey(box_scene):
    box_scene.ambient_occlusion.method = "ssao"
    app = make_app(box_scene, show_panel=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot, app)
        await pilot.press("O")
        assert app.view.ao_only
        await settle(pilot, app)
        w, h = view_size(app)
        shown = screen_pixels(app)
        term = termphong.occlusion_term(app.scene, w, h, shader="phong")
        assert (shown[..., 0] == shown[..., 1]).all() and (shown[..., 1] == shown[..., 2]).all()
        np.testing.assert_array_equal(shown[..., 0], np.rint(term * 255.0).astype(np.uint8))
        assert term.min() < 0.9  # some occlusion shows
        await pilot.press("O")  # and back to the picture
        await settle(pilot, app)
        np.testing.assert_array_equal(screen_pixels(app),
                                      termphong.to_rgb8(termphong.render(app.scene, w, h)))


@run_async
async def test_the_o_key_cycles_the_methods(box_scene):
    app = make_app(box_scene, show_panel=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot, app)
        seen = []
        for _ in termphong.occlusion.names():
            await pilot.press("o")
            seen.append(app.scene.ambient_occlusion.method)
        assert seen == [*termphong.occlusion.names()[1:], "off"]
        assert app.panel.query_one("#ao-method", Choice).choice == "off"
        assert app.dirty


@run_async
async def test_raytraced_accumulates_while_paused_until_its_goal_then_stops(box_scene):
    box_scene.ambient_occlusion.method = "raytraced"
    box_scene.ambient_occlusion.samples = 32
    app = make_app(box_scene, show_panel=False)
    async with app.run_test(size=(80, 24)) as pilot:
        goal = raytrace.samples_goal(32)
        await wait_for(pilot, lambda: app.view.frame is not None, "no frame")
        await settle(pilot, app)  # idle: the goal is met and the thread sleeps
        frame = app.view.frame
        assert frame.ao_progress == (goal, goal)
        assert f"AO raytraced {goal}/{goal} spp" in status(app)
        assert app.stats.frames >= goal // 32  # one frame per batch, the last one on screen
        w, h = view_size(app)
        want = termphong.render(app.scene, w, h, converged=True)
        np.testing.assert_array_equal(screen_pixels(app), termphong.to_rgb8(want))
        shown = []  # every frame shown from now on
        add = app.stats.add
        app.stats.add = lambda frame: (shown.append(frame), add(frame))
        await pilot.press("left")  # the camera moves: the sums start again
        await settle(pilot, app)
        assert app.view.frame.ao_progress == (goal, goal)
        moved = [f for f in shown if f.state.version == app.view.frame.state.version]
        assert moved[0].ao_status == "AO raytraced: ssao while moving"  # cheap, at once
        assert [f.ao_progress[0] for f in moved[1:]] == list(range(32, goal + 1, 32))
        frames = app.stats.frames
        app.view.render_thread.wake()  # a wake without an edit renders nothing
        await settle(pilot, app)
        assert app.stats.frames == frames


@run_async
async def test_a_still_view_refines_in_steps_its_ray_budget_pays_for(box_scene, monkeypatch):
    """With a frame's rays bounded (FRAME_RAYS, a big pixel view's case), each frame adds the
    same few rays per pixel, the last step ends on the goal, and the picture is export's."""
    monkeypatch.setattr(live_occlusion, "FRAME_RAYS", 10 * 80 * 48)  # >= 10 rays a pixel
    box_scene.ambient_occlusion.method = "raytraced"
    box_scene.ambient_occlusion.samples = 32
    app = make_app(box_scene, show_panel=False)
    shown = []
    add = app.stats.add
    app.stats.add = lambda frame: (shown.append(frame), add(frame))
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_for(pilot, lambda: app.view.frame is not None, "no frame")
        await settle(pilot, app)
        goal = raytrace.samples_goal(32)
        done = [f.ao_progress[0] for f in shown if f.ao_progress is not None]
        steps = {b - a for a, b in zip([0, *done[:-2]], done[:-1], strict=True)}
        assert len(steps) == 1 and 10 <= steps.pop() < 32, done
        assert done[-1] == goal and goal - done[-2] <= done[0]
        w, h = view_size(app)
        want = termphong.render(app.scene, w, h, converged=True)
        np.testing.assert_array_equal(screen_pixels(app), termphong.to_rgb8(want))


@run_async
async def test_ctrl_s_saves_the_edited_ao_settings(box_scene, tmp_path):
    source = tmp_path / "box.toml"
    app = make_app(box_scene)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        await pick_method(pilot, app, "raytraced")
        for id in ("#ao-radius", "#ao-samples"):
            app.panel.query_one(id, Slider).focus()
            await pilot.press("right")
        assert app.dirty
        await pilot.press("ctrl+s")
        await wait_for(pilot, lambda: not app.dirty, "not saved")
    loaded = termphong.load_scene(source)
    assert loaded.ambient_occlusion.method == "raytraced"
    assert loaded.ambient_occlusion.radius == pytest.approx(1.05)
    assert loaded.ambient_occlusion.samples == 17
    assert loaded == app.scene
    assert "[ambient_occlusion]" in source.read_text()


@run_async
async def test_plugin_titles_show_literally_and_an_unknown_method_is_kept(box_scene, tmp_path,
                                                                         add_method):
    fake = termphong.occlusion.OcclusionMethod(
        "fake", "[red]Fake[/red]\x1b[31m", lambda frame, settings, state: None, order=99)
    add_method(fake)
    box_scene.ambient_occlusion.method = "nope"
    app = make_app(box_scene)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        w, h = view_size(app)
        scene = termphong.load_scene(tmp_path / "box.toml")  # drawn as without AO
        scene.ambient_occlusion.method = "off"
        np.testing.assert_array_equal(screen_pixels(app),
                                      termphong.to_rgb8(termphong.render(scene, w, h)))
        labels = [str(b.label) for b in app.panel.query_one("#ao-method").query(RadioButton)]
        assert labels[-1] == "[red]Fake[/red]\\x1b[31m · fake"  # escaped, no markup
        note = app.panel.query_one("#ao-note")
        assert note.display and "nope" in str(note.render())
        app.scene.ambient_occlusion.radius = 2.0
        app.scene_edited()
        await pilot.press("ctrl+s")
        await wait_for(pilot, lambda: not app.dirty, "not saved")
    assert termphong.load_scene(tmp_path / "box.toml").ambient_occlusion.method == "nope"


@run_async
async def test_export_uses_the_converged_reference_and_help_lists_the_keys(box_scene,
                                                                         tmp_path):
    box_scene.ambient_occlusion.method = "raytraced"
    out = tmp_path / "out"
    out.mkdir()
    app = make_app(box_scene, show_panel=False, export_dir=out, export_size=(48, 30))
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot, app)
        rows = dict(help_rows(app, app.models))
        assert rows["o"].startswith("Ambient occlusion") and "grey" in rows["O"]
        await pilot.press("e")
        await wait_for(pilot, lambda: len(list(out.glob("*.png"))) >= 2, "no export")
        await app.workers.wait_for_complete()
        files = sorted(out.glob("termphong-*.png"), key=lambda p: len(p.name))
        w, h = view_size(app)
        for path, (ew, eh) in zip(files, [(w, h), (48, 30)], strict=True):
            want = termphong.render(app.scene, ew, eh, converged=True)
            np.testing.assert_array_equal(np.asarray(Image.open(path)),
                                          termphong.to_rgb8(want))


def test_pty_viewer_converges_raytraced_then_o_turns_it_off(box_scene, tmp_path):
    """The real viewer on a pty (ptyterm + pyte): raytraced accumulates on a still scene until
    the status bar says the goal is met, and the screen is then render(converged=True)."""
    from ptyterm import spawn
    from test_ssh_viewer import START_TIMEOUT, quit_viewer, status_line, view_pixels, view_rows

    box_scene.ambient_occlusion.method = "raytraced"
    path = tmp_path / "raytraced.toml"
    termphong.save_scene(box_scene, path)
    argv = [sys.executable, "-m", "termphong", str(path), "--colors", "truecolor"]

    def shows(scene, converged: bool):
        def check(s) -> bool:
            pixels = view_pixels(s)
            if pixels is None:
                return False
            frame = termphong.render(scene, s.cols, 2 * view_rows(s), converged=converged)
            return bool(np.array_equal(pixels, termphong.to_rgb8(frame)))
        return check

    with spawn(argv, 150, 30, env={"COLORTERM": "truecolor"}) as s:
        s.wait_for_text("AO raytraced 256/256 spp", timeout=START_TIMEOUT)
        s.wait_for(shows(box_scene, True), 30, what="the converged frame")
        s.send("o")  # raytraced is last: o goes back to off
        s.wait_for(lambda t: "AO " not in status_line(t) and "edited" in status_line(t), 20,
                   what="AO off in the status bar")
        box_scene.ambient_occlusion.method = "off"
        s.wait_for(shows(box_scene, False), 30, what="the frame without AO")
        assert quit_viewer(s) == 0


@run_async
async def test_a_moving_view_shows_ssao_for_raytraced_and_accumulates_once_paused():
    scene = termphong.load_scene(termphong.scene.scenes_dir() / "seed.toml")  # it spins
    scene.ambient_occlusion.method = "raytraced"
    app = make_app(scene, paused=False, show_panel=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_for(pilot, lambda: app.view.frame is not None, "no frame")
        frame = app.view.frame
        assert frame.ao_status == "AO raytraced: ssao while moving"
        assert frame.ao_progress is None
        await pilot.press("p")
        await settle(pilot, app)
        assert app.view.frame.ao_progress == (256, 256)
        assert app.view.frame.ao_status == "AO raytraced 256/256 spp"


@run_async
async def test_a_failing_occlusion_plugin_is_drawn_without_and_not_blamed_on_the_shader(
        box_scene, add_method):
    def broken(frame, settings, state):
        raise RuntimeError("boom")

    fake = termphong.occlusion.OcclusionMethod("broken", "Broken", broken, order=99)
    add_method(fake)
    box_scene.ambient_occlusion.method = "broken"
    app = make_app(box_scene, show_panel=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot, app)
        assert app.shaders[0] == "phong"  # the shader is kept
        assert "boom" in (app.view.frame.ao_error or "")
        w, h = view_size(app)
        box_scene.ambient_occlusion.method = "off"
        np.testing.assert_array_equal(screen_pixels(app),
                                      termphong.to_rgb8(termphong.render(box_scene, w, h)))
        assert "AO failed" in status(app)


def test_a_hung_occlusion_plugin_is_given_up_on_and_q_still_quits(box_scene, monkeypatch,
                                                                  add_method):
    """A plugin whose call never returns: the watchdog reports it in one escaped line, a
    fresh render thread draws without AO, and q ends the viewer."""
    release = threading.Event()

    def stuck(frame, settings, state):
        release.wait()
        return np.ones((frame.height, frame.width), np.float32)

    fake = termphong.occlusion.OcclusionMethod("stuck", "Stuck", stuck, order=99,
                                               distribution="tp-\x1b[2Jstuck")
    add_method(fake)
    monkeypatch.setattr(termphong.occlusion.api, "_hung", {})
    box_scene.ambient_occlusion.method = "stuck"
    app, seen = make_app(box_scene, show_panel=False), []

    async def go() -> None:
        async with app.run_test(size=(80, 24)) as pilot:
            app.view.hang_seconds = 0.5
            seen.append(app.view.render_thread)
            await wait_for(pilot, lambda: hang.current(seen[0]),
                           "the stuck call")
            hung = seen[0]
            await wait_for(pilot, lambda: app.view.frame is not None, "a frame without AO")
            await settle(pilot, app)
            notices = [n.message for n in app._notifications]  # noqa: SLF001
            said = r"occlusion plugin 'stuck' \(tp-\\x1b\[2Jstuck\) hung: no answer within 0\.5"
            assert any(re.search(said, n) for n in notices), notices
            assert not any("\x1b" in n for n in notices)
            assert app.view.render_thread is not hung and hung.is_alive()
            assert app.shaders[0] == "phong"
            assert "AO failed" in status(app)
            w, h = view_size(app)
            off = copy.deepcopy(box_scene)
            off.ambient_occlusion.method = "off"
            want = termphong.render(off, w, h)
            np.testing.assert_array_equal(screen_pixels(app), termphong.to_rgb8(want))
            await pilot.press("q")

    try:
        asyncio.run(go())
    finally:
        release.set()
    assert app.return_code == 0
    seen[0].join(timeout=30.0)  # released: it sees it was given up on and ends
    assert not seen[0].is_alive()


@run_async
async def test_compare_mode_occludes_both_halves(box_scene):
    box_scene.ambient_occlusion.method = "ssao"
    app = make_app(box_scene, show_panel=False)
    async with app.run_test(size=(81, 24)) as pilot:
        await settle(pilot, app)
        await pilot.press("c")
        await settle(pilot, app)
        w, h = view_size(app)
        left = (w - 1) // 2
        shown = screen_pixels(app)
        for (x0, width), shader in zip([(0, left), (left + 1, w - 1 - left)], app.shaders,
                                       strict=True):
            want = termphong.to_rgb8(termphong.render(app.scene, width, h, shader=shader))
            np.testing.assert_array_equal(shown[:, x0:x0 + width], want)
