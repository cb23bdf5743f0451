"""Benchmark the real viewer in a pseudo-terminal: fps, CPU, bytes per frame, RSS, key latency.

Runs `termphong SCENE --exit-after S` on a 200x60 pty (panel hidden), drains its output as fast
as a terminal would (no decoding, so the reader never throttles the app), and reads the app's own
JSON stats line. CPU and peak RSS come from the child's resource usage. Key latency: with the
scene paused (nothing else changes on screen but the status bar), the time from typing a shader
key to the first large burst of output (the changed frame).

Run: python benchmarks/bench_viewer.py [--seconds 20] [--quick] [--ao RUNS]

`--ao RUNS` measures only the seed scene with ambient occlusion off and with `ssao`, taking
turns RUNS times (the issue's goal: at least 55 fps with ssao on), and prints the medians.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import termphong  # noqa: E402
from ptyterm import DrainSession, child_env  # noqa: E402

COLS, ROWS = 200, 60
SEED = termphong.scene.scenes_dir() / "seed.toml"
CLOSE_UP = Path(__file__).with_name("close-up.toml")  # every cell changes each frame


def _stats_line(raw: bytes) -> dict:
    for line in reversed(raw.decode("utf-8", "replace").splitlines()):
        line = line.strip()
        start = line.find('{"frames"')
        if start >= 0:
            return json.loads(line[start:line.rindex("}") + 1])
    raise RuntimeError("the viewer printed no stats line")


def with_ssao(folder: Path) -> Path:
    """The seed scene with `[ambient_occlusion] method = "ssao"` (its other keys default)."""
    path = folder / "seed-ssao.toml"
    path.write_text(SEED.read_text() + '\n[ambient_occlusion]\nmethod = "ssao"\n')
    return path


def ao_runs(runs: int, seconds: float, env: dict) -> int:
    """Seed with AO off and with ssao, in turns: fps and render ms medians of each."""
    with tempfile.TemporaryDirectory() as folder:
        scenes = {"off": SEED, "ssao": with_ssao(Path(folder))}
        got: dict[str, list[dict]] = {name: [] for name in scenes}
        for _ in range(runs):
            for name, scene in scenes.items():
                got[name].append(run(scene, seconds, "truecolor", env))
    print(f"seed scene, {COLS}x{ROWS} pty, truecolor, {runs} x {seconds:g} s per case, "
          f"{os.cpu_count()} CPUs")
    for name, stats in got.items():
        fps = statistics.median(s["fps"] for s in stats)
        render = statistics.median(s["render_ms"] for s in stats)
        each = ", ".join(f"{s['fps']:.1f}" for s in stats)
        print(f"  AO {name:4}: fps {fps:.1f} (runs {each}), render {render:.2f} ms "
              "(median of medians)")
    ratio = statistics.median(a["fps"] / b["fps"] for a, b in zip(got["ssao"], got["off"],
                                                                 strict=True))
    print(f"  ssao / off fps ratio (median over paired runs): {ratio:.2f}")
    return 0


def naive_bytes_per_frame(colors: str) -> int:
    """One `ESC[38;2;r;g;b;48;2;r;g;bm▀ESC[0m` per cell (or the 256-colour form)."""
    per_cell = {"truecolor": len("\x1b[38;2;120;120;120;48;2;120;120;120m") + 3 + 4,
                "256": len("\x1b[38;5;123;48;5;123m") + 3 + 4}[colors]
    return per_cell * COLS * (ROWS - 3)  # the view's rows: status bar and footer excluded


def run(scene: Path, seconds: float, colors: str, env: dict) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    argv = ["termphong", str(scene), "--exit-after", str(seconds), "--colors", colors]
    session = DrainSession(argv, COLS, ROWS, env=child_env(env))
    status = session.wait_exit(seconds + 120)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    stats = _stats_line(session.raw())
    session.close()
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    wall = time.monotonic() - session.started_at
    stats.update(status=status, cpu_seconds=round(cpu, 2), wall=round(wall, 2),
                 rss_mb=round(after.ru_maxrss / 1024, 1))
    return stats


def key_latency(env: dict, presses: int = 8) -> list[float]:
    """ms from a shader key until 4 KB have arrived (the re-encoded frame; the status bar that
    also repaints while paused is a few hundred bytes)."""
    session = DrainSession(["termphong", str(SEED)], COLS, ROWS, env=child_env(env))
    try:
        deadline = time.monotonic() + 120
        while session.bytes_received < 50_000 and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)
        session.send("p")  # pause: only the status bar changes from now on
        time.sleep(1.0)
        out = []
        for i in range(presses):
            key = "1" if i % 2 == 0 else "4"  # flat / blinn: every object's cells change
            time.sleep(0.6)
            mark = len(session.chunks())
            t0 = time.monotonic()
            session.send(key)
            end = t0 + 2.0
            while time.monotonic() < end:
                total = 0
                for t, n in session.chunks()[mark:]:
                    total += n
                    if total > 4096:
                        out.append((t - t0) * 1e3)
                        end = 0.0
                        break
                time.sleep(0.001)
        session.send("q")
        session.wait_exit(10)
        return out
    finally:
        session.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--quick", action="store_true", help="5 s runs")
    ap.add_argument("--ao", type=int, metavar="RUNS", help="only AO off vs ssao, RUNS times")
    args = ap.parse_args()
    seconds = 5.0 if args.quick else args.seconds
    env = {"COLORTERM": "truecolor"}
    if args.ao:
        return ao_runs(args.ao, seconds, env)
    configs = [("seed, truecolor", SEED, "truecolor"),
               ("close-up sphere, truecolor", CLOSE_UP, "truecolor"),
               ("seed, 256 colours", SEED, "256")]
    print(f"termphong viewer, {COLS}x{ROWS} pty, panel hidden, {seconds:g} s per run, "
          f"{os.cpu_count()} CPUs")
    for name, scene, colors in configs:
        s = run(scene, seconds, colors, env)
        naive = naive_bytes_per_frame(colors)
        print(f"\n{name}:")
        print(f"  fps {s['fps']:.1f} ({s['frames']} frames in {s['seconds']:.1f} s), "
              f"render {s['render_ms']:.2f} ms, encode {s['encode_ms']:.2f} ms (medians)")
        print(f"  CPU {100 * s['cpu_seconds'] / s['wall']:.0f}% of one core over the whole "
              f"run incl. start-up ({s['cpu_seconds']:.1f} s in {s['wall']:.1f} s)")
        print(f"  bytes/frame {s['bytes_per_frame']:,} = "
              f"{s['bytes_per_frame'] / naive:.1%} of a naive repaint ({naive:,})")
        print(f"  peak RSS {s['rss_mb']:.0f} MB, exit status {s['status']}")
    lat = key_latency(env)
    if lat:
        print(f"\nkey press to changed frame: median {statistics.median(lat):.0f} ms, "
              f"max {max(lat):.0f} ms over {len(lat)} presses")
    else:
        print("\nkey press to changed frame: no frame seen")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
