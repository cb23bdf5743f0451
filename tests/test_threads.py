"""Frames drawn on 1, 2 and 4 threads are bit-identical, and the thread count is the user's."""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import termphong
from conftest import BUILTIN, SCENES, mesh_file
from termphong.renderer import pipeline
from termphong.renderer.pipeline import DrawItem, FrameSetup
from termphong.shading.registry import get_shader
from termphong.util import threads

COUNTS = (1, 2, 4)


@pytest.fixture(autouse=True)
def small_pieces(monkeypatch):
    """Cut even small frames into many bands and setup pieces, so every test crosses band
    edges; the sizes the pipeline really uses are covered by the 641x479 cases."""
    monkeypatch.setattr(threads, "MIN_BAND_PIXELS", 64)
    monkeypatch.setattr(threads, "MIN_BAND_ROWS", 1)
    monkeypatch.setattr(threads, "MIN_FACES", 8)
    monkeypatch.setattr(threads, "MIN_SETUP", 8)
    yield
    threads.use(None)


def test_frames_are_cut_into_bands():
    assert threads.bands(200, 120, 2) == 2 * threads.PIECES_PER_THREAD


def on_threads(n: int, draw):
    threads.use(n)
    return draw()


def assert_same_on_every_count(draw):
    frames = [on_threads(n, draw) for n in COUNTS]
    for n, frame in zip(COUNTS[1:], frames[1:], strict=True):
        assert frame.tobytes() == frames[0].tobytes(), f"{n} threads differ from 1"
    return frames[0]


@pytest.mark.parametrize("model", BUILTIN)
@pytest.mark.parametrize("size", [(200, 120), (641, 479), (7, 3)])
@pytest.mark.parametrize("pieces", ["small", "real"])
def test_seed_scene_is_bit_identical_on_any_thread_count(seed_scene, warm_shaders, monkeypatch,
                                                         model, size, pieces):
    if pieces == "real":
        monkeypatch.undo()
    frame = assert_same_on_every_count(
        lambda: termphong.render(seed_scene, *size, shader=model, time=1.3))
    assert (frame != seed_scene.background).any()  # something was drawn


@pytest.mark.parametrize("model", BUILTIN)
def test_bunny_is_bit_identical_on_any_thread_count(warm_shaders, model):
    bunny = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    assert_same_on_every_count(lambda: termphong.render(bunny, 320, 240, shader=model))


def test_visibility_buffer_is_bit_identical_on_any_thread_count(seed_scene, warm_shaders):
    setup = pipeline.prepare(seed_scene, 333, 222, get_shader("phong"), 0.7)
    packed = pipeline.pack(setup.items)
    buffers = [on_threads(n, lambda: pipeline.rasterize(setup, packed)) for n in COUNTS]
    for other in buffers[1:]:
        for a, b in zip(buffers[0], other, strict=True):
            assert a.tobytes() == b.tobytes()


def random_setup(rng: np.random.Generator, width: int, height: int, triangles: int,
                 duplicates: int) -> FrameSetup:
    """Random triangles in front of, around and behind the camera (some cross the near plane),
    plus exact copies in other materials: equal depths, so only submission order decides."""
    p = rng.uniform(-3.0, 3.0, (triangles * 3, 3))
    p[:, 2] = rng.uniform(-6.0, 5.5, triangles * 3)  # the camera sits at z = 5
    n = rng.normal(size=p.shape)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    faces = np.arange(triangles * 3, dtype=np.int32).reshape(-1, 3)
    items = []
    for k in range(1 + duplicates):
        material = np.r_[rng.uniform(0.0, 1.0, 9), rng.uniform(1.0, 64.0)]
        items.append(DrawItem(p.copy(), n.copy(), faces.copy(), material, name=f"copy {k}"))
    scene = termphong.Scene()
    scene.camera.position = (0.0, 0.0, 5.0)
    view, proj = pipeline.camera_matrices(scene, width, height)
    lights = np.array([[2.0, 3.0, 4.0, 0.1, 0.1, 0.1, 0.8, 0.7, 0.6, 1.0, 1.0, 1.0],
                       [-3.0, -1.0, 2.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.9, 0.5, 0.5, 1.0]])
    return FrameSetup(items, view, proj, np.array([0.0, 0.0, 5.0]), lights,
                      np.array([0.2, 0.3, 0.3]), width, height)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), width=st.integers(1, 300), height=st.integers(1, 200),
       triangles=st.integers(1, 300), duplicates=st.integers(0, 2),
       model=st.sampled_from(BUILTIN))
def test_random_triangles_are_bit_identical_on_any_thread_count(warm_shaders, seed, width, height,
                                                                triangles, duplicates, model):
    setup = random_setup(np.random.default_rng(seed), width, height, triangles, duplicates)
    frame = assert_same_on_every_count(lambda: pipeline.render_setup(setup, get_shader(model)))
    assert np.isfinite(frame).all()


def test_equal_depths_keep_the_first_triangle_drawn(warm_shaders):
    """Depth LESS: of two copies of a triangle, the one submitted first stays, on every band."""
    setup = random_setup(np.random.default_rng(7), 240, 160, 40, 1)
    setup.items[0].unlit, setup.items[1].unlit = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    frame = assert_same_on_every_count(lambda: pipeline.render_setup(setup, get_shader("flat")))
    _, tri_id, _ = pipeline.rasterize(setup, pipeline.pack(setup.items))
    drawn = tri_id >= 0
    assert drawn.sum() > 1000
    assert (tri_id[drawn] < 40).all()  # the first copy's faces
    assert (frame[drawn] == (1.0, 0.0, 0.0)).all()


def test_a_frame_after_another_is_as_if_drawn_first(seed_scene, warm_shaders):
    """render_setup draws into buffers kept from the thread's last frame, and leaves the
    barycentrics of uncovered pixels as they were: nothing of the last frame shows."""
    bunny = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    for n in COUNTS:
        threads.use(n)
        first = termphong.render(seed_scene, 200, 150, shader="gouraud", time=0.4)
        termphong.render(bunny, 200, 150, shader="phong")  # other pixels covered
        again = termphong.render(seed_scene, 200, 150, shader="gouraud", time=0.4)
        assert again.tobytes() == first.tobytes(), f"{n} threads"
    setup = pipeline.prepare(seed_scene, 200, 150, get_shader("phong"))
    _, tri_id, bary = pipeline.rasterize(setup, pipeline.pack(setup.items))
    assert (bary[tri_id < 0] == 0.0).all()  # a plain rasterize: fresh buffers, all defined


@pytest.mark.parametrize("weights", [np.ones(480), np.r_[np.zeros(200), np.ones(80) * 50,
                                                         np.zeros(200)] + 640,
                                     np.r_[np.zeros(99), [1.0], np.zeros(100)], np.zeros(7),
                                     np.ones(1), np.random.default_rng(3).exponential(size=333)])
@pytest.mark.parametrize("pieces", [1, 2, 8, 32])
def test_bands_of_equal_work_cover_every_row_once(weights, pieces):
    cuts = threads.balanced(weights, pieces)
    assert cuts[0] == 0 and cuts[-1] == len(weights)
    assert (np.diff(cuts) > 0).all() and len(cuts) - 1 <= pieces
    work = np.add.reduceat(weights, cuts[:-1])
    if weights.sum() > 0 and len(cuts) - 1 == pieces:  # each band within a row of its share
        assert (np.abs(work - weights.sum() / pieces) <= weights.max() + 1e-9).all()


# --- the thread count -------------------------------------------------------------------------


def test_count_follows_use_then_the_environment_then_the_cores(monkeypatch):
    monkeypatch.delenv(threads.ENV, raising=False)
    assert threads.count() == threads.cores()
    monkeypatch.setenv(threads.ENV, "3")
    assert threads.count() == 3
    assert threads.use(2) == 2 and threads.count() == 2
    assert threads.use(None) == 3


@pytest.mark.parametrize(("cores", "viewer", "expected"),
                         [(1, True, 1), (2, True, 1), (4, True, 4), (2, False, 2)])
def test_viewer_leaves_the_ui_a_core_on_small_machines(monkeypatch, cores, viewer, expected):
    monkeypatch.delenv(threads.ENV, raising=False)
    monkeypatch.setattr(threads, "cores", lambda: cores)
    assert threads.default(viewer=viewer) == expected


@pytest.mark.parametrize("text", ["0", "-2", "two", "1.5", str(threads.MAX_THREADS + 1)])
def test_a_bad_thread_count_is_named(text):
    with pytest.raises(ValueError, match=threads.ENV):
        threads.parse(text)


def run_cli(args, env_threads=None):
    env = dict(os.environ)
    env.pop(threads.ENV, None)
    if env_threads is not None:
        env[threads.ENV] = env_threads
    return subprocess.run([sys.executable, "-m", "termphong", *args], capture_output=True,
                          text=True, env=env, timeout=120)


@pytest.mark.parametrize(("args", "env"), [(["--threads", "0"], None),
                                           (["--threads", "many"], None),
                                           (["--threads", "9999"], None),
                                           ([], "zero")])
def test_render_rejects_a_bad_thread_count(tmp_path, args, env):
    out = tmp_path / "x.png"
    done = run_cli(["render", str(SCENES / "seed.toml"), "-o", str(out), *args], env)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert "thread" in done.stderr.strip().splitlines()[-1]  # argparse's usage, then one line
    assert not out.exists()


def test_render_on_three_threads_writes_the_same_file(tmp_path):
    outs = []
    for n in ("1", "3"):
        out = tmp_path / f"t{n}.npy"
        done = run_cli(["render", str(SCENES / "seed.toml"), "-o", str(out), "--size",
                        "160x90", "--threads", n])
        assert done.returncode == 0, done.stderr
        outs.append(np.load(out))
    assert outs[0].tobytes() == outs[1].tobytes()


# --- the pool ---------------------------------------------------------------------------------


def test_run_calls_every_piece_once_across_threads():
    seen: list[tuple[int, str]] = []
    lock = threading.Lock()

    def task(i: int) -> None:
        with lock:
            seen.append((i, threading.current_thread().name))

    threads.run(task, 50, 4)
    assert sorted(i for i, _ in seen) == list(range(50))


def test_run_raises_a_helpers_error_in_the_caller():
    def task(i: int) -> None:
        if i == 5:
            raise RuntimeError("piece 5")

    with pytest.raises(RuntimeError, match="piece 5"):
        threads.run(task, 8, 2)
    threads.run(lambda i: None, 8, 2)  # the pool still works afterwards


def test_frames_from_two_threads_at_once_are_each_right(seed_scene, warm_shaders):
    """The viewer renders while an export renders: both share one pool."""
    threads.use(2)
    expected = termphong.render(seed_scene, 160, 120, shader="phong", time=0.5)
    results: list[np.ndarray] = []

    def draw() -> None:
        for _ in range(5):
            results.append(termphong.render(seed_scene, 160, 120, shader="phong", time=0.5))

    workers = [threading.Thread(target=draw) for _ in range(3)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert len(results) == 15
    assert all(r.tobytes() == expected.tobytes() for r in results)
