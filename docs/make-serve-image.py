"""Make docs/serve.png: `termphong serve` in Debian's Chromium (headless, through Playwright),
the seed scene with the side panel open (run from the repository root).

    python docs/make-serve-image.py
"""

from __future__ import annotations

import io
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1280, "height": 720}
FONT_SIZE = 10  # textual-serve's ?fontsize= (16 by default): more, smaller half-block pixels


def _until(check, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while not (value := check()):
        if time.monotonic() > deadline:
            raise SystemExit(f"timed out waiting for {what}")
        time.sleep(0.25)
    return value


def main() -> int:
    from playwright.sync_api import sync_playwright

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen([sys.executable, "-m", "termphong", "serve", "seed", "--port",
                               str(port)], stdout=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/"

    def up() -> bool:
        try:
            return urllib.request.urlopen(url, timeout=5).status == 200
        except OSError:
            return False

    try:
        _until(up, 60, "the server")
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(f"{url}?fontsize={FONT_SIZE}")

            def shot() -> Image.Image:
                return Image.open(io.BytesIO(page.screenshot())).convert("RGB")

            def drawn() -> bool:  # the sphere, not the "loading shading kernels" line
                centre = np.asarray(shot())[200:500, 300:700].reshape(-1, 3)
                return len(np.unique(centre, axis=0)) > 100

            _until(drawn, 180, "the first frame")
            page.locator(".xterm-helper-textarea").focus()  # xterm.js reads keys there
            page.keyboard.press("p")  # paused: a still picture, and the panel's change shows
            page.wait_for_timeout(1000)
            before = np.asarray(shot())[:600, -300:]
            page.keyboard.press("F2")  # the side panel

            def panel() -> bool:  # the right-hand columns are the panel's now
                return (np.asarray(shot())[:600, -300:] != before).any(axis=2).mean() > 0.5

            _until(panel, 60, "the side panel")
            page.wait_for_timeout(1000)  # its sliders' first paint
            shot().save(HERE / "serve.png", optimize=True)
            browser.close()
    finally:
        server.terminate()
        server.wait(30)
    print(HERE / "serve.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
