"""The viewer through a real SSH loopback session (issue 5): bytes/s, fps, idle bytes, latency.

    python benchmarks/bench_ssh.py [--seconds 8] [--cols 120 --rows 40]

Starts a throw-away sshd on 127.0.0.1 (tests/sshbox.py) and runs ``termphong`` (seed scene,
spinning) through ``ssh -tt`` on a pty decoded by pyte (tests/ptyterm.py), using the SSH
defaults (no --fps: the viewer picks its SSH cap). For each colour mode and ``--quality``:

* bytes/s: what arrived at the local terminal, from the pty reads (``chunks()``), from 1 s
  after the first frame to the viewer's exit;
* fps: from the viewer's ``--exit-after`` JSON line (stderr merges into the pty through ssh);

then a paused scene's bytes/s (goal 0) and key-press to updated frame latency while spinning
(``c`` turns on compare mode, whose divider colour is easy to find in the byte stream;
goal under 100 ms).
Goals: at most 1 MB/s at 30 fps in truecolor, at most 300 KB/s in 256 colours.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from ptyterm import DrainSession, TermSession  # noqa: E402
from sshbox import SSHServer, skip_reason  # noqa: E402
from test_ssh_viewer import (  # noqa: E402
    START_TIMEOUT,
    stats_line,
    viewer_argv,
    viewer_missing,
    wait_view,
    warm_kernels,
)

GOALS = {"truecolor": 1_000_000, "256": 300_000}


def _env(mode: str) -> tuple[dict[str, str], str]:
    return ({"COLORTERM": "truecolor"}, "xterm-256color") if mode == "truecolor" \
        else ({}, "xterm-256color")


def spinning(srv: SSHServer, mode: str, quality: int, seconds: float, cols: int,
             rows: int) -> dict:
    env, term = _env(mode)
    s = srv.session(viewer_argv("--colors", mode, "--quality", str(quality), "--exit-after",
                                str(seconds)), cols, rows, env=env, term=term)
    try:
        wait_view(s, START_TIMEOUT, what="the first frame")
        t0 = time.monotonic() + 1.0
        s.wait_exit(seconds + 30)
        stats = stats_line(s.raw()) or {}
        # bytes up to the last read before the exit (the restore and JSON line are tiny)
        end = max(t for t, _ in s.chunks())
        return {"rate": s.byte_rate(t0, end), "fps": stats.get("fps", float("nan")),
                "bytes_per_frame": stats.get("bytes_per_frame", 0)}
    finally:
        s.close()


def paused_rate(srv: SSHServer, cols: int, rows: int) -> float:
    env, term = _env("truecolor")
    s = srv.session(viewer_argv("--colors", "truecolor"), cols, rows, env=env, term=term,
                    session_class=DrainSession)
    try:
        _wait_first_frame(s)
        s.send("p")
        _wait_quiet(s, quiet=0.6)
        time.sleep(1.5)  # the status bar settles
        t0 = time.monotonic()
        time.sleep(4.0)
        rate = s.byte_rate(t0, time.monotonic())
        s.send("q")
        s.wait_exit(20.0)
        return rate
    finally:
        s.close()


def _wait_first_frame(s: TermSession) -> None:
    s.wait_for(lambda ss: b"\xe2\x96\x80" in ss.raw_since(0), START_TIMEOUT,
               what="the first frame")  # the first half-block cell


def _wait_quiet(s: TermSession, quiet: float, timeout: float = 20.0) -> None:
    """Until no byte has arrived for `quiet` seconds (on the raw stream, not a decoded one)."""
    deadline = time.monotonic() + timeout
    last, since = s.bytes_received, time.monotonic()
    while time.monotonic() < deadline:
        time.sleep(0.05)
        now = s.bytes_received
        if now != last:
            last, since = now, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return


#: The divider (24, 24, 24) drawn as a full block beside the seed scene's background
#: (51, 76, 76), as Textual writes it: no cell of the spinning scene alone looks like this.
MARKER = b"38;2;24;24;24;48;2;51;76;76m\xe2\x96\x88"


def _arrival(s: TermSession, offset: int, index: int) -> float:
    """Monotonic time of the pty read that delivered byte ``offset + index``."""
    seen = 0
    for t, n in s.chunks():
        seen += n
        if seen > offset + index:
            return t
    return time.monotonic()


def latency(srv: SSHServer, cols: int, rows: int, presses: int = 8) -> list[float]:
    """Seconds from pressing c to the bytes of the compare divider arriving at the terminal.

    Timed on the raw byte stream (the pty reads), not on pyte's decoded screen, which can lag
    behind a fast stream. Only the "compare on" presses are timed.
    """
    env, term = _env("truecolor")
    # Only record the bytes: a decoding reader is slower than the link and would throttle it.
    s = srv.session(viewer_argv("--colors", "truecolor"), cols, rows, env=env, term=term,
                    session_class=DrainSession)
    out = []
    try:
        _wait_first_frame(s)
        time.sleep(1.0)
        for _ in range(presses):
            offset = s.bytes_received
            t0 = time.monotonic()
            s.send("c")
            index = s.wait_for(lambda ss, at=offset: ss.raw_since(at).find(MARKER) + 1, 10.0,
                               interval=0.002, what="the compare divider") - 1
            out.append(_arrival(s, offset, index) - t0)
            time.sleep(0.3)
            s.send("c")  # compare off again, and let the stream settle
            time.sleep(1.0)
        s.send("q")
        s.wait_exit(20.0)
        return out
    finally:
        s.close()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=8.0, help="--exit-after per run")
    p.add_argument("--cols", type=int, default=120)
    p.add_argument("--rows", type=int, default=40)
    args = p.parse_args(argv)
    reason = viewer_missing() or skip_reason()
    if reason:
        print(f"bench_ssh: cannot run: {reason}")
        return 0
    warm_kernels()
    cols, rows = args.cols, args.rows
    print(f"termphong over SSH loopback, {cols}x{rows}, seed scene spinning, SSH defaults")
    print(f"{'mode':<10} {'quality':>7} {'fps':>6} {'KB/s':>8} {'B/frame':>8}  goal")
    with SSHServer() as srv:
        for mode in ("truecolor", "256"):
            for quality in (8, 6, 5, 4):
                r = spinning(srv, mode, quality, args.seconds, cols, rows)
                ok = "ok" if r["rate"] <= GOALS[mode] else "OVER"
                print(f"{mode:<10} {quality:>7} {r['fps']:>6.1f} {r['rate'] / 1000:>8.1f} "
                      f"{r['bytes_per_frame']:>8}  <= {GOALS[mode] / 1000:.0f} KB/s {ok}",
                      flush=True)
        idle = paused_rate(srv, cols, rows)
        print(f"paused scene: {idle:.0f} bytes/s (goal 0) {'ok' if idle == 0 else 'OVER'}")
        lat = latency(srv, cols, rows)
        med, worst = statistics.median(lat) * 1000, max(lat) * 1000
        print(f"key press (c) to updated frame: median {med:.0f} ms, max {worst:.0f} ms "
              f"over {len(lat)} presses (goal < 100 ms) {'ok' if worst < 100 else 'OVER'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
