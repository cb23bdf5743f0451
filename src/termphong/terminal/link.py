"""Bandwidth policy for the terminal link: frame caps over SSH, frame skipping, idle output.

A write blocks only once every buffer on the way (the pty, sshd's channel, the socket) is full,
which is late; so a byte budget paces the average output, and frames are skipped, never queued,
so the next one shows the newest state. Pure Python (no Textual): every rule is tested with a
fake clock.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Protocol, TextIO

from .colors import ColorMode
from .env import is_ssh

LOCAL_FPS = 60.0
SSH_FPS = 30.0
DEFAULT_QUALITY = 8
#: A write that took longer than this (seconds) waited for the link, not for memory.
BLOCKED = 0.004
#: A write that blocked longer than this (seconds) met a stalled link (a reader that stopped,
#: a suspended ssh client), not a slow one: it teaches nothing about the throughput, and once
#: it ends the buffers have room again, so the hold-off after it is at most this long.
STALL = 1.0
#: Only a write of at least this many bytes that blocked measures the link's throughput: a small
#: one (a status line, kitty's file reference) waited for the bytes before it to drain, so its
#: bytes / seconds is the terminal's latency, not its rate (a 300-byte write blocked 0.9 s read
#: as 333 B/s held every later frame for ten seconds).
MIN_SAMPLE = 16_384

Clock = Callable[[], float]


def default_fps(env: Mapping[str, str], requested: float | None) -> tuple[float, str]:
    """The frame cap and its reason for the status bar, e.g. (30.0, "30 fps cap: SSH session").

    ``requested`` (``--fps``) always wins; otherwise 60 locally and 30 over SSH.
    """
    if requested is not None:
        return float(requested), f"{requested:g} fps cap: --fps"
    if is_ssh(env):
        return SSH_FPS, f"{SSH_FPS:g} fps cap: SSH session"
    return LOCAL_FPS, f"{LOCAL_FPS:g} fps cap"


def default_quality(env: Mapping[str, str], mode: str, requested: int | None) -> int:
    """Bits per colour channel: ``requested`` (``--quality``) if given, else 8 everywhere.

    Also 8 over SSH: 8 bits stays far inside the SSH byte budgets, and fewer bits save bytes only
    undithered, with banding (the README's SSH table). ``env`` and ``mode`` are taken so that
    the policy can change without changing its callers.
    """
    del env, mode  # the measured policy does not depend on them (yet)
    if requested is not None:
        if not 4 <= requested <= 8:
            raise ValueError(f"--quality: bits per channel must be 4..8, not {requested}")
        return requested
    return DEFAULT_QUALITY


#: The byte budget for real pixels (kitty, sixel) over SSH, bytes/s.
PIXEL_SSH_BUDGET = 4e6
_UNITS = {"": 1.0, "K": 1e3, "M": 1e6, "G": 1e9}


def parse_bandwidth(text: str) -> float:
    """``--bandwidth``: bytes/s as ``4M``, ``500K``, ``250000`` or ``1.5MB/s`` (decimal units,
    as the status bar's KB/s and MB/s); ValueError with a one-line message otherwise."""
    raw = text.strip().upper().removesuffix("/S").removesuffix("B")
    unit = raw[-1:] if raw[-1:] in _UNITS else ""
    try:
        value = float(raw[:len(raw) - len(unit)]) * _UNITS[unit]
    except ValueError:
        raise ValueError(
            f"--bandwidth: expected bytes/s such as 4M or 500K, not {text!r}") from None
    if not 1000 <= value < float("inf"):
        raise ValueError(f"--bandwidth: {text} is below 1K (1000 bytes/s) or not a number")
    return value


def default_budget(env: Mapping[str, str], mode: str, graphics: str = "halfblocks",
                   requested: float | None = None) -> float | None:
    """Average output cap in bytes/s: ``requested`` (``--bandwidth``) for every presenter, here
    or over SSH; else None locally; over SSH 4 MB/s for real pixels (kitty, sixel), and for
    half-blocks 1 MB/s in truecolor, 300 KB/s in the indexed modes (ColorMode.ssh_budget)."""
    if requested is not None:
        return float(requested)
    if not is_ssh(env):
        return None
    return ColorMode(mode).ssh_budget if graphics == "halfblocks" else PIXEL_SSH_BUDGET


def should_send(changed_rows: Sequence[int], forced: bool = False) -> bool:
    """Whether a frame costs any output: only if some row changed (or a full repaint is due,
    e.g. after a resize or when a message gave way to the view). An unchanged frame sends
    nothing, so a paused scene costs zero bytes per second."""
    return forced or len(changed_rows) > 0


def format_rate(bytes_per_second: float) -> str:
    """A rate for the status bar in whole KB/s ("0 KB/s" below 1 KB/s, "1.2 MB/s" above 1 MB/s).

    Coarse on purpose: the status line only changes (and costs bytes) when the figure does, so
    an idle view settles on "0 KB/s" instead of reporting its own status updates.
    """
    if bytes_per_second >= 999_500:
        return f"{bytes_per_second / 1e6:.1f} MB/s"
    return f"{bytes_per_second / 1000:.0f} KB/s"


class StatusGate:
    """Remembers the last status text; ``changed(text)`` is True only when it differs.

    Use it to call ``Static.update`` only on a change: every update re-sends the status line.
    """

    def __init__(self) -> None:
        self._last: str | None = None

    def changed(self, text: str) -> bool:
        if text == self._last:
            return False
        self._last = text
        return True


class LinkMeter:
    """Output accounting and the frame-skip rule. Thread-safe (writer thread + UI/render).

    * :meth:`queued` (``driver.write``, any thread): characters handed to Textual's writer
      thread.
    * :meth:`record` (:class:`MeteredFile`, writer thread): bytes (and characters) that reached
      the terminal, with the time spent in the write calls.
    * :meth:`ready`: whether to start the next frame now (False = skip it).
    * :meth:`rate`: the sliding-window output rate in bytes/s, for the status bar.

    ``ready(now)`` is False while

    1. text queued earlier is still waiting for the writer thread (the link is behind: the
       previous frame has not drained), or
    2. the last write blocked for longer than a frame interval, and as long again (at most
       :data:`STALL`) has not passed since it ended (the link stalled; give it the time back),
       or
    3. a budget is set and the bytes written so far, paced at ``budget`` bytes/s (a token
       bucket without burst), are not paid off yet; or, after a blocked write, when they are
       not paid off at the throughput measured while blocked (``throughput``).
    """

    def __init__(self, fps: float, *, budget: float | None = None, window: float = 1.0,
                 clock: Clock = time.monotonic) -> None:
        if not fps > 0:
            raise ValueError(f"fps must be positive, not {fps}")
        self.interval = 1.0 / fps
        self.set_budget(budget)
        self.window = window
        self.clock = clock
        self.skipped = 0  # frames ready() refused
        self.total = 0  # bytes written to the terminal
        self._lock = threading.Lock()
        self._queued = 0  # characters handed to the writer thread
        self._written = 0  # characters it has written
        self._events: deque[tuple[float, int]] = deque()  # (end time, bytes) of writes
        self._paid_until = 0.0  # when the bytes written so far are paid off at the budget
        self._link_paid_until = 0.0  # same, at the measured throughput
        self._stall_end = 0.0
        self._stall = 0.0
        self._throughput: float | None = None
        self._throughput_at = 0.0

    def set_budget(self, budget: float | None) -> None:
        """Pace at ``budget`` bytes/s from now on (None: no budget). The budget belongs to the
        presenter (default_budget): g switching from pixels to half-blocks over SSH changes it.
        Bytes already written stay paid off at the rate they were sent under."""
        if budget is not None and not budget > 0:
            raise ValueError(f"budget must be positive bytes/s or None, not {budget}")
        self.budget = budget

    # accounting -------------------------------------------------------------------------

    def queued(self, chars: int) -> None:
        """``chars`` characters were handed to the writer (``driver.write``); not yet on the
        terminal."""
        with self._lock:
            self._queued += chars

    def record(self, nbytes: int, start: float, end: float, chars: int | None = None) -> None:
        """``nbytes`` bytes, ``chars`` characters (as many as bytes unless given: ASCII)
        reached the terminal; the write calls ran from ``start`` to ``end``."""
        busy = max(end - start, 0.0)
        with self._lock:
            self._written += nbytes if chars is None else chars
            self.total += nbytes
            self._events.append((end, nbytes))
            self._trim(end)
            if self.budget is not None:
                self._paid_until = max(self._paid_until, start) + nbytes / self.budget
            if BLOCKED < busy <= STALL and nbytes >= MIN_SAMPLE:
                sample = nbytes / busy
                old = self._throughput
                self._throughput = sample if old is None else 0.5 * old + 0.5 * sample
                self._throughput_at = end
            if self._throughput is not None:  # never held more than a stall's time: a frame
                self._link_paid_until = min(max(self._link_paid_until, start)  # a second
                                            + nbytes / self._throughput, end + STALL)
            if busy > self.interval:
                self._stall_end, self._stall = end, min(busy, STALL)

    def _trim(self, now: float) -> None:
        while self._events and self._events[0][0] <= now - self.window:
            self._events.popleft()

    # queries ----------------------------------------------------------------------------

    @property
    def pending(self) -> int:
        """Characters queued but not written yet (0 when the writer thread has caught up)."""
        with self._lock:
            return max(self._queued - self._written, 0)

    @property
    def throughput(self) -> float | None:
        """Link throughput (bytes/s) measured from blocked writes; None if none blocked lately."""
        with self._lock:
            return self._throughput

    def rate(self, now: float | None = None) -> float:
        """Bytes per second written over the last ``window`` seconds."""
        now = self.clock() if now is None else now
        with self._lock:
            self._trim(now)
            return sum(n for _, n in self._events) / self.window

    def bytes_since(self, start: float, now: float | None = None) -> int:
        """Bytes written from `start` on (within the last `window` seconds)."""
        now = self.clock() if now is None else now
        with self._lock:
            self._trim(now)
            return sum(n for end, n in self._events if end >= start)

    def ready(self, now: float | None = None) -> bool:
        """Whether to start the next frame now; False counts one skipped frame."""
        now = self.clock() if now is None else now
        with self._lock:
            if self._throughput is not None and now - self._throughput_at > 10 * self.window:
                self._throughput = None  # no write blocked for a while: trust the link again
            ok = (
                self._queued <= self._written
                and now >= self._stall_end + self._stall
                and (self.budget is None or now >= self._paid_until - self.interval)
                and (self._throughput is None or now >= self._link_paid_until - self.interval)
            )
            if not ok:
                self.skipped += 1
            return ok

    def status(self, now: float | None = None) -> str:
        """Status-bar text: "243 KB/s", plus "link behind" while frames are being skipped."""
        text = format_rate(self.rate(now))
        return f"{text} (link behind)" if self.pending else text


class _Writable(Protocol):
    def write(self, text: str) -> object: ...
    def flush(self) -> object: ...
    def fileno(self) -> int: ...


class MeteredFile:
    """A text file proxy that reports each flushed batch to a :class:`LinkMeter`.

    Textual's writer thread, not ``driver.write``, waits for the link (in ``file.write``, and in
    ``file.flush`` when its queue runs empty), so this replaces the driver's ``_file`` before
    application mode starts, and the driver tells the meter what it queued (``queued``). Each
    ``flush`` records the bytes and characters since the last with the time the calls took.
    """

    def __init__(self, file: TextIO | _Writable, meter: LinkMeter,
                 clock: Clock | None = None) -> None:
        self._file = file
        self._meter = meter
        self._clock = clock or meter.clock  # one time base: ready(now) compares with it
        self._bytes = 0
        self._chars = 0
        self._busy = 0.0

    def write(self, text: str) -> int:
        t0 = self._clock()
        self._file.write(text)
        self._busy += self._clock() - t0
        # str.isascii is a flag lookup in CPython: only non-ASCII text is encoded to count it
        self._bytes += len(text) if text.isascii() else len(text.encode("utf-8", "replace"))
        self._chars += len(text)
        return len(text)

    def flush(self) -> None:
        t0 = self._clock()
        self._file.flush()
        end = self._clock()
        busy = self._busy + (end - t0)
        nbytes, chars, self._bytes, self._chars, self._busy = self._bytes, self._chars, 0, 0, 0.0
        if nbytes:
            self._meter.record(nbytes, end - busy, end, chars)

    def fileno(self) -> int:
        return self._file.fileno()

    def isatty(self) -> bool:
        return True

    def __getattr__(self, name: str) -> object:  # encoding, errors, ...: the real file's
        return getattr(self._file, name)
