"""The live view: the state handed to the render thread and the frame it hands back (`state`),
the thread (`thread`) and the watch that replaces it when it hangs (`watch`), the widget that
shows its frames (`widget`, with `picture` for pixel presenters) and the frame statistics
(`stats`). The frames themselves are composed below the viewer, in `renderer.compose`.
"""

from termphong.tui.view.state import Clock, Frame, ViewState
from termphong.tui.view.stats import Stats
from termphong.tui.view.thread import LINK_POLL, RenderThread
from termphong.tui.view.watch import HANG_SECONDS, WATCH_PERIOD
from termphong.tui.view.widget import ShadedView

__all__ = [
    "HANG_SECONDS",
    "LINK_POLL",
    "WATCH_PERIOD",
    "Clock",
    "Frame",
    "RenderThread",
    "ShadedView",
    "Stats",
    "ViewState",
]
