"""The real `termphong` binary on a pseudo-terminal (ptyterm + pyte): keys in, screen out."""

from __future__ import annotations

import json
import shutil
import sys

import pytest

from ptyterm import spawn

TERMPHONG = shutil.which("termphong")
ARGV = [TERMPHONG] if TERMPHONG else [sys.executable, "-m", "termphong"]


def view_colours(s) -> list:
    return [s.half_block(x, y) for y in range(0, 27, 2) for x in range(0, 120, 2)]


def test_the_binary_draws_switches_shaders_and_restores_the_terminal(warm_shaders):
    with spawn([*ARGV, "--exit-after", "60"], 120, 30, env={"COLORTERM": "truecolor"}) as s:
        s.wait_for_text("triangles", timeout=90)
        assert "truecolor: COLORTERM=truecolor" in s.text()
        s.send_key("p")  # pause: the screen holds still
        s.wait_for_text("PAUSED", timeout=10)
        before = view_colours(s)
        assert any(top != (51, 76, 76) for top, _ in before)  # objects, not only background
        s.send_key("1")  # flat
        s.wait_for(lambda t: "flat" in t.screen_text()[-2] and view_colours(t) != before, 20)
        s.send_key("c")
        s.wait_for_text("◀ Flat", timeout=20)  # compare: flat (kept) | its partner
        s.wait_for_text("flat | phong", timeout=10)
        s.send("?")
        s.wait_for_text("Pick a shader", timeout=10)
        s.send_key("escape")  # alone: "escape q" in one read would be alt+q
        s.wait_for(lambda t: "Pick a shader" not in t.text(), 10)
        s.send_key("q")
        assert s.wait_exit(20) == 0
        assert s.terminal_restored()
        raw = s.raw().decode()
        stats = json.loads(raw[raw.rindex('{"frames"'):].split("}")[0] + "}")
        assert stats["frames"] >= 1 and stats["bytes"] > 0


@pytest.mark.parametrize("env, message", [({"TERM": "dumb"}, "TERM=dumb")])
def test_no_terminal_gives_one_clear_message(env, message):
    with spawn(ARGV, 80, 24, env=env) as s:
        assert s.wait_exit(30) == 2
        assert message in s.text() and "termphong render" in s.text()
