"""Benchmark a still view's raytraced AO step: one call with the viewer's ray budget against
one full `samples` batch (what export does), at the kitty/sixel size 960x640.

For each bundled scene (ao, seed) and thread count (1, 2): the median seconds of --runs calls
of each kind, the tree already built, and their ratio. Both kinds are timed in this one
process, alternately, so a shared machine slows both alike (say so when quoting them).

Run: python benchmarks/bench_ao_step.py [--runs 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import termphong
from termphong.occlusion import raytrace
from termphong.renderer import pipeline
from termphong.tui.live_occlusion import FRAME_RAYS
from termphong.util import threads


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    runs = parser.parse_args().runs
    for name in ("ao", "seed"):
        scene = termphong.load_scene(name)
        scene.ambient_occlusion.method = "raytraced"
        model = pipeline._model(scene, None)  # noqa: SLF001
        setup = pipeline.prepare(scene, 960, 640, model, 0.0)
        packed = pipeline.pack(setup.items)
        depth, tri_id, bary = pipeline.rasterize(setup, packed)
        frame = pipeline.occlusion_input(setup, packed, depth, tri_id, bary)
        for n in (1, 2):
            threads.use(n)
            budget: dict = {"ray_budget": FRAME_RAYS}
            full: dict = {}
            for state in (budget, full):  # build the tree and compile, untimed
                raytrace.occlusion(frame, scene.ambient_occlusion, state)
            times: dict[str, list[float]] = {"budget": [], "full": []}
            for _ in range(runs):
                for kind, state in (("budget", budget), ("full", full)):
                    t0 = time.perf_counter()
                    raytrace.occlusion(frame, scene.ambient_occlusion, state)
                    times[kind].append(time.perf_counter() - t0)
            b, f = statistics.median(times["budget"]), statistics.median(times["full"])
            step = raytrace.call_samples(scene.ambient_occlusion.samples, 0, 256,
                                         int(frame.covered.sum()), FRAME_RAYS)
            print(f"{name:5} {n} thread(s): budget step {step:2d} rays/pixel {b:.3f} s, "
                  f"full batch {scene.ambient_occlusion.samples} rays/pixel {f:.3f} s, "
                  f"ratio {f / b:.1f}x")
        threads.use(None)


if __name__ == "__main__":
    main()
