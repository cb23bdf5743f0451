"""Ambient occlusion against issue 10's goals, measured on the sphere-on-plane case.

Goals (2 cores):
- raytraced, converged: the mean AO of every ring (0.1 R wide, 1.05 R to 3 R) within 0.02 of
  1 - (R/D)^3; ssao within 0.12 (both at radius 4 R, which reaches the sphere from every ring);
- ssao costs <= 2 ms a frame at 200x120 and <= 10 ms at 640x480 (the method's call on a
  frame's surfaces, default radius 1 and 16 samples);
- raytraced at 200x120 reaches the 0.02 in <= 5 s of accumulation (16 rays a call, the time
  of the calls only, the error checked between them);
- the BVH of a 70k-triangle mesh (the Stanford bunny of tests/meshes) builds in <= 2 s.

Times are the median of --runs runs after a warm-up. The machine is shared with other work: the
load average is printed with the table, and a busy machine makes every time longer.

    python benchmarks/bench_occlusion_goals.py [--runs 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

from termphong.bench import occlusion as ao
from termphong.mesh import load_file
from termphong.occlusion import bvh, occlude
from termphong.renderer import pipeline

BUNNY = Path(__file__).resolve().parent.parent / "tests" / "meshes" / "stanford-bunny.obj"
RING_GOAL_RAYTRACED, RING_GOAL_SSAO = 0.02, 0.12
SSAO_GOALS_MS = {(200, 120): 2.0, (640, 480): 10.0}
ACCUMULATE_GOAL_S = 5.0
BVH_GOAL_S = 2.0


def median_ms(call, runs: int) -> tuple[float, float]:
    """(median wall ms, median CPU ms of this process: every thread's) after a warm-up. On a
    busy machine the wall time grows with the load, the CPU time much less."""
    call()
    wall, cpu = [], []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        call()
        wall.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return statistics.median(wall), statistics.median(cpu)


def ring_max(term: np.ndarray, r: np.ndarray) -> float:
    return float(np.nanmax(ao.ring_errors(term, r)))


def accumulate_to(frame, r: np.ndarray, goal: float, budget_s: float, samples: int = 16,
                  per_pixel: bool = False) -> tuple[float, int, float]:
    """(seconds of raytraced calls until the worst ring (or, `per_pixel`, the mean |error| per
    pixel) is within `goal`, rays per pixel, that error); stops at twice the budget."""
    tracer = ao.method_occlusion("raytraced", ao.FORMULA_RADIUS, samples)
    ao.one_frame(frame, tracer)  # the tree is built once per mesh, before the view is still
    tracer.state.pop("key", None)
    spent, err = 0.0, 1.0
    while spent < 2 * budget_s:
        t0 = time.perf_counter()
        term = occlude(frame, tracer)
        spent += time.perf_counter() - t0
        err = ao.formula_error(term, r)[0] if per_pixel else ring_max(term, r)
        if err <= goal:
            break
    return spent, int(tracer.samples_done), err


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="timed runs per figure (median)")
    args = parser.parse_args()
    rows: list[tuple[str, str, str, bool | None]] = []  # None: a figure, not a goal

    frame = ao.surfaces(ao.sphere_on_plane(), 200, 120)
    r = ao.plane_distance(frame)
    _, reference, rays = ao.converged(frame, ao.FORMULA_RADIUS)
    err = ring_max(reference, r)
    rows.append(("raytraced ring error (converged)", f"<= {RING_GOAL_RAYTRACED}",
                 f"{err:.4f} ({rays} rays/px)", err <= RING_GOAL_RAYTRACED))
    for samples in (16, 64):
        ssao = ao.one_frame(frame, ao.method_occlusion("ssao", ao.FORMULA_RADIUS, samples))
        err = ring_max(ssao, r)
        rows.append((f"ssao ring error ({samples} samples)", f"<= {RING_GOAL_SSAO}",
                     f"{err:.4f}", err <= RING_GOAL_SSAO))

    for (w, h), goal in SSAO_GOALS_MS.items():
        f = frame if (w, h) == (200, 120) else ao.surfaces(ao.sphere_on_plane(), w, h)
        method = ao.method_occlusion("ssao", 1.0, 16)
        ms, cpu = median_ms(lambda f=f, m=method: occlude(f, m), args.runs)
        rows.append((f"ssao ms/frame {w}x{h}", f"<= {goal:g}",
                     f"{ms:.2f} (cpu {cpu:.2f} all threads)", ms <= goal))
        whole, _ = median_ms(lambda w=w, h=h: pipeline.occlusion_term(
            ao.sphere_on_plane("ssao", 1.0, 16), w, h), max(1, args.runs // 2))
        rows.append((f"  whole occlusion_term {w}x{h} ms", "", f"{whole:.2f}", None))

    spent = [accumulate_to(frame, r, RING_GOAL_RAYTRACED, ACCUMULATE_GOAL_S)
             for _ in range(max(1, args.runs // 2))]
    s, rays, err = sorted(spent)[len(spent) // 2]
    rows.append(("raytraced 200x120 rings to 0.02 (s)", f"<= {ACCUMULATE_GOAL_S:g}",
                 f"{s:.2f} ({rays} rays/px, err {err:.4f})",
                 err <= RING_GOAL_RAYTRACED and s <= ACCUMULATE_GOAL_S))
    s, rays, err = accumulate_to(frame, r, RING_GOAL_RAYTRACED, ACCUMULATE_GOAL_S,
                                 per_pixel=True)
    rows.append(("  stricter: each pixel, mean |err| 0.02 (s)", "",
                 f"{s:.2f} ({rays} rays/px, err {err:.4f})", None))

    bunny = load_file(BUNNY)
    faces = len(bunny.faces)
    build_ms, _ = median_ms(lambda: bvh.build(bunny.positions, bunny.faces), args.runs)
    rows.append((f"BVH build, bunny {faces // 1000}k tris (s)", f"<= {BVH_GOAL_S:g}",
                 f"{build_ms / 1e3:.3f}", build_ms / 1e3 <= BVH_GOAL_S))

    width = max(len(g) for g, *_ in rows)
    print(f"{'goal':<{width}}  {'target':>8}  {'measured':<36} met")
    for goal, target, measured, met in rows:
        mark = "" if met is None else ("yes" if met else "NO")
        print(f"{goal:<{width}}  {target:>8}  {measured:<36} {mark}")
    load = os.getloadavg()
    print(f"\nmedian of {args.runs} runs (accumulation: of {max(1, args.runs // 2)}); "
          f"{os.cpu_count()} cores shared with other work, load average "
          f"{load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")


if __name__ == "__main__":
    main()
