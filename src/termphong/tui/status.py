"""The status bar: shader, fps and its cap, output rate, colour mode, then the last frame's
costs, on one line. It is one label, repainted only when its text changes (every repaint
costs bytes on a slow link). (A label per entry, each of auto width, cost a layout per change:
a frame more from key to picture.) A line wider than the bar is fitted by priority (`fit`):
the least important entry gives up its reason, then goes; no word is cut. `?` shows them all.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from rich.cells import cell_len
from textual.widgets import Static

from termphong.mesh import lod
from termphong.terminal.link import LinkMeter, StatusGate, format_rate
from termphong.tui.view import LINK_POLL, Frame
from termphong.util.text import safe_text

STATUS_PERIOD = 0.5  # seconds between status bar refreshes (each costs bytes only on a change)
BEHIND = 0.25  # "link behind" once frames waited for the link this share of the time
STATUS_BYTES = 2048  # at most a status repaint or two: no frame went out
SEPARATOR = " │ "
ELLIPSIS = "…"


def heads(text: str) -> list[str]:
    """Shorter forms of an entry, longest first: the text before each ": " or " (" outside
    parentheses, from the last ("kitty 960x640: the terminal answers" -> "kitty 960x640")."""
    cuts, depth = [], 0
    for i, ch in enumerate(text):
        if depth == 0 and (text.startswith(": ", i) or text.startswith(" (", i)) and i > 0:
            cuts.append(i)
        depth += (ch == "(") - (ch == ")")
    return [text[:i] for i in reversed(cuts)]


def heads_then_word(text: str) -> list[str]:
    """`heads`, then the first word alone ("kitty 960x640" -> "kitty")."""
    forms = heads(text)
    word = text.split(" ", 1)[0]
    return forms + [word] if word != (forms[-1] if forms else text) else forms


def clauses(text: str) -> list[str]:
    """The text before each ", ", from the last ("diffuse term, light 2 only" -> "diffuse
    term")."""
    parts = text.split(", ")
    return [", ".join(parts[:k]) for k in range(len(parts) - 1, 0, -1)]


def whole(text: str) -> list[str]:
    """No shorter form: the entry is shown whole or not at all."""
    return []


@dataclass(frozen=True)
class Entry:
    """One field of the bar: `priority` 0 is kept longest; `shorter` gives its shorter forms,
    longest first, tried before the entry is dropped; `title` names it in `?`."""

    name: str
    title: str
    priority: int
    shorter: Callable[[str], list[str]] = heads


# The entries, left to right. A new one is one line here (and its text in StatusBar.show).
ENTRIES = (
    Entry("shaders", "Shaders", 0, whole),
    Entry("showing", "Showing", 1, clauses),  # "diffuse term, light 2 only": not the picture
    Entry("fps", "Frame rate", 2),
    Entry("link", "Output", 4, whole),
    Entry("colours", "Colours", 6),
    Entry("occlusion", "Ambient occlusion", 7),
    Entry("edited", "Scene", 3, whole),
    Entry("render", "Render", 9, whole),
    Entry("encode", "Encode", 10, whole),
    Entry("triangles", "Triangles", 5),
    Entry("presenter", "Graphics", 8, heads_then_word),
)


def triangles_text(frame: Frame) -> str:
    """The triangles drawn, out of those in the mesh files (as the render thread counted
    them), and a detail chain's progress."""
    text = f"{frame.triangles:,} triangles"
    if frame.file_triangles:
        text = f"{frame.triangles:,}/{frame.file_triangles:,} triangles"
    building = lod.progress()
    if building:
        text += " (detail " + ", ".join(f"{name} {100 * f:.0f}%" for name, f in building) + ")"
    return text


def _cut(text: str, width: int) -> str:
    """`text` in `width` cells: whole words and an ellipsis (a first word that alone is too
    wide is the one thing cut)."""
    if cell_len(text) <= width:
        return text
    words = text.split(" ")
    out = words[0]
    for word in words[1:]:
        if cell_len(f"{out} {word}{ELLIPSIS}") > width:
            break
        out = f"{out} {word}"
    if cell_len(out + ELLIPSIS) <= width:
        return out + ELLIPSIS
    while out and cell_len(out + ELLIPSIS) > width:
        out = out[:-1]
    return out + ELLIPSIS if width > 0 else ""


def fit(entries: Sequence[Entry], texts: Sequence[str | None], width: int) -> str:
    """The line of `texts` (None: absent) in `width` cells, in the entries' order. While too
    wide, the least important entry present takes its next shorter form, and once it has none
    left is dropped (priority is lexicographic: an entry's reason outranks every less important
    entry); then the room left goes to the most important first, as the longest form that fits
    of a shortened or dropped entry. The last entry left is cut at a word (`_cut`)."""
    forms = {i: [t, *entries[i].shorter(t)] for i, t in enumerate(texts) if t is not None}
    shown = {i: f[0] for i, f in forms.items()}

    def fits() -> bool:
        return cell_len(SEPARATOR.join(shown[i] for i in sorted(shown))) <= width

    by_priority = sorted(forms, key=lambda i: entries[i].priority)
    for i in reversed(by_priority):
        for form in forms[i][1:]:
            if fits():
                break
            shown[i] = form
        if fits() or len(shown) == 1:
            break
        del shown[i]
    for i in by_priority:  # the room left, to the most important first: its longest form
        now = shown.get(i)
        for form in forms[i][: forms[i].index(now) if now is not None else None]:
            shown[i] = form
            if fits():
                break
            if now is None:
                del shown[i]
            else:
                shown[i] = now
    return _cut(SEPARATOR.join(shown[i] for i in sorted(shown)), width)


class LinkRate:
    """The measured output rate, and "(link behind)" while the render thread spent more than
    BEHIND of the time since the last look waiting for the link. (LinkMeter.status flags any
    byte still in flight, which every frame is for a moment: it would flicker.)"""

    def __init__(self, meter: LinkMeter, clock: Callable[[], float] = time.monotonic) -> None:
        self._meter, self._clock = meter, clock
        self._skips = (clock(), 0)  # (when, meter.skipped) at the last look
        self._behind = False

    def text(self, still: bool = False) -> str:
        """`still`: the view sends no frames; once the last half second carried nothing but
        status repaints the rate reads 0 (the window's average would take two seconds more
        to get there, each step of it one more repaint)."""
        now = self._clock()
        then, before = self._skips
        if now - then >= STATUS_PERIOD:
            waited = (self._meter.skipped - before) * LINK_POLL  # one poll per skip
            self._behind = waited > BEHIND * (now - then)
            self._skips = (now, self._meter.skipped)
        quiet = still and self._meter.bytes_since(now - STATUS_PERIOD, now) <= STATUS_BYTES
        rate = format_rate(0.0 if quiet else self._meter.rate(now))
        return f"{rate} (link behind)" if self._behind else rate


class StatusBar(Static):
    """The status line. Attributes down: the app `show`s what it knows at each look; the link
    entry measures for itself, on `clock`."""

    def __init__(self, meter: LinkMeter, *, fps_cap: float, fps_reason: str, colours: str,
                 clock: Callable[[], float] = time.monotonic, id: str | None = None) -> None:
        """`fps_reason`: why the cap is not the local default ("SSH session"), or ""."""
        # markup=False: plugin and file names show as written ("[bold]" is no style here)
        super().__init__("", markup=False, id=id)
        self.link = LinkRate(meter, clock)
        self._cap, self._reason, self._colours = fps_cap, fps_reason, colours
        self._texts: list[str | None] = [None] * len(ENTRIES)  # None: the entry is absent
        self._gate = StatusGate()
        self.shown = ""  # the line as fitted to the bar's width

    def show(self, *, shaders: str, paused: bool, fps: float, frame: Frame | None,
             edited: bool, presenter: str, activity: str = "still", showing: str = "") -> None:
        """Every figure settles while the view is idle (paused shows "PAUSED", not a falling
        fps; the rate is in whole KB/s), so an idle status line stops changing."""
        moving = f"{fps:.0f}/{self._cap:g} fps" + (f": {self._reason}" if self._reason else "")
        if activity == "refining":
            rate = "refining"
        elif activity == "moving" or (frame is None and not paused):
            rate = f"PAUSED, {moving}" if paused else moving
        else:
            rate = "PAUSED" if paused else "still (nothing moves: drawn once per change)"
        texts: dict[str, str | None] = dict.fromkeys(e.name for e in ENTRIES)
        link = self.link.text(still=activity == "still" or paused)
        texts.update(shaders=shaders, showing=showing or None, fps=rate, link=link,
                     colours=self._colours, presenter=presenter)  # "kitty 960x640: why"
        if frame is not None and frame.ao_status:
            texts["occlusion"] = frame.ao_status + (" (term alone)" if frame.state.ao_only
                                                    else "")
        if edited:
            texts["edited"] = "edited"
        if frame is not None:
            texts.update(render=f"render {frame.render_ms:.1f} ms",
                         encode=f"encode {frame.encode_ms:.1f} ms",
                         triangles=triangles_text(frame))
        # mesh file names (detail) and reasons from the environment: escaped
        self._texts = [None if t is None else safe_text(t) for t in texts.values()]
        self._repaint()

    def on_resize(self) -> None:
        self._repaint()

    def _repaint(self) -> None:
        """Fit the line to the bar's width (not laid out yet: the whole line), and repaint
        only if that changed it."""
        width = self.size.width
        self.shown = fit(ENTRIES, self._texts, width) if width > 0 else self.text
        if self._gate.changed(self.shown):
            self.update(self.shown)

    @property
    def text(self) -> str:
        """The whole line, every entry in full (the bar shows it fitted: `shown`)."""
        return SEPARATOR.join(t for t in self._texts if t is not None)

    def details(self) -> list[tuple[str, str]]:
        """(title, full text) of each entry present, for `?`: what a narrow bar shortened."""
        return [(e.title, t) for e, t in zip(ENTRIES, self._texts, strict=True) if t is not None]
