"""Keys typed while the start-up probe holds the terminal are acted upon, in order."""

from __future__ import annotations

import os
import sys
import threading

from ptyterm import TermSession, child_env
from termphong.terminal.probe import END, exchange, parse_replies, typed_ahead

DA1 = b"\x1b[?62;22c"
XTERM = (b"\x1bP1$r0;38:2::1:2:3m\x1b\\\x1bP0+r524742\x1b\\\x1b_Gi=31;ENOTSUPPORTED\x1b\\"
         b"\x1b[6;14;7t" + DA1)


def test_the_answers_are_taken_out_and_the_keys_kept_in_order():
    first = XTERM.index(b"\x1bP0+r")  # a key comes between two answers, never inside one
    assert typed_ahead(b"p" + XTERM[:first] + b"3" + XTERM[first:] + b"\x1b[A") == b"p3\x1b[A"
    assert typed_ahead(XTERM) == b""
    assert parse_replies(b"p" + XTERM).truecolor is True  # a key does not hide an answer


def test_no_key_typed_during_the_exchange_is_lost():
    """Keys before the answers are returned in the data; keys after DA1 stay in the tty."""
    master, slave = os.openpty()

    def terminal() -> None:
        asked = b""
        while not asked.endswith(END.encode()):
            asked += os.read(master, 4096)
        os.write(master, b"p" + XTERM + b"q")

    thread = threading.Thread(target=terminal, daemon=True)
    thread.start()
    try:
        data = exchange(slave, slave, timeout=30.0)
        thread.join(5)
        os.set_blocking(slave, False)
        try:
            rest = os.read(slave, 4096)
        except BlockingIOError:
            rest = b""
    finally:
        os.close(master)
        os.close(slave)
    assert typed_ahead(data) + rest == b"pq"


def test_keys_typed_while_the_viewer_probes_the_terminal_are_acted_upon():
    """Without COLORTERM the viewer asks the terminal; `p` and `3` typed before it answers must
    pause the view and pick the third shader, as they do once the viewer runs."""
    env = child_env({"COLORTERM": None, "NO_COLOR": None, "TMUX": None, "STY": None})
    argv = [sys.executable, "-m", "termphong", "seed", "--exit-after", "60"]
    with TermSession(argv, 120, 30, env, answer_queries=False) as term:
        term.wait_for(lambda t: END.encode() in bytes(t._raw), timeout=30,
                      what="the probe's questions")
        term.send("p3")  # typed while the probe waits for the terminal's DA1 answer
        term.send(DA1)
        term.wait_for(lambda t: "PAUSED" in t.text() and "phong" in t.text(), timeout=60,
                      what="the view paused on the third shader")
        assert "blinn" not in term.text().split("PAUSED")[0].lower()
