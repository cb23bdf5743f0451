"""An orbit key's turn spread over a few frames: a held arrow key repeats 25-30 times a second,
so a view that jumped a step per press would show no more frames than that; gliding, it draws
a frame every display tick and ends where the presses add up to, GLIDE seconds after the last.
"""

from __future__ import annotations

import time
from collections.abc import Callable

GLIDE = 0.1  # seconds over which each press's turn is spread (shorter than a key's repeat x 3)
TICK = 1.0 / 60.0  # seconds between steps


class Glide:
    """The turn still to make, (yaw, pitch) in degrees, and when it is due in full."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self.left = (0.0, 0.0)
        self._due = 0.0
        self._last = 0.0

    @property
    def active(self) -> bool:
        return self.left != (0.0, 0.0)

    def add(self, yaw: float, pitch: float) -> None:
        now = self._clock()
        if not self.active:
            self._last = now - TICK  # the first step is taken at once
        self.left = (self.left[0] + yaw, self.left[1] + pitch)
        self._due = now + GLIDE

    def step(self) -> tuple[float, float]:
        """The share of the turn for the time since the last step: what is left, spread
        evenly up to the due time (all of it once that has come)."""
        now = self._clock()
        share = 1.0 if now >= self._due else min(1.0, (now - self._last) / (self._due - self._last))
        self._last = now
        yaw, pitch = self.left[0] * share, self.left[1] * share
        self.left = (0.0, 0.0) if share >= 1.0 else (self.left[0] - yaw, self.left[1] - pitch)
        return yaw, pitch

    def stop(self) -> None:
        self.left = (0.0, 0.0)
