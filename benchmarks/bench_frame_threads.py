"""Where a two-thread frame's time goes: the serial work before the thread pool's pass, the pass
(each band filled, then shaded, by whichever thread takes it), and each thread's busy time in it.

The scaling a machine lets two threads reach depends on its second core: on a shared virtual
machine it comes and goes. This prints, beside the measured scaling, the one the frame's own
CPU times give (1-thread time / (serial + the busier thread's share of the pass)), and the
pool's own costs: how late the helper starts its first band, and how long the caller waits
after its last band for the helper's. Median of N frames, ours on one and two threads in turn.

    python benchmarks/bench_frame_threads.py [--runs 40] [--size 640x480]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import termphong  # noqa: E402
from scene_files import torus_scene  # noqa: E402
from termphong.util import threads  # noqa: E402

_pool_run = threads.run
_events: list[tuple] = []


def _watched_run(task, pieces: int, count: int | None = None) -> None:
    """threads.run, timing every piece of a pass that the pool shares out (several pieces)."""
    if pieces == 1:
        return _pool_run(task, pieces, count)

    def timed(i: int) -> None:
        start = time.perf_counter()
        task(i)
        _events.append((threading.current_thread() is threading.main_thread(), start,
                        time.perf_counter()))

    start = time.perf_counter()
    _pool_run(timed, pieces, count)
    _events.append(("pass", start, time.perf_counter()))


def frame_parts(scene, w: int, h: int) -> dict[str, float]:
    """One two-thread frame, ms: total, serial (outside the pool's passes), pass, busy times."""
    _events.clear()
    start = time.perf_counter()
    termphong.render(scene, w, h, shader="phong", time=1.0)
    total = time.perf_counter() - start
    passes = [e for e in _events if e[0] == "pass"]
    pieces = [e for e in _events if e[0] != "pass"]
    in_pass = sum(b - a for _, a, b in passes)
    mine = [e for e in pieces if e[0] is True]
    helper = [e for e in pieces if e[0] is False]
    first = min((a for _, a, _ in helper), default=float("nan"))
    return {
        "total": total, "serial": total - in_pass, "pass": in_pass,
        "caller busy": sum(b - a for _, a, b in mine),
        "helper busy": sum(b - a for _, a, b in helper),
        "helper starts": first - passes[0][1] if passes else float("nan"),
        "caller waits": passes[-1][2] - max(b for _, _, b in mine) if mine and passes else 0.0,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--size", default="640x480")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    with tempfile.TemporaryDirectory() as tmp:
        scene = termphong.load_scene(torus_scene(Path(tmp)))
        threads.run = _watched_run
        ones, parts = [], []
        for n in (1, 2):  # warm: compile, caches, the kept buffers
            threads.use(n)
            termphong.render(scene, w, h, shader="phong", time=1.0)
        for _ in range(args.runs):
            threads.use(1)
            start = time.perf_counter()
            termphong.render(scene, w, h, shader="phong", time=1.0)
            ones.append(time.perf_counter() - start)
            threads.use(2)
            parts.append(frame_parts(scene, w, h))
        threads.use(None)
    ms = {k: 1000 * statistics.median(p[k] for p in parts) for k in parts[0]}
    one = 1000 * statistics.median(ones)
    busier = max(ms["caller busy"], ms["helper busy"])
    print(f"torus, 3 lights, Phong, {w}x{h}; median of {args.runs} frames, ms; "
          f"{threads.cores()} cores")
    print(f"1 thread {one:.2f}; 2 threads {ms['total']:.2f} (measured scaling "
          f"{statistics.median(a / p['total'] for a, p in zip(ones, parts, strict=True)):.2f}x)")
    print(f"  serial {ms['serial']:.2f} ({ms['serial'] / ms['total']:.0%}), the pool's pass "
          f"{ms['pass']:.2f}: caller busy {ms['caller busy']:.2f}, helper busy "
          f"{ms['helper busy']:.2f}")
    print(f"  helper's first band starts {1000 * ms['helper starts']:.0f} us into the pass; the "
          f"caller waits {1000 * ms['caller waits']:.0f} us after its last band")
    print(f"  pieces' CPU on 2 threads / the frame's parallel work on 1: "
          f"{(ms['caller busy'] + ms['helper busy']) / (one - ms['serial']):.2f}")
    print(f"  projected from CPU times: {one / (ms['serial'] + busier):.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
