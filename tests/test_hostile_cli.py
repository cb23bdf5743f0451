"""Issue 22, the second hostile probe: `render`'s output and signals. An --fps an animation
cannot store is bad input (exit 2, the range named); an output path that cannot be written
is named as the user gave it; a signal that trimesh's `except BaseException` swallows still
ends the process (143 for SIGTERM, 130 for Ctrl-C)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

import pytest
from PIL import Image

from conftest import SCENES
from termphong.renderer.image import FRAME_DELAY_MS, fps_range

SEED = str(SCENES / "seed.toml")


def run(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "termphong", *args], capture_output=True,
                          timeout=300, **kw)


def one_line(proc: subprocess.CompletedProcess) -> str:
    err = proc.stderr.decode("utf-8", "replace")
    assert proc.returncode == 2 and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    return err.strip()


# --- 11: --fps per animation format ------------------------------------------------------


@pytest.mark.parametrize("suffix, fps", [
    (".gif", "0.001"), (".gif", "0.0015"), (".gif", "101"), (".gif", "1e300"),
    (".apng", "0.015"), (".apng", "1e-6"), (".apng", "1001"),
    (".webp", "5e-5"), (".webp", "1e-6"), (".webp", "1e9"),
])
def test_an_fps_the_format_cannot_store_is_bad_input(tmp_path, suffix, fps):
    low, high = fps_range(suffix)
    assert not low <= float(fps) <= high
    out = tmp_path / f"o{suffix}"
    err = one_line(run("render", SEED, "-o", str(out), "--frames", "2", "--fps", fps,
                       "--size", "16x12"))
    assert f"animations store {low:.4g} to {high:g} frames per second" in err
    assert not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize("suffix", sorted(FRAME_DELAY_MS))
def test_the_ends_of_the_range_are_written(tmp_path, suffix):
    for fps in fps_range(suffix):
        out = tmp_path / f"o{suffix}"
        proc = run("render", SEED, "-o", str(out), "--frames", "2", "--fps", repr(fps),
                   "--size", "16x12")
        assert proc.returncode == 0, proc.stderr
        with Image.open(out) as image:
            assert image.is_animated or image.n_frames >= 1


# --- 17: output paths ----------------------------------------------------------------------


def test_a_symlink_loop_as_output_is_one_line(tmp_path):
    (tmp_path / "loop.png").symlink_to("loop.png")
    err = one_line(run("render", SEED, "-o", "loop.png", "--size", "16x12", cwd=tmp_path))
    assert err == "termphong: loop.png: cannot write: Too many levels of symbolic links"
    (tmp_path / "a.png").symlink_to("b.png")
    (tmp_path / "b.png").symlink_to("a.png")
    err = one_line(run("render", SEED, "-o", "a.png", "--size", "16x12", cwd=tmp_path))
    assert err.startswith("termphong: a.png: cannot write: Too many levels")


def test_a_failed_write_names_the_path_given_not_the_temporary_file(tmp_path):
    # /proc takes no new files (even for root): the temporary file cannot be made
    err = one_line(run("render", SEED, "-o", "/proc/x.png", "--size", "16x12"))
    assert err.startswith("termphong: /proc/x.png: cannot write: "), err
    assert ".tmp" not in err


# --- 5, 6: a signal during a read that trimesh wraps in `except BaseException` ------------

CHILD = """
import sys
from termphong.mesh.formats import obj

fifo = sys.argv[1]
given = obj._Given.get


def slow(self, name):  # a texture's read from a disk that hangs; the FIFO stands for it
    if self.libraries is None:
        with open(fifo, "rb") as f:
            f.read()
    return given(self, name)


obj._Given.get = slow  # trimesh's parse_mtl calls it inside `except BaseException`
from termphong.cli.main import main

sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("signum, status, says", [
    (signal.SIGTERM, 143, "termphong: stopped by SIGTERM; no partial file left"),
    (signal.SIGINT, 130, "termphong: interrupted"),
])
def test_a_signal_during_a_hung_read_inside_trimesh_ends_render(tmp_path, signum, status,
                                                                 says):
    fifo = tmp_path / "hang"
    os.mkfifo(fifo)
    (tmp_path / "m.mtl").write_text("newmtl m\nKd 1 0 0\nmap_Kd tex.png\n")
    Image.new("RGB", (4, 4)).save(tmp_path / "tex.png")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nusemtl m\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                                    "vt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    out = tmp_path / "out.png"
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(fifo), "render",
                             str(tmp_path / "m.obj"), "-o", str(out), "--size", "16x12"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    opened: list = []
    opener = threading.Thread(target=lambda: opened.append(open(fifo, "wb")), daemon=True)
    opener.start()  # returns once the child has opened the FIFO: it is inside the read
    opener.join(240)
    try:
        assert opened, proc.stderr.read1() if proc.poll() is not None else "never opened"
        os.kill(proc.pid, signum)
        _, err = proc.communicate(timeout=120)
    finally:
        for f in opened:
            f.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = err.decode("utf-8", "replace")
    assert proc.returncode == status, text
    assert says in text and "Traceback" not in text, text
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.suffix == ".tmp"]
