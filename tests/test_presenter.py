"""The presenter seam (issue 9): which presenter `--graphics` picks and why, and the viewer's
pixels end to end in a real pty, decoded from the kitty APCs and sixel DCSs it writes.

The pty's pixel size is set by the child itself before it becomes the viewer (TIOCSWINSZ with
ws_xpixel / ws_ypixel), and this side answers the graphics query like a kitty or a sixel
terminal would (or not at all). The scene is the seed with nothing spinning, so every frame
is `render()` of the same state and a frame is drawn once per change.
"""

from __future__ import annotations

import asyncio
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from textual.widgets import RadioButton

import termphong
from graphics_decode import GraphicsStripper, kitty_events, sixel_images
from ptyterm import TermSession, child_env
from termphong.terminal import probe
from termphong.terminal.link import PIXEL_SSH_BUDGET, LinkMeter
from termphong.terminal.presenters import (
    HALFBLOCKS,
    KITTY,
    SIXEL,
    GraphicsChoice,
    choose_graphics,
    make_presenter,
)
from termphong.terminal.probe import TerminalReport, parse_replies
from termphong.tui.panel import Choice
from test_app import make_app, settle
from test_ssh_viewer import START_TIMEOUT, quit_viewer, require_viewer, stats_line

CELL = (8, 16)  # pixels of one cell in the pty
COLS, ROWS = 40, 12
VIEW = (COLS * CELL[0], (ROWS - 2) * CELL[1])  # the view: every row but status and footer
PLAIN_ENV = {"TERM": "xterm-256color", "COLORTERM": "truecolor", "TMUX": None, "STY": None,
             "KITTY_WINDOW_ID": None, "TERM_PROGRAM": None, "SSH_CONNECTION": None,
             "SSH_CLIENT": None, "SSH_TTY": None, "NO_COLOR": None}
KITTY_REPORT = TerminalReport(answered=True, attributes=(62, 22), kitty_graphics=True)


# -- choosing -----------------------------------------------------------------------------


def test_replies_parsed_in_any_order():
    report = parse_replies(b"\x1b[6;16;8t\x1b_Gi=31;OK\x1b\\\x1b[?62;4;22c")
    assert report.answered and report.kitty_graphics and report.sixel
    assert report.cell_pixels == (8, 16)
    assert parse_replies(b"\x1b[?1;2c").attributes == (1, 2)
    assert parse_replies(b"\x1b[6;0;0t").cell_pixels is None  # a size of 0: none


@pytest.mark.parametrize("env, report, name, why", [
    ({}, KITTY_REPORT, KITTY, "the terminal answers kitty's query"),
    ({}, TerminalReport(answered=True, attributes=(62, 4)), SIXEL, "the terminal reports sixel"),
    ({"TERM": "xterm-kitty"}, TerminalReport(answered=True, attributes=(62,)), HALFBLOCKS,
     "no kitty graphics or sixel"),  # its answer beats a hint
    ({"TERM": "xterm-kitty"}, TerminalReport(), KITTY, "TERM=xterm-kitty"),
    ({"TERM_PROGRAM": "WezTerm"}, TerminalReport(), KITTY, "TERM_PROGRAM=WezTerm"),
    ({"TERM_PROGRAM": "iTerm.app"}, TerminalReport(), SIXEL, "TERM_PROGRAM=iTerm.app"),
    ({}, TerminalReport(), HALFBLOCKS, "no answer to the graphics query"),
    ({"TMUX": "/tmp/tmux-0/default,1,0"}, KITTY_REPORT, HALFBLOCKS,
     "inside tmux, which passes no graphics through"),
    ({"TERM": "screen-256color"}, KITTY_REPORT, HALFBLOCKS,
     "inside screen, which passes no graphics through"),
])
def test_auto(env, report, name, why):
    choice = choose_graphics("auto", env, report, CELL)
    assert (choice.name, choice.reason) == (name, why)


def test_explicit_choice_is_obeyed_but_needs_a_pixel_size():
    assert choose_graphics("sixel", {"TMUX": "x"}, None, CELL).name == SIXEL
    assert choose_graphics("halfblocks", {}, KITTY_REPORT, CELL).name == HALFBLOCKS
    none = choose_graphics("kitty", {}, None, None)
    assert none == GraphicsChoice(HALFBLOCKS, "--graphics kitty, but the terminal reports "
                                  "no pixel size")
    # the probe's CSI 16 t answer stands in for a tty that reports no pixel size
    probed = dataclasses.replace(KITTY_REPORT, cell_pixels=(9, 18))
    assert choose_graphics("auto", {}, probed, None).cell_pixels == (9, 18)
    with pytest.raises(ValueError, match="--graphics"):
        choose_graphics("iterm", {}, None, CELL)


def test_kitty_pixels_go_by_file_only_on_kittys_own_machine():
    local = {"KITTY_WINDOW_ID": "1"}
    assert choose_graphics("auto", local, KITTY_REPORT, CELL).medium == "file"
    assert choose_graphics("auto", {**local, "SSH_CONNECTION": "1 2 3 4"}, KITTY_REPORT,
                           CELL).medium == "direct"
    assert choose_graphics("auto", {}, KITTY_REPORT, CELL).medium == "direct"  # not kitty


@pytest.mark.parametrize("name", [KITTY, SIXEL])
def test_link_seconds_is_the_last_frames_share_of_the_budget(name):
    rng = np.random.default_rng(9)
    frame = rng.integers(0, 256, (32, 48, 3), dtype=np.uint8)
    presenter = make_presenter(GraphicsChoice(name, "test", cell_pixels=CELL, budget=100_000))
    sent = presenter.encode(frame, (6, 2)).graphics
    assert sent and presenter.link_seconds == pytest.approx(len(sent.encode()) / 100_000)
    assert presenter.encode(frame, (6, 2)).graphics is None  # unchanged: nothing, no cost
    assert presenter.link_seconds == 0.0
    free = make_presenter(GraphicsChoice(name, "test", cell_pixels=CELL))
    free.encode(frame, (6, 2))
    assert free.link_seconds == 0.0  # no budget: the link costs no frame time


# -- the viewer in a pty --------------------------------------------------------------------


class PixelTerm(TermSession):
    """A pty terminal that answers the graphics query as `answer` says ("kitty", "sixel" or
    None: silence) and hides the graphics escapes from pyte (it would draw them as text)."""

    def __init__(self, argv, env, answer: str | None) -> None:
        self.answer = answer
        self.stripper = GraphicsStripper()
        super().__init__(argv, COLS, ROWS, env, answer_queries=answer is not None)

    def _ingest(self, data: bytes) -> None:
        with self._lock:
            self._raw += data
            self._chunks.append((time.monotonic(), len(data)))  # for byte_rate, wait_quiet
            if self.answer and b"a=q" in data and b"\x1b[c" in data:
                data = data.replace(b"\x1b[c", b"")  # answered here, not by pyte
                kitty = b"\x1b_Gi=31;OK\x1b\\" if self.answer == "kitty" else b""
                da1 = b"\x1b[?62;4;22c" if self.answer == "sixel" else b"\x1b[?62;22c"
                self.send(kitty + da1)
            self._stream.feed(self.tracker.feed(self.stripper.feed(data)))


def _argv(scene: Path, *args: str) -> list[str]:
    """The viewer, started by a child that first gives its pty a pixel size."""
    xpix, ypix = COLS * CELL[0], ROWS * CELL[1]
    boot = ("import fcntl, os, struct, sys, termios; "
            f"fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack('HHHH', {ROWS}, {COLS}, "
            f"{xpix}, {ypix})); os.execv(sys.executable, [sys.executable] + sys.argv[1:])")
    return [sys.executable, "-c", boot, "-m", "termphong", str(scene), *args]


def _expected(scene, size=VIEW, shader=None):
    frame = termphong.render(scene, *size, shader=shader or scene.shader)
    return termphong.to_rgb8(frame, scene.gamma)


def _status(s: TermSession) -> str:
    return s.screen_text()[ROWS - 2]


def _transmissions(s: TermSession) -> list:
    return [e for e in kitty_events(s.raw()) if e.image is not None]


@pytest.mark.parametrize("env, medium", [({}, "d"), ({"KITTY_WINDOW_ID": "7"}, "t")])
def test_kitty_stream_equals_render(still_seed, env, medium):
    path, scene = still_seed
    with PixelTerm(_argv(path), child_env({**PLAIN_ENV, **env}), "kitty") as s:
        first = s.wait_for(_transmissions, START_TIMEOUT, what="a kitty image")[0]
        assert first.keys["a"] == "T" and first.keys["q"] == "2"
        assert first.keys.get("t", "d") == medium
        assert (first.keys["c"], first.keys["r"]) == (str(COLS), str(ROWS - 2))
        assert first.image.shape == (VIEW[1], VIEW[0], 3)
        assert np.array_equal(first.image, _expected(scene))  # every pixel, exactly
        raw = s.raw()
        start = raw.index(b"\x1b_Ga=T")
        assert raw.rfind(b"\x1b[?2026h", 0, start) > raw.rfind(b"\x1b[?2026l", 0, start)
        assert raw[:start].endswith(b"\x1b7\x1b[1;1H")  # at the view's top-left cell
        if medium == "d":
            chunks = [m for m in kitty_chunks(raw)]
            assert len(chunks) > 1 and max(len(c) for c in chunks) <= 4096
        assert quit_viewer(s) == 0
        tail = kitty_events(s.raw())[-1]
        assert tail.keys["a"] == "d" and tail.keys["d"] == "I"  # the image removed on exit
        assert s.terminal_restored()


def kitty_chunks(raw: bytes) -> list[bytes]:
    from graphics_decode import APC

    return [m.group(2) or b"" for m in APC.finditer(raw)]


def test_kitty_image_leaves_while_help_is_up(still_seed):
    path, scene = still_seed
    with PixelTerm(_argv(path), child_env(PLAIN_ENV), "kitty") as s:
        s.wait_for(_transmissions, START_TIMEOUT, what="a kitty image")
        mark = len(s.raw())
        s.send("?")
        s.wait_for(lambda t: any(e.keys.get("a") == "d" and e.keys.get("d") == "i"
                                 for e in kitty_events(t.raw_since(mark))), 10,
                   what="the image hidden under the help screen")
        s.wait_for_text("keys and mouse")
        mark = len(s.raw())
        s.send_key("escape")
        s.wait_for(lambda t: any(e.keys.get("a") == "p"
                                 for e in kitty_events(t.raw_since(mark))), 10,
                   what="the image placed again")
        mark = len(s.raw())
        s.send("3")  # phong: a new frame, a new image under the same id
        event = s.wait_for(lambda t: [e for e in kitty_events(t.raw_since(mark))
                                      if e.image is not None], 20, what="a phong frame")[0]
        assert event.keys["i"] == _transmissions(s)[0].keys["i"]
        assert np.array_equal(event.image, _expected(scene, shader="phong"))
        assert quit_viewer(s) == 0


def test_sixel_stream_matches_render(still_seed):
    path, scene = still_seed
    with PixelTerm(_argv(path, "--exit-after", "6"), child_env(PLAIN_ENV), "sixel") as s:
        image = s.wait_for(lambda t: sixel_images(t.raw()), START_TIMEOUT,
                           what="a sixel image")[0]
        expected = _expected(scene)
        assert image.shape == expected.shape
        assert np.abs(image.astype(int) - expected).mean() <= 4.0
        assert s.wait_exit(30) == 0
        stats = stats_line(s.raw())
        assert stats["presenter"] == "sixel" and stats["resolution"] == "x".join(map(str, VIEW))
        assert len(sixel_images(s.raw())) == 1  # a still scene: one frame, sent once


def test_silent_terminal_gives_halfblocks_and_says_why(still_seed):
    path, _ = still_seed
    with PixelTerm(_argv(path, "--exit-after", "4"), child_env(PLAIN_ENV), None) as s:
        s.wait_for(lambda t: "half-blocks" in _status(t) or t.exit_status() is not None,
                   START_TIMEOUT, what="the status bar")
        assert s.wait_exit(30) == 0
        raw = s.raw()
        assert b"\x1b_G" not in raw.replace((probe.GRAPHICS_QUERIES + probe.END).encode(), b"")
        assert stats_line(raw)["presenter"] == "halfblocks"


@pytest.mark.parametrize("answer, label", [
    (None, "half-blocks 240x20: no answer to the graphics query"),
    ("kitty", "kitty 1920x160: the terminal answers kitty's query"),
])
def test_status_bar_names_presenter_resolution_and_why(still_seed, monkeypatch, answer, label):
    """On a terminal wide enough for the whole status bar."""
    path, _ = still_seed
    monkeypatch.setattr(sys.modules[__name__], "COLS", 240)
    with PixelTerm(_argv(path), child_env(PLAIN_ENV), answer) as s:
        s.wait_for(lambda t: label in _status(t), START_TIMEOUT, what=label)
        s.send("q")
        assert s.wait_exit(20) == 0


def test_paused_view_is_full_resolution():
    """A spinning scene may render smaller (the terminal scales it up); paused, it is full."""
    require_viewer()
    with PixelTerm(_argv(Path(termphong.scene.scenes_dir() / "seed.toml")),
                   child_env(PLAIN_ENV), "kitty") as s:
        s.wait_for(lambda t: len(_transmissions(t)) > 3, START_TIMEOUT, what="spinning frames")
        mark = len(s.raw())
        s.send("p")
        full = (VIEW[1], VIEW[0], 3)
        event = s.wait_for(lambda t: [e for e in kitty_events(t.raw_since(mark))
                                      if e.image is not None and e.image.shape == full], 20,
                           what="a full-size frame once paused")[-1]
        assert (event.keys["c"], event.keys["r"]) == (str(COLS), str(ROWS - 2))
        assert quit_viewer(s) == 0


def test_compare_and_resize_in_pixels(still_seed):
    """Compare mode draws both halves (and the divider) into the one image; a resize sends an
    image of the new cell box at the new pixel size."""
    from termphong.renderer.compose import DIVIDER

    path, scene = still_seed
    with PixelTerm(_argv(path), child_env(PLAIN_ENV), "kitty") as s:
        s.wait_for(_transmissions, START_TIMEOUT, what="a kitty image")
        mark = len(s.raw())
        s.send("c")  # phong | blinn, the report's figure
        width, height = VIEW[0], VIEW[1] - CELL[1]  # the labels above the halves take a row
        event = s.wait_for(lambda t: [e for e in kitty_events(t.raw_since(mark))
                                      if e.image is not None and e.image.shape[0] == height],
                           20, what="the compare frame")[-1]
        left = (width - 1) // 2
        expected = np.concatenate([
            _expected(scene, (left, height), "phong"),
            np.broadcast_to(DIVIDER, (height, 1, 3)),
            _expected(scene, (width - 1 - left, height), "blinn")], axis=1)
        assert np.array_equal(event.image, expected)
        assert s.raw()[:mark + event.offset].rfind(b"\x1b7\x1b[2;1H\x1b_Ga=T") > mark
        s.wait_for_text("Phong")  # the labels stay text
        mark = len(s.raw())
        s.resize(COLS - 10, ROWS)  # (the pty now reports no pixels: the start's cell size holds)
        event = s.wait_for(lambda t: [e for e in kitty_events(t.raw_since(mark))
                                      if e.image is not None and e.keys["c"] == str(COLS - 10)],
                           20, what="a frame for the new size")[-1]
        assert event.keys["r"] == str(ROWS - 3)
        assert event.image.shape == ((ROWS - 3) * CELL[1], (COLS - 10) * CELL[0], 3)
        assert quit_viewer(s) == 0


def test_g_switches_to_halfblocks_and_back(still_seed):
    """g: the image is removed and the view is drawn in half-blocks (= render at cells x 2
    rows); g again: pixels again."""
    from test_ssh_viewer import view_pixels

    path, scene = still_seed
    with PixelTerm(_argv(path), child_env(PLAIN_ENV), "kitty") as s:
        s.wait_for(_transmissions, START_TIMEOUT, what="a kitty image")
        mark = len(s.raw())
        s.send("g")
        s.wait_for(lambda t: any(e.keys.get("a") == "d" and e.keys.get("d") == "I"
                                 for e in kitty_events(t.raw_since(mark))), 10,
                   what="the image removed")
        halfblocks = _expected(scene, (COLS, 2 * (ROWS - 2)))
        # (the view is blank between the switch and the first half-block frame)
        s.wait_for(lambda t: (p := view_pixels(t)) is not None and np.array_equal(p, halfblocks),
                   20, what="half-block cells equal to render()")
        mark = len(s.raw())
        s.send("g")
        event = s.wait_for(lambda t: [e for e in kitty_events(t.raw_since(mark))
                                      if e.image is not None], 20, what="pixels again")[-1]
        assert np.array_equal(event.image, _expected(scene))
        assert quit_viewer(s) == 0


# -- the presenter in the panel (headless, Pilot) -------------------------------------------


async def _panel_switch() -> None:
    app = make_app(paused=True, show_panel=True,
                   graphics=GraphicsChoice(KITTY, "test", cell_pixels=CELL))
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot, app)
        choice = app.query_one("#presenter", Choice)
        assert [b.label.plain for b in choice.query(RadioButton)] == ["kitty pixels",
                                                                      "half-blocks"]
        assert choice.choice == "pixels" and app.view.frame.state.presenter == KITTY
        choice.focus()
        await pilot.press("right", "enter")  # half-blocks: the app switches, as g does
        await settle(pilot, app)
        assert app.view.graphics.name == HALFBLOCKS
        assert app.view.frame.state.presenter == HALFBLOCKS
        assert "half-blocks" in app.status.text
        await pilot.press("escape")  # leave the panel, then g: back to pixels, panel follows
        app.action_graphics()
        await settle(pilot, app)
        assert app.view.graphics.name == KITTY and choice.choice == "pixels"
        assert app.view.frame.state.presenter == KITTY and not app.dirty  # no scene edit


def test_panel_switches_presenter():
    asyncio.run(_panel_switch())


async def _budget_follows_the_presenter() -> None:
    meter = LinkMeter(30, budget=PIXEL_SSH_BUDGET)  # as run.py makes it over SSH
    app = make_app(paused=True, meter=meter, halfblocks_budget=1e6,
                   graphics=GraphicsChoice(KITTY, "test", cell_pixels=CELL,
                                           budget=PIXEL_SSH_BUDGET))
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot, app)
        app.action_graphics()  # g: half-blocks
        await settle(pilot, app)
        assert app.view.graphics.name == HALFBLOCKS and meter.budget == 1e6
        app.action_graphics()  # g: pixels again
        await settle(pilot, app)
        assert app.view.graphics.name == KITTY and meter.budget == PIXEL_SSH_BUDGET


def test_g_switches_the_links_byte_budget_with_the_presenter():
    """Over SSH pixels get 4 MB/s, half-blocks 1 MB/s: a g switch must not keep the other's."""
    asyncio.run(_budget_follows_the_presenter())


async def _no_choice_without_pixels() -> None:
    app = make_app(paused=True, show_panel=True,
                   graphics=GraphicsChoice(HALFBLOCKS, "no answer to the graphics query"))
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot, app)
        assert not app.query("#presenter")  # half-blocks only: nothing to choose
        assert app.query("#gamma")


def test_panel_offers_no_presenter_without_pixels():
    asyncio.run(_no_choice_without_pixels())
