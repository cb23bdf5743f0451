"""Self-tests for the pty/pyte runner (`ptyterm`) and the loopback OpenSSH harness (`sshbox`)."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

import pyte
import pytest

from ptyterm import AltScreen, ModeTracker, TermSession, decode_colour, palette_rgb, spawn
from sshbox import SSHServer, remote_command, ssh_server_fixture

ssh_server = ssh_server_fixture()

# A tiny full-screen program: colours on rows 0-1, status on rows 2-5, keys echoed as hex.
DEMO = r'''
import os, select, signal, sys, termios, tty

out = sys.stdout
winches = 0

def on_winch(signum, frame):
    global winches
    winches += 1

signal.signal(signal.SIGWINCH, on_winch)
out.write("MAIN-BEFORE\r\n")
old = termios.tcgetattr(0)
tty.setraw(0)
out.write("\x1b[?1049h\x1b[?25l\x1b[H")
# truecolor half blocks at (0,0) (1,0); a space with truecolor bg at (2,0)
out.write("\x1b[38;2;255;0;0m\x1b[48;2;0;0;255m\u2580")
out.write("\x1b[38;2;1;2;3;48;2;250;251;252m\u2584")
out.write("\x1b[0m\x1b[48;2;9;8;7m \x1b[0m")
# 256-colour at (0,1) (1,1); named colours at (2,1); bright at (3,1)
out.write("\x1b[2;1H\x1b[38;5;196m\x1b[48;5;21m\u2580\x1b[38;5;244;48;5;16m\u2580")
out.write("\x1b[31;42m\u2580\x1b[91;49mX\x1b[0m")
env = os.environ
size = os.get_terminal_size()
out.write(f"\x1b[3;1HREADY TERM={env.get('TERM')} COLORTERM={env.get('COLORTERM')} "
          f"T={env.get('TERMPHONG_TEST')} N={env.get('NOT_ACCEPTED')} "
          f"size={size.columns}x{size.lines}")
out.write("\x1b[4;1H\x1b[6n")  # cursor position report: the terminal must answer
out.flush()
reply = b""
while not reply.endswith(b"R"):
    reply += os.read(0, 1)
out.write(f"\x1b[4;1HCPR:{reply[1:].decode()}\x1b[5;1HKEYS:")
out.flush()
keys = b""
seen = 0
while True:
    if winches != seen:
        seen = winches
        size = os.get_terminal_size()
        out.write(f"\x1b[6;1H\x1b[KWINCH:{seen} {size.columns}x{size.lines}")
        out.flush()
    ready, _, _ = select.select([0], [], [], 0.05)
    if not ready:
        continue
    data = os.read(0, 1024)
    keys += data
    out.write(f"\x1b[5;1HKEYS:{keys.hex()}")
    out.flush()
    if keys.endswith(b"q"):
        break
termios.tcsetattr(0, termios.TCSADRAIN, old)
out.write("\x1b[?1049l\x1b[?25hBYE\r\n")
out.flush()
sys.exit(3)
'''

Starter = Callable[..., TermSession]


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("demo") / "demo.py"
    path.write_text(DEMO)
    return path


@pytest.fixture(params=["local", "ssh"])
def start(request: pytest.FixtureRequest) -> Starter:
    """Start a command through the local pty runner or through SSH (same signature)."""
    if request.param == "local":
        sessions: list[TermSession] = []

        def start_local(argv: list[str], cols: int, rows: int,
                        env: Mapping[str, str] | None = None, term: str = "xterm-256color"
                        ) -> TermSession:
            sessions.append(spawn(argv, cols, rows, env, term))
            return sessions[-1]

        request.addfinalizer(lambda: [s.close() for s in sessions])
        return start_local
    server: SSHServer = request.getfixturevalue("ssh_server")
    return server.session


def _run_demo(start: Starter, demo: Path, **env: str) -> TermSession:
    session = start([sys.executable, str(demo)], 80, 10, env=env, term="screen-256color")
    session.wait_for_text("KEYS:")
    return session


def test_colours_decoded_at_the_right_cells(start: Starter, demo: Path) -> None:
    s = _run_demo(start, demo)
    assert s.cell(0, 0) == ("▀", (255, 0, 0), (0, 0, 255))
    assert s.cell(1, 0) == ("▄", (1, 2, 3), (250, 251, 252))
    assert s.cell(2, 0) == (" ", None, (9, 8, 7))
    assert s.half_block(0, 0) == ((255, 0, 0), (0, 0, 255))
    assert s.half_block(1, 0) == ((250, 251, 252), (1, 2, 3))
    assert s.half_block(2, 0) == ((9, 8, 7), (9, 8, 7))
    # 256 colours: xterm palette (196 = cube red, 21 = cube blue, 244 = grey 128, 16 = black)
    assert s.cell(0, 1) == ("▀", (255, 0, 0), (0, 0, 255))
    assert s.cell(1, 1) == ("▀", (128, 128, 128), (0, 0, 0))
    assert s.cell(2, 1) == ("▀", palette_rgb(1), palette_rgb(2))
    assert s.cell(3, 1) == ("X", palette_rgb(9), None)
    assert s.raw_cell(2, 1).fg == "red"
    assert s.cell(4, 1) == (" ", None, None)


def test_env_term_and_size_reach_the_program(start: Starter, demo: Path,
                                             request: pytest.FixtureRequest) -> None:
    s = _run_demo(start, demo, COLORTERM="truecolor", TERMPHONG_TEST="hello",
                  NOT_ACCEPTED="nope")
    line = s.screen_text()[2]
    assert "TERM=screen-256color COLORTERM=truecolor T=hello" in line
    assert line.rstrip().endswith("size=80x10")
    # sshd only accepts the AcceptEnv names; the local runner passes everything
    via_ssh = "ssh" in request.node.callspec.id
    assert ("N=None" if via_ssh else "N=nope") in line
    assert s.screen_text()[3].startswith("CPR:[4;1R")


def test_keys_reach_the_program(start: Starter, demo: Path) -> None:
    s = _run_demo(start, demo)
    expected = b""
    for key, raw in [("a", b"a"), ("up", b"\x1b[A"), ("tab", b"\t"), ("enter", b"\r"),
                     ("ctrl+c", b"\x03"), ("space", b" "), ("left", b"\x1b[D")]:
        s.send_key(key)
        expected += raw
        s.wait_for_text("KEYS:" + expected.hex())
    s.send("é")
    s.wait_for_text("KEYS:" + (expected + "é".encode()).hex())


def test_resize_delivers_sigwinch_with_new_size(start: Starter, demo: Path) -> None:
    s = _run_demo(start, demo)
    s.resize(57, 13)
    s.wait_for(lambda t: "57x13" in t.screen_text()[5], what="WINCH line")
    assert s.screen_text()[5].startswith("WINCH:")
    assert len(s.screen_text()) == 13 and len(s.screen_text()[0]) == 57


def test_alt_screen_cursor_and_exit_status(start: Starter, demo: Path) -> None:
    s = _run_demo(start, demo)
    assert s.in_alt_screen and s.entered_alt_screen
    assert not s.cursor_visible and s.cursor()[2]
    assert not s.terminal_restored()
    assert "MAIN-BEFORE" not in s.text()
    s.send_key("q")
    assert s.wait_exit() == 3
    assert s.terminal_restored()
    assert s.mode_events == [(1049, True), (25, False), (1049, False), (25, True)]
    text = s.text()  # the main screen is back, the alternate one is gone
    assert "MAIN-BEFORE" in text and "BYE" in text and "READY" not in text


def test_byte_accounting(start: Starter, demo: Path) -> None:
    s = _run_demo(start, demo)
    chunks = s.chunks()
    assert s.bytes_received == len(s.raw()) == sum(n for _, n in chunks) > 100
    assert b"\x1b[38;2;255;0;0m" in s.raw()
    first, last = chunks[0][0], chunks[-1][0]
    assert s.byte_rate(first, last + 1.0) == pytest.approx(s.bytes_received / (last + 1 - first))
    assert all(a[0] <= b[0] for a, b in zip(chunks, chunks[1:], strict=False))


def test_close_ends_the_program(start: Starter) -> None:
    code = "import os, time\nprint('PID', os.getpid(), flush=True)\ntime.sleep(600)\n"
    s = start([sys.executable, "-c", code], 40, 5)
    s.wait_for_text("PID ")
    pid = int(s.text().split()[1])
    s.close()
    assert s.exit_status() is not None

    def gone(_: object) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"

    s.wait_for(gone, what=f"pid {pid} to exit")


def test_ssh_exit_status_and_shell_string(ssh_server: SSHServer) -> None:
    s = ssh_server.session("echo remote-$((6*7)); exit 5", 30, 4)
    assert s.wait_exit() == 5
    assert "remote-42" in s.text()
    result = ssh_server.run(["python", "-c", "import sys; print(sys.executable)"])
    assert result.returncode == 0, result.stderr
    assert os.path.samefile(result.stdout.strip(), sys.executable)


TEXTUAL_APP = """
from textual.app import App
from textual.widgets import Static

class Demo(App):
    CSS = "Static { background: rgb(10,200,30); color: rgb(250,1,2); }"
    BINDINGS = [("q", "quit", "Quit")]

    def compose(self):
        yield Static("", id="s")

    def on_key(self, event):
        self.query_one(Static).update(f"KEY {event.key}")

    def on_resize(self, event):
        self.query_one(Static).update(f"SIZE {event.size.width}x{event.size.height}")

Demo().run()
"""


def test_textual_app_renders_and_restores(start: Starter, tmp_path: Path) -> None:
    """A real Textual app (kitty keyboard, mouse modes, sync queries) decodes cleanly."""
    pytest.importorskip("textual")
    app = tmp_path / "app.py"
    app.write_text(TEXTUAL_APP)
    s = start([sys.executable, str(app)], 60, 12, env={"COLORTERM": "truecolor"})
    s.wait_for_text("SIZE 60x12", timeout=30)
    assert s.cell(0, 0) == ("S", (250, 1, 2), (10, 200, 30))
    assert s.in_alt_screen and s.kitty_keyboard_depth == 1 and s.private_modes[1003]
    s.send_key("down")
    s.wait_for_text("KEY down")
    s.resize(70, 15)
    s.wait_for_text("SIZE 70x15")
    s.send_key("q")
    assert s.wait_exit(30) == 0
    assert s.terminal_restored(), s.private_modes
    assert s.text().strip() == ""  # nothing leaked onto the main screen


# -- pure unit tests of the decoding layer --------------------------------------------------


def test_decode_colour() -> None:
    assert decode_colour("default") is None
    assert decode_colour("0a0b0c") == (10, 11, 12)
    assert decode_colour("red") == (0xCD, 0, 0)
    assert decode_colour("brightblue") == (0x5C, 0x5C, 0xFF)
    assert decode_colour("bfightmagenta") == (0xFF, 0, 0xFF)  # pyte's spelling for SGR 105
    assert palette_rgb(232) == (8, 8, 8) and palette_rgb(231) == (255, 255, 255)


def test_tracker_filters_split_sequences() -> None:
    tracker = ModeTracker()
    stream = b"a\x1b[>1ub\x1b[?1049;25hc\x1b[38:2::1:2:3md\x1b[<ue"
    out = b"".join(tracker.feed(stream[i:i + 1]) for i in range(len(stream)))
    assert out == b"ab\x1b[?1049;25hc\x1b[38;2;1;2;3md" + b"e"
    assert tracker.events == [(1049, True), (25, True)]
    assert tracker.kitty_depth == 0


def test_alt_screen_buffer_restores_main() -> None:
    screen = AltScreen(10, 2)
    stream = pyte.ByteStream(screen)
    stream.feed(b"main\x1b[?1049halt")  # like xterm: cleared, but the cursor stays put
    assert screen.display[0] == "    alt   "
    stream.feed(b"\x1b[?1049l")
    assert screen.display[0] == "main      "
    assert (screen.cursor.x, screen.cursor.y) == (4, 0)


def test_remote_command_quoting() -> None:
    line = remote_command(["python", "-c", "print('a b')"], cwd="/tmp/x y", path="/bin")
    assert line == "export PATH=/bin && cd '/tmp/x y' && exec python -c 'print('\"'\"'a b'\"'\"')'"
