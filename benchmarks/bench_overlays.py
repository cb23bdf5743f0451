"""Benchmark the overlays' cost in the real viewer: the seed scene at 200x60 in a pty, fps.

Three cases in turns, RUNS times each (bench_viewer's `run`: the app's own stats line):
`before`, the code at BEFORE (the commit before the equation work, by default; unpacked with
`git archive` into a temporary folder and run through PYTHONPATH), overlays off; `now`, this
tree, overlays off; `wireframe`, this tree with `f` typed once the first frame is in.

Run: python benchmarks/bench_overlays.py [--runs 5] [--seconds 10] [--before REV]
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from bench_viewer import COLS, ROWS, SEED, _stats_line  # noqa: E402

from ptyterm import DrainSession, child_env  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BEFORE = "6f16a7f^"  # the parent of "The equation's terms alone", the first of the work
FIRST_FRAME = 50_000  # bytes: a whole 200x60 truecolor frame has arrived


def unpack(rev: str, folder: Path) -> Path:
    """`src` and `plugins` of `rev` in `folder` (no worktree, nothing left in the repo)."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src", "plugins"],
                          check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def run(tree: Path, seconds: float, key: str | None = None) -> dict:
    """One `termphong seed --exit-after seconds` of the code in `tree`; `key` typed once the
    first frame is in (--exit-after counts from the first frame: the run is that long)."""
    env = {"COLORTERM": "truecolor",
           "PYTHONPATH": os.pathsep.join(str(tree / p) for p in ("src", "plugins"))}
    argv = [sys.executable, "-m", "termphong", str(SEED), "--exit-after", str(seconds),
            "--colors", "truecolor"]
    session = DrainSession(argv, COLS, ROWS, env=child_env(env))
    try:
        if key is not None:
            deadline = time.monotonic() + 120
            while session.bytes_received < FIRST_FRAME and time.monotonic() < deadline:
                time.sleep(0.01)
            session.send(key)
        status = session.wait_exit(seconds + 120)
        stats = _stats_line(session.raw())
    finally:
        session.close()
    stats["status"] = status
    stats["shown"] = key is None or b"wireframe" in session.raw()  # the status bar says so
    return stats


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--before", default=BEFORE, help=f"the revision to compare (default "
                    f"{BEFORE})")
    args = ap.parse_args()
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.before],
                         check=True, capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory() as folder:
        old = unpack(rev, Path(folder))
        cases = {f"before ({rev}), overlays off": (old, None), "now, overlays off": (ROOT, None),
                 "now, wireframe (f)": (ROOT, "f")}
        for tree, _ in dict.fromkeys(cases.values()):  # compile or load each tree's kernels
            run(tree, 2.0)
        got: dict[str, list[dict]] = {name: [] for name in cases}
        for _ in range(args.runs):
            for name, (tree, key) in cases.items():
                got[name].append(run(tree, args.seconds, key))
    print(f"seed scene, {COLS}x{ROWS} pty, truecolor, panel hidden, {args.runs} x "
          f"{args.seconds:g} s per case in turns, {os.cpu_count()} CPUs")
    for name, stats in got.items():
        fps = statistics.median(s["fps"] for s in stats)
        render = statistics.median(s["render_ms"] for s in stats)
        each = ", ".join(f"{s['fps']:.1f}" for s in stats)
        bad = [s["status"] for s in stats if s["status"]]
        unseen = sum(not s["shown"] for s in stats)
        print(f"  {name:30} fps {fps:5.1f} (runs {each}), render {render:.2f} ms"
              + (f", exit status {bad}" if bad else "")
              + (f", {unseen} runs never showed the wireframe" if unseen else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
