"""Which colour mode the terminal can show, and a short reason for the status bar.

:class:`ColorMode` holds every fact that depends on the mode (:func:`dithered` the one that also
depends on the bits), so no two places disagree. ``dumb`` (no terminal a full-screen view can
run in) is returned rather than raised: the caller says why and exits, or writes an image.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

from rich.color import ColorSystem

from .env import in_multiplexer

if TYPE_CHECKING:
    from .probe import TerminalReport


@dataclass(frozen=True)
class _Facts:
    label: str  # for the status bar
    system: ColorSystem  # the Rich colour system of the view's console
    long_run: int  # solid cells that pay for a segment of their own (encoder)
    ssh_budget: float  # average output cap over SSH, bytes/s


_FACTS = {
    "truecolor": _Facts("truecolor", ColorSystem.TRUECOLOR, 10, 1_000_000.0),
    "256": _Facts("256 colours", ColorSystem.EIGHT_BIT, 7, 300_000.0),
    "16": _Facts("16 colours", ColorSystem.STANDARD, 4, 300_000.0),
    "mono": _Facts("no colour", ColorSystem.STANDARD, 0, 300_000.0),
}
_RICH_NAMES = {ColorSystem.TRUECOLOR: "truecolor", ColorSystem.EIGHT_BIT: "256",
               ColorSystem.STANDARD: "standard"}


class ColorMode(StrEnum):
    """A colour mode the view draws in; equal to its string ("256" == ColorMode.C256)."""

    TRUECOLOR = "truecolor"
    C256 = "256"
    C16 = "16"
    MONO = "mono"

    @property
    def label(self) -> str:
        return _FACTS[self].label

    @property
    def system(self) -> ColorSystem:
        return _FACTS[self].system

    @property
    def system_name(self) -> str:
        """The colour system's name as Rich's ``Console(color_system=...)`` takes it."""
        return _RICH_NAMES[self.system]

    @property
    def long_run(self) -> int:
        return _FACTS[self].long_run

    @property
    def ssh_budget(self) -> float:
        return _FACTS[self].ssh_budget


VIEW_MODES = tuple(m.value for m in ColorMode)
DUMB = "dumb"

# TEXTUAL_COLOR_SYSTEM values (Textual's names) -> the mode they mean.
_TEXTUAL_SYSTEMS = {
    **{m.system_name: m for m in (ColorMode.TRUECOLOR, ColorMode.C256, ColorMode.C16)},
    "windows": ColorMode.C16,
}


def dithered(mode: str, bits: int) -> bool:
    """Whether the view's encoder dithers: always in the indexed modes and mono; in truecolor
    only at 8 bits (where it changes nothing), since below that each dithered pixel starts a new
    colour run and costs more bytes than the fewer bits save."""
    return mode != "truecolor" or bits >= 8


def _where(env: Mapping[str, str]) -> str:
    """Name the multiplexer, since tmux and screen are the usual reason truecolor is lost."""
    mux = in_multiplexer(env)
    return f"{mux}, " if mux else ""


def decided_without_asking(
    env: Mapping[str, str], requested: str = "auto", is_tty: bool = True
) -> tuple[str, str] | None:
    """(mode, reason) when rules 1-6 of :func:`detect_color_mode` decide; None when asking the
    terminal could change it.

    Raises ValueError for a ``requested`` value that is neither "auto" nor a view mode.
    """
    if requested != "auto" and requested not in VIEW_MODES:
        raise ValueError(
            f"unknown colour mode {requested!r}; expected auto, {', '.join(VIEW_MODES)}"
        )
    term = env.get("TERM", "").strip().lower()
    if not is_tty:
        return DUMB, "not a terminal: output is not a TTY"
    if term == "dumb":
        return DUMB, "not a terminal: TERM=dumb"
    if requested != "auto":
        return requested, f"{ColorMode(requested).label}: --colors {requested}"
    if env.get("NO_COLOR", ""):
        return ColorMode.MONO.value, "no colour: NO_COLOR is set"
    system = env.get("TEXTUAL_COLOR_SYSTEM", "").strip().lower()
    if system in _TEXTUAL_SYSTEMS:
        mode = _TEXTUAL_SYSTEMS[system]
        return mode.value, f"{mode.label}: TEXTUAL_COLOR_SYSTEM={system}"
    colorterm = env.get("COLORTERM", "").strip().lower()
    if colorterm in ("truecolor", "24bit"):
        return "truecolor", f"truecolor: COLORTERM={colorterm}"
    if term.endswith("-direct"):
        return "truecolor", f"truecolor: TERM={term}"
    return None


def detect_color_mode(
    env: Mapping[str, str],
    requested: str = "auto",
    is_tty: bool = True,
    report: TerminalReport | None = None,
) -> tuple[str, str]:
    """Return (mode, reason): the colour mode to draw with and why, e.g. "256 colours: ...".

    ``mode`` is one of VIEW_MODES, or ``"dumb"`` when no full-screen view is possible.
    ``report`` is what the terminal answered at start-up (``terminal.probe``), if it was asked.
    Raises ValueError for a ``requested`` value that is neither "auto" nor a view mode.
    The first rule that matches wins:

    1. not a TTY, or TERM=dumb -> ``dumb`` (nothing else can make a TUI work there)
    2. an explicit ``requested`` mode (``--colors``)
    3. NO_COLOR set and non-empty -> ``mono`` (https://no-color.org)
    4. TEXTUAL_COLOR_SYSTEM (truecolor / 256 / standard / windows), as Textual itself obeys it
    5. COLORTERM=truecolor or 24bit -> truecolor
    6. TERM=``*-direct`` -> truecolor
    7. the terminal (or tmux) answered that it draws 24-bit colour -> truecolor (OpenSSH
       forwards TERM but not COLORTERM: this rule is why the probe exists)
    8. TERM ``*256color`` -> 256, anything else -> 16

    Rules 1-6 need no answer from the terminal (:func:`decided_without_asking`); only when none
    decides is the probe worth its start-up round trip.
    """
    decided = decided_without_asking(env, requested, is_tty)
    if decided is not None:
        return decided
    if report is not None and report.truecolor:
        return "truecolor", f"truecolor: {report.why}"
    term = env.get("TERM", "").strip().lower()
    if term.endswith("256color"):
        return "256", f"256 colours: {_where(env)}COLORTERM not set"
    if not term:
        return "16", "16 colours: TERM not set"
    return "16", f"16 colours: {_where(env)}TERM={term}"
