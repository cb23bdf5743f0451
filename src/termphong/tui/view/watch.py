"""The view's watch over its render thread. A plugin's kernel or AO call may never return, and
the thread running it can be neither stopped nor interrupted: past the bound the call is given
up on (its plugin marked hung, so it fails at once from then on), the stuck thread is left to
spin and a fresh one takes over.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from termphong.tui.view.state import ViewState
from termphong.tui.view.thread import RenderThread
from termphong.util import hang

HANG_SECONDS = 3.0  # a plugin call running this long is hung (compiling apart)
WATCH_PERIOD = 0.25  # seconds between looks at the render thread


@dataclass(frozen=True)
class Hung:
    """A frame given up on: the plugin call it hung in, the state it was drawing, and the
    plugin kind's own report of it (what `Call.give_up` returned)."""

    call: hang.Call
    state: ViewState
    report: Any


class WatchedThread:
    """The render thread in use, replaced by a fresh one (`make()`) when it hangs in a plugin."""

    def __init__(self, make: Callable[[], RenderThread], seconds: float = HANG_SECONDS) -> None:
        self._make = make
        self.thread = make()
        # A frame's bands are filled inside the shading's recorded call: a raster kernel's
        # first use may compile there, which is not a hang (nor is another thread compiling).
        self.hangs = hang.Watch(seconds, compiling=hang.compiler().compiling)

    def check(self) -> Hung | None:
        """Give up on the frame being drawn if its plugin call is past its bound, and start a
        fresh thread (the stuck one ends if its call ever returns); None while none is."""
        call, state = self.hangs.overdue(self.thread), self.thread.rendering
        if call is None or state is None:
            return None
        report = call.give_up(self.hangs.bound(call))
        self.thread.stop(wait=False)
        self.thread = self._make()
        self.thread.start()
        return Hung(call, state, report)
