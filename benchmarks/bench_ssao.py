"""Benchmark termphong.occlusion.ssao: milliseconds per call and the error against the analytic
case.

The input is the sphere-on-plane G-buffer of tests/ssao_scenes.py (a sphere of radius 1 on
y = 0, seen from 55 degrees up, 9 units away; AO radius 4 so every ray that hits the sphere
from 3 R does so within it). For each size and sample count: the median wall time of --runs
calls on the frame's threads and on one thread (and that thread's CPU time, which other
processes on the machine inflate far less), after a warm-up call, and the largest and mean
|ssao - formula| over the rings 0.1 R wide from 1.05 R to 3 R. "half" marks the occlusion
sampled on every other row and column (frames over ssao.HALF_ABOVE pixels), "quarter" on
every fourth (over ssao.QUARTER_ABOVE); 200x120 is also run whole, to show what the half
grid costs in accuracy and saves in time. The issue's goals: at most 2 ms at 200x120 and
10 ms at 640x480 with 16 samples, and each ring within 0.12. Share the machine with nothing
else when the figures matter: a busy core slows the threaded case most.

Run: python benchmarks/bench_ssao.py [--runs 15] [--radius 4.0]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from ssao_scenes import render, ring_errors, sphere_on_plane  # noqa: E402
from termphong.occlusion import ssao  # noqa: E402
from termphong.util import threads  # noqa: E402

SIZES = ((200, 120, None), (200, 120, 10**9), (640, 480, None))  # (w, h, HALF_ABOVE override)
SAMPLES = (4, 8, 16, 32, 64)


def median_ms(call, runs: int, clock=time.perf_counter) -> float:
    call()  # warm-up: compiled or loaded from the cache, scratch allocated
    times = []
    for _ in range(runs):
        t0 = clock()
        call()
        times.append(clock() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--radius", type=float, default=4.0)
    args = ap.parse_args()
    n = threads.count()
    print(f"ssao, sphere on plane, radius {args.radius}, median of {args.runs} runs, "
          f"{n} threads (cores here: {threads.cores()})")
    print(f"{'size':>12} {'samples':>7} {f'ms {n}T':>8} {'ms 1T':>8} {'cpu 1T':>8} {'ring max':>9} "
          f"{'ring mean':>9}")
    default_half = ssao.HALF_ABOVE
    for w, h, half in SIZES:
        ssao.HALF_ABOVE = default_half if half is None else half
        grid = (" quarter" if w * h > ssao.QUARTER_ABOVE else
                " half" if w * h > ssao.HALF_ABOVE else "")
        label = f"{w}x{h}{grid}"
        g = sphere_on_plane(w, h)
        out = np.empty((h, w), np.float32)
        for samples in SAMPLES:
            def call(g=g, out=out, samples=samples):
                return ssao.ssao(g.position, g.normal, g.covered, g.proj, args.radius,
                                 samples, out=out)

            threaded = median_ms(call, args.runs)
            threads.use(1)
            single = median_ms(call, args.runs)
            cpu = median_ms(call, args.runs, time.thread_time)  # what another process cannot
            threads.use(None)
            errors = ring_errors(call(), g)
            print(f"{label:>12} {samples:>7} {threaded:8.2f} {single:8.2f} {cpu:8.2f} "
                  f"{np.nanmax(errors):9.3f} {np.nanmean(errors):9.3f}")
    ssao.HALF_ABOVE = default_half
    failure_modes(args.radius)


def failure_modes(radius: float) -> None:
    """The issue's failure modes, measured at 200x120 and 16 samples."""
    sphere, floor = [((0.0, 1.0, 0.0), 1.0)], [((0, 0, 0), (0, 1, 0))]

    def ao(g, radius=radius):
        return ssao.ssao(g.position, g.normal, g.covered, g.proj, radius, 16)

    print("\nfailure modes (200x120, 16 samples)")
    for elevation in (20, 35, 55, 80):  # view dependence: the same rings from other heights
        g = sphere_on_plane(200, 120, elevation=elevation)
        e = ring_errors(ao(g), g)
        print(f"  view {elevation:2d} deg up: ring max {np.nanmax(e):.3f} mean {np.nanmean(e):.3f}")
    for x in (0.0, 2.6, 3.2):  # off screen: looking down beside the sphere
        g = render(200, 120, (x, 7.0, 0.01), (x, 0.0, 0.0), sphere, floor, fov=30.0)
        e = ring_errors(ao(g), g)
        print(f"  looking down at x = {x}: {int((g.hit == 0).sum()):4d} sphere pixels on "
              f"screen, ring max {np.nanmax(e):.3f} mean {np.nanmean(e):.3f}")
    g = render(200, 120, (4.0, 0.6, 3.0), (0.0, 0.0, 0.0), planes=floor)
    print(f"  lone plane at a grazing angle: min {ao(g)[g.covered].min():.4f}")
    g = render(200, 120, (0.0, 0.0, 5.0), (0.0, 0.0, 0.0), spheres=[((0, 0, 0), 1.0)])
    print(f"  lone sphere (convex): min {ao(g)[g.covered].min():.4f}")
    g = render(200, 120, (0.0, 0.0, 10.0), (0.0, 0.0, 0.0), [((0.0, 0.0, 5.0), 1.0)],
               [((0, 0, 0), (0, 0, 1))])
    for near in (0.5, 1.0, 2.0):  # the sphere is 4 in front of the wall: out of reach
        print(f"  halo: wall 4 behind a sphere, radius {near}: wall min "
              f"{ao(g, near)[g.hit == 1].min():.4f}")
    g = render(200, 120, (0.0, 3.0, 6.0), (0.0, 0.0, 0.0), [((0.0, 0.15, 0.0), 0.15)], floor)
    on = g.hit == 1
    r = np.hypot(g.world[..., 0], g.world[..., 2]) / 0.15
    band = on & (r > 1.05) & (r < 2.0)
    exact = 1.0 - (1.0 / np.hypot(r[band], 1.0)) ** 3
    print(f"  small: a sphere of R 0.15 ({int((g.hit == 0).sum())} pixels), radius 0.6: ring "
          f"1.05-2 R mean {ao(g, 0.6)[band].mean():.3f}, formula {exact.mean():.3f}")


if __name__ == "__main__":
    main()
