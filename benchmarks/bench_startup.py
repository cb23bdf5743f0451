"""Start-up: import to first frame with warm kernel caches, and the cold first compile.

Each figure is a fresh process (median of --runs). The cold run points NUMBA_CACHE_DIR at an
empty folder, so it compiles the rasterizer and all four built-in shading passes.

    python benchmarks/bench_startup.py [--runs 5] [--cold]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

PROBE = """
import time; t0 = time.perf_counter()
import termphong
scene = termphong.load_scene(termphong.scene.bundled_scene_path("seed"))
for name in {models!r}:
    termphong.render(scene, 200, 120, shader=name)
print(time.perf_counter() - t0)
"""


def run(models: tuple[str, ...], env: dict[str, str]) -> float:
    out = subprocess.run([sys.executable, "-c", PROBE.format(models=models)], env=env,
                         capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--cold", action="store_true", help="also measure a cold compile")
    args = ap.parse_args()
    env = dict(os.environ)
    run(("blinn",), env)  # make sure the caches are warm
    warm = [run(("blinn",), env) for _ in range(args.runs)]
    print(f"warm start, import to first 200x120 frame: {statistics.median(warm):.2f} s "
          f"(median of {args.runs}; goal <= 1.5 s)")
    if args.cold:
        with tempfile.TemporaryDirectory() as tmp:
            cold_env = dict(env, NUMBA_CACHE_DIR=tmp)
            t = run(("flat", "gouraud", "phong", "blinn"), cold_env)
        print(f"cold first compile, all four models: {t:.1f} s (goal <= 30 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
