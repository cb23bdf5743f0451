"""Which thread is inside which plugin call, since when: one hang watch for every kind of plugin.

A plugin's compiled kernel or Python call may never return, and a thread can be neither
interrupted nor killed. So each call is recorded for its thread while it runs (`inside`);
whoever waits on that thread asks a `Watch` whether the call is past its bound, then gives the
plugin up (`Call.give_up`: its later calls fail at once) and leaves the thread to spin.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

Clock = Callable[[], float]


@dataclass(frozen=True)
class Call:
    """One plugin call in progress on one thread."""

    plugin: Any  # what runs: a shading pass, an occlusion method
    started: float  # on the clock `inside` was given (monotonic)
    give_up: Callable[[float], Any]  # mark the plugin hung after that many seconds: its report
    allowance: float = 1.0  # how many times a watch's bound this call may take (more work)


_calls: dict[int, Call] = {}  # thread ident -> the plugin call it is inside


@contextmanager
def inside(plugin: Any, give_up: Callable[[float], Any], allowance: float = 1.0,
           clock: Clock = time.monotonic) -> Iterator[Call]:
    """Record the calling thread as inside a call of `plugin` for the block."""
    me = threading.get_ident()
    outer = _calls.get(me)
    call = _calls[me] = Call(plugin, clock(), give_up, allowance)
    try:
        yield call
    finally:
        if outer is None:
            _calls.pop(me, None)
        else:
            _calls[me] = outer


def current(thread: threading.Thread | None) -> Call | None:
    """The plugin call `thread` is inside now; None outside one (or before it started)."""
    return _calls.get(thread.ident) if thread is not None and thread.ident else None


class Watch:
    """Whether a thread's plugin call has run past `seconds` times its allowance.

    With `compiling`, time numba spends compiling does not count (a first call may compile for
    a minute, which is no hang): the call's time runs from the last moment compiling was seen.
    """

    def __init__(self, seconds: float, *, clock: Clock = time.monotonic,
                 compiling: Callable[[], bool] | None = None) -> None:
        self.seconds = seconds
        self._clock = clock
        self._compiling = compiling
        self._compiled_at = float("-inf")  # when compiling was last seen

    def bound(self, call: Call) -> float:
        """Seconds `call` may run before it counts as hung."""
        return self.seconds * call.allowance

    def running_for(self, call: Call) -> float:
        """Seconds `call` has run, compiling apart (when the watch was given `compiling`)."""
        now = self._clock()
        if self._compiling is not None and self._compiling():
            self._compiled_at = now
        return now - max(call.started, self._compiled_at)

    def overdue(self, thread: threading.Thread | None) -> Call | None:
        """The call `thread` is inside, if it has run past its bound; else None."""
        call = current(thread)
        if call is None or self.running_for(call) < self.bound(call):
            return None
        return call


class CompilerWatch:
    """How many threads are inside numba's compiler lock (compiling, loading cached code, or
    waiting to), heard through numba's documented event API ("numba:compiler_lock" events,
    numba >= 0.53) rather than read from the lock's private attributes."""

    def __init__(self) -> None:
        self.inside = 0
        self._lock = threading.Lock()
        self.listening = self._listen()

    def entered(self) -> None:
        with self._lock:
            self.inside += 1

    def left(self) -> None:
        with self._lock:  # not below 0: a lock entered before the listener was, left after
            self.inside = max(0, self.inside - 1)

    def compiling(self) -> bool:
        return self.inside > 0

    def _listen(self) -> bool:
        """Register for numba's compiler lock events; False on a numba without them (then
        compiling is never seen, and a first compile longer than a bound counts as a hang)."""
        try:
            from numba.core import event

            watch = self

            class Listener(event.Listener):
                def on_start(self, ev) -> None:
                    watch.entered()

                def on_end(self, ev) -> None:
                    watch.left()

            event.register("numba:compiler_lock", Listener())
        except Exception:  # no such module or event kind in this numba
            return False
        return True


_compiler: CompilerWatch | None = None
_compiler_lock = threading.Lock()


def compiler() -> CompilerWatch:
    """The process's one listener to numba's compiler lock, registered on the first call: a
    watch that counts compiling asks for it when it is made, before any compile it watches."""
    global _compiler
    with _compiler_lock:
        if _compiler is None:
            _compiler = CompilerWatch()
        return _compiler
