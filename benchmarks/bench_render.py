"""termphong.render against Mesa's llvmpipe on the same triangles, in the same process.

Prints, per scene, size and shading model, the warm median of N runs for both renderers
and the ratio ours / llvmpipe (goal: <= 1.0 at 200x120, <= 1.5 at 640x480 and 1080p).
llvmpipe's time includes reading the frame back, as ours includes producing it in memory.

    python benchmarks/bench_render.py [--runs 10] [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from functools import partial
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import gl_oracle  # noqa: E402
import termphong  # noqa: E402
from termphong import pipeline  # noqa: E402
from termphong.plugins import get_shader  # noqa: E402

SCENES = termphong.scene.scenes_dir()
BUNNY = HERE.parent / "tests" / "meshes" / "stanford-bunny.obj"
MODELS = ("flat", "gouraud", "phong", "blinn")


def median_ms(fn, runs: int) -> float:
    fn()  # warm: compile, caches
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1000.0)
    return statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--quick", action="store_true", help="seed scene at 200x120 and 640x480")
    args = ap.parse_args()
    ok, why = gl_oracle.available()
    if not ok:
        print(f"no llvmpipe here: {why}")
        return 1
    cases = [("seed", SCENES / "seed.toml", (200, 120)), ("seed", SCENES / "seed.toml",
             (640, 480))]
    if not args.quick:
        cases += [("seed", SCENES / "seed.toml", (1920, 1080)), ("bunny", BUNNY, (640, 480))]
    print(f"GL: {gl_oracle.gl_info()}; median of {args.runs} warm runs, ms")
    print(f"{'scene':<6} {'size':>9} {'model':<8} {'ours':>7} {'llvmpipe':>9} {'ratio':>6}")
    for label, path, (w, h) in cases:
        if not Path(path).exists():
            print(f"{label}: {path} missing, skipped")
            continue
        scene = termphong.load_scene(path)
        for model in MODELS:
            ours = median_ms(partial(termphong.render, scene, w, h, shader=model, time=1.0),
                             args.runs)
            s = pipeline.prepare(scene, w, h, get_shader(model), 1.0)
            theirs = median_ms(partial(gl_oracle.render_gl, s.items, s.view, s.proj, s.eye,
                                       s.lights, s.background, w, h, model), args.runs)
            print(f"{label:<6} {w:>4}x{h:<4} {model:<8} {ours:7.2f} {theirs:9.2f} "
                  f"{ours / theirs:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
