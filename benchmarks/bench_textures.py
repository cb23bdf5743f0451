"""Benchmark textures: render time textured vs untextured, and shimmer with and without mipmaps.

The scene is the bundled spot (scenes/spot.toml, its own 512x512 texture), drawn by each model.
Time: the same frame setup rendered with its texture and with the texture taken off (so the
untextured frame takes the plain kernels), interleaved, median of --runs after a warm-up, in
one process: trust the ratio more than the milliseconds on a shared machine.

Shimmer: spot turns 1 degree per frame; per frame triple the mean over covered pixels of
|f(t+1) - 2 f(t) + f(t-1)| (the largest channel), averaged. Smooth motion has a small second
difference; texels popping in and out as the object turns (a minified texture sampled without
mipmaps) a large one. Figures are in 1/255; a white texture gives the shading's own share.

Run: python benchmarks/bench_textures.py [--runs 9]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import termphong
from termphong.mesh import textures
from termphong.renderer import pipeline
from termphong.shading.registry import get_shader

SIZES = ((200, 120), (640, 480))


def spot():
    scene = termphong.load_scene(termphong.scene.scenes_dir() / "spot.toml")
    scene.objects[0].spin = 20.0
    return scene


def render_ms(scene, w, h, model, runs: int) -> tuple[float, float]:
    """(textured, untextured) median ms, the two interleaved run by run (a shared machine's
    load then weighs on both alike)."""
    shader = get_shader(model)
    textured = pipeline.prepare(scene, w, h, shader)
    plain = pipeline.prepare(scene, w, h, shader)
    for item in plain.items:
        item.texture, item.uvs = None, None
    times: dict[int, list[float]] = {0: [], 1: []}
    for setup in (textured, plain):
        pipeline.render_setup(setup, shader)  # compile or load the kernels
    for _ in range(runs):
        for k, setup in enumerate((textured, plain)):
            t0 = time.perf_counter()
            pipeline.render_setup(setup, shader)
            times[k].append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times[0]), 1000.0 * statistics.median(times[1])


def shimmer(scene, w, h, mipmaps: bool, frames: int = 24, white: bool = False) -> float:
    shader = get_shader("phong")
    out = []
    for i in range(frames):
        setup = pipeline.prepare(scene, w, h, shader, i * 0.05)  # 1 degree at 20 deg/s
        for item in setup.items:
            if item.texture is not None and not mipmaps:
                item.texture = textures.Texture(item.texture.name, item.texture.levels[:1])
            if item.texture is not None and white:  # the shading's own change: a baseline
                item.texture = textures.Texture("white", textures.pyramid(
                    np.ones((1, 1, 3), np.float32)))
        out.append(pipeline.render_setup(setup, shader))
    bg = np.asarray(scene.background)
    seconds = []
    for a, b, c in zip(out, out[1:], out[2:], strict=False):
        covered = (np.abs(a - bg).max(axis=2) > 1e-6) & (np.abs(c - bg).max(axis=2) > 1e-6)
        seconds.append(np.abs(a - 2 * b + c).max(axis=2)[covered].mean())
    return 255.0 * float(np.mean(seconds))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9)
    args = parser.parse_args()
    scene = spot()
    print("render ms (median), spot, textured vs untextured")
    for model in ("flat", "gouraud", "phong", "blinn"):
        for w, h in SIZES:
            tex, plain = render_ms(scene, w, h, model, args.runs)
            print(f"  {model:8s} {w}x{h}: textured {tex:6.2f}  untextured {plain:6.2f}  "
                  f"ratio {tex / plain:4.2f}")
    print("shimmer (mean |second difference| per frame, 1/255), phong, 1 degree per frame")
    for w, h in SIZES:
        print(f"  {w}x{h}: trilinear {shimmer(scene, w, h, True):5.2f}  "
              f"bilinear, no mipmaps {shimmer(scene, w, h, False):5.2f}  "
              f"white texture (the shading alone) {shimmer(scene, w, h, True, white=True):5.2f}")


if __name__ == "__main__":
    main()
