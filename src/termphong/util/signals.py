"""The catchable signals that end a process, and a way to end it cleanly on them.

Their default action kills the process where it stands: a half-written `.NAME.tmp` stays on
disk, and the viewer leaves the terminal in the alternate screen. `raising()` turns them into
an exception instead, so every `finally` and atomic write's clean-up runs on the way out.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

# SIGINT is left out: Python already raises KeyboardInterrupt for it. SIGHUP is what a closed
# SSH connection sends; SIGPIPE and SIGXFSZ Python ignores (they surface as OSError).
TERMINATING = (signal.SIGHUP, signal.SIGTERM, signal.SIGQUIT, signal.SIGALRM, signal.SIGUSR1,
               signal.SIGUSR2)


class Terminated(BaseException):
    """A terminating signal arrived. A BaseException, so `except Exception` lets it pass."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum

    @property
    def exit_status(self) -> int:
        """128 + the signal's number, the shell's convention for a signal's end."""
        return 128 + self.signum


# The exception each signal raised inside `raising()`, kept so that `check` can raise it again
# when third-party code caught it (trimesh's loaders wrap reads in `except BaseException`).
_arrived: list[BaseException] = []


@contextmanager
def raising(signals: tuple[int, ...] = TERMINATING) -> Iterator[None]:
    """Raise Terminated in the main thread on any of `signals` while the block runs (and
    KeyboardInterrupt on SIGINT, as Python does, both remembered for `check`).

    The first signal raises; later ones are ignored until the block is left, so the clean-up
    it starts is not cut short. Outside the main thread (where Python cannot catch signals)
    it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, _frame: object) -> None:
        for s in caught:
            signal.signal(s, signal.SIG_IGN)
        error = KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)
        _arrived.append(error)
        raise error

    interrupt = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    caught = (*signals, signal.SIGINT) if interrupt else signals
    previous = {s: signal.signal(s, handler) for s in caught}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
        _arrived.clear()


def check() -> None:
    """Raise again the signal's exception that arrived in `raising()` if a library swallowed
    it: called after each call into code that catches BaseException, so a signal ends the
    process when that call returns instead of being lost."""
    if _arrived:
        raise _arrived[0]
