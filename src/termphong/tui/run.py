"""`run_viewer(args)`: what `termphong [SCENE]` runs. Checks the terminal, then runs the app.

Returns the exit status: 0 done, 2 bad input or no usable terminal. With --exit-after, prints
the DESIGN.md JSON stats line to stderr once the terminal is restored.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

import termphong
from termphong.scene import SceneError

NOT_A_TERMINAL = ("termphong: {reason}. The viewer needs a full-screen terminal; to write an "
                  "image instead use: termphong render {scene} -o frame.png")


def _error(message: str) -> int:
    print(f"termphong: {message}" if not message.startswith("termphong") else message,
          file=sys.stderr)
    return 2


def _size(text: str | tuple[int, int]) -> tuple[int, int]:
    """'WxH' (or an already parsed (w, h)) as a checked pair."""
    if isinstance(text, tuple):
        w, h = text
        text = f"{w}x{h}"
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise SceneError(f"--export-size: expected WxH such as 1920x1080, found {text!r}") from None
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise SceneError(f"--export-size: {w}x{h} is outside 1x1 .. 16384x16384")
    return w, h


def _counting_driver() -> type:
    """Textual's LinuxDriver, counting the bytes it writes to the terminal (for the stats)."""
    from textual.drivers.linux_driver import LinuxDriver

    class CountingDriver(LinuxDriver):
        written = 0

        def write(self, data: str) -> None:
            CountingDriver.written += len(data.encode("utf-8", "replace"))
            super().write(data)

    return CountingDriver


def run_viewer(args: Any) -> int:
    """Run the viewer for an argparse Namespace (see cli.py); returns the exit status."""
    from termphong.terminal.colors import DUMB, detect_color_mode

    opt = vars(args)
    try:
        path = opt.get("scene") or Path(termphong.__file__).parent / "scenes" / "seed.toml"
        scene = termphong.load_scene(path)
        export_size = _size(opt.get("export_size") or "1920x1080")
        bits = opt.get("quality") or 8
        if not 4 <= bits <= 8:
            raise SceneError(f"--quality: bits per channel must be 4..8, found {bits}")
        fps = opt.get("fps") or 60.0
        if not 0 < fps <= 1000:
            raise SceneError(f"--fps: expected a rate in (0, 1000], found {fps}")
        mode, reason = detect_color_mode(os.environ, opt.get("colors") or "auto",
                                         sys.stdout.isatty())
    except (SceneError, ValueError) as exc:
        return _error(str(exc))
    if mode == DUMB:
        return _error(NOT_A_TERMINAL.format(reason=reason, scene=opt.get("scene") or "SCENE"))
    from termphong.plugins import UnknownShader, get_shader

    shader = opt.get("shader")
    try:
        get_shader(shader or scene.shader)
    except UnknownShader as exc:
        return _error(str(exc))

    from termphong.tui.app import TermphongApp

    driver = _counting_driver()
    app = TermphongApp(
        scene, shader=shader, color_mode=mode, color_reason=reason, bits=bits, fps=fps,
        exit_after=opt.get("exit_after"), export_dir=opt.get("export_dir") or ".",
        export_size=export_size, tty_fd=sys.stdout.fileno(), driver_class=driver,
    )
    status = app.run()
    if opt.get("exit_after") is not None:
        stats = app.stats.summary(driver.written, app.stopped_at)
        print(json.dumps(stats), file=sys.stderr)
    return int(status or 0) if app.return_code in (None, 0) else int(app.return_code)
