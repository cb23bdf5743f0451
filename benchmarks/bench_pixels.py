"""Benchmark the pixel presenters in a pseudo-terminal: fps and bytes/s at 960x640.

Runs `termphong seed --graphics P --exit-after S` on a 120x42 pty whose cells are 8x16 pixels
(the view: 120x40 cells, 960x640 pixels), drains the output as fast as a terminal would, and
reads the app's own JSON stats line. kitty runs twice: as on kitty's own machine (pixels by
temporary file, which this side deletes as kitty would) and as over SSH (inline, zlib; the
SSH frame cap of 30 fps applies). Half-blocks on the same pty, for comparison.

Then the key-to-changed-frame latency of kitty on the same machine (t=t): the scene paused (so
that every image that follows a key is the key's doing; the presenter sends an image only when
the frame differs from the last one), an arrow key is sent, and the time runs until the pty
has delivered the whole next kitty transmission (the issue's goal: at most 60 ms).

Run: python benchmarks/bench_pixels.py [--seconds 10] [--keys 20]
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import re
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from ptyterm import DrainSession, child_env  # noqa: E402

COLS, ROWS, CELL = 120, 42, (8, 16)
FILE_PAYLOAD = re.compile(rb"t=t;([A-Za-z0-9+/=]+)\x1b\\")
CASES = {
    "kitty (local, t=t)": ("kitty", {"KITTY_WINDOW_ID": "1", "SSH_CONNECTION": None}),
    "kitty (SSH, inline zlib)": ("kitty", {"KITTY_WINDOW_ID": None,
                                           "SSH_CONNECTION": "127.0.0.1 1 127.0.0.1 22"}),
    "sixel": ("sixel", {"SSH_CONNECTION": None}),
    "half-blocks": ("halfblocks", {"SSH_CONNECTION": None}),
}


class KittyDrain(DrainSession):
    """Drains, and deletes the temporary files of t=t transmissions as kitty would."""

    def _ingest(self, data: bytes) -> None:
        super()._ingest(data)
        self._tail = getattr(self, "_tail", b"")[-512:] + data
        for m in FILE_PAYLOAD.finditer(self._tail):
            path = base64.b64decode(m.group(1)).decode()
            if "tty-graphics-protocol" in path and os.path.exists(path):
                os.unlink(path)
        self._tail = self._tail[-200:]


def _argv(*args: str) -> list[str]:
    """The viewer, started by a child that first gives its pty a pixel size."""
    boot = ("import fcntl, os, struct, sys, termios; "
            f"fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack('HHHH', {ROWS}, {COLS}, "
            f"{COLS * CELL[0]}, {ROWS * CELL[1]})); "
            "os.execv(sys.executable, [sys.executable] + sys.argv[1:])")
    return [sys.executable, "-c", boot, "-m", "termphong", "seed", *args]


def run(graphics: str, env: dict, seconds: float) -> dict:
    argv = _argv("--graphics", graphics, "--exit-after", str(seconds))
    session = KittyDrain(argv, COLS, ROWS, env=child_env({"COLORTERM": "truecolor", **env}))
    try:
        session.wait_exit(seconds + 120)
        raw = session.raw().decode("utf-8", "replace")
    finally:
        session.close()
    found = re.findall(r'\{"frames"[^{}]*\}', raw)
    if not found:
        raise RuntimeError(f"{graphics}: the viewer printed no stats line")
    stats = json.loads(found[-1])
    stats["bytes_per_s"] = round(stats["bytes"] / max(stats["seconds"], 1e-9))
    return stats


TRANSMIT_END = re.compile(rb"\x1b_Ga=T[^\x1b]*\x1b\\")  # t=t: one APC per image


def _wait(session: DrainSession, predicate, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        found = predicate()
        if found:
            return found
        time.sleep(0.005)  # a benchmark's poll; the times come from the reader's chunks
    raise RuntimeError(f"no {what} within {timeout} s")


def _arrival(session: DrainSession, offset: int) -> float:
    """When the pty delivered the byte at `offset` (monotonic time of its read)."""
    total = 0
    for at, n in session.chunks():
        total += n
        if total > offset:
            return at
    return time.monotonic()


def _quiet(session: DrainSession, seconds: float) -> None:
    _wait(session, lambda: time.monotonic() - session.chunks()[-1][0] >= seconds, 60,
          f"{seconds} s of quiet")


def key_latency(keys: int) -> list[float]:
    """Milliseconds from an arrow key to the end of the next kitty image, `keys` times."""
    env = child_env({"COLORTERM": "truecolor", "KITTY_WINDOW_ID": "1", "SSH_CONNECTION": None})
    session = KittyDrain(_argv("--graphics", "kitty"), COLS, ROWS, env=env)
    out = []
    try:
        _wait(session, lambda: TRANSMIT_END.search(session.raw()), 120, "first kitty image")
        session.send("p")
        _quiet(session, 1.0)
        for i in range(keys):
            mark = len(session.raw())
            sent = time.monotonic()
            session.send_key("left" if i % 2 else "right")
            m = _wait(session, lambda mark=mark: TRANSMIT_END.search(session.raw_since(mark)), 10,
                      "kitty image after a key")
            out.append((_arrival(session, mark + m.end() - 1) - sent) * 1e3)
            _quiet(session, 0.3)
        session.send("q")
        session.wait_exit(20)
    finally:
        session.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--keys", type=int, default=20, help="arrow keys for the latency")
    parser.add_argument("--latency-only", action="store_true")
    args = parser.parse_args()
    if not args.latency_only:
        throughput(args.seconds)
    ms = key_latency(args.keys)
    print(f"kitty (local, t=t), paused: key to changed frame {statistics.median(ms):.1f} ms "
          f"median, {max(ms):.1f} ms max over {len(ms)} keys (goal: at most 60 ms)")


def throughput(seconds: float) -> None:
    print(f"{'presenter':<26} {'resolution':>10} {'fps':>6} {'render ms':>9} "
          f"{'encode ms':>9} {'MB/s':>7} {'KB/frame':>9}")
    for name, (graphics, env) in CASES.items():
        s = run(graphics, env, seconds)
        print(f"{name:<26} {s['resolution']:>10} {s['fps']:>6.1f} {s['render_ms']:>9.1f} "
              f"{s['encode_ms']:>9.1f} {s['bytes_per_s'] / 1e6:>7.2f} "
              f"{s['bytes_per_frame'] / 1e3:>9.1f}")


if __name__ == "__main__":
    main()
