"""Frames shown and what they cost, counted on the UI thread: the status bar's fps and the
--exit-after JSON line (docs/cli.md). The clock is injectable so a test can step time instead
of sleeping through it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from termphong.terminal.presenters import HALFBLOCKS
from termphong.tui.view.state import Frame


@dataclass
class Stats:
    """Frames shown and their costs: for the status bar and the --exit-after JSON line."""

    frames: int = 0
    presenter: str = HALFBLOCKS
    resolution: tuple[int, int] = (0, 0)  # of the last frame shown
    first: float | None = None
    last: float = 0.0
    render_ms: list[float] = field(default_factory=list)
    encode_ms: list[float] = field(default_factory=list)
    triangles: list[int] = field(default_factory=list)
    recent: list[float] = field(default_factory=list)  # clock times of recent frames
    clock: Callable[[], float] = field(default=time.monotonic, repr=False, compare=False)

    def add(self, frame: Frame) -> None:
        now = self.clock()
        if self.first is None:
            self.first = now
        self.frames += 1
        self.last = now
        self.presenter, self.resolution = frame.state.presenter, frame.state.pixels
        self.render_ms.append(frame.render_ms)
        self.encode_ms.append(frame.encode_ms)
        self.triangles.append(frame.triangles)
        self.recent.append(now)
        if len(self.recent) > 240:
            del self.recent[:120]

    def fps(self, window: float = 1.0) -> float:
        now = self.clock()
        times = [t for t in self.recent if now - t <= window]
        return len(times) / window if times else 0.0

    def summary(self, written: int, end: float | None = None) -> dict[str, float | int]:
        """The stats line (docs/cli.md): seconds run from the first frame shown."""
        seconds = max((end or self.clock()) - (self.first or self.clock()), 1e-9)
        return {
            "frames": self.frames,
            "seconds": round(seconds, 3),
            "fps": round(self.frames / seconds, 2),
            "render_ms": round(_median(self.render_ms), 3),
            "encode_ms": round(_median(self.encode_ms), 3),
            "bytes": written,
            "bytes_per_frame": round(written / self.frames) if self.frames else 0,
            "presenter": self.presenter,
            "resolution": "x".join(map(str, self.resolution)),
            "triangles": round(_median(self.triangles)),
            "triangles_last": self.triangles[-1] if self.triangles else 0,
        }


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else 0.0
