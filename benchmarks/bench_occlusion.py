"""Benchmark ray-traced ambient occlusion: the BVH build and the time to converge.

- BVH build of the test bunny (69,451 triangles), compiled kernels warm, median of --runs.
- Sphere on a plane (the analytic case of tests/test_occlusion.py, seen obliquely) at 200x120:
  seconds of accumulation, `samples` rays per pixel per call, until every ring's mean AO (0.1 R
  wide, 1.05 R to 3 R) is within 0.02 of 1 - (R/D)^3, and until the 256-ray goal; median of
  --runs, each from an empty state (the tree build included).
- The bunny on a floor at 200x120: seconds to the 256-ray goal, tree included.

Times are wall clock on this machine with its default thread count; other work on a shared
machine slows them (say so when quoting them).

Run: python benchmarks/bench_occlusion.py [--runs 5]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import termphong
from termphong.mesh import load_file
from termphong.occlusion import Occlusion, bvh, get_method
from termphong.renderer import pipeline
from termphong.scene.model import AmbientOcclusion, Camera, Light, Scene, SceneObject
from termphong.shading.registry import get_shader
from termphong.util import threads

ROOT = Path(__file__).resolve().parents[1]
BUNNY = ROOT / "tests" / "meshes" / "stanford-bunny.obj"
R = 1.0
W, H = 200, 120


def frame_input(scene: Scene):
    setup = pipeline.prepare(scene, W, H, get_shader("phong"))
    packed = pipeline.pack(setup.items)
    return pipeline.occlusion_input(setup, packed, *pipeline.rasterize(setup, packed))


def sphere_scene() -> Scene:
    return Scene(camera=Camera(position=(4.0, 5.0, 6.0), target=(0.0, 0.5, 0.0), fov=35.0,
                               near=1.0, far=100.0), lights=[Light(lamp=0.0)],
                 objects=[SceneObject(name="floor", mesh="plane", scale=(40.0, 1.0, 40.0)),
                          SceneObject(name="ball", mesh="sphere", position=(0.0, R, 0.0),
                                      scale=(2 * R,) * 3, segments=(64, 128))],
                 ambient_occlusion=AmbientOcclusion("raytraced", 100.0, 16))


def bunny_scene() -> Scene:
    scene = termphong.load_scene(BUNNY)  # framed by the default camera
    bunny = scene.objects[0]
    low = float((load_file(BUNNY).positions[:, 1]).min())
    floor_y = bunny.position[1] + low * bunny.scale[1]
    scene.objects.append(SceneObject(name="floor", mesh="plane",
                                     position=(0.0, floor_y, 0.0), scale=(40.0, 1.0, 40.0)))
    scene.lights = [Light(lamp=0.0)]
    scene.ambient_occlusion = AmbientOcclusion("raytraced", 0.5 * max(bunny.scale), 16)
    return scene


def ring_error(frame, term: np.ndarray) -> float:
    floor = frame.covered & (np.abs(frame.position[..., 1]) < 1e-9)
    r = np.hypot(frame.position[..., 0], frame.position[..., 2])
    worst = 0.0
    for lo in np.arange(1.05, 2.951, 0.1) * R:
        ring = floor & (r >= lo) & (r < lo + 0.1 * R)
        exact = 1.0 - (R / np.sqrt(r[ring] ** 2 + R * R)) ** 3
        worst = max(worst, abs(float(term[ring].mean() - exact.mean())))
    return worst


def converge(scene: Scene, frame, error=None) -> tuple[float, float | None, int]:
    """(seconds to the goal, seconds until error() <= 0.02, rays per pixel then)."""
    ao = Occlusion(get_method("raytraced"), scene.ambient_occlusion)
    start = time.perf_counter()
    within, at = None, 0
    while True:
        term = pipeline.occlude(frame, ao)
        if within is None and error is not None and error(frame, term) <= 0.02:
            within, at = time.perf_counter() - start, ao.samples_done
        if ao.samples_done >= ao.samples_goal:
            return time.perf_counter() - start, within, at


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    print(f"threads: {threads.count()}, runs: {args.runs} (medians)")

    mesh = load_file(BUNNY)
    bvh.build(mesh.positions, mesh.faces[:10])  # compile (or load) the builder
    builds = []
    for _ in range(args.runs):
        t = time.perf_counter()
        bvh.build(mesh.positions, mesh.faces)
        builds.append(time.perf_counter() - t)
    print(f"BVH build, bunny {mesh.triangles} triangles: {statistics.median(builds):.3f} s "
          f"(goal <= 2 s)")

    scene = sphere_scene()
    frame = frame_input(scene)
    converge(scene, frame)  # warm: compile or load every kernel
    runs = [converge(scene, frame, ring_error) for _ in range(args.runs)]
    print(f"sphere on plane {W}x{H}, {int(frame.covered.sum())} pixels, "
          f"{len(frame.faces)} triangles:")
    print(f"  every ring within 0.02: {statistics.median(r[1] for r in runs):.3f} s "
          f"({runs[0][2]} rays per pixel; goal <= 5 s)")
    print(f"  256-ray goal: {statistics.median(r[0] for r in runs):.3f} s")

    scene = bunny_scene()
    frame = frame_input(scene)
    runs = [converge(scene, frame) for _ in range(max(1, args.runs // 2))]
    seconds = statistics.median(r[0] for r in runs)
    print(f"bunny on a floor {W}x{H}, {int(frame.covered.sum())} pixels, "
          f"{len(frame.faces)} triangles: 256-ray goal in {seconds:.3f} s")


if __name__ == "__main__":
    main()
