"""The `termphong` command: outputs read back, and every kind of bad input gives exit
status 2 and one clear line, never a traceback and never a partial file."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import termphong
from conftest import SCENES

SEED = str(SCENES / "seed.toml")


def run(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "termphong", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def assert_user_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in proc.stderr, proc.stderr


def test_render_png_equals_the_api(tmp_path, seed_scene, warm_shaders):
    out = tmp_path / "seed.png"
    proc = run("render", SEED, "-o", str(out), "--size", "160x120", "--shader", "phong",
               "--time", "1.5")
    assert proc.returncode == 0, proc.stderr
    expect = termphong.to_rgb8(termphong.render(seed_scene, 160, 120, shader="phong", time=1.5))
    assert np.array_equal(np.asarray(Image.open(out)), expect)


def test_render_npy_is_the_float_frame(tmp_path, seed_scene, warm_shaders):
    out = tmp_path / "seed.npy"
    assert run("render", SEED, "-o", str(out), "--size", "64x48").returncode == 0
    assert np.array_equal(np.load(out), termphong.render(seed_scene, 64, 48))


def test_render_frames_writes_a_sequence(tmp_path, seed_scene, warm_shaders):
    out = tmp_path / "spin.png"
    proc = run("render", SEED, "-o", str(out), "--size", "48x32", "--frames", "3", "--fps", "2")
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["spin_0000.png", "spin_0001.png", "spin_0002.png"]
    last = np.asarray(Image.open(tmp_path / "spin_0002.png"))
    assert np.array_equal(last, termphong.to_rgb8(termphong.render(seed_scene, 48, 32,
                                                                   time=1.0)))


def test_shaders_and_materials_list():
    proc = run("shaders")
    assert proc.returncode == 0
    names = [line.split()[0] for line in proc.stdout.splitlines()]
    assert names[:4] == ["flat", "gouraud", "phong", "blinn"]
    assert "pixel" in proc.stdout.splitlines()[2]
    proc = run("materials")
    assert proc.returncode == 0 and len(proc.stdout.splitlines()) == 25
    assert "cyan_plastic" in proc.stdout


def test_help():
    for args in ([], ["render"], ["shaders"], ["materials"], ["scenes"]):
        proc = run(*args, "--help")
        assert proc.returncode == 0 and "usage:" in proc.stdout
    assert "scenes" in run("--help").stdout


def test_scenes_lists_name_and_title():
    proc = run("scenes")
    assert proc.returncode == 0, proc.stderr
    rows = [line.split(None, 1) for line in proc.stdout.splitlines()]
    assert rows == [[name, termphong.load_scene(SCENES / f"{name}.toml").title]
                    for name in ("ao", "lights", "materials", "mix", "seed", "spot")]


def test_render_a_bundled_scene_by_name(tmp_path, seed_scene, warm_shaders):
    proc = run("render", "seed", "-o", "seed.png", "--size", "64x48", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    expect = termphong.to_rgb8(termphong.render(seed_scene, 64, 48))
    assert np.array_equal(np.asarray(Image.open(tmp_path / "seed.png")), expect)


def test_an_existing_file_wins_over_a_bundled_name(tmp_path, warm_shaders):
    (tmp_path / "seed.toml").write_text("background = [1.0, 0.0, 0.0]\n")  # no objects: all red
    proc = run("render", "seed.toml", "-o", "x.png", "--size", "8x6", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (np.asarray(Image.open(tmp_path / "x.png")) == [255, 0, 0]).all()


def test_unknown_name_suggests_the_closest(tmp_path):
    proc = run("render", "mxi", "-o", "x.png", cwd=tmp_path)
    assert_user_error(proc, 'no such file or bundled scene "mxi"; did you mean "mix"?')
    assert list(tmp_path.iterdir()) == []


def test_missing_scene(tmp_path):
    assert_user_error(run("render", str(tmp_path / "nope.toml"), "-o", str(tmp_path / "x.png")),
                      "nope.toml", "no such file")


def test_malformed_toml_names_line_and_column(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('title = "x"\nbackground = [0.1, 0.2\n')
    proc = run("render", str(bad), "-o", str(tmp_path / "x.png"))
    assert_user_error(proc, "bad.toml", "line")
    assert "column" in proc.stderr


@pytest.mark.parametrize(("text", "needles"), [
    ('[[objects]]\nmesh = "cube"\npostion = [0, 0, 0]\n', ("postion", "position")),
    ('[[objects]]\nmaterial = "golld"\n', ("golld", "gold")),
    ('background = "blue"\n', ("background",)),
    ('[[objects]]\nscale = -1\n', ("scale",)),
    ('[camera]\nfov = 0\n', ("fov",)),
    ('[[objects]]\nmesh = "sphere"\nsegments = [1, 1]\n', ("segments",)),
    ('[[objects]]\nposition = [nan, 0, 0]\n', ("position",)),
    ('[[objects]]\nmesh = "missing.obj"\n', ("missing.obj",)),
])
def test_bad_scene_values(tmp_path, text, needles):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert_user_error(run("render", str(bad), "-o", str(tmp_path / "x.png")), *needles)
    assert not (tmp_path / "x.png").exists()


def test_corrupt_and_nan_meshes(tmp_path):
    corrupt = tmp_path / "corrupt.ply"
    corrupt.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 99\n\x00\x01")
    assert_user_error(run("render", str(corrupt), "-o", str(tmp_path / "x.png")), "corrupt.ply")
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 1 0\nf 1 2 4\nf 1 3 4\n")
    scene = tmp_path / "s.toml"
    scene.write_text('[[objects]]\nmesh = "nan.obj"\n')
    proc = run("render", str(scene), "-o", str(tmp_path / "x.png"))
    assert_user_error(proc, f"{scene}: objects[0].mesh: {nan.resolve()}: 1 vertex has NaN")
    assert not (tmp_path / "x.png").exists()


def test_bad_arguments(tmp_path):
    out = str(tmp_path / "x.png")
    assert_user_error(run("render", SEED, "-o", out, "--size", "0x10"), "--size")
    assert_user_error(run("render", SEED, "-o", out, "--size", "100000x100000"), "--size")
    assert_user_error(run("render", SEED, "-o", out, "--size", "2000000x1"), "--size")  # a side
    assert_user_error(run("render", SEED, "-o", out, "--shader", "phongg"), "phong")
    assert_user_error(run("render", SEED, "-o", str(tmp_path / "x.jpg")), ".png or .npy")
    assert_user_error(run("render", SEED, "-o", out, "--time", "nan"), "--time")


def test_unwritable_output_leaves_no_partial_file(tmp_path):
    assert_user_error(run("render", SEED, "-o", str(tmp_path / "no" / "x.png")), "does not exist")
    folder = tmp_path / "dir.png"
    folder.mkdir()  # a directory where the file should go: rename fails
    assert_user_error(run("render", SEED, "-o", str(folder), "--size", "8x8"), "cannot write")
    assert [p.name for p in tmp_path.iterdir()] == ["dir.png"]
    assert list(folder.iterdir()) == []
