"""`run_viewer(args)`: what `termphong [SCENE]` runs. It checks the input and the terminal
before Textual takes the terminal, so a mistake is one line on a normal screen. It returns
the exit status (docs/cli.md: 0, 2 bad input or no usable terminal, 128 + N ended by signal
N) and, with --exit-after, prints the JSON stats line once the terminal is restored.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
from functools import partial
from pathlib import Path
from typing import Any

from termphong.cli.args import UsageError, shader_for
from termphong.scene import SceneError, default_scene, load_scene
from termphong.terminal.link import (
    LinkMeter,
    MeteredFile,
    default_budget,
    default_fps,
    default_quality,
)
from termphong.tui import browser
from termphong.tui.options import ViewerOptions
from termphong.util.text import safe_text

MAX_EXPORT_SIDE = 16384  # pixels a side of the viewer's --export-size
NOT_A_TERMINAL = ("termphong: {reason}. The viewer needs a full-screen terminal; to write an "
                  "image instead use: termphong render {scene} -o frame.png")


def _error(message: str) -> int:
    message = safe_text(message)  # it may quote a file or a plugin
    print(f"termphong: {message}" if not message.startswith("termphong") else message,
          file=sys.stderr)
    return 2


def _export_size(size: tuple[int, int]) -> tuple[int, int]:
    """--export-size as the command line parsed it, within what the viewer exports."""
    w, h = size
    if not (1 <= w <= MAX_EXPORT_SIDE and 1 <= h <= MAX_EXPORT_SIDE):
        raise SceneError(f"--export-size: {w}x{h} is outside 1x1 .. "
                         f"{MAX_EXPORT_SIDE}x{MAX_EXPORT_SIDE}")
    return w, h


def _metered_driver(meter: LinkMeter, typed: bytes = b"") -> type:
    """Textual's LinuxDriver, its output metered for the link policy and the stats, its input
    starting with the keys ``typed`` while the start-up probe held the terminal.

    ``LinuxDriver.write`` only queues text for Textual's writer thread, which writes it to the
    driver's ``_file``: wrapping that file in a MeteredFile times the writes that wait for the
    link and counts their bytes, and telling the meter how many characters were queued (no
    encode on the UI thread) lets it see a link that has fallen behind. The typed keys go
    through Textual's own parser on the input thread, before anything it reads: in order.
    """
    from textual._xterm_parser import XTermParser
    from textual.drivers.linux_driver import LinuxDriver

    class MeteredDriver(LinuxDriver):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self._file = MeteredFile(self._file, meter)  # before the writer thread starts

        def write(self, data: str) -> None:
            meter.queued(len(data))
            super().write(data)

        def run_input_thread(self) -> None:
            if typed:
                parser = XTermParser()
                for event in [*parser.feed(typed.decode(errors="replace")), *parser.feed("")]:
                    self.process_message(event)
            super().run_input_thread()

    return MeteredDriver


def run_viewer(args: Any) -> int:
    """Run the viewer for an argparse Namespace (cli/args.py); returns the exit status."""
    from termphong.terminal.colors import DUMB, decided_without_asking, detect_color_mode
    from termphong.terminal.env import cell_pixels_of_tty, in_multiplexer
    from termphong.terminal.presenters import HALFBLOCKS, choose_graphics
    from termphong.terminal.probe import probe_terminal

    opt = vars(args)
    web = browser.served(os.environ)  # a browser tab (termphong serve): no tty, no probe
    try:
        scene = load_scene(opt["scene"]) if opt.get("scene") else default_scene()
        export_size = _export_size(opt.get("export_size") or ViewerOptions.export_size)
        fps, fps_reason = (browser.fps if web else partial(default_fps, os.environ))(
            opt.get("fps"))
        if not 0 < fps <= 1000:
            raise SceneError(f"--fps: expected a rate in (0, 1000], found {fps:g}")
        requested, is_tty = opt.get("colors") or "auto", web or sys.stdout.isatty()
        # One exchange with the terminal (before Textual takes stdin) answers both questions:
        # does it draw 24-bit colour, and which pixel protocol does it speak. A multiplexer
        # would eat the graphics escapes, so there only the colour question is asked (of tmux).
        graphics_requested = opt.get("graphics") or "auto"
        ask_colour = decided_without_asking(os.environ, requested, is_tty) is None
        ask_graphics = graphics_requested == "auto" and in_multiplexer(os.environ) is None
        report = None
        if (ask_colour or ask_graphics) and sys.stdin.isatty() and not web:
            report = probe_terminal(sys.stdin.fileno(), sys.stdout.fileno(), os.environ,
                                    colour=ask_colour, graphics=ask_graphics)
        mode, reason = detect_color_mode(os.environ, requested, is_tty, report)
        bits = default_quality(os.environ, mode, opt.get("quality"))
    except (SceneError, ValueError) as exc:
        return _error(str(exc))
    if mode == DUMB:
        return _error(NOT_A_TERMINAL.format(reason=reason, scene=opt.get("scene") or "SCENE"))
    try:
        graphics = browser.GRAPHICS if web else choose_graphics(
            graphics_requested, os.environ, report if ask_graphics else None,
            cell_pixels_of_tty(sys.stdout.fileno()))
    except ValueError as exc:
        return _error(str(exc))
    try:  # resolved here, once: the app and everything below it take the ShadingModel
        shader = shader_for(opt.get("shader"), scene)
    except UsageError as exc:  # a name from the scene says which file
        return _error(str(exc))

    # Textual batches screen updates at TEXTUAL_FPS (read once, at import). Two 60 Hz clocks,
    # its and our frame cap, beat against each other and drop frames: let the cap be ours.
    os.environ.setdefault("TEXTUAL_FPS", str(int(min(max(2 * fps, 60), 240))))
    from termphong.tui.app import TermphongApp
    from termphong.tui.recovery import Recovery
    from termphong.tui.shaders import mesh_problem

    problem = mesh_problem(scene)  # as render would: name the file, before the terminal is taken
    if problem is not None:
        return _error(problem)

    halfblocks_budget = (browser.budget(mode, opt.get("bandwidth")) if web else
                         default_budget(os.environ, mode, HALFBLOCKS, opt.get("bandwidth")))
    meter = LinkMeter(fps, budget=halfblocks_budget if web else default_budget(
        os.environ, mode, graphics.name, opt.get("bandwidth")))
    driver = (browser.metered_driver(meter) if web else
              _metered_driver(meter, report.typed if report is not None else b""))
    graphics = dataclasses.replace(graphics, budget=meter.budget)
    options = ViewerOptions(
        shader=shader, color_mode=mode, color_reason=reason, bits=bits, fps=fps,
        fps_reason=fps_reason, meter=meter, exit_after=opt.get("exit_after"),
        export_dir=Path(opt.get("export_dir") or "."), export_size=export_size,
        turntable_frames=opt.get("turntable_frames") or 60,
        turntable_size=opt.get("turntable_size"),
        tty_fd=None if web else sys.stdout.fileno(), graphics=graphics,
        halfblocks_budget=halfblocks_budget,
    )  # a browser session keeps no recovery file: nothing is written on the server
    app = TermphongApp(scene, options, recovery=None if web else Recovery.of(scene),
                       driver_class=driver)
    status = app.run()
    if app.lifecycle.exit_note:
        try:
            print(app.lifecycle.exit_note, file=sys.stderr)
        except OSError:  # SIGHUP: the terminal has gone
            pass
    if opt.get("exit_after") is not None:
        stats = app.stats.summary(meter.total, app.lifecycle.stopped_at)  # the writer ended
        print(json.dumps(stats), file=sys.stderr)
    return int(status or 0) if app.return_code in (None, 0) else int(app.return_code)
