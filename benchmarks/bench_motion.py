"""Benchmark "cheap while moving, exact when still" on a big scan, in the real viewer.

The mesh is bench_lod's: the test bunny subdivided twice (1,111,216 triangles, binary PLY in a
temporary folder), its detail chain built first into a temporary cache. `termphong MESH` (the
default scene of a mesh file: nothing spins) runs on a 200x60 pty, its output drained as fast
as a terminal would take it, while the input moves the camera:

- `key`: an arrow key "held" (a press every 33 ms, a terminal's key repeat) for the whole run:
  the viewer's own JSON stats line gives the fps and the median triangles drawn;
- `drag`: the same with a mouse drag (SGR mouse reports, a step every 16 ms);
- `kitty`: the key held, kitty graphics at 960x640 (a pty whose cells are 8x16 pixels);
- `release`: the key held for 3 s, then nothing: the last frame's triangles (the exact frame)
  and the bytes per second sent from 1 s to 3 s after the last key.

Run: python benchmarks/bench_motion.py [--seconds 8] [--runs 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_lod import big_bunny, open_seconds  # noqa: E402
from bench_pixels import KittyDrain  # noqa: E402
from bench_viewer import _stats_line  # noqa: E402

from ptyterm import DrainSession, child_env  # noqa: E402

COLS, ROWS = 200, 60
KITTY_COLS, KITTY_ROWS, CELL = 120, 42, (8, 16)  # a 960x640 view
RIGHT = "\x1b[C"


def _argv(mesh: Path, seconds: float, *args: str, pixels: tuple[int, int] | None = None
          ) -> list[str]:
    """The viewer on `mesh`; with `pixels`, started by a child that gives its pty that size."""
    tail = ["-m", "termphong", str(mesh), "--exit-after", str(seconds), *args]
    if pixels is None:
        return [sys.executable, *tail]
    boot = ("import fcntl, os, struct, sys, termios; "
            f"fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack('HHHH', {KITTY_ROWS}, "
            f"{KITTY_COLS}, {pixels[0]}, {pixels[1]})); "
            "os.execv(sys.executable, [sys.executable] + sys.argv[1:])")
    return [sys.executable, "-c", boot, *tail]


def _first_frame(session: DrainSession, timeout: float = 300.0) -> None:
    """Until the first frame is on its way: 50 KB of half-blocks, or a kitty image."""
    end = time.monotonic() + timeout
    while (session.bytes_received < 50_000 and b"\x1b_Ga=T" not in session.raw()
           and time.monotonic() < end):
        time.sleep(0.05)


def _hold(session: DrainSession, step, period: float, until: float) -> None:
    """Send `step(i)` every `period` seconds until monotonic `until` or the child exits."""
    i = 0
    while time.monotonic() < until and session.proc.poll() is None:
        try:
            session.send(step(i))
        except OSError:
            return
        i += 1
        time.sleep(period)


def _drag(i: int) -> str:
    x = 40 + i % 100  # sweeps right across the view, then jumps back
    press = "\x1b[<0;40;20M" if i == 0 else ""
    return press + f"\x1b[<32;{x};20M"


def held(mesh: Path, seconds: float, env: dict, how: str) -> dict:
    """The viewer while the camera moves the whole time: its stats line."""
    if how == "kitty":
        pixels = (KITTY_COLS * CELL[0], KITTY_ROWS * CELL[1])
        argv = _argv(mesh, seconds, "--graphics", "kitty", pixels=pixels)
        session: DrainSession = KittyDrain(argv, KITTY_COLS, KITTY_ROWS,
                                           env=child_env({"KITTY_WINDOW_ID": "1", **env}))
    else:
        session = DrainSession(_argv(mesh, seconds, "--colors", "truecolor"), COLS, ROWS,
                               env=child_env(env))
    try:
        _first_frame(session)
        step, period = (_drag, 0.016) if how == "drag" else ((lambda i: RIGHT), 0.033)
        _hold(session, step, period, time.monotonic() + seconds + 60)
        session.wait_exit(120)
        return _stats_line(session.raw())
    finally:
        session.close()


def release(mesh: Path, env: dict) -> dict:
    """Keys for 3 s, then none: the exact frame's triangles and the bytes sent afterwards."""
    session = DrainSession(_argv(mesh, 7.0, "--colors", "truecolor"), COLS, ROWS,
                           env=child_env(env))
    try:
        _first_frame(session)
        keys = threading.Thread(target=_hold, args=(session, lambda i: RIGHT, 0.033,
                                                     time.monotonic() + 3.0))
        keys.start()
        keys.join()
        last_key = time.monotonic()
        session.wait_exit(120)
        stats = _stats_line(session.raw())
        stats["bytes_per_s_after_1s"] = round(session.byte_rate(last_key + 1.0, last_key + 3.0))
        bursts = [t for t, n in session.chunks() if t > last_key and n > 2048]
        stats["exact_after_s"] = round(bursts[-1] - last_key, 3) if bursts else None
        return stats
    finally:
        session.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--runs", type=int, default=3, help="viewer runs of each (median)")
    parser.add_argument("--only", choices=("key", "drag", "kitty", "release"),
                        help="measure one case")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        env = {"TERMPHONG_CACHE_DIR": str(folder / "cache"), "COLORTERM": "truecolor",
               "SSH_CONNECTION": None}
        mesh = big_bunny(folder)
        open_seconds(mesh, {**os.environ, "TERMPHONG_CACHE_DIR": env["TERMPHONG_CACHE_DIR"]})
        for how in [h for h in ("key", "drag", "kitty") if args.only in (None, h)]:
            runs = [held(mesh, args.seconds, env, how) for _ in range(args.runs)]
            fps = statistics.median(r["fps"] for r in runs)
            tri = statistics.median(r["triangles"] for r in runs)
            print(f"{how:>6} held: {fps:5.1f} fps (runs {', '.join(str(r['fps']) for r in runs)}),"
                  f" median {tri:,.0f} triangles drawn, {runs[0]['resolution']}")
        for _ in range(args.runs if args.only in (None, "release") else 0):
            r = release(mesh, env)
            print(f"release: last frame {r['triangles_last']:,} triangles, its last burst "
                  f"{r['exact_after_s']} s after the last key; "
                  f"{r['bytes_per_s_after_1s']} bytes/s from 1 s to 3 s after it")


if __name__ == "__main__":
    main()
