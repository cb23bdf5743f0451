"""Colour-mode detection: environment in, (mode, status-bar reason) out."""

import pytest

from termphong.terminal.colors import detect_color_mode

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
