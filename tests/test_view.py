"""The view's parts without Textual's event loop: the render thread's one-frame slot, the
compare split, pixel aspect, camera navigation and the hang watch."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import termphong
from termphong.renderer.compose import export_size, render_composition, render_part
from termphong.scene.camera import FOV_RANGE, fly, orbit, zoom
from termphong.shading.registry import get_shader
from termphong.terminal.link import LinkMeter
from termphong.tui.export import export_names
from termphong.tui.live_occlusion import LiveOcclusion
from termphong.tui.view import Clock, RenderThread, ViewState
from termphong.util import hang
from test_app import expected, make_app, run_async, screen_pixels, settle

SCENES = termphong.scene.scenes_dir()


@pytest.fixture
def scene(warm_shaders):
    return termphong.load_scene(SCENES / "seed.toml")


def state(scene, shaders=("blinn",), cells=(40, 12), version=1, playing=False, aspect=1.0):
    models = tuple(get_shader(s) for s in shaders)
    return ViewState(scene, models, Clock(0.5, time.monotonic(), playing), cells, aspect, version)


def render_state(st: ViewState, t: float):
    """The state's frame as the render thread composes it, each part's AO fresh."""
    return render_composition(st.composition, t, [LiveOcclusion() for _ in st.shaders])


def test_render_state_is_termphong_render(scene):
    rgb8, triangles = render_state(state(scene), 0.5)
    want = termphong.to_rgb8(termphong.render(scene, 40, 24, "blinn", 0.5))
    np.testing.assert_array_equal(rgb8, want)
    assert triangles > 1000


def test_compare_split_renders_each_half_at_its_own_size(scene):
    rgb8, _ = render_state(state(scene, ("phong", "blinn")), 0.0)
    left, right = 19, 20  # 40 columns: 19 | divider | 20
    np.testing.assert_array_equal(
        rgb8[:, :left], termphong.to_rgb8(termphong.render(scene, left, 24, "phong")))
    np.testing.assert_array_equal(
        rgb8[:, left + 1:], termphong.to_rgb8(termphong.render(scene, right, 24, "blinn")))


def test_non_square_pixels_keep_the_picture_undistorted(scene):
    st = state(scene, aspect=2.0)  # half-block pixels twice as wide as tall
    assert export_size(st.composition) == (40, 12)
    wide, _ = render_state(st, 0.0)
    square = termphong.to_rgb8(termphong.render(scene, 40, 12, "blinn"))
    # Every other pixel row of the stretched view is the square picture's row.
    assert np.abs(wide[1::2].astype(int) - square.astype(int)).mean() < 12


def test_the_slot_holds_one_frame_and_merges_changed_rows(scene):
    ready = threading.Event()
    thread = RenderThread(ready.set, "truecolor", 8, fps=1000.0)
    thread.start()
    try:
        thread.submit(state(scene, version=1))
        assert ready.wait(30)
        first = thread.take()
        assert first.changed == set(range(12)) and first.failure is None
        ready.clear()
        moved = scene.__class__(**{**scene.__dict__})
        moved.background = (0.9, 0.1, 0.1)
        thread.submit(state(moved, version=2))
        assert ready.wait(30)
        ready.clear()
        assert not ready.wait(0.2)  # not taken: the thread renders no further frame meanwhile
        second = thread.take()
        assert second.state.version == 2 and second.changed == set(range(12))
        assert thread.take() is None
    finally:
        thread.stop()
    assert not thread.is_alive()


def test_a_frame_held_for_the_link_and_replaced_still_sends_its_rows(scene):
    """While the link is behind the thread holds its finished frame; an edit replaces it, and
    the frame finally shown carries the rows the replaced one changed (the encoder compares
    with the last frame it encoded, which the screen never got)."""
    ready, asked, gate = threading.Event(), threading.Event(), threading.Event()
    gate.set()

    def link_ready() -> bool:
        if not gate.is_set():
            asked.set()
        return gate.is_set()

    rendered: list[int] = []

    class Recording(RenderThread):
        def _render(self, st: ViewState):
            frame = super()._render(st)
            rendered.append(st.version)
            return frame

    thread = Recording(ready.set, "truecolor", 8, fps=1000.0, link_ready=link_ready)
    thread.start()
    try:
        thread.submit(state(scene, version=1))
        assert ready.wait(30)
        ready.clear()
        assert thread.take().changed == set(range(12))
        red = scene.__class__(**{**scene.__dict__})
        red.background = (0.9, 0.1, 0.1)
        gate.clear()
        thread.submit(state(red, version=2))
        assert asked.wait(30)  # rendered, held: the link is behind
        assert not ready.is_set()
        thread.submit(state(red, version=3))  # the same picture: no row differs from v2's
        end = time.monotonic() + 30
        while 3 not in rendered and time.monotonic() < end:
            time.sleep(0.001)
        assert rendered == [1, 2, 3] and not ready.is_set()
        gate.set()
        assert ready.wait(30)
        shown = thread.take()
        assert shown.state.version == 3 and shown.changed == set(range(12))
    finally:
        thread.stop()


@pytest.mark.parametrize("mode", ["truecolor", "256"])
def test_a_paused_unchanged_state_renders_once(scene, mode):
    """Once; in 256 colours once more when the edit is SETTLE s old, error-diffused (issue 22:
    a frame that stays keeps its block means), and then never again."""
    count = []
    ready = threading.Event()
    thread = RenderThread(lambda: (count.append(1), ready.set()), mode, 8, fps=1000.0)
    thread.start()
    try:
        thread.submit(state(scene))
        assert ready.wait(30)
        ready.clear()
        first = thread.take()
        assert first is not None and first.unsettled == (mode == "256")
        if mode == "256":
            assert ready.wait(30)  # the settled frame, every row of it anew
            ready.clear()
            settled = thread.take()
            assert settled is not None and not settled.unsettled and settled.changed
        assert not ready.wait(0.4 + thread.settle)  # taken, nothing moves: no more frames
        assert len(count) == (2 if mode == "256" else 1) and thread.take() is None
    finally:
        thread.stop()


def test_navigation(scene):
    cam = scene.camera
    moved = fly(cam, 1, 0, 0)
    assert moved.position[0] > cam.position[0] and moved.target[0] > cam.target[0]
    turned = orbit(cam, 90, 0)
    dist = np.linalg.norm(np.subtract(turned.position, turned.target))
    assert dist == pytest.approx(np.linalg.norm(np.subtract(cam.position, cam.target)))
    assert turned.position[0] == pytest.approx(8.5) and abs(turned.position[2]) < 1e-9
    top = orbit(cam, 0, 500)  # pitch clamps below the pole: lookAt never degenerates
    assert 0 < np.degrees(np.arcsin(top.position[1] / dist)) <= 89.0 + 1e-9
    assert zoom(cam, 100).fov == FOV_RANGE[1] and zoom(cam, -100).fov == FOV_RANGE[0]


def test_export_names_never_overwrite(tmp_path):
    from datetime import datetime

    when = datetime(2024, 5, 6, 7, 8, 9)
    small, large = export_names(tmp_path, (1920, 1080), when)
    assert small.name == "termphong-20240506-070809.png"
    assert large.name == "termphong-20240506-070809-1920x1080.png"
    small.write_bytes(b"")
    again, _ = export_names(tmp_path, (1920, 1080), when)
    assert again.name == "termphong-20240506-070809-2.png"


def test_a_part_equals_render_for_its_own_shader_with_auto_spheres(warm_shaders):
    """`segments = "auto"` tessellates for the shader drawing the part, as render() does:
    flat asks for a far finer sphere than the scene's own Blinn."""
    scene = termphong.load_scene(SCENES / "seed.toml")
    scene.objects[2].segments = "auto"
    assert scene.shader == "blinn"
    frame, triangles = render_part(scene, 160, 120, get_shader("flat"), 0.5)
    assert np.array_equal(frame, termphong.render(scene, 160, 120, shader="flat", time=0.5))
    _, blinn_triangles = render_part(scene, 160, 120, get_shader("blinn"), 0.5)
    assert triangles > blinn_triangles


class GatedMeter(LinkMeter):
    """A link that is "behind" while `gate` is clear: the render thread renders nothing."""

    def __init__(self) -> None:
        super().__init__(60.0)
        self.gate = threading.Event()
        self.gate.set()

    def ready(self, now: float | None = None) -> bool:
        return self.gate.is_set()


@run_async
async def test_the_view_shows_render_at_its_size_and_never_a_stale_frame():
    """After start-up, a resize and a panel toggle the cells are render() at the view's content
    size; between a resize and the frame for the new size the view is blank, not the old frame
    cropped or padded."""
    meter = GatedMeter()
    app = make_app(meter=meter)
    async with app.run_test(size=(64, 20)) as pilot:
        await settle(pilot, app)
        assert tuple(app.view.size) == (64, 18)  # all rows but the status bar and the footer
        np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))
        meter.gate.clear()  # the next frame waits for the link
        await pilot.resize_terminal(80, 26)
        end = time.monotonic() + 10
        while tuple(app.view.size) != (80, 24) and time.monotonic() < end:
            await pilot.pause(0.02)
        await pilot.pause(0.05)
        assert tuple(app.view.size) == (80, 24) and not app.view.up_to_date
        blank = screen_pixels(app)
        assert len(np.unique(blank.reshape(-1, 3), axis=0)) == 1  # no pixel of the old frame
        meter.gate.set()
        await settle(pilot, app)
        np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))
        for panel in (True, False):
            await pilot.press("f2")
            end = time.monotonic() + 10
            while (app.view.size.width < 80) != panel and time.monotonic() < end:
                await pilot.pause(0.02)
            await settle(pilot, app)
            assert (app.view.size.width < 80) == panel
            np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))


@run_async
async def test_the_compositor_gets_the_encoders_own_strips():
    """The view hands its frame's strips to the compositor as they are (their escapes joined in
    the render thread), and the screen still shows render(); a view with padding goes through
    Textual's styles cache instead and shows the same picture inside it."""
    from textual.geometry import Region

    app = make_app()
    async with app.run_test(size=(64, 20)) as pilot:
        await settle(pilot, app)
        view = app.view
        lines = view.render_lines(Region(0, 0, *view.size))
        assert all(a is b for a, b in zip(lines, view.frame.strips, strict=True))
        assert all(s._render_cache is not None for s in lines)
        np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))
        view.styles.padding = (0, 1)
        view._submit()
        await settle(pilot, app)
        lines = view.render_lines(Region(0, 0, *view.size))
        assert not any(a is b for a, b in zip(lines, view.frame.strips, strict=True))
        np.testing.assert_array_equal(screen_pixels(app, 1, view.content_size.width),
                                      expected(app, "blinn"))


def test_the_hang_watch_hears_numbas_compiler_lock_in_any_thread():
    """Through numba's event API: the lock numba compiles under, held by another thread (as
    when another plugin compiles), counts while it is held and not once it is released."""
    from numba.core.compiler_lock import global_compiler_lock

    compiler = hang.compiler()
    assert compiler.listening and hang.compiler() is compiler  # one listener per process
    held, release = threading.Event(), threading.Event()

    def hold() -> None:
        with global_compiler_lock:
            held.set()
            release.wait()

    holder = threading.Thread(target=hold)
    holder.start()
    held.wait()
    assert compiler.compiling()
    release.set()
    holder.join()
    end = time.monotonic() + 60.0  # a compile of another test's thread may still be running
    while compiler.compiling():
        assert time.monotonic() < end, "numba's compiler lock seen held after its release"
        time.sleep(0.01)


def test_the_hang_watch_does_not_count_time_numba_spends_compiling():
    """A frame's bands are filled inside the shading pass's recorded call, so a raster
    kernel's first use can compile there: a call counts as hung only after the watch's bound
    of its run with numba not compiling (on the watch's own clock: no sleeping)."""
    now, compiling, marked = [100.0], [True], []
    watch = hang.Watch(3.0, clock=lambda: now[0], compiling=lambda: compiling[0])
    me = threading.current_thread()
    with hang.inside("plugin", marked.append, clock=lambda: 90.0) as call:  # 10 s ago
        assert hang.current(me) is call and call.started == 90.0
        assert watch.overdue(me) is None  # compiling right now
        compiling[0] = False
        assert watch.overdue(me) is None  # 10 s into the run, but compiling just now
        now[0] = 102.9
        assert watch.overdue(me) is None  # 2.9 s since the compile ended
        now[0] = 103.0
        assert watch.overdue(me) is call  # 3 s: hung
        call.give_up(watch.bound(call))
    assert marked == [3.0] and hang.current(me) is None


def test_a_call_handed_more_work_may_take_longer_and_calls_nest():
    """An allowance scales the bound (an AO call on more triangles); a call inside another
    is the one watched while it runs, and the outer one is watched again after."""
    now = [0.0]
    watch = hang.Watch(2.0, clock=lambda: now[0])
    me = threading.current_thread()
    with hang.inside("outer", lambda s: None, clock=lambda: 0.0) as outer:
        with hang.inside("inner", lambda s: None, allowance=1.5, clock=lambda: 0.0) as inner:
            now[0] = 2.5
            assert watch.bound(inner) == 3.0 and watch.overdue(me) is None
            now[0] = 3.0
            assert watch.overdue(me) is inner
        assert hang.current(me) is outer and watch.overdue(me) is outer
    assert hang.current(me) is None
    assert hang.current(None) is None and hang.current(threading.Thread()) is None
