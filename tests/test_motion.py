"""Cheap while anything moves, exact once it stops: a mesh file is drawn by the motion rule
while edits keep coming, then once more by the still rule, and then nothing is drawn."""

from __future__ import annotations

import copy
import math
import threading
import time

import numpy as np
import pytest

import termphong
from conftest import mesh_file
from termphong.mesh import lod
from termphong.renderer import pipeline
from termphong.renderer.compose import Composition
from termphong.shading.registry import get_shader
from termphong.tui.view import Clock, RenderThread, ViewState

FULL = 69451  # the test bunny's triangles


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))


@pytest.fixture
def bunny():
    scene = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    lod.chain(scene.objects[0].mesh_path)  # ready, as the viewer's background build makes it
    return scene


def _covered(setup) -> np.ndarray:
    _, tri_id, _ = pipeline.rasterize(setup, pipeline.pack(setup.items))
    return tri_id >= 0


def test_in_motion_a_still_bunny_is_drawn_coarser_within_the_silhouette_bound(bunny):
    model = get_shader("blinn")
    still = pipeline.prepare(bunny, 200, 120, model)
    moving = pipeline.prepare(bunny, 200, 120, model, motion=True)
    assert still.triangles == FULL and moving.triangles <= FULL // 4
    a, b = _covered(still), _covered(moving)
    assert np.count_nonzero(a ^ b) <= 0.01 * np.count_nonzero(a)
    assert Composition(bunny, (model,), (200, 120)).coarser_in_motion()


def test_motion_changes_nothing_where_nothing_is_coarser():
    """Procedural shapes have no detail chain: a moving seed scene draws its still frame, so no
    exact frame is owed after a move."""
    seed = termphong.load_scene("seed")
    assert not Composition(seed, (get_shader("phong"),), (200, 120)).coarser_in_motion()


def test_the_render_thread_refines_once_the_edits_stop(warm_shaders, bunny):
    frames = []
    ready = threading.Event()
    thread = RenderThread(ready.set, "truecolor", 8, fps=1000.0)
    thread.settle = 2.0  # an edit keeps the view in motion this long (a busy machine's margin)
    thread.start()
    shaders = (get_shader("blinn"),)
    clock = Clock(0.0, time.monotonic(), False)
    try:
        for version in range(1, 5):  # the camera orbits, one edit at a time
            cam = bunny.camera
            angle = math.radians(5.0)
            x, y, z = np.subtract(cam.position, cam.target)
            turned = (x * math.cos(angle) + z * math.sin(angle), y,
                      -x * math.sin(angle) + z * math.cos(angle))
            cam.position = tuple(np.add(cam.target, turned))
            ready.clear()
            thread.submit(ViewState(copy.deepcopy(bunny), shaders, clock, (100, 30),
                                    version=version))
            assert ready.wait(60)
            frames.append(thread.take())
            assert thread.in_motion
        deadline = time.monotonic() + 60
        while not (thread.waiting and not thread.refining) and time.monotonic() < deadline:
            ready.wait(0.05)
            ready.clear()
            frame = thread.take()
            if frame is not None:
                frames.append(frame)
        assert thread.waiting, "the thread kept drawing after the view stopped"
    finally:
        thread.stop()
    moving, exact = frames[:4], frames[4:]
    assert all(f.state.motion and f.triangles < FULL for f in moving)
    assert len(exact) == 1 and not exact[0].state.motion and exact[0].triangles == FULL
    assert exact[0].state.version == 4  # the last edit, drawn exactly


def test_the_viewer_shows_the_rate_while_moving_then_refines_and_goes_quiet(bunny, tmp_path):
    """In a real pty: arrow keys orbit the bunny; the status bar shows the frame rate and the
    coarser triangle count while they come, then the whole mesh and "still", then the view
    sends nothing more."""
    import os
    import sys

    from ptyterm import TermSession, child_env

    env = child_env({"COLORTERM": "truecolor",
                     "TERMPHONG_CACHE_DIR": os.environ["TERMPHONG_CACHE_DIR"]})
    argv = [sys.executable, "-m", "termphong", mesh_file("stanford-bunny.obj").as_posix(),
            "--exit-after", "120"]
    with TermSession(argv, 220, 24, env) as term:
        status = lambda t: t.screen_text()[-2] + t.screen_text()[-1]  # noqa: E731
        term.wait_for(lambda t: f"{FULL:,}/{FULL:,} triangles" in status(t), timeout=120,
                      what="the first exact frame")
        seen_moving = False
        deadline = time.monotonic() + 60
        while not seen_moving and time.monotonic() < deadline:
            term.send_key("right")  # a key held: a press every 30 ms
            line = status(term)
            seen_moving = "fps" in line and f"/{FULL:,} triangles" in line \
                and f"{FULL:,}/" not in line
            time.sleep(0.03)
        assert seen_moving, status(term)
        term.wait_for(lambda t: "still" in status(t) and f"{FULL:,}/{FULL:,}" in status(t),
                      timeout=60, what="the exact frame once the keys stop")
        quiet = len(term.raw())
        term.wait_for(lambda t: time.monotonic() - t.chunks()[-1][0] >= 1.0, timeout=30,
                      what="a second without output")
        assert len(term.raw()) - quiet < 4096  # the rate figure settling, never a frame


def test_a_glide_spreads_each_press_over_glide_seconds_and_ends_on_their_sum():
    from termphong.tui.glide import GLIDE, TICK, Glide

    now = [100.0]
    glide = Glide(clock=lambda: now[0])
    steps = []
    glide.add(5.0, 0.0)
    steps.append(glide.step())  # at once: a first share
    assert 0 < steps[0][0] < 5.0
    for i in range(40):  # a key held: a press every 33 ms, a step every tick
        now[0] += TICK
        if i % 2 == 1 and i < 20:
            glide.add(5.0, -1.0)
        steps.append(glide.step())
        if not glide.active:
            break
    assert not glide.active
    assert sum(s[0] for s in steps) == pytest.approx(5.0 * 11)
    assert sum(s[1] for s in steps) == pytest.approx(-10.0)
    moving = [s for s in steps if s != (0.0, 0.0)]
    assert len(moving) >= 20  # a frame a tick while the keys come, not one a press
    assert now[0] - 100.0 <= 20 * TICK + GLIDE + TICK  # done GLIDE after the last press


def test_edits_faster_than_the_cap_do_not_push_the_exact_frame_out(warm_shaders, bunny):
    """At a 1 fps cap, 20 quick edits are each drawn at once; the exact frame after them
    comes a period or so later, not 20 periods (the cadence once ran ahead of the clock)."""
    ready = threading.Event()
    thread = RenderThread(ready.set, "truecolor", 8, fps=1.0)
    thread.settle = 0.05
    thread.start()
    shaders = (get_shader("blinn"),)
    clock = Clock(0.0, time.monotonic(), False)
    try:
        for version in range(1, 21):
            bunny.camera = termphong.scene.camera.orbit(bunny.camera, 1.0, 0.0)
            ready.clear()
            thread.submit(ViewState(copy.deepcopy(bunny), shaders, clock, (60, 20),
                                    version=version))
            assert ready.wait(60)
            assert thread.take().state.motion
        start = time.monotonic()
        deadline = start + 10.0  # 20 periods would be 20 s
        exact = None
        while exact is None and time.monotonic() < deadline:
            ready.wait(0.05)
            ready.clear()
            frame = thread.take()
            if frame is not None and not frame.state.motion:
                exact = frame
    finally:
        thread.stop()
    assert exact is not None and exact.triangles == FULL
