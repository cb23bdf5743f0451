"""termphong.render against Mesa's llvmpipe on the same triangles, in the same process.

Prints, per scene, size and shading model, the warm median of N runs of ours on one thread
and on --threads threads (default: every core), the scaling between them (the median of each
run's own ratio), the ceiling (that scaling for pure arithmetic on the same thread pool, just
before: what the machine's cores give right now, 2.00x when two are idle; a scaling read on a
busy machine says little), llvmpipe's median (its default threads) and the ratio ours (all
threads) / llvmpipe. Ours on one and on N threads are timed in turn within each run, so a load
that comes and goes hits them alike; llvmpipe is
timed right after, on its own: interleaved frame by frame with llvmpipe's worker threads, our
second thread measured no faster than the first (llvmpipe slowed down too), which is the two
renderers fighting over the same two cores, not either one's speed. So llvmpipe runs in a child
process of this run (`--gl-child`), one case at a time, right after ours: no GL context ever
lives in the process that times us. llvmpipe's time includes reading the frame back, as ours
includes producing it in memory.

Goals (issue 11, 2 cores): torus with 3 lights, Phong, <= 0.5x llvmpipe at 200x120 and <= 1.0x
at 640x480 and 1920x1080; bunny <= 0.7x at 640x480; 2 threads >= 1.7x one thread at 640x480
and 1920x1080 on a quiet machine.

    python benchmarks/bench_render.py [--runs 20] [--quick] [--threads N] [--models phong,...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

from numba import njit

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import gl_oracle  # noqa: E402
import termphong  # noqa: E402
from scene_files import torus_scene  # noqa: E402
from termphong.renderer import pipeline  # noqa: E402
from termphong.shading.registry import get_shader  # noqa: E402
from termphong.util import threads  # noqa: E402

SCENES = termphong.scene.scenes_dir()
BUNNY = HERE.parent / "tests" / "meshes" / "stanford-bunny.obj"
MODELS = ("flat", "gouraud", "phong", "blinn")

def samples_ms(fns, runs: int) -> list[list[float]]:
    """Every run's time of each function, ms, the functions timed in turn within every run
    (after one warm call each: compile, caches)."""
    for fn in fns:
        fn()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(runs):
        for fn, out in zip(fns, times, strict=True):
            t = time.perf_counter()
            fn()
            out.append((time.perf_counter() - t) * 1000.0)
    return times


def medians_ms(fns, runs: int) -> list[float]:
    """Warm median of each function, timed in turn within every run."""
    return [statistics.median(t) for t in samples_ms(fns, runs)]


def scaling(one: list[float], many: list[float]) -> float:
    """The median of each run's own ratio (one thread / N threads, timed back to back): a load
    that comes and goes slows both of a pair, where a ratio of medians would mix runs."""
    return statistics.median(a / b for a, b in zip(one, many, strict=True))


@njit(cache=True, nogil=True)
def _arithmetic(n: int) -> float:
    s = 0.0
    for i in range(n):
        s += (i * 1.000001) % 7.0
    return s


def ceiling(n: int) -> float:
    """What `n` threads give right now on pure arithmetic, through the same pool (8 pieces,
    ~2 ms): 2.0 on two idle cores; less when other processes hold a core."""
    def work(k: int):
        return lambda: threads.run(lambda i: _arithmetic(30_000), 8, k)
    return scaling(*samples_ms([work(1), work(n)], 15))


def on_threads(n: int, fn):
    def run():
        threads.use(n)
        return fn()
    return run


class GLChild:
    """llvmpipe in a child process: `time(path, w, h, model, runs)` -> its warm median, ms."""

    def __init__(self) -> None:
        import subprocess

        self.proc = subprocess.Popen([sys.executable, __file__, "--gl-child"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        ok, self.info = self.proc.stdout.readline().rstrip("\n").split("\t", 1)
        self.ok = ok == "ok"

    def time(self, path: Path, w: int, h: int, model: str, runs: int) -> float:
        self.proc.stdin.write(f"{path}\t{w}\t{h}\t{model}\t{runs}\n")
        self.proc.stdin.flush()
        return float(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def gl_child() -> int:
    """The child's side: whether GL works (and which), then one line per case in, its median
    out."""
    ok, why = gl_oracle.available()
    print(f"{'ok' if ok else 'no'}\t{why}", flush=True)
    for line in sys.stdin:
        path, w, h, model, runs = line.rstrip("\n").split("\t")
        w, h, runs = int(w), int(h), int(runs)
        s = pipeline.prepare(termphong.load_scene(path), w, h, get_shader(model), 1.0)
        (gl,) = medians_ms([partial(gl_oracle.render_gl, s.items, s.view, s.proj, s.eye,
                                    s.lights, s.background, w, h, model)], runs)
        print(gl, flush=True)
    return 0


def main() -> int:
    if sys.argv[1:] == ["--gl-child"]:
        return gl_child()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--quick", action="store_true", help="seed and torus at 200x120 and 640x480")
    ap.add_argument("--threads", type=int, default=threads.default(),
                    help="the thread count to compare with one (default: every core)")
    ap.add_argument("--models", default=None,
                    help="comma-separated models (default: all four for the seed scene, "
                    "Phong for the torus and the bunny)")
    args = ap.parse_args()
    child = GLChild()
    if not child.ok:
        print(f"no llvmpipe here: {child.info}")
        return 1
    chosen = tuple(args.models.split(",")) if args.models else None
    with tempfile.TemporaryDirectory() as tmp:
        torus = torus_scene(Path(tmp))
        bunny = BUNNY
        seed = SCENES / "seed.toml"
        small = [(200, 120), (640, 480)]
        cases = [("seed", seed, s, MODELS) for s in small]
        cases += [("torus", torus, s, ("phong",)) for s in small]
        if not args.quick:
            cases += [("seed", seed, (1920, 1080), MODELS),
                      ("torus", torus, (1920, 1080), ("phong",)),
                      ("bunny", bunny, (640, 480), ("phong", "flat"))]
        n = args.threads
        try:
            load = " ".join(f"{v:.2f}" for v in os.getloadavg())
        except OSError:
            load = "?"
        print(f"GL (a child process): {child.info}; median of {args.runs} warm runs, ms; "
              f"{threads.cores()} cores, load average {load}")
        print(f"{'scene':<6} {'size':>9} {'model':<8} {'1 thread':>8} {f'{n} threads':>10} "
              f"{'scaling':>7} {'ceiling':>7} {'llvmpipe':>9} {'ratio':>6}")
        for label, path, (w, h), models in cases:
            if not Path(path).exists():
                print(f"{label}: {path} missing, skipped")
                continue
            scene = termphong.load_scene(path)
            for model in chosen or models:
                ours = partial(termphong.render, scene, w, h, shader=model, time=1.0)
                top = ceiling(n)
                ones, manys = samples_ms([on_threads(1, ours), on_threads(n, ours)], args.runs)
                one, many = statistics.median(ones), statistics.median(manys)
                gl = child.time(path, w, h, model, args.runs)
                print(f"{label:<6} {w:>4}x{h:<4} {model:<8} {one:8.2f} {many:10.2f} "
                      f"{scaling(ones, manys):6.2f}x {top:6.2f}x {gl:9.2f} {many / gl:6.2f}",
                      flush=True)
        child.close()
    print(f"scaling: median of each run's 1-thread / {n}-thread time (back to back); ceiling: "
          f"the same for pure arithmetic on the pool just before (2.00x on {n} idle cores); "
          f"load average now {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
