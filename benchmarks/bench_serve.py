"""Frames per second of `termphong serve` in real browser tabs: the seed scene (spinning) in
Debian's Chromium (headless, through Playwright) at 160x50 cells, one tab and then four at once.

Two measures of each tab: in the page, animation frames (requestAnimationFrame) in which
xterm.js was handed screen data, and the viewer's own stats line (--exit-after: frames the link
meter let through, bytes per frame), which textual-serve prints when the viewer ends.
`--client raw` replaces the browser with websocket clients that answer at once (what the
server side alone can send, the browser's drawing left out).

    python benchmarks/bench_serve.py [--seconds 15] [--tabs 1 4] [--scene seed] [--client raw]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
CELL = (9, 19)  # xterm.js cell in CSS pixels at textual-serve's font size 16 (measured)
COLS, ROWS = 160, 50
WARM = 5.0  # seconds after a tab's first frame before counting (the first frames compile)

# Counts, in the page, the binary websocket messages (textual-serve sends each batch of screen
# output as one, and textual.js hands it to xterm.js) and the animation frames that had some.
COUNTER = """
window.__msgs = 0; window.__bytes = 0; window.__frames = 0; let fresh = false;
const Socket = window.WebSocket;
window.WebSocket = class extends Socket {
  constructor(...args) {
    super(...args);
    this.addEventListener("message", (e) => {
      if (typeof e.data !== "string") {
        window.__msgs++; window.__bytes += e.data.byteLength; fresh = true;
      }
    });
  }
};
function tick() { if (fresh) { window.__frames++; fresh = false; } requestAnimationFrame(tick); }
requestAnimationFrame(tick);
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(scene: str, tabs: int, log: Path) -> tuple[subprocess.Popen, str]:
    """The server of `termphong serve`, its viewers run with --exit-after (never reached: a
    closed tab ends them) so that each prints its stats line as it ends."""
    port = free_port()
    code = ("import sys; from termphong.cli.serve import viewer_command, viewer_server; "
            "from termphong.scene import load_scene; "
            f"s = load_scene({scene!r}); "
            f"viewer_server(viewer_command(str(s.path)) + ' --exit-after 3600', "
            f"'127.0.0.1', {port}, {tabs}).serve()")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=log.open("w"),
                            stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}/"
    deadline = time.monotonic() + 60
    while True:
        try:
            urllib.request.urlopen(url, timeout=5)
            return proc, url
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"the server did not start:\n{log.read_text()}") from None
            time.sleep(0.2)


def cpu_seconds(match) -> dict[str, float]:
    """User + system CPU seconds of the processes whose command line `match`es, by kind."""
    tick = os.sysconf("SC_CLK_TCK")
    used: dict[str, float] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        kind = match(cmd)
        if kind:
            used[kind] = used.get(kind, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return used


def _kind(cmd: str) -> str | None:
    if "-m termphong" in cmd and "--exit-after 3600" in cmd:
        return "viewers"
    if "chromium" in cmd:
        return "chromium"
    if "viewer_server(" in cmd:
        return "server"
    return None


def measure(browsers: list, url: str, tabs: int, seconds: float) -> tuple[list[dict], dict]:
    """Open `tabs` tabs at once (round robin over `browsers`); count each one's frames over
    `seconds` once all are warm."""
    pages = []
    for i in range(tabs):
        context = browsers[i % len(browsers)].new_context(
            viewport={"width": COLS * CELL[0], "height": ROWS * CELL[1]})
        context.add_init_script(COUNTER)
        page = context.new_page()
        sizes: list[str] = []
        page.on("websocket", lambda ws, sizes=sizes: sizes.append(ws.url))
        page.goto(url)
        pages.append((page, sizes))
    first = pages[0][0]
    deadline = time.monotonic() + 240
    # warm: every tab is receiving frames (its kernels are loaded); then WARM seconds more
    while not all(p.evaluate("window.__frames") > 30 for p, _ in pages):
        if time.monotonic() > deadline:
            raise SystemExit("the tabs did not start drawing within 240 s")
        first.wait_for_timeout(250)
    first.wait_for_timeout(WARM * 1000)
    cpu0, t0 = cpu_seconds(_kind), time.monotonic()
    before = [p.evaluate("[window.__frames, window.__msgs, window.__bytes, performance.now()]")
              for p, _ in pages]
    first.wait_for_timeout(seconds * 1000)
    after = [p.evaluate("[window.__frames, window.__msgs, window.__bytes, performance.now()]")
             for p, _ in pages]
    cpu1, t1 = cpu_seconds(_kind), time.monotonic()
    cores = {k: round((cpu1.get(k, 0.0) - cpu0.get(k, 0.0)) / (t1 - t0), 2) for k in cpu1}
    results = []
    for (_, sizes), b, a in zip(pages, before, after, strict=True):
        dt = (a[3] - b[3]) / 1000
        size = re.search(r"width=(\d+)&height=(\d+)", sizes[0] if sizes else "")
        results.append({"cells": f"{size[1]}x{size[2]}" if size else "?",
                        "fps": round((a[0] - b[0]) / dt, 1),
                        "messages_per_s": round((a[1] - b[1]) / dt, 1),
                        "kb_per_s": round((a[2] - b[2]) / dt / 1000, 1)})
    for page, _ in pages:
        page.context.close()
    return results, cores


def measure_raw(url: str, tabs: int, seconds: float) -> tuple[list[dict], dict]:
    """`tabs` websocket clients of 160x50 cells that take every message at once and answer
    the viewer's receipt queries (tui/browser.ASK) as xterm.js would."""
    import asyncio

    import aiohttp

    ws_url = url.replace("http:", "ws:") + f"ws?width={COLS}&height={ROWS}"
    counts = [[0, 0] for _ in range(tabs)]  # messages, bytes

    async def client(i: int, session, stop: asyncio.Event) -> None:
        async with session.ws_connect(ws_url) as ws:
            while not stop.is_set():
                msg = await ws.receive()
                if msg.type != aiohttp.WSMsgType.BINARY:
                    if msg.type in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED):
                        return
                    continue
                counts[i][0] += 1
                counts[i][1] += len(msg.data)
                for _ in range(msg.data.count(b"\x1b[6n")):
                    await ws.send_json(["stdin", "\x1b[1;1R"])

    async def run() -> tuple[list, list, dict, float]:
        stop = asyncio.Event()
        async with aiohttp.ClientSession() as session:
            tasks = [asyncio.create_task(client(i, session, stop)) for i in range(tabs)]
            deadline = time.monotonic() + 240
            while not all(c[0] > 100 for c in counts):  # every viewer is drawing
                if time.monotonic() > deadline:
                    raise SystemExit("the viewers did not start drawing within 240 s")
                await asyncio.sleep(0.25)
            await asyncio.sleep(WARM)
            before, cpu0, t0 = [list(c) for c in counts], cpu_seconds(_kind), time.monotonic()
            await asyncio.sleep(seconds)
            after, cpu1, t1 = [list(c) for c in counts], cpu_seconds(_kind), time.monotonic()
            stop.set()
            for t in tasks:
                t.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
        cores = {k: round((cpu1.get(k, 0.0) - cpu0.get(k, 0.0)) / (t1 - t0), 2) for k in cpu1}
        return before, after, cores, t1 - t0

    before, after, cores, dt = asyncio.run(run())
    return [{"cells": f"{COLS}x{ROWS}", "fps": round((a[0] - b[0]) / dt, 1),
             "messages_per_s": round((a[0] - b[0]) / dt, 1),
             "kb_per_s": round((a[1] - b[1]) / dt / 1000, 1)}
            for b, a in zip(before, after, strict=True)], cores


def viewer_stats(log: Path) -> list[dict]:
    """The stats lines the viewers printed (through textual-serve) when they quit."""
    stats = []
    for line in log.read_text(errors="replace").splitlines():
        line = line.strip()
        if line.startswith("{") and '"fps"' in line:
            stats.append(json.loads(line))
    return stats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=15.0)
    parser.add_argument("--tabs", type=int, nargs="+", default=[1, 4])
    parser.add_argument("--scene", default="seed")
    parser.add_argument("--client", choices=("chromium", "raw"), default="chromium")
    parser.add_argument("--browsers", type=int, default=1,
                        help="Chromium instances the tabs are spread over (default 1)")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}, client: {args.client}", flush=True)
    with contextlib.ExitStack() as stack:
        tmp = stack.enter_context(tempfile.TemporaryDirectory())
        browsers = []
        if args.client == "chromium":  # its sync API runs an event loop in this thread
            from playwright.sync_api import sync_playwright

            p = stack.enter_context(sync_playwright())
            browsers = [p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
                        for _ in range(args.browsers)]
        for tabs in args.tabs:
            log = Path(tmp) / f"serve-{tabs}.log"
            proc, url = start_server(args.scene, tabs, log)
            try:
                results, cores = (measure(browsers, url, tabs, args.seconds) if browsers else
                                  measure_raw(url, tabs, args.seconds))
                deadline = time.monotonic() + 120  # closed tabs end their viewers
                while len(viewer_stats(log)) < tabs and time.monotonic() < deadline:
                    time.sleep(0.5)
            finally:
                proc.terminate()
                proc.wait(30)
            for i, r in enumerate(results):
                print(f"tabs={tabs} tab={i + 1} cells={r['cells']} page_fps={r['fps']} "
                      f"messages/s={r['messages_per_s']} KB/s={r['kb_per_s']}", flush=True)
            # each viewer's own count over its whole session (start-up included), in the
            # order they ended
            for s in viewer_stats(log):
                print(f"tabs={tabs} viewer fps={s['fps']} frames={s['frames']} "
                      f"seconds={s['seconds']} bytes/frame={s['bytes_per_frame']} "
                      f"render_ms={s['render_ms']}", flush=True)
            print(f"tabs={tabs} cores busy while counting: {cores}; load average "
                  f"{os.getloadavg()[0]:.2f}", flush=True)
        for browser in browsers:
            browser.close()


if __name__ == "__main__":
    main()
