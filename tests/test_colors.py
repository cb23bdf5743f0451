"""Colour-mode detection: environment in, (mode, status-bar reason) out."""

import pytest

from termphong.terminal.colors import (
    VIEW_MODES,
    ColorMode,
    decided_without_asking,
    detect_color_mode,
    dithered,
)
from termphong.terminal.probe import TerminalReport

TABLE = [
    # (env, requested, is_tty, mode, reason)
    (
        {"COLORTERM": "truecolor", "TERM": "xterm-256color"},
        "auto",
        True,
        "truecolor",
        "truecolor: COLORTERM=truecolor",
    ),
    (
        {"COLORTERM": "24bit", "TERM": "xterm"},
        "auto",
        True,
        "truecolor",
        "truecolor: COLORTERM=24bit",
    ),
    ({"COLORTERM": "TrueColor "}, "auto", True, "truecolor", "truecolor: COLORTERM=truecolor"),
    ({"TERM": "xterm-256color"}, "auto", True, "256", "256 colours: COLORTERM not set"),
    (
        {"TERM": "xterm-256color", "COLORTERM": "yes"},
        "auto",
        True,
        "256",
        "256 colours: COLORTERM not set",
    ),
    ({"TERM": "tmux-256color"}, "auto", True, "256", "256 colours: tmux, COLORTERM not set"),
    (
        {"TERM": "screen-256color", "TMUX": "/tmp/tmux-0/default,1,0"},
        "auto",
        True,
        "256",
        "256 colours: tmux, COLORTERM not set",
    ),
    ({"TERM": "screen-256color"}, "auto", True, "256", "256 colours: screen, COLORTERM not set"),
    ({"TERM": "screen"}, "auto", True, "16", "16 colours: screen, TERM=screen"),
    (
        {"TERM": "xterm-256color", "STY": "1234.pts-0.host"},  # screen with its TERM set
        "auto",
        True,
        "256",
        "256 colours: screen, COLORTERM not set",
    ),
    ({"TERM": "xterm"}, "auto", True, "16", "16 colours: TERM=xterm"),
    ({"TERM": "linux"}, "auto", True, "16", "16 colours: TERM=linux"),
    ({}, "auto", True, "16", "16 colours: TERM not set"),
    ({"TERM": "xterm-direct"}, "auto", True, "truecolor", "truecolor: TERM=xterm-direct"),
    (
        {"TERM": "xterm-256color", "NO_COLOR": "1"},
        "auto",
        True,
        "mono",
        "no colour: NO_COLOR is set",
    ),
    (
        {"COLORTERM": "truecolor", "NO_COLOR": "yes"},
        "auto",
        True,
        "mono",
        "no colour: NO_COLOR is set",
    ),
    # An empty NO_COLOR does not count (no-color.org).
    (
        {"TERM": "xterm-256color", "NO_COLOR": ""},
        "auto",
        True,
        "256",
        "256 colours: COLORTERM not set",
    ),
    (
        {"TERM": "xterm", "TEXTUAL_COLOR_SYSTEM": "truecolor"},
        "auto",
        True,
        "truecolor",
        "truecolor: TEXTUAL_COLOR_SYSTEM=truecolor",
    ),
    (
        {"COLORTERM": "truecolor", "TEXTUAL_COLOR_SYSTEM": "256"},
        "auto",
        True,
        "256",
        "256 colours: TEXTUAL_COLOR_SYSTEM=256",
    ),
    (
        {"TERM": "xterm-256color", "TEXTUAL_COLOR_SYSTEM": "standard"},
        "auto",
        True,
        "16",
        "16 colours: TEXTUAL_COLOR_SYSTEM=standard",
    ),
    (
        {"TERM": "xterm-256color", "TEXTUAL_COLOR_SYSTEM": "auto"},
        "auto",
        True,
        "256",
        "256 colours: COLORTERM not set",
    ),
    # Explicit --colors wins over every variable...
    ({"TERM": "xterm"}, "truecolor", True, "truecolor", "truecolor: --colors truecolor"),
    ({"COLORTERM": "truecolor", "NO_COLOR": "1"}, "256", True, "256", "256 colours: --colors 256"),
    ({"COLORTERM": "truecolor"}, "16", True, "16", "16 colours: --colors 16"),
    ({"COLORTERM": "truecolor"}, "mono", True, "mono", "no colour: --colors mono"),
    # ...but not over a terminal that cannot run a full-screen view at all.
    ({"TERM": "dumb"}, "auto", True, "dumb", "not a terminal: TERM=dumb"),
    (
        {"TERM": "dumb", "COLORTERM": "truecolor"},
        "truecolor",
        True,
        "dumb",
        "not a terminal: TERM=dumb",
    ),
    ({"COLORTERM": "truecolor"}, "auto", False, "dumb", "not a terminal: output is not a TTY"),
]


@pytest.mark.parametrize(("env", "requested", "is_tty", "mode", "reason"), TABLE)
def test_detection_table(env, requested, is_tty, mode, reason):
    assert detect_color_mode(env, requested, is_tty) == (mode, reason)


def test_unknown_request_is_rejected():
    with pytest.raises(ValueError, match="unknown colour mode 'rgb'"):
        detect_color_mode({}, "rgb")


def test_reasons_fit_a_status_bar():
    assert max(len(detect_color_mode(env, req, tty)[1]) for env, req, tty, *_ in TABLE) <= 45


YES = TerminalReport(truecolor=True, why="the terminal says so", answered=True)
NO = TerminalReport(truecolor=False, why="the terminal maps 24-bit colour", answered=True)
TMUX_YES = TerminalReport(truecolor=True, why="tmux says so", answered=True)


@pytest.mark.parametrize(
    ("env", "requested", "report", "mode", "reason"),
    [
        # OpenSSH: TERM arrives, COLORTERM does not; the terminal's answer decides.
        ({"TERM": "xterm-256color"}, "auto", YES, "truecolor", "truecolor: the terminal says so"),
        ({"TERM": "xterm"}, "auto", YES, "truecolor", "truecolor: the terminal says so"),
        ({"TERM": "tmux-256color", "TMUX": "/tmp/t,1,0"}, "auto", TMUX_YES, "truecolor",
         "truecolor: tmux says so"),
        # no answer, or a "no": today's rules
        ({"TERM": "xterm-256color"}, "auto", TerminalReport(), "256",
         "256 colours: COLORTERM not set"),
        ({"TERM": "xterm-256color"}, "auto", NO, "256", "256 colours: COLORTERM not set"),
        ({"TERM": "xterm"}, "auto", NO, "16", "16 colours: TERM=xterm"),
        # the environment and --colors still win when they say so
        ({"TERM": "xterm-256color"}, "256", YES, "256", "256 colours: --colors 256"),
        ({"TERM": "xterm-256color", "NO_COLOR": "1"}, "auto", YES, "mono",
         "no colour: NO_COLOR is set"),
        ({"COLORTERM": "truecolor"}, "auto", NO, "truecolor", "truecolor: COLORTERM=truecolor"),
        ({"TERM": "dumb"}, "auto", YES, "dumb", "not a terminal: TERM=dumb"),
    ],
)
def test_the_terminals_answer(env, requested, report, mode, reason):
    assert detect_color_mode(env, requested, True, report) == (mode, reason)


def test_probe_only_when_the_environment_does_not_decide():
    assert decided_without_asking({"TERM": "xterm-256color"}) is None
    assert decided_without_asking({"TERM": "xterm"}) is None
    for env, requested in [({"COLORTERM": "truecolor"}, "auto"), ({"TERM": "x"}, "16"),
                           ({"NO_COLOR": "1"}, "auto"), ({"TERM": "xterm-direct"}, "auto"),
                           ({"TEXTUAL_COLOR_SYSTEM": "256"}, "auto"), ({"TERM": "dumb"}, "auto")]:
        assert decided_without_asking(env, requested) is not None


def test_color_mode_is_one_table():
    assert [m.value for m in ColorMode] == list(VIEW_MODES)
    assert ColorMode("256") == "256"  # (the palettes themselves: test_quantize)
    assert ColorMode.TRUECOLOR.ssh_budget == 1_000_000.0
    assert {m.system_name for m in ColorMode} == {"truecolor", "256", "standard"}


def test_the_view_dithers_except_truecolor_below_8_bits():
    assert dithered("truecolor", 8) and dithered(ColorMode.TRUECOLOR, 8)
    assert not any(dithered("truecolor", bits) for bits in range(4, 8))
    assert all(dithered(mode, bits) for mode in ("256", "16", "mono") for bits in range(4, 9))


def test_help_says_how_to_forward_colorterm_over_ssh(monkeypatch):
    import asyncio

    import termphong
    from termphong.tui.app import TermphongApp
    from termphong.tui.help import colour_hint
    from termphong.tui.options import ViewerOptions

    ssh = {"SSH_CONNECTION": "127.0.0.1 5 127.0.0.1 22"}
    assert "SendEnv COLORTERM" in colour_hint("256", ssh)
    assert "SetEnv COLORTERM=truecolor" in colour_hint("256", ssh)
    assert colour_hint("256", {}) is None and colour_hint("truecolor", ssh) is None

    monkeypatch.setenv("SSH_CONNECTION", ssh["SSH_CONNECTION"])
    scene = termphong.load_scene("seed")

    async def run() -> str:
        app = TermphongApp(scene, ViewerOptions(color_mode="256", paused=True))
        async with app.run_test(size=(100, 40)) as pilot:
            await pilot.press("question_mark")
            await pilot.pause()
            return str(app.screen.query_one("#colour-hint").render())

    assert "AcceptEnv COLORTERM" in asyncio.run(run())
