"""A pixel presenter's picture (kitty graphics, sixel) over the view's cells. Textual draws the
cells, left blank for it; the picture is written over them afterwards, as one escape string,
taken away while anything covers the view (another screen, a toast) and put back after.
"""

from __future__ import annotations

from collections.abc import Callable

from textual.app import App
from textual.widget import Widget

from termphong.terminal.presenters import Presenter


class Picture:
    """The picture of one view: what is on screen, what waits to be, and whether it is hidden."""

    def __init__(self, view: Widget, presenter: Callable[[], Presenter]) -> None:
        self._view = view
        self._presenter = presenter  # the view's presenter now (it changes on a switch)
        self.hidden = False  # the picture is taken away (covered)
        self.unsent: str | None = None  # a picture that arrived while covered
        self._after_draw_due = False

    def clear(self) -> None:
        """The presenter changed (the old picture removed): nothing of the new one is shown."""
        self.hidden, self.unsent = False, None

    def covered(self) -> bool:
        """Whether Textual draws something over the view: another screen, or a toast."""
        view = self._view
        return view.app.screen is not view.screen or bool(view.screen.query("Toast"))

    def show(self, graphics: str) -> None:
        if self.covered():
            self.unsent = graphics
            self.check_cover()
        else:
            self.unsent = None
            self.write(graphics)

    def check_cover(self) -> None:
        """Take the picture away while the view is covered; put it back once it is not."""
        if not self._presenter().pixels:
            return
        covered = self.covered()
        if covered and not self.hidden:
            self.hidden = True
            self.write(self._presenter().hide())
        elif not covered and self.hidden:
            self.hidden = False
            self._restore()

    def drawn_soon(self) -> None:
        """Textual is drawing the view's cells: the picture goes back over them after."""
        if not self._after_draw_due:
            self._after_draw_due = True
            self._view.call_after_refresh(self._after_draw)

    def _restore(self) -> None:
        if self.unsent is not None:
            graphics, self.unsent = self.unsent, None
            self.write(graphics)
        else:
            self.write(self._presenter().restore() or "")

    def _after_draw(self) -> None:
        self._after_draw_due = False
        if self.covered():
            self.check_cover()
        else:
            self.hidden = False
            self._restore()

    def write(self, data: str, final: bool = False) -> None:
        """Write escapes at the view's top-left cell, in one synchronized update; once the
        app is exiting only the `final` removal (a late frame would land on the main screen)."""
        app = self._view.app
        exiting = app.return_code is not None
        if not data or app.is_headless or (exiting and not final):
            return
        region = self._view.content_region
        write_raw(app, f"\x1b[?2026h\x1b7\x1b[{region.y + 1};{region.x + 1}H{data}"
                       "\x1b8\x1b[?2026l")


def write_raw(app: App, data: str) -> None:
    """Send `data` to the terminal as it is, in order with Textual's own screen updates (its
    driver's `write` queues both for one writer thread, and run.py's meter counts them).

    The only place that touches Textual's private `App._driver`: Textual 8.2.8 has no public
    way to send raw bytes (`App.console` writes to a null file; Textual's own clipboard and
    cursor escapes go through `_driver.write` too). textual-image instead returns its kitty
    and sixel escapes as control segments in the strips of `render_lines`, which sends the
    whole picture again whenever Textual repaints those rows; the view sends it only when the
    picture changed, so it writes after Textual's drawing, here."""
    driver = app._driver  # noqa: SLF001
    if driver is not None:
        driver.write(data)
        driver.flush()
