"""The start-up probe: replies parsed, and a terminal that answers nothing costs one timeout."""

from __future__ import annotations

import os
import threading

import pytest

from termphong.terminal.colors import detect_color_mode
from termphong.terminal.probe import QUERIES, exchange, parse_replies, probe_terminal

XTERM = (b"\x1bP1$r0;38:2::1:2:3m\x1b\\\x1bP0+r524742\x1b\\\x1bP0+r5463\x1b\\"
         b"\x1b[?64;1;2;6;9;15;16;17;18;21;22;28c")


def test_xterms_reply_means_truecolor():
    report = parse_replies(XTERM)
    assert report.truecolor is True and report.why == "the terminal says so"
    assert report.answered and not report.sixel and report.attributes[0] == 64


def test_a_palette_answer_and_the_other_replies():
    report = parse_replies(b"\x1bP1$r0;38;5;16m\x1b\\\x1b_Gi=31;OK\x1b\\\x1b[6;14;7t"
                           b"\x1b[?62;4c")
    assert report.truecolor is False
    assert report.kitty_graphics is True and report.cell_pixels == (7, 14) and report.sixel
    assert parse_replies(b"\x1bP1+r524742=\x1b\\\x1b[?1;2c").truecolor is True  # XTGETTCAP RGB
    da1_alone = parse_replies(b"\x1b[?6c")  # answered, and nothing else is known
    assert da1_alone.answered and da1_alone.attributes == (6,) and not da1_alone.sixel
    assert da1_alone.truecolor is None and da1_alone.why == "no answer"
    assert da1_alone.kitty_graphics is None and da1_alone.cell_pixels is None
    assert parse_replies(b"").truecolor is None and not parse_replies(b"").answered


def test_a_pty_that_answers_nothing_falls_back_after_the_timeout():
    master, slave = os.openpty()
    try:
        report = probe_terminal(slave, slave, {"TERM": "xterm-256color"}, timeout=0.1)
        assert os.read(master, 4096) == QUERIES.encode()  # everything asked in one write
    finally:
        os.close(master)
        os.close(slave)
    assert not report.answered and report.truecolor is None
    assert detect_color_mode({"TERM": "xterm-256color"}, "auto", True, report)[0] == "256"


def test_a_terminal_that_answers_ends_the_wait_at_its_da1_reply():
    master, slave = os.openpty()

    def terminal() -> None:
        asked = b""
        while not asked.endswith(b"\x1b[c"):
            asked += os.read(master, 4096)
        os.write(master, XTERM)

    thread = threading.Thread(target=terminal, daemon=True)
    thread.start()
    try:
        data = exchange(slave, slave, timeout=30.0)  # returns at the DA1 reply, not at 30 s
    finally:
        thread.join(5)
        os.close(master)
        os.close(slave)
    assert parse_replies(data).truecolor is True


@pytest.mark.evidence
def test_in_tmux_tmux_is_asked(tmp_path):
    """Inside tmux the answer comes from tmux's own settings, not from the terminal behind it."""
    import shutil
    import subprocess
    import sys
    import time

    if not shutil.which("tmux"):
        pytest.skip("tmux is not installed")
    sock = str(tmp_path / "tmux.sock")
    out = tmp_path / "out.txt"
    code = ("import os; from termphong.terminal.probe import probe_terminal; "
            f"open({str(out)!r}, 'w').write(probe_terminal(0, 1, os.environ).why)")
    base = ["tmux", "-S", sock, "-f", "/dev/null"]
    env = dict(os.environ)
    env.pop("TMUX", None)
    subprocess.run([*base, "new-session", "-d", "-x", "80", "-y", "24", "sleep 60"], check=True,
                   env=env)
    try:
        subprocess.run([*base, "set", "-g", "terminal-features", "*:RGB"], check=True, env=env)
        subprocess.run([*base, "new-window", f"{sys.executable} -c {code!r}"], check=True,
                       env=env)
        deadline = time.monotonic() + 20
        while not (out.exists() and out.read_text()) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert out.read_text() == "tmux says so"
    finally:
        subprocess.run([*base, "kill-server"], env=env)
