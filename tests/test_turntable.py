"""Turntable export: `render --frames N -o spin.gif|.apng|.webp [--turntable]` and shift+e in
the viewer write one looping animation whose frames, read back with Pillow, are the renders of
the orbited camera; a failed or interrupted write leaves nothing behind."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
from PIL import Image, ImageSequence

import termphong
from scene_files import torus_scene
from termphong.renderer.image import save_animation
from termphong.scene import Camera
from termphong.scene.camera import turntable
from termphong.tui.keys import help_rows
from test_app import make_app, run_async, settle
from test_cli import SEED, assert_user_error, run

SIZE = (48, 32)
FRAMES = 8
GIF_TOLERANCE = 3.0  # mean absolute error in 8-bit levels for a 256-colour palette frame

def read_frames(path) -> tuple[Image.Image, list[np.ndarray]]:
    image = Image.open(path)
    return image, [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(image)]


def orbited(scene, i: int, n: int, shader: str, t: float) -> np.ndarray:
    placed = dataclasses.replace(scene, camera=turntable(scene.camera, i / n))
    return termphong.to_rgb8(termphong.render(placed, *SIZE, shader=shader, time=t), scene.gamma)


def assert_frame(got: np.ndarray, want: np.ndarray, suffix: str) -> None:
    if suffix == ".gif":
        error = np.abs(got.astype(int) - want.astype(int)).mean()
        assert error < GIF_TOLERANCE, error
    else:
        np.testing.assert_array_equal(got, want)


def test_turntable_orbits_the_eye_about_up_through_the_target():
    cam = Camera(position=(1.0, 2.0, 5.0), target=(1.0, 0.0, 1.0), up=(0.0, 2.0, 0.0))
    assert turntable(cam, 0.0) is cam and turntable(cam, 1.0) is cam
    half = turntable(cam, 0.5)
    np.testing.assert_allclose(half.position, (1.0, 2.0, -3.0), atol=1e-12)
    quarter = turntable(cam, 0.25)  # eye moves right (+x seen from +z), as orbit's right arrow
    np.testing.assert_allclose(quarter.position, (5.0, 2.0, 1.0), atol=1e-12)
    assert quarter.target == cam.target and quarter.up == cam.up and quarter.fov == cam.fov
    offsets = [np.subtract(turntable(cam, f).position, cam.target) for f in np.linspace(0, 1, 7)]
    assert all(math.isclose(np.linalg.norm(o), np.linalg.norm(offsets[0])) for o in offsets)


@pytest.mark.parametrize("suffix", [".webp", ".apng", ".gif"])
def test_render_turntable_frames_are_the_orbited_renders(tmp_path, suffix, warm_shaders):
    source = torus_scene(tmp_path / "scene")  # nothing moves: only the camera turns
    out = tmp_path / f"spin{suffix}"
    proc = run("render", str(source), "-o", str(out), "--size", "48x32",
               "--frames", str(FRAMES), "--turntable")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no progress bar when stderr is not a terminal
    image, frames = read_frames(out)
    assert len(frames) == FRAMES and image.info["loop"] == 0
    scene = termphong.load_scene(source)
    for i, got in enumerate(frames):
        assert_frame(got, orbited(scene, i, FRAMES, "phong", 0.0), suffix)
    unorbited = termphong.to_rgb8(termphong.render(scene, *SIZE, shader="phong"))
    assert_frame(frames[0], unorbited, suffix)
    assert np.abs(frames[-1].astype(int) - frames[0]).mean() > 1.0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["scene", out.name])


def test_a_spinning_scene_keeps_its_time_steps_while_turning(tmp_path, seed_scene):
    out = tmp_path / "seed.webp"
    proc = run("render", SEED, "-o", str(out), "--size", "48x32", "--frames", "4",
               "--fps", "2", "--time", "1", "--turntable", "--shader", "flat")
    assert proc.returncode == 0, proc.stderr
    image, frames = read_frames(out)
    assert len(frames) == 4 and image.info["duration"] == 500
    for i, got in enumerate(frames):
        np.testing.assert_array_equal(got, orbited(seed_scene, i, 4, "flat", 1.0 + i / 2))


def test_an_animation_without_frames_is_one_frame(tmp_path, seed_scene, warm_shaders):
    out = tmp_path / "still.webp"
    assert run("render", SEED, "-o", str(out), "--size", "48x32").returncode == 0
    _, frames = read_frames(out)
    assert len(frames) == 1
    np.testing.assert_array_equal(frames[0], orbited(seed_scene, 0, 1, seed_scene.shader, 0.0))


def test_bad_animation_requests_exit_2_and_write_nothing(tmp_path):
    out = str(tmp_path / "spin.gif")
    assert_user_error(run("render", SEED, "-o", out, "--turntable"), "--turntable needs --frames")
    assert_user_error(run("render", SEED, "-o", out, "--frames", "2000", "--size", "1920x1080"),
                      "GB")
    assert_user_error(run("render", SEED, "-o", str(tmp_path / "x.npy"), "--frames", "2"),
                      ".gif")
    assert_user_error(run("render", SEED, "-o", str(tmp_path / "x.mp4")), ".webp")
    assert list(tmp_path.iterdir()) == []


def test_the_viewer_takes_the_turntable_length_and_size():
    from termphong.cli.args import viewer_parser

    args = viewer_parser().parse_args(["--turntable-frames", "12", "--turntable-size", "40x30"])
    assert (args.turntable_frames, args.turntable_size) == (12, (40, 30))
    defaults = viewer_parser().parse_args([])
    assert (defaults.turntable_frames, defaults.turntable_size) == (60, None)
    assert_user_error(run("--turntable-frames", "0"), "--turntable-frames")


@pytest.mark.parametrize("suffix", [".gif", ".apng", ".webp"])
@pytest.mark.parametrize("fault", [KeyboardInterrupt, OSError])
def test_an_interrupted_or_failing_write_leaves_no_file(tmp_path, suffix, fault):
    def frames():
        for i in range(3):
            yield np.full((8, 8, 3), 40 * i, np.uint8)
        raise fault("stop")

    with pytest.raises(fault):
        save_animation(frames(), tmp_path / f"x{suffix}", 10)
    with pytest.raises(ValueError, match="no frames"):
        save_animation(iter(()), tmp_path / f"y{suffix}", 10)
    assert list(tmp_path.iterdir()) == []


@run_async
async def test_shift_e_exports_a_turntable_gif_of_the_view(tmp_path, warm_shaders):
    app = make_app(export_dir=tmp_path, turntable_frames=4)
    async with app.run_test(size=(64, 20)) as pilot:
        await settle(pilot, app)
        await pilot.press("left")  # the turntable starts from the camera as shown
        await settle(pilot, app)
        await pilot.press("E")
        end = time.monotonic() + 60
        while not list(tmp_path.glob("*.gif")) and time.monotonic() < end:
            await pilot.pause(0.05)
        await app.workers.wait_for_complete()
        w, rows = app.view.size
        scene = app.scene
        assert dict(help_rows(app, app.models))["E"] == "Export a turntable GIF"
    (path,) = tmp_path.glob("termphong-*.gif")
    image, frames = read_frames(path)
    assert len(frames) == 4 and image.info["loop"] == 0
    for i, got in enumerate(frames):
        placed = dataclasses.replace(scene, camera=turntable(scene.camera, i / 4))
        want = termphong.to_rgb8(termphong.render(placed, w, 2 * rows, "blinn", 0.0))
        assert_frame(got, want, ".gif")
