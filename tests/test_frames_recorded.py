"""Every bundled scene x every installed shading model, on 1, 2 and 4 threads, bit for bit.

Frames recorded before the package move of issue 19 must not change: a move changes no pixel.
Each frame's sha256 is compared with tests/frames_recorded.json (and 1, 2, 4 threads agree).
Re-record with `python tests/test_frames_recorded.py --record` only for a deliberate change of
the kernels, and say so in the commit.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType

import numba
import numpy as np
import pytest

import termphong

# Internals the thread-count variants adjust (the tests/test_threads.py way). If a move
# renames these modules, change the imports here; never the recorded hashes.
from termphong.occlusion import ssao
from termphong.util import threads

DATA = Path(__file__).with_name("frames_recorded.json")
SIZE = (96, 72)  # small, but each of the 24 material spheres is still ~11 pixels across
TIME = 1.7  # scene seconds: every spinning object is mid-turn
RAYTRACED = "raytraced"
# The AO term alone at sizes where SSAO samples a coarser grid and upsamples (step 2 above
# ssao.HALF_ABOVE pixels, step 4 above QUARTER_ABOVE): the viewer's usual sizes.
AO_SIZES = ((176, 132), (416, 312))


def _home(function: Callable) -> ModuleType:
    """The module a function is defined in: a name re-exported after a move still leads to the
    module whose globals the pipeline reads."""
    return sys.modules[function.__module__]


# How each stage is cut into pieces. At SIZE the real thresholds leave most stages in one
# piece, so the 2 and 4 thread frames are also drawn with small ones, as test_threads does.
_BANDS = {"MIN_BAND_PIXELS": 64, "MIN_BAND_ROWS": 1}
_SSAO_BANDS = {"BAND_PIXELS": 64, "OCCLUDE_BAND_PIXELS": 64}
PIECES = {
    "real pieces": {},
    # row bands, real set-up pieces: a small mesh is binned in one call (raster.binned)
    "small bands": {threads.bands: _BANDS, ssao.ssao: _SSAO_BANDS},
    # every stage in many pieces: vertices, faces, set-up, bands, SSAO rows
    "small pieces": {
        threads.bands: {**_BANDS, "MIN_FACES": 8, "MIN_SETUP": 8},
        ssao.ssao: _SSAO_BANDS,
    },
}
VARIANTS = ((1, "real pieces"),
            *((n, pieces) for n in (2, 4) for pieces in PIECES))


def label(count: int, pieces: str) -> str:
    return "1 thread" if count == 1 else f"{count} threads ({pieces})"


@contextmanager
def drawing_on(count: int, pieces: str) -> Iterator[None]:
    """Frames are drawn on `count` threads, cut as PIECES[pieces] says; all restored after."""
    saved = []
    try:
        for function, values in PIECES[pieces].items():
            module = _home(function)
            for name, value in values.items():
                saved.append((module, name, getattr(module, name)))  # a name gone: AttributeError
                setattr(module, name, value)
        assert threads.use(count) == count
        if pieces != "real pieces" and count > 1:  # the patch reached the code that cuts
            assert threads.bands(*SIZE, count) > 1, f"{label(count, pieces)}: not cut in bands"
        yield
    finally:
        for module, name, value in reversed(saved):
            setattr(module, name, value)
        threads.use(None)


def in_fresh_thread(draw: Callable[[], dict]) -> dict:
    """draw() on a new Python thread: nothing the pipeline keeps per thread (its memo of
    placed and packed geometry, its buffers) is carried over from a frame of another count."""
    out: dict = {}

    def run() -> None:
        try:
            out["value"] = draw()
        except BaseException as exc:  # re-raised on the caller's thread
            out["error"] = exc

    worker = threading.Thread(target=run, name="frames-recorded")
    worker.start()
    worker.join()
    if "error" in out:
        raise out["error"]
    return out["value"]


def digest(frame: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(frame, dtype=np.float32).tobytes()).hexdigest()


def shader_names() -> list[str]:
    return [model.name for model in termphong.shaders()]


def scene_names() -> list[str]:
    return [name for name, _ in termphong.scene.bundled_scenes()]


def draw_scene(scene: termphong.Scene, name: str, shaders: list[str]) -> dict[str, np.ndarray]:
    """Every frame recorded of one scene, by key: "scene/shader" (render, with the scene's own
    ambient occlusion), and for a scene with AO its term alone, also by the raytraced method."""
    w, h = SIZE
    frames = {}
    for shader in shaders:
        frame = termphong.render(scene, w, h, shader=shader, time=TIME)
        assert frame.shape == (h, w, 3) and frame.dtype == np.float32, f"{name}/{shader}"
        frames[f"{name}/{shader}"] = frame
    if scene.ambient_occlusion.method != "off":
        frames[f"{name}/occlusion_term"] = termphong.occlusion_term(scene, w, h, time=TIME)
        for aw, ah in AO_SIZES:
            frames[f"{name}/occlusion_term@{aw}x{ah}"] = termphong.occlusion_term(
                scene, aw, ah, time=TIME)
        if scene.ambient_occlusion.method != RAYTRACED:  # one call: its first samples per pixel
            traced = dataclasses.replace(scene, ambient_occlusion=dataclasses.replace(
                scene.ambient_occlusion, method=RAYTRACED))
            frames[f"{name}/occlusion_term:{RAYTRACED}"] = termphong.occlusion_term(
                traced, w, h, time=TIME)
    return frames


def drawn(frame: np.ndarray) -> bool:
    """Not one flat colour: something of the scene (or of its occlusion) shows."""
    return bool(np.ptp(frame.reshape(-1, frame.shape[-1] if frame.ndim == 3 else 1), axis=0).any())


def scene_hashes(name: str) -> tuple[dict[str, str], list[str]]:
    """(key -> sha256 of the 1 thread frame, problems): every VARIANT is drawn, and a frame
    that differs from the 1 thread one, or shows nothing, is a problem."""
    scene = termphong.load_scene(name)
    shaders = shader_names()
    by_variant, problems = {}, []
    for count, pieces in VARIANTS:
        with drawing_on(count, pieces):
            frames = in_fresh_thread(lambda: draw_scene(scene, name, shaders))
        by_variant[count, pieces] = {key: digest(frame) for key, frame in frames.items()}
        if count == 1:
            problems += [f"{key}: a flat frame, nothing drawn" for key, frame in frames.items()
                         if not drawn(frame)]
    first = by_variant[VARIANTS[0]]
    for (count, pieces), hashes in list(by_variant.items())[1:]:
        for key in sorted(first):
            if hashes.get(key) != first[key]:
                problems.append(f"{key} on {label(count, pieces)}: {str(hashes.get(key))[:12]} "
                                f"differs from 1 thread's {first[key][:12]}")
    return first, problems


def load_recorded() -> dict | None:
    try:
        return json.loads(DATA.read_text("utf-8"))
    except FileNotFoundError:
        return None


RECORDED = load_recorded()


def recorded_scenes() -> list[str]:
    keys = RECORDED["frames"] if RECORDED else {}
    return sorted({key.split("/")[0] for key in keys} | set(scene_names()))


def require_recorded() -> dict:
    if RECORDED is None:
        pytest.fail(f"{DATA} is missing: python tests/test_frames_recorded.py --record")
    assert RECORDED["size"] == list(SIZE) and RECORDED["time"] == TIME, (
        f"{DATA.name} was recorded at {RECORDED['size']}, time {RECORDED['time']}; this test "
        f"draws {list(SIZE)}, time {TIME}: re-record, or put SIZE and TIME back")
    return RECORDED


def test_every_scene_and_shader_is_recorded():
    """The recorded set is what is installed: a scene or plugin the move lost is named here."""
    frames = require_recorded()["frames"]
    assert sorted({key.split("/")[0] for key in frames}) == sorted(scene_names())
    assert {key.split("/")[1] for key in frames if "occlusion_term" not in key} == set(
        shader_names()), "the installed shading models are not the recorded ones"


@pytest.mark.parametrize("name", recorded_scenes())
def test_frames_are_as_recorded(warm_shaders, name):
    frames = require_recorded()["frames"]
    expected = {key: value for key, value in frames.items() if key.split("/")[0] == name}
    got, problems = scene_hashes(name)
    for key in sorted(expected.keys() - got.keys()):
        problems.append(f"{key}: recorded but not drawn (scene or shader not installed?)")
    for key in sorted(got.keys() - expected.keys()):
        problems.append(f"{key}: drawn but not recorded")
    for key in sorted(got.keys() & expected.keys()):
        if got[key] != expected[key]:
            problems.append(f"{key} on every thread count: {got[key][:12]} differs from the "
                            f"recorded {expected[key][:12]}")
    if problems:
        pytest.fail(f"{len(problems)} frame(s) of scene {name!r}:\n" + "\n".join(problems))


def record() -> None:
    """Draw every frame and write DATA; refuses if thread counts disagree or a frame is flat."""
    frames, problems = {}, []
    for name in scene_names():
        hashes, scene_problems = scene_hashes(name)
        frames.update(hashes)
        problems += scene_problems
    if problems:
        sys.exit("not recorded:\n" + "\n".join(problems))
    data = {"size": list(SIZE), "time": TIME, "frames": dict(sorted(frames.items())),
            # for whoever finds a mismatch: numba/LLVM on another CPU may round differently
            "recorded_with": {"numba": numba.__version__, "numpy": np.__version__,
                              "python": platform.python_version(),
                              "machine": platform.machine()}}
    DATA.write_text(json.dumps(data, indent=1) + "\n", "utf-8")
    print(f"{DATA}: {len(frames)} frames of {len(scene_names())} scenes x {shader_names()}, "
          f"{SIZE[0]}x{SIZE[1]} at time {TIME}, drawn by {Path(termphong.__file__).parent}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit(f"usage: python {sys.argv[0]} --record   (writes {DATA.name})")
    record()
