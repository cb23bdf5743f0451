"""The viewer's status bar: what each entry says, the link entry on an injected clock, a
narrow terminal's cut (where one label of the whole line ends), and no repaint while the
line is unchanged."""

from __future__ import annotations

from textual.app import App
from textual.widgets import Static

import termphong
from termphong.shading.registry import get_shader
from termphong.terminal.link import LinkMeter
from termphong.tui.status import StatusBar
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
    """The status bar and, above it, the single label it used to be."""

    CSS = CSS

    def __init__(self, facts: dict) -> None:
        super().__init__()
        self.facts = facts
        self.bar = StatusBar(LinkMeter(60.0), fps_cap=60.0, fps_reason="",
                             colours="256 colours: 日本語 TERM", id="status")

    def compose(self):
        yield Static(id="one", markup=False)
        yield self.bar

    def on_mount(self) -> None:
        self.bar.show(**self.facts)
        self.query_one("#one", Static).update(self.bar.text)


def rows(app: App) -> list[str]:
    return ["".join(s.text for s in strip) for strip in app.screen._compositor.render_strips()]


@run_async
async def test_a_narrow_terminal_cuts_the_line_as_one_label_of_it_would():
    cases = [
        dict(shaders="[i]blinn | phong", paused=False, fps=59.6, frame=frame(ao_status="AO "
             "raytraced 128/256 spp", file_triangles=99999), edited=True,
             presenter="half-blocks 80x44: SSH session, so no pixels"),
        dict(shaders="averyveryverylongshadernamewithoutanyspaceinit", paused=True, fps=0.0,
             frame=None, edited=False, presenter="x"),
    ]
    for facts in cases:
        for width in (12, 17, 23, 31, 40, 47, 58, 64, 77, 80, 95, 120, 160, 200):
            app = Both(facts)
            async with app.run_test(size=(width, 3)) as pilot:
                await pilot.pause()
                one, bar = rows(app)[:2]
                assert bar == one, (width, one, bar)
                await pilot.resize_terminal(width + 9, 3)  # and again at the new width
                await pilot.pause()
                one, bar = rows(app)[:2]
                assert bar == one, (width + 9, one, bar)


@run_async
async def test_the_bar_repaints_only_when_its_text_changed():
    app = Both(dict(shaders="blinn", paused=True, fps=0.0, frame=None, edited=False,
                    presenter="half-blocks"))
    async with app.run_test(size=(120, 3)) as pilot:
        await pilot.pause()
        painted: list[str] = []
        app.bar.update = painted.append
        app.bar.show(shaders="blinn", paused=True, fps=0.0, frame=None, edited=True,
                     presenter="half-blocks")
        assert painted == ["blinn │ PAUSED │ 0 KB/s │ 256 colours: 日本語 TERM │ edited │ "
                           "half-blocks"]
        # the same again: an idle status line sends nothing
        app.bar.show(shaders="blinn", paused=True, fps=0.0, frame=None, edited=True,
                     presenter="half-blocks")
        assert len(painted) == 1
