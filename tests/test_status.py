"""The viewer's status bar: what each entry says, the link entry on an injected clock, a
narrow terminal's fit (by priority, no word cut; `?` in full), and no repaint while the line is
unchanged."""

from __future__ import annotations

from rich.cells import cell_len
from textual.app import App
from textual.widgets import Static

import termphong
from termphong.shading.registry import get_shader
from termphong.terminal.link import LinkMeter
from termphong.tui.help import HelpScreen
from termphong.tui.status import ENTRIES, SEPARATOR, StatusBar, clauses, fit, heads
from termphong.tui.view import Clock, Frame, ViewState
from test_app import run_async

CSS = """
#one, #status { height: 1; padding: 0 1; }
"""


def frame(**kw) -> Frame:
    state = ViewState(termphong.load_scene("seed"), (get_shader("blinn"),), Clock(), (40, 12),
                      ao_only=kw.pop("ao_only", False))
    return Frame(state, 0.0, render_ms=3.25, encode_ms=1.0, triangles=12345,
                 file_triangles=kw.pop("file_triangles", 0), **kw)


def test_the_line_names_every_figure_in_order():
    bar = StatusBar(LinkMeter(60.0), fps_cap=30.0, fps_reason="SSH session",
                    colours="truecolor: COLORTERM=truecolor")
    bar.show(shaders="phong | blinn", paused=False, fps=29.4, frame=None, edited=False,
             presenter="half-blocks")
    assert bar.text == ("phong | blinn │ 29/30 fps: SSH session │ 0 KB/s │ "
                        "truecolor: COLORTERM=truecolor │ half-blocks")
    shown = frame(ao_status="AO ssao", ao_only=True, file_triangles=99999)
    bar.show(shaders="blinn", paused=True, fps=0.0, frame=shown, edited=True,
             presenter="kitty 80x48: \x1b]52")
    assert bar.text == ("blinn │ PAUSED │ 0 KB/s │ truecolor: COLORTERM=truecolor │ "
                        "AO ssao (term alone) │ edited │ render 3.2 ms │ encode 1.0 ms │ "
                        "12,345/99,999 triangles │ kitty 80x48: \\x1b]52")


def test_the_link_is_behind_only_while_frames_waited_for_it():
    """Behind once the skipped frames' polls took more than a quarter of the time since the
    last look, looked at no more than twice a second: the clock is the bar's own."""
    now = [10.0]
    meter = LinkMeter(60.0)
    bar = StatusBar(meter, fps_cap=60.0, fps_reason="", colours="c", clock=lambda: now[0])
    assert "behind" not in bar.link.text()
    meter.skipped = 200  # 200 polls of 2 ms: 0.4 s of the next 1 s spent waiting
    now[0] = 10.4  # too soon for a new look: the last verdict stands
    assert "behind" not in bar.link.text()
    now[0] = 11.0
    assert bar.link.text().endswith(" (link behind)")
    now[0] = 12.0  # no skip in the second since
    assert "behind" not in bar.link.text()


class Both(App):
    """The status bar, and above it a plain label of its whole line."""

    CSS = CSS
    BINDINGS = [("question_mark", "help")]

    def __init__(self, facts: dict) -> None:
        super().__init__()
        self.facts = facts
        self.status = StatusBar(LinkMeter(60.0), fps_cap=60.0, fps_reason="SSH session",
                                colours="256 colours: 日本語 TERM", id="status")

    def compose(self):
        yield Static(id="one", markup=False)
        yield self.status

    def on_mount(self) -> None:
        self.status.show(**self.facts)
        self.query_one("#one", Static).update(self.status.text)

    def action_help(self) -> None:
        self.push_screen(HelpScreen([("q", "Quit")]))


def rows(app: App) -> list[str]:
    return ["".join(s.text for s in strip) for strip in app.screen._compositor.render_strips()]


KITTY = dict(shaders="[i]blinn | phong", paused=False, fps=59.6,
             frame=frame(ao_status="AO raytraced 128/256 spp", file_triangles=99999),
             edited=True, presenter="kitty 1296x774: the terminal answers kitty's query",
             activity="moving", showing="diffuse term, light 2 only")
LONG_NAME = dict(shaders="averyveryverylongshadernamewithoutanyspaceinit", paused=True, fps=0.0,
                 frame=None, edited=False, presenter="x")


PRIORITY = {e.name: e.priority for e in ENTRIES}


def by_name(**texts: str) -> list[str | None]:
    """The bar's texts, entry by entry, from their names (None: absent)."""
    return [texts.get(e.name) for e in ENTRIES]


def entry_forms(bar: StatusBar) -> list[tuple[int, set[str]]]:
    """(priority, every form it may show) of each entry present, left to right."""
    return [(e.priority, {t, *e.shorter(t)}) for e, t in zip(ENTRIES, bar._texts, strict=True)
            if t is not None]


@run_async
async def test_the_bar_fits_its_width_by_priority_without_cutting_a_word():
    """Issue 22: kitty's bar read "kitty 1296x774: the". At every width the line fits; each
    entry shown is whole or one of its shorter forms (cut at a reason, never in a word); an
    entry more important than one shown is missing only where it had no room; the shader,
    what the view shows and the frame rate are there from 60 columns."""
    for facts in (KITTY, LONG_NAME):
        for width in (40, 47, 60, 64, 80, 95, 120, 160, 260):
            app = Both(facts)
            async with app.run_test(size=(width, 3)) as pilot:
                await pilot.pause()
                bar = app.status
                line = rows(app)[1]
                assert line.rstrip() == f" {bar.shown}", (width, line)
                assert cell_len(bar.shown) <= width - 2  # padding 0 1
                if facts is LONG_NAME and width < 50:
                    continue  # one name wider than the bar: the only word ever cut
                forms = entry_forms(bar)
                kept = []
                for part in bar.shown.split(SEPARATOR):  # in order, each an entry's form
                    while part not in forms[0][1]:
                        forms.pop(0)
                    kept.append(forms.pop(0)[0])
                for priority, options in entry_forms(bar):  # a missing entry: no room for it
                    if priority not in kept and priority < max(kept):
                        least = min(map(cell_len, options))
                        assert cell_len(bar.shown) + len(SEPARATOR) + least > width - 2
                if facts is KITTY and width >= 60:  # shader, what the view shows, rate
                    assert {PRIORITY["shaders"], PRIORITY["showing"], PRIORITY["fps"]} <= set(kept)
                if facts is KITTY and width >= 64:
                    assert bar.shown.startswith("[i]blinn | phong │ diffuse term, light 2 only │ "
                                                "60/60 fps")
                if width >= 260:
                    assert bar.shown == bar.text  # room for everything: nothing shortened
                await pilot.resize_terminal(width + 9, 3)  # fitted again at the new width
                await pilot.pause()
                assert rows(app)[1].rstrip() == f" {bar.shown}"
                assert cell_len(bar.shown) <= width + 7


def test_fit_shortens_the_least_important_first_then_drops_it():
    """Encode and render have no shorter form: they go first; kitty's reason, then its size,
    then colours' reason; the room left goes back (kitty's name beside the frame rate)."""
    texts = by_name(shaders="blinn", fps="60/60 fps: SSH session",
                    colours="256 colours: COLORTERM not set", render="render 3.2 ms",
                    encode="encode 1.0 ms",
                    presenter="kitty 1296x774: the terminal answers kitty's query")
    full = fit(ENTRIES, texts, 500)
    assert full == SEPARATOR.join(t for t in texts if t)
    assert fit(ENTRIES, texts, len(full) - 1) == full.replace(
        " │ encode 1.0 ms", "")  # encode has no shorter form: it goes first
    head = "blinn │ 60/60 fps: SSH session │ 256 colours: COLORTERM not set"
    assert fit(ENTRIES, texts, 80) == head + " │ kitty 1296x774"  # 80 cells: its reason goes
    assert fit(ENTRIES, texts, 79) == head + " │ kitty"
    assert fit(ENTRIES, texts, 70) == head
    assert fit(ENTRIES, texts, 50) == "blinn │ 60/60 fps: SSH session │ 256 colours"
    assert fit(ENTRIES, texts, 40) == "blinn │ 60/60 fps: SSH session │ kitty"  # room left
    assert fit(ENTRIES, texts, 20) == "blinn │ 60/60 fps"
    assert fit(ENTRIES, texts, 12) == "blinn"
    assert fit(ENTRIES, by_name(shaders="averyverylongname"), 8) == "averyve…"
    assert heads("still (nothing moves: drawn once per change)") == ["still"]
    assert heads("12 triangles (detail a: b.ply 50%)") == ["12 triangles"]
    assert clauses("diffuse term, light 2 only, probe 3,4") == ["diffuse term, light 2 only",
                                                                "diffuse term"]


@run_async
async def test_help_shows_the_status_in_full():
    """At 40 columns the bar drops kitty's reason and more; `?` lists every entry in full."""
    app = Both(KITTY)
    async with app.run_test(size=(40, 40)) as pilot:
        await pilot.pause()
        assert "the terminal answers" not in app.status.shown
        await pilot.press("question_mark")
        await pilot.pause()
        shown = " ".join(" ".join(rows(app)).split())  # words in order, wrapped or not
        assert "status bar, in full" in shown
        for title, text in app.status.details():
            assert f"{title} {text}" in shown, text
        assert "Graphics kitty 1296x774: the terminal answers kitty's query" in shown


@run_async
async def test_the_bar_repaints_only_when_its_text_changed():
    app = Both(dict(shaders="blinn", paused=True, fps=0.0, frame=None, edited=False,
                    presenter="half-blocks"))
    async with app.run_test(size=(120, 3)) as pilot:
        await pilot.pause()
        painted: list[str] = []
        app.status.update = painted.append
        app.status.show(shaders="blinn", paused=True, fps=0.0, frame=None, edited=True,
                     presenter="half-blocks")
        assert painted == ["blinn │ PAUSED │ 0 KB/s │ 256 colours: 日本語 TERM │ edited │ "
                           "half-blocks"]
        # the same again: an idle status line sends nothing
        app.status.show(shaders="blinn", paused=True, fps=0.0, frame=None, edited=True,
                     presenter="half-blocks")
        assert len(painted) == 1


def test_a_still_views_rate_reads_zero_once_only_status_repaints_went_out():
    from termphong.terminal.link import LinkMeter
    from termphong.tui.status import STATUS_PERIOD, LinkRate

    now = [50.0]
    meter = LinkMeter(60, clock=lambda: now[0])
    rate = LinkRate(meter, clock=lambda: now[0])
    meter.record(40_000, now[0] - 0.01, now[0])  # a frame
    assert rate.text(still=True) == "40 KB/s"  # it just went out
    now[0] += STATUS_PERIOD + 0.01
    meter.record(300, now[0] - 0.001, now[0])  # a status repaint
    assert rate.text(still=False) == "40 KB/s"  # moving: the window's average
    assert rate.text(still=True) == "0 KB/s"  # still: nothing but repaints lately
