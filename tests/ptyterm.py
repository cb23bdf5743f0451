"""Run a program in a real pseudo-terminal and decode its output with pyte.

`TermSession` spawns a command on a fresh pty of fixed size, reads the master side in a
background thread and feeds every byte to a `pyte` screen, so tests can read back text and
colours of individual cells, send keys, resize the terminal and check that the program put
the terminal back the way it found it.  The same class is used by `sshbox` for commands run
through a real OpenSSH session (there the pty's child is the `ssh` client).

Colours: pyte stores a cell's fg/bg as ``"default"``, an ANSI colour name (SGR 30-37, 40-47,
90-97, 100-107, e.g. ``"red"``, ``"brightblue"``) or six hex digits.  Truecolor
(``38;2;r;g;b``) becomes the exact ``"rrggbb"``; 256-colour (``38;5;n``) becomes the hex of
xterm's palette entry *n* (pyte's ``graphics.FG_BG_256``; 16-231 colour cube with levels
0,95,135,175,215,255 and 232-255 grey ramp 8+10*k).  `decode_colour` turns all of these into an
``(r, g, b)`` tuple (names via the same palette's first 16 entries), or ``None`` for default.
"""

from __future__ import annotations

import copy
import fcntl
import os
import re
import select
import signal
import struct
import subprocess
import termios
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple, TypeVar

import pyte
from pyte import graphics

RGB = tuple[int, int, int]
T = TypeVar("T")

#: ANSI colour names as pyte spells them (including its "bfightmagenta" typo) -> palette index.
_NAMED = ["black", "red", "green", "brown", "blue", "magenta", "cyan", "white"]
COLOUR_NAMES: dict[str, int] = {name: i for i, name in enumerate(_NAMED)}
COLOUR_NAMES.update({"bright" + name: i + 8 for i, name in enumerate(_NAMED)})
COLOUR_NAMES["bfightmagenta"] = 13

#: Escape sequences for `TermSession.send_key` (xterm, normal cursor-key mode).
KEYS: dict[str, str] = {
    "up": "\x1b[A", "down": "\x1b[B", "right": "\x1b[C", "left": "\x1b[D",
    "home": "\x1b[H", "end": "\x1b[F", "insert": "\x1b[2~", "delete": "\x1b[3~",
    "pageup": "\x1b[5~", "pagedown": "\x1b[6~",
    "f1": "\x1bOP", "f2": "\x1bOQ", "f3": "\x1bOR", "f4": "\x1bOS",
    "f5": "\x1b[15~", "f6": "\x1b[17~", "f7": "\x1b[18~", "f8": "\x1b[19~",
    "f9": "\x1b[20~", "f10": "\x1b[21~", "f11": "\x1b[23~", "f12": "\x1b[24~",
    "tab": "\t", "shift+tab": "\x1b[Z", "escape": "\x1b", "esc": "\x1b",
    "enter": "\r", "return": "\r", "space": " ", "backspace": "\x7f",
}
KEYS.update({f"ctrl+{c}": chr(ord(c) - 96) for c in "abcdefghijklmnopqrstuvwxyz"})

#: Private modes that a well-behaved full-screen program must have reset on exit.
MOUSE_MODES = (1000, 1002, 1003, 1005, 1006, 1015, 1016)
ALT_SCREEN_MODES = (47, 1047, 1049)

_CSI = re.compile(rb"\x1b\[([\x30-\x3f]*)([\x20-\x2f]*)([\x40-\x7e])")
_PARTIAL_CSI = re.compile(rb"\x1b(\[[\x30-\x3f]*[\x20-\x2f]*)?\Z")
# DCS / APC strings (terminal queries such as DECRQSS, XTGETTCAP, kitty graphics): pyte would
# draw their text, a real terminal never does.
_STRING = re.compile(rb"\x1b[P_][^\x1b]*\x1b\\")
_PARTIAL_STRING = re.compile(rb"\x1b[P_][^\x1b]*\x1b?\Z")


class Cell(NamedTuple):
    """One decoded screen cell; colours are ``(r, g, b)`` or ``None`` for the default."""

    char: str
    fg: RGB | None
    bg: RGB | None


def decode_colour(value: str) -> RGB | None:
    """Turn a pyte colour string into ``(r, g, b)``; ``"default"`` gives ``None``."""
    if value == "default":
        return None
    if value in COLOUR_NAMES:
        value = graphics.FG_BG_256[COLOUR_NAMES[value]]
    if len(value) == 6:
        return int(value[0:2], 16), int(value[2:4], 16), int(value[4:6], 16)
    raise ValueError(f"unknown pyte colour {value!r}")


def palette_rgb(index: int) -> RGB:
    """RGB of xterm 256-colour palette entry *index*, exactly as pyte decodes ``38;5;index``."""
    rgb = decode_colour(graphics.FG_BG_256[index])
    assert rgb is not None
    return rgb


class AltScreen(pyte.Screen):
    """pyte screen that also implements the alternate screen buffer (modes 47/1047/1049).

    Plain pyte records these modes but draws on a single buffer; here entering saves the main
    buffer (and, for 1049, the cursor) and clears, leaving restores it, like xterm.
    """

    def __init__(self, columns: int, lines: int) -> None:
        super().__init__(columns, lines)
        self.in_alt_screen = False
        self._saved_main: dict[int, Any] | None = None
        self._saved_cursor: Any = None
        self.responder: Callable[[str], None] | None = None

    def write_process_input(self, data: str) -> None:
        """Send terminal replies (device status / attributes) back to the program."""
        if self.responder is not None:
            self.responder(data)

    def set_mode(self, *modes: int, **kwargs: Any) -> None:
        if kwargs.get("private") and not self.in_alt_screen:
            if any(m in ALT_SCREEN_MODES for m in modes):
                self._saved_main = {y: copy.copy(line) for y, line in self.buffer.items()}
                self._saved_cursor = copy.copy(self.cursor) if 1049 in modes else None
                self.in_alt_screen = True
                self.erase_in_display(2)
        super().set_mode(*modes, **kwargs)

    def reset_mode(self, *modes: int, **kwargs: Any) -> None:
        if kwargs.get("private") and self.in_alt_screen:
            if any(m in ALT_SCREEN_MODES for m in modes):
                self.buffer.clear()
                self.buffer.update(self._saved_main or {})
                if self._saved_cursor is not None:
                    self.cursor = self._saved_cursor
                self.in_alt_screen = False
                self._saved_main = self._saved_cursor = None
                self.dirty.update(range(self.lines))
        super().reset_mode(*modes, **kwargs)


class ModeTracker:
    """Scans raw output for private modes and kitty-keyboard pushes, and sanitises it for pyte.

    pyte (0.8) mis-parses CSI sequences with ``<``/``=``/``>`` prefixes (kitty keyboard
    protocol, XTVERSION, secondary DA: it would *draw* part of them) and colon sub-parameters
    (``38:2::r:g:b``).  `feed` drops the former and rewrites the latter to the ``;`` form.
    Sequences split across reads are held back until complete.
    """

    def __init__(self) -> None:
        self.modes: dict[int, bool] = {}
        self.events: list[tuple[int, bool]] = []
        self.kitty_depth = 0
        self._pending = b""

    def feed(self, data: bytes) -> bytes:
        """Record mode changes in *data*; return the bytes to hand to pyte."""
        data = self._pending + data
        held = _PARTIAL_STRING.search(data)
        if held:
            data, self._pending = data[:held.start()], data[held.start():]
            return _CSI.sub(self._handle, _STRING.sub(b"", data))
        data = _STRING.sub(b"", data)
        partial = _PARTIAL_CSI.search(data[-64:])
        if partial:
            cut = len(data) - (len(data[-64:]) - partial.start())
            data, self._pending = data[:cut], data[cut:]
        else:
            self._pending = b""
        return _CSI.sub(self._handle, data)

    def _handle(self, match: re.Match[bytes]) -> bytes:
        params, _inter, final = match.groups()
        if params[:1] == b"?" and final in b"hl":
            for mode in params[1:].split(b";"):
                if mode.isdigit():
                    self.modes[int(mode)] = final == b"h"
                    self.events.append((int(mode), final == b"h"))
            return match.group(0)
        if params[:1] in (b"<", b"=", b">"):
            if final == b"u" and params[:1] == b">":
                self.kitty_depth += 1
            elif final == b"u" and params[:1] == b"<":
                count = int(params[1:]) if params[1:].isdigit() else 1
                self.kitty_depth = max(0, self.kitty_depth - count)
            return b""
        if b":" in params and final == b"m":
            return b"\x1b[" + _fix_colon_sgr(params) + b"m"
        return match.group(0)


def _fix_colon_sgr(params: bytes) -> bytes:
    """Rewrite ``38:2:[cs:]r:g:b`` / ``38:5:n`` (and other colon groups) into ``;`` form."""
    out: list[bytes] = []
    for group in params.split(b";"):
        parts = group.split(b":")
        if len(parts) == 1:
            out.append(group)
        elif parts[0] in (b"38", b"48") and parts[1] == b"2" and len(parts) >= 5:
            out.append(b";".join([parts[0], b"2", *parts[-3:]]))
        elif parts[0] in (b"38", b"48") and parts[1] == b"5" and len(parts) >= 3:
            out.append(b";".join([parts[0], b"5", parts[2]]))
        elif parts[0] not in (b"58",):  # 58 = underline colour: pyte has no use for it
            out.append(parts[0])
    return b";".join(p or b"0" for p in out)


def child_env(env: Mapping[str, str | None] | None = None, term: str = "xterm-256color",
              base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a child: *base* (default ``os.environ``) + TERM + *env*; None deletes."""
    out = dict(os.environ if base is None else base)
    out["TERM"] = term
    out.setdefault("LANG", "C.UTF-8")
    for key, value in (env or {}).items():
        if value is None:
            out.pop(key, None)
        else:
            out[key] = value
    return out


def half_block(char: Any, x: int = 0, y: int = 0) -> tuple[RGB | None, RGB | None]:
    """(top, bottom) colours of a pyte ``Char`` holding ``▀``/``▄``/``█``/blank (reverse honoured);
    ValueError for any other character (x, y only name the cell in the message)."""
    fg, bg = decode_colour(char.fg), decode_colour(char.bg)
    if char.reverse:
        fg, bg = bg, fg
    halves = {"▀": (fg, bg), "▄": (bg, fg), "█": (fg, fg), " ": (bg, bg)}
    if char.data not in halves:
        raise ValueError(f"cell ({x}, {y}) holds {char.data!r}, not a half block")
    return halves[char.data]


class PaneCapture:
    """A still screen decoded from ``tmux capture-pane -e -p -N`` (rows x cols of the pane).

    Each captured line is drawn at its own row (a cursor move before it): fed as a stream, the
    newline after the last line would scroll a terminal of the pane's height by one row, which
    looks exactly like the application drawing one row too high (issue 8's "one-row offset").
    Colours carry over from line to line as tmux writes them (it emits SGR only on a change).
    Reads like a `TermSession`: ``cols``, ``rows``, ``raw_cell``, ``half_block``, ``screen_text``.
    """

    def __init__(self, data: bytes, cols: int, rows: int) -> None:
        self.cols, self.rows = cols, rows
        self.screen = pyte.Screen(cols, rows)
        stream = pyte.ByteStream(self.screen)
        for y, line in enumerate(data.split(b"\n")[:rows]):
            stream.feed(b"\x1b[%d;1H" % (y + 1) + line)

    def raw_cell(self, x: int, y: int) -> Any:
        return self.screen.buffer[y][x]

    def half_block(self, x: int, y: int) -> tuple[RGB | None, RGB | None]:
        return half_block(self.raw_cell(x, y), x, y)

    def screen_text(self) -> list[str]:
        return list(self.screen.display)

    def text(self) -> str:
        return "\n".join(line.rstrip() for line in self.screen_text())


def _set_winsize(fd: int, cols: int, rows: int) -> None:
    fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))


def _become_tty_owner() -> None:  # runs in the child between fork and exec
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


class TermSession:
    """A command running on its own pseudo-terminal, decoded by a pyte screen.

    The child is a session leader with the pty as controlling terminal, so resizes deliver
    SIGWINCH like a real terminal emulator does.  All screen reads are thread-safe.
    """

    def __init__(self, argv: Sequence[str], cols: int = 80, rows: int = 24,
                 env: Mapping[str, str] | None = None, cwd: str | os.PathLike[str] | None = None,
                 answer_queries: bool = True) -> None:
        """Start *argv* with exactly *env* (see `child_env`) on a *cols* x *rows* pty."""
        self.argv = list(argv)
        self.cols, self.rows = cols, rows
        self.started_at = time.monotonic()
        self._lock = threading.RLock()
        self._write_lock = threading.Lock()
        self._raw = bytearray()
        self._chunks: list[tuple[float, int]] = []
        self._eof = threading.Event()
        self._stop = threading.Event()
        self.reader_errors: list[Exception] = []
        self.screen = AltScreen(cols, rows)
        self._stream = pyte.ByteStream(self.screen)
        self.tracker = ModeTracker()
        if answer_queries:
            self.screen.responder = lambda text: self.send(text)

        master, slave = os.openpty()
        _set_winsize(slave, cols, rows)
        try:
            self.proc = subprocess.Popen(
                self.argv, stdin=slave, stdout=slave, stderr=slave, cwd=cwd,
                env=dict(env) if env is not None else child_env(),
                start_new_session=True, preexec_fn=_become_tty_owner, close_fds=True,
            )
        except BaseException:
            os.close(master)
            raise
        finally:
            os.close(slave)
        self.master_fd = master
        self._reader = threading.Thread(target=self._read_loop, daemon=True,
                                        name=f"pty-reader-{self.proc.pid}")
        self._reader.start()

    # -- reading ---------------------------------------------------------------------------

    def _read_loop(self) -> None:
        fd = self.master_fd
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([fd], [], [], 0.1)
                if not ready:
                    continue
                data = os.read(fd, 65536)
            except (OSError, ValueError):  # EIO: every slave fd closed; EBADF: closed by us
                break
            if not data:
                break
            try:
                self._ingest(data)
            except Exception as exc:  # keep reading; surface the decoder bug in wait_for
                self.reader_errors.append(exc)
        self._eof.set()

    def _ingest(self, data: bytes) -> None:
        with self._lock:
            self._raw += data
            self._chunks.append((time.monotonic(), len(data)))
            self._stream.feed(self.tracker.feed(data))

    # -- input -----------------------------------------------------------------------------

    def send(self, data: str | bytes) -> None:
        """Write text (UTF-8) or bytes to the program, as if typed."""
        buf = data.encode() if isinstance(data, str) else bytes(data)
        with self._write_lock:
            while buf:
                written = os.write(self.master_fd, buf)
                buf = buf[written:]

    def send_key(self, name: str) -> None:
        """Send a named key from `KEYS` (``"up"``, ``"ctrl+c"``, ``"f5"`` ...) or one character."""
        key = KEYS.get(name.lower())
        if key is None:
            if len(name) != 1:
                raise KeyError(f"unknown key {name!r}; known: {sorted(KEYS)}")
            key = name
        self.send(key)

    def resize(self, cols: int, rows: int) -> None:
        """Change the window size; the kernel then sends SIGWINCH to the foreground group.

        Through SSH the local ``ssh`` client gets that SIGWINCH and forwards a window-change
        request, so the remote program gets its own SIGWINCH.
        """
        with self._lock:
            self.screen.resize(lines=rows, columns=cols)
            self.cols, self.rows = cols, rows
        _set_winsize(self.master_fd, cols, rows)

    # -- screen ----------------------------------------------------------------------------

    def screen_text(self) -> list[str]:
        """The visible screen as one string per row (right-padded to the width)."""
        with self._lock:
            return list(self.screen.display)

    def text(self) -> str:
        """The visible screen joined with newlines, trailing blanks stripped."""
        return "\n".join(line.rstrip() for line in self.screen_text())

    def raw_cell(self, x: int, y: int) -> Any:
        """pyte's ``Char`` at column *x*, row *y* (with bold/reverse/... attributes)."""
        with self._lock:
            return self.screen.buffer[y][x]

    def cell(self, x: int, y: int) -> Cell:
        """``(char, fg_rgb, bg_rgb)`` at column *x*, row *y*; default colours are ``None``."""
        char = self.raw_cell(x, y)
        return Cell(char.data, decode_colour(char.fg), decode_colour(char.bg))

    def half_block(self, x: int, y: int) -> tuple[RGB | None, RGB | None]:
        """Colours of the (top, bottom) halves of a ``▀``/``▄``/``█``/blank cell.

        Honours the reverse attribute.  Raises ValueError for other characters.
        """
        return half_block(self.raw_cell(x, y), x, y)

    def cursor(self) -> tuple[int, int, bool]:
        """``(x, y, hidden)`` of pyte's cursor."""
        with self._lock:
            return self.screen.cursor.x, self.screen.cursor.y, self.screen.cursor.hidden

    def wait_for(self, predicate: Callable[[TermSession], T], timeout: float = 10.0,
                 interval: float = 0.02, what: str = "") -> T:
        """Poll ``predicate(self)`` until truthy and return its value; TimeoutError otherwise."""
        deadline = time.monotonic() + timeout
        while True:
            with self._lock:
                result = predicate(self)
            if result:
                return result
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"waited {timeout}s for {what or predicate!r}; exit={self.proc.poll()}; "
                    f"decoder errors={self.reader_errors!r}; "
                    f"screen:\n{self.text()}\nlast raw bytes: {bytes(self._raw[-400:])!r}"
                )
            time.sleep(interval)

    def wait_for_text(self, text: str, timeout: float = 10.0) -> None:
        """Wait until *text* appears somewhere on the visible screen."""
        self.wait_for(lambda s: any(text in line for line in s.screen_text()), timeout,
                      what=f"text {text!r}")

    # -- output accounting -----------------------------------------------------------------

    @property
    def bytes_received(self) -> int:
        """Total bytes the program wrote to the terminal so far."""
        with self._lock:
            return len(self._raw)

    def raw(self) -> bytes:
        """Everything received so far, unfiltered."""
        with self._lock:
            return bytes(self._raw)

    def raw_since(self, offset: int) -> bytes:
        """The bytes received after the first `offset` (cheap to poll, unlike `raw()`)."""
        with self._lock:
            return bytes(self._raw[offset:])

    def chunks(self) -> list[tuple[float, int]]:
        """``(time.monotonic() of the read, byte count)`` for every read from the pty."""
        with self._lock:
            return list(self._chunks)

    def byte_rate(self, start: float, end: float | None = None) -> float:
        """Bytes per second received in the monotonic-time window ``[start, end)``."""
        end = time.monotonic() if end is None else end
        total = sum(n for t, n in self.chunks() if start <= t < end)
        return total / (end - start) if end > start else 0.0

    # -- terminal modes --------------------------------------------------------------------

    @property
    def private_modes(self) -> dict[int, bool]:
        """Last state the program set for each DEC private mode (``?N h/l``) it touched."""
        with self._lock:
            return dict(self.tracker.modes)

    @property
    def mode_events(self) -> list[tuple[int, bool]]:
        """Every DEC private mode change in order, e.g. ``[(1049, True), (25, False)]``."""
        with self._lock:
            return list(self.tracker.events)

    @property
    def in_alt_screen(self) -> bool:
        """True while the program has the alternate screen active."""
        return any(self.private_modes.get(m, False) for m in ALT_SCREEN_MODES)

    @property
    def entered_alt_screen(self) -> bool:
        """True if the program ever switched to the alternate screen."""
        return any(m in ALT_SCREEN_MODES and on for m, on in self.mode_events)

    @property
    def cursor_visible(self) -> bool:
        """False after ``?25l`` until ``?25h`` (visible by default)."""
        return self.private_modes.get(25, True)

    @property
    def kitty_keyboard_depth(self) -> int:
        """Kitty keyboard-protocol pushes (``CSI > n u``) not yet popped (``CSI < u``)."""
        with self._lock:
            return self.tracker.kitty_depth

    def terminal_restored(self) -> bool:
        """Main screen back, cursor shown, mouse reporting/bracketed paste/focus/kitty off."""
        modes = self.private_modes
        leftover = [m for m in (*MOUSE_MODES, 1004, 2004) if modes.get(m)]
        return (not self.in_alt_screen and self.cursor_visible and not leftover
                and self.kitty_keyboard_depth == 0)

    # -- process ---------------------------------------------------------------------------

    @property
    def pid(self) -> int:
        return self.proc.pid

    def exit_status(self) -> int | None:
        """The child's exit code (negative signal number if killed), None while running."""
        return self.proc.poll()

    def wait_exit(self, timeout: float = 10.0) -> int:
        """Wait for the child to exit and all its output to be read; return its exit code."""
        code = self.proc.wait(timeout)
        self._eof.wait(timeout)
        return code

    def close(self, timeout: float = 5.0) -> int | None:
        """Stop the child (SIGHUP, then SIGKILL to its process group) and release the pty."""
        if self.proc.poll() is None:
            for sig in (signal.SIGHUP, signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(self.proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self.proc.wait(timeout / 3)
                    break
                except subprocess.TimeoutExpired:
                    continue
        self._eof.wait(timeout)
        self._stop.set()
        self._reader.join(timeout)
        if self.master_fd >= 0:
            os.close(self.master_fd)
            self.master_fd = -1
        return self.proc.poll()

    def __enter__(self) -> TermSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def spawn(argv: Sequence[str], cols: int = 80, rows: int = 24,
          env: Mapping[str, str | None] | None = None, term: str = "xterm-256color",
          cwd: str | os.PathLike[str] | None = None) -> TermSession:
    """Start *argv* locally on a pty with `child_env(env, term)`."""
    return TermSession(argv, cols, rows, child_env(env, term), cwd)


class DrainSession(TermSession):
    """A session that only records output, for benchmarks: decoding every byte with pyte is
    slower than a fast program writes, and the back-pressure would throttle what is measured."""

    def _ingest(self, data: bytes) -> None:
        with self._lock:
            self._raw += data
            self._chunks.append((time.monotonic(), len(data)))
