"""Benchmark the pixel presenters in a pseudo-terminal: fps and bytes/s at 960x640.

Runs `termphong seed --graphics P --exit-after S` on a 120x42 pty whose cells are 8x16 pixels
(the view: 120x40 cells, 960x640 pixels), drains the output as fast as a terminal would, and
reads the app's own JSON stats line. kitty runs twice: as on kitty's own machine (pixels by
temporary file, which this side deletes as kitty would) and as over SSH (inline, zlib; the
SSH frame cap of 30 fps applies). Half-blocks on the same pty, for comparison.

Run: python benchmarks/bench_pixels.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import re
import sys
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


def run(graphics: str, env: dict, seconds: float) -> dict:
    boot = ("import fcntl, os, struct, sys, termios; "
            f"fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack('HHHH', {ROWS}, {COLS}, "
            f"{COLS * CELL[0]}, {ROWS * CELL[1]})); "
            "os.execv(sys.executable, [sys.executable] + sys.argv[1:])")
    argv = [sys.executable, "-c", boot, "-m", "termphong", "seed", "--graphics", graphics,
            "--exit-after", str(seconds)]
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    print(f"{'presenter':<26} {'resolution':>10} {'fps':>6} {'render ms':>9} "
          f"{'encode ms':>9} {'MB/s':>7} {'KB/frame':>9}")
    for name, (graphics, env) in CASES.items():
        s = run(graphics, env, args.seconds)
        print(f"{name:<26} {s['resolution']:>10} {s['fps']:>6.1f} {s['render_ms']:>9.1f} "
              f"{s['encode_ms']:>9.1f} {s['bytes_per_s'] / 1e6:>7.2f} "
              f"{s['bytes_per_frame'] / 1e3:>9.1f}")


if __name__ == "__main__":
    main()
