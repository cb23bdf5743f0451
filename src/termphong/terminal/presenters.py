"""How a frame reaches the screen: half-block cells, the kitty graphics protocol or sixel.

`choose_graphics` decides once, at start-up, from ``--graphics``, the start-up probe's answers and
the environment, and says why for the status bar. `make_presenter` turns the choice into one
object for the render thread, so the view draws every protocol through the same calls.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import kitty, sixel
from .env import in_multiplexer, is_ssh

HALFBLOCKS, KITTY, SIXEL = "halfblocks", "kitty", "sixel"
GRAPHICS = ("auto", KITTY, SIXEL, HALFBLOCKS)
LABELS = {HALFBLOCKS: "half-blocks", KITTY: "kitty", SIXEL: "sixel"}
IMAGE_ID = 1717  # the view's kitty image
_HINTS = (("TERM", "xterm-kitty", KITTY), ("TERM_PROGRAM", "WezTerm", KITTY),
          ("TERM_PROGRAM", "ghostty", KITTY), ("TERM_PROGRAM", "iTerm.app", SIXEL))


# ------------------------------------------------------------------------------------------
# Asking the terminal, and deciding.


@dataclass(frozen=True)
class GraphicsChoice:
    """The presenter the viewer uses and why (for the status bar)."""

    name: str = HALFBLOCKS
    reason: str = ""
    medium: str = "direct"  # kitty: "direct" (inline, zlib) or "file" (t=t, same machine)
    cell_pixels: tuple[int, int] | None = None  # the probe's, where the tty reports none
    budget: float | None = None  # the link's bytes/s (run.py: the meter's), for link_seconds
    reported_cell: tuple[int, int] | None = None  # its CSI 16 t answer, for env.fit_cell

    @property
    def label(self) -> str:
        return LABELS[self.name]


def choose_graphics(requested: str, env: Mapping[str, str], report: Any = None,
                    cell_pixels: tuple[int, int] | None = None) -> GraphicsChoice:
    """The presenter for `--graphics requested`; an explicit choice is obeyed (it needs a
    pixel size, though). `report`: the start-up probe's TerminalReport, None if not asked."""
    if requested not in GRAPHICS:
        raise ValueError(f"--graphics: expected one of {', '.join(GRAPHICS)}, found "
                         f"{requested!r}")
    reported = getattr(report, "cell_pixels", None)
    cell_pixels = cell_pixels or reported
    if requested == HALFBLOCKS:
        return GraphicsChoice(HALFBLOCKS, "--graphics halfblocks")
    if requested != "auto":
        name, why = requested, f"--graphics {requested}"
    elif (mux := in_multiplexer(env)) is not None:
        return GraphicsChoice(HALFBLOCKS, f"inside {mux}, which passes no graphics through")
    else:
        name, why = _detected(env, report)
        if name is None:
            return GraphicsChoice(HALFBLOCKS, why)
    if cell_pixels is None:
        return GraphicsChoice(HALFBLOCKS, f"{why}, but the terminal reports no pixel size")
    local_kitty = env.get("TERM") == "xterm-kitty" or bool(env.get("KITTY_WINDOW_ID"))
    medium = "file" if name == KITTY and local_kitty and not is_ssh(env) else "direct"
    return GraphicsChoice(name, why, medium, cell_pixels, reported_cell=reported)


def _detected(env: Mapping[str, str], report: Any) -> tuple[str | None, str]:
    if report is not None and report.answered:
        if report.kitty_graphics:
            return KITTY, "the terminal answers kitty's query"
        if report.sixel:
            return SIXEL, "the terminal reports sixel"
        return None, "no kitty graphics or sixel"
    if env.get("KITTY_WINDOW_ID"):
        return KITTY, "KITTY_WINDOW_ID is set"
    for key, value, name in _HINTS:
        if env.get(key) == value:
            return name, f"{key}={value}"
    if report is None:
        return None, "not asked (no terminal)"
    return None, "no answer to the graphics query"


# ------------------------------------------------------------------------------------------
# Presenters: used by the render thread (encode) and the view (hide, close).


@dataclass
class Encoded:
    """One frame as the view sends it: strips and their changed rows, or one escape string."""

    strips: list = field(default_factory=list)
    changed: set[int] = field(default_factory=set)
    graphics: str | None = None  # pixel presenters: None when nothing changed


class Presenter:
    name = HALFBLOCKS
    pixels = False  # draws pixels itself (the view's cells are left blank)

    def resolution(self, cells: tuple[int, int], cell_pixels: tuple[int, int] | None
                   ) -> tuple[int, int]:
        return cells[0], 2 * cells[1]

    @property
    def settles(self) -> bool:
        """Whether a frame that stays is drawn better with ``encode(..., settled=True)`` (the
        256 colours diffuse it): then it is owed once the view stops moving."""
        return False

    def encode(self, rgb8: np.ndarray, cells: tuple[int, int],
               shown: tuple[int, int] | None = None, settled: bool = False) -> Encoded:
        """`rgb8` for a view of `cells`; `shown`: the size in pixels it covers, when it was
        rendered smaller; `settled`: the frame stays (nothing moves, no edit for a while)."""
        raise NotImplementedError

    def hide(self) -> str:
        """Escapes that take the picture off the screen (an overlay is up); "" if none."""
        return ""

    def restore(self) -> str | None:
        """Escapes that put the last picture back (after hide, or Textual drew over it)."""
        return None

    def close(self) -> str:
        """Escapes that remove the picture for good (exit, switch to half-blocks)."""
        return ""


class HalfBlocks(Presenter):
    def __init__(self, mode: str, bits: int, dither: bool) -> None:
        from .encode import HalfBlockEncoder  # needs Textual: only here

        self._encoder = HalfBlockEncoder(mode, bits, dither=dither)

    @property
    def settles(self) -> bool:
        return self._encoder.settles

    def encode(self, rgb8: np.ndarray, cells: tuple[int, int],
               shown: tuple[int, int] | None = None, settled: bool = False) -> Encoded:
        strips = self._encoder.encode(rgb8, settled)
        return Encoded(strips, set(self._encoder.changed_rows))


class _PixelPresenter(Presenter):
    """`budget` (bytes/s): the link's; `link_seconds` says what the last frame cost of it."""

    pixels = True

    def __init__(self, budget: float | None = None) -> None:
        self._last: np.ndarray | None = None
        self._last_cells: tuple[int, int] | None = None
        self.sent: str | None = None  # the last escape string: what restore resends
        self.budget = budget
        self.link_seconds = 0.0
        """Seconds of the link's budget the last encoded frame takes (0: no budget, or the
        frame was unchanged). A frame's cost for adaptive resolution is its render and encode
        time plus this: over a slow link a moving view then renders smaller (the terminal
        scales it up), a still one stays at full resolution."""

    def resolution(self, cells: tuple[int, int], cell_pixels: tuple[int, int] | None
                   ) -> tuple[int, int]:
        cw, ch = cell_pixels or (1, 2)
        return max(1, cells[0] * cw), max(1, cells[1] * ch)

    def encode(self, rgb8: np.ndarray, cells: tuple[int, int],
               shown: tuple[int, int] | None = None, settled: bool = False) -> Encoded:
        if (self._last is not None and cells == self._last_cells
                and self._last.shape == rgb8.shape and np.array_equal(self._last, rgb8)):
            self.link_seconds = 0.0
            return Encoded()  # unchanged: nothing is sent
        self._last, self._last_cells = rgb8.copy(), cells
        self.sent = self._escape(rgb8, cells, shown or rgb8.shape[1::-1])
        self.link_seconds = len(self.sent) / self.budget if self.budget else 0.0
        return Encoded(graphics=self.sent)

    def _escape(self, rgb8: np.ndarray, cells: tuple[int, int], shown: tuple[int, int]) -> str:
        raise NotImplementedError


class Kitty(_PixelPresenter):
    """kitty scales a frame rendered smaller up to the cell box itself.

    By file, the terminal deletes each file as it reads it; one still there when the next
    frame is due was never read (a terminal that only claims to be kitty): it is removed and
    the rest of the session goes inline."""

    name = KITTY

    def __init__(self, medium: str = "direct", image_id: int = IMAGE_ID,
                 budget: float | None = None) -> None:
        super().__init__(budget)
        self.medium, self.image_id = medium, image_id
        self._file: str | None = None  # the last temporary file

    def _escape(self, rgb8: np.ndarray, cells: tuple[int, int], shown: tuple[int, int]) -> str:
        if self.medium == "file" and not self._unread():
            escape, self._file = kitty.transmit_file(rgb8, self.image_id, cells)
            return escape
        return kitty.transmit(rgb8, self.image_id, cells)

    def _unread(self) -> bool:
        """Remove the last file if the terminal has not; then go inline."""
        if self._file is None or not os.path.exists(self._file):
            return False
        with contextlib.suppress(OSError):
            os.unlink(self._file)
        self._file, self.medium = None, "direct"
        return True

    def hide(self) -> str:
        return kitty.hide(self.image_id)

    def restore(self) -> str | None:
        return None if self._last_cells is None else kitty.place(self.image_id,
                                                                 self._last_cells)

    def close(self) -> str:
        if self._file is not None:  # the last frame, if the terminal never got to it
            with contextlib.suppress(OSError):
                os.unlink(self._file)
        return kitty.delete(self.image_id)


class Sixel(_PixelPresenter):
    """Sixel pixels live in the cells: Textual's drawing replaces them, so `restore` resends."""

    name = SIXEL

    def _escape(self, rgb8: np.ndarray, cells: tuple[int, int], shown: tuple[int, int]) -> str:
        height, width = rgb8.shape[:2]
        if (width, height) != shown:  # rendered smaller: sixel has no scaling, so scale here
            rows = np.arange(shown[1]) * height // shown[1]
            cols = np.arange(shown[0]) * width // shown[0]
            rgb8 = rgb8[rows[:, None], cols[None, :]]
        return sixel.encode(rgb8)

    def restore(self) -> str | None:
        return self.sent


def make_presenter(choice: GraphicsChoice | None, mode: str = "truecolor", bits: int = 8,
                   dither: bool = True) -> Presenter:
    name = choice.name if choice is not None else HALFBLOCKS
    if name == KITTY:
        return Kitty(choice.medium, budget=choice.budget)
    if name == SIXEL:
        return Sixel(choice.budget)
    return HalfBlocks(mode, bits, dither)
