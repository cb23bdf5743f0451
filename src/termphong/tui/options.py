"""`ViewerOptions`: everything `termphong [SCENE]` decides before the app starts, in one object.

run.py resolves the command line and the environment into it (the colour mode and why, the fps
cap and why, ...); `TermphongApp(scene, options)` only reads it. Tests build one directly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from termphong.shading import ShadingModel
from termphong.terminal.link import LinkMeter
from termphong.terminal.presenters import GraphicsChoice


@dataclass
class ViewerOptions:
    """How the viewer runs; the defaults are a local truecolor terminal at 60 fps."""

    shader: ShadingModel | None = None
    """The shader to open with (resolved by run.py); None: the scene's own."""
    models: list[ShadingModel] | None = None
    """The shading models to offer; None: the discovered plugins."""
    color_mode: str = "truecolor"
    color_reason: str = ""
    """Why that mode, for the status bar ("256: TERM=xterm-256color"); empty: the mode."""
    bits: int = 8
    """Bits per channel in truecolor (fewer to spare a slow link)."""
    fps: float = 60.0
    fps_reason: str = ""
    """default_fps's reason, "30 fps cap: SSH session"; the status bar shows its second part."""
    meter: LinkMeter | None = None
    """The output meter run.py wires into the driver; None: nothing is measured."""
    exit_after: float | None = None
    """Quit after this many seconds (for benchmarks and scripted runs)."""
    export_dir: Path = Path(".")
    export_size: tuple[int, int] = (1920, 1080)
    turntable_frames: int = 60
    """Frames of the turntable GIF that shift+e exports."""
    turntable_size: tuple[int, int] | None = None
    """Its size; None: the view's own size in square pixels."""
    paused: bool = False
    start_time: float = 0.0
    """Scene time at start, in seconds."""
    show_panel: bool = False
    tty_fd: int | None = None
    """The terminal's file descriptor, to measure its pixel aspect; None: square pixels."""
    graphics: GraphicsChoice = GraphicsChoice()
    """How frames reach the screen (half-blocks, kitty, sixel) and why, with the link's byte
    budget while it draws (the meter's at start); run.py decides."""
    halfblocks_budget: float | None = None
    """The link's byte budget once g switches to half-blocks (default_budget); None: none."""

    @property
    def color_label(self) -> str:
        """The colour mode as the status bar names it: the reason, and reduced bits."""
        label = self.color_reason or self.color_mode
        if self.color_mode == "truecolor" and self.bits < 8:
            label += f", {self.bits} bits"
        return label
