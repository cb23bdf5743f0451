"""The terminal the viewer draws on: Textual's colour system set to the view's mode, the
pixel sizes the tty reports, what g switches between, the compare mode's titles, and the
default screen, which gives way to a message when the terminal is too small for the view.
"""

from __future__ import annotations

from rich.console import Console
from textual.containers import Horizontal
from textual.screen import Screen
from textual.widgets import Label, Static

from termphong.terminal.colors import ColorMode
from termphong.terminal.env import cell_pixels_of_tty, pixel_aspect_of_tty
from termphong.terminal.presenters import HALFBLOCKS, GraphicsChoice
from termphong.util.text import safe_text

MIN_SIZE = (30, 10)  # terminal columns, rows below which the view gives way to a message


def use_color_system(console: Console, mode: str) -> None:
    """Make `console` downgrade styles to the view's colour mode.

    Textual downgrades every style to its console's colour system, per colour and slowly: as
    the view's mode, the view's already-quantised colours pass untouched. Neither has a public
    way to do it: Rich's `Console.color_system` is read-only, and Textual builds its console
    from TEXTUAL_COLOR_SYSTEM, read when textual is imported (usually too early to set).
    """
    console._color_system = ColorMode(mode).system  # noqa: SLF001


def pixel_aspect(headless: bool, tty_fd: int | None) -> float:
    """Width / height of a half-block pixel on this terminal (1.0: unknown, or headless)."""
    return 1.0 if headless or tty_fd is None else pixel_aspect_of_tty(tty_fd)


def cell_pixels(headless: bool, tty_fd: int | None,
                reported: tuple[int, int] | None = None) -> tuple[int, int] | None:
    """A cell's size in pixels from the tty and the terminal's own answer `reported`
    (terminal.env.fit_cell; None: unknown, or headless)."""
    return None if headless else cell_pixels_of_tty(tty_fd, reported)


def other_graphics(start: GraphicsChoice, now: GraphicsChoice,
                   halfblocks_budget: float | None) -> GraphicsChoice:
    """What g switches to: half-blocks from the pixel presenter chosen at `start`, and back."""
    if now.name != HALFBLOCKS:
        return GraphicsChoice(HALFBLOCKS, "g", budget=halfblocks_budget)
    return start


class CompareBar(Horizontal):
    """The titles of the two shaders over compare mode's halves (the bar shows in compare
    mode only); the labels are kept, so a late update after the app closed finds them."""

    def __init__(self, id: str | None = None) -> None:
        super().__init__(id=id)
        # markup=False: plugin titles show as written ("[bold]" would be a style to Textual)
        self.left = Label(id="left-label", markup=False)
        self.right = Label(id="right-label", markup=False)

    def compose(self):
        yield self.left
        yield self.right

    def show(self, left: str, right: str) -> None:
        self.left.update(f"◀ {safe_text(left)}")
        self.right.update(f"{safe_text(right)} ▶")


class ViewerScreen(Screen):
    """The default screen; it sees Resize (the App never does: Textual stops it there), so it
    gives way to a message when the terminal is too small for the view."""

    def on_resize(self) -> None:
        self.check_size()

    def check_size(self) -> None:
        width, height = self.app.size
        small = width < MIN_SIZE[0] or height < MIN_SIZE[1]
        self.set_class(small, "-too-small")
        if small:
            self.query_one("#too-small", Static).update(
                f"The terminal is too small for the view: {width}x{height}; "
                f"it needs at least {MIN_SIZE[0]}x{MIN_SIZE[1]}. Make it larger, or press q.")
