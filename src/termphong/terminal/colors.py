"""Which colour mode the terminal can show, and a short reason for the status bar.

Modes the view can draw: ``truecolor``, ``256``, ``16`` and ``mono`` (no colour at all).
A fifth answer, ``dumb``, means "this is no terminal a full-screen view can run in" (TERM=dumb,
or output that is not a TTY); it is returned rather than raised so that the caller can print the
reason and exit (or fall back to writing an image) in its own words.

Order of precedence, first match wins:

1. not a TTY, or TERM=dumb   -> ``dumb`` (nothing else can make a TUI work there)
2. an explicit ``requested`` mode (``--colors``)
3. NO_COLOR set and non-empty -> ``mono``  (https://no-color.org)
4. TEXTUAL_COLOR_SYSTEM (truecolor / 256 / standard / windows), as Textual itself obeys it
5. COLORTERM=truecolor or 24bit -> ``truecolor``
6. TERM: ``*-direct`` -> truecolor, ``*256color`` -> 256, anything else -> 16
"""

from __future__ import annotations

from collections.abc import Mapping

VIEW_MODES = ("truecolor", "256", "16", "mono")
DUMB = "dumb"

_LABELS = {"truecolor": "truecolor", "256": "256 colours", "16": "16 colours", "mono": "no colour"}
_TEXTUAL_SYSTEMS = {"truecolor": "truecolor", "256": "256", "standard": "16", "windows": "16"}


def _where(env: Mapping[str, str]) -> str:
    """Name the multiplexer, since tmux and screen are the usual reason truecolor is lost."""
    term = env.get("TERM", "")
    if env.get("TMUX") or term.startswith("tmux"):
        return "tmux, "
    if term.startswith("screen"):
        return "screen, "
    return ""


def detect_color_mode(
    env: Mapping[str, str], requested: str = "auto", is_tty: bool = True
) -> tuple[str, str]:
    """Return (mode, reason): the colour mode to draw with and why, e.g. "256 colours: ...".

    ``mode`` is one of VIEW_MODES, or ``"dumb"`` when no full-screen view is possible.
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
        return requested, f"{_LABELS[requested]}: --colors {requested}"
    if env.get("NO_COLOR", ""):
        return "mono", "no colour: NO_COLOR is set"
    system = env.get("TEXTUAL_COLOR_SYSTEM", "").strip().lower()
    if system in _TEXTUAL_SYSTEMS:
        mode = _TEXTUAL_SYSTEMS[system]
        return mode, f"{_LABELS[mode]}: TEXTUAL_COLOR_SYSTEM={system}"
    colorterm = env.get("COLORTERM", "").strip().lower()
    if colorterm in ("truecolor", "24bit"):
        return "truecolor", f"truecolor: COLORTERM={colorterm}"
    if term.endswith("-direct"):
        return "truecolor", f"truecolor: TERM={term}"
    if term.endswith("256color"):
        return "256", f"256 colours: {_where(env)}COLORTERM not set"
    if not term:
        return "16", "16 colours: TERM not set"
    return "16", f"16 colours: {_where(env)}TERM={term}"
