"""How many threads draw a frame, and the small pool that runs a frame's bands on them.

The kernels release the GIL (numba ``nogil=True``), so plain threads run them on every core.
Work is cut into more pieces than threads and handed out one at a time: a core another process
keeps busy takes fewer pieces instead of holding the frame back. Each piece writes only its own
pixels, so frames do not depend on the count.
"""

from __future__ import annotations

import itertools
import os
import queue
import threading
from collections.abc import Callable

import numpy as np
from numba import njit

ENV = "TERMPHONG_THREADS"
MAX_THREADS = 256

_count: int | None = None
_pool: list[queue.SimpleQueue] = []
_pool_lock = threading.Lock()


def cores() -> int:
    """The cores this process may run on (its affinity mask, not the machine's total)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def parse(text: str, source: str = ENV) -> int:
    """A thread count from text; ValueError with a one-line message naming `source`."""
    try:
        n = int(text)
    except ValueError:
        raise ValueError(f"{source}: expected a whole number of threads, not {text!r}") from None
    if not 1 <= n <= MAX_THREADS:
        raise ValueError(f"{source}: the thread count must be 1..{MAX_THREADS}, not {n}")
    return n


def default(viewer: bool = False) -> int:
    """TERMPHONG_THREADS if set, else every core this process may run on. The viewer leaves one
    core to the UI on 2 or fewer: its own thread encodes and writes while the next frame
    renders."""
    text = os.environ.get(ENV, "").strip()
    if text:
        return parse(text)
    n = cores()
    return max(1, n - 1) if viewer and n <= 2 else n


def use(n: int | None) -> int:
    """Draw frames with `n` threads from now on (None: the default); returns the count."""
    global _count
    _count = parse(str(n), "--threads") if n is not None else None
    return count()


def count() -> int:
    """The thread count frames are drawn with: `use(n)` (``--threads``), else `default()`."""
    return _count if _count is not None else default()


def run(task: Callable[[int], None], pieces: int, threads: int | None = None) -> None:
    """Call `task(i)` for every i in range(pieces), on up to `threads` threads (the caller's
    among them), and return when all are done; the first exception is raised here."""
    threads = min(count() if threads is None else threads, pieces)
    if threads <= 1:
        for i in range(pieces):
            task(i)
        return
    job = _Job(task, pieces)
    for q in _helpers(threads - 1):
        q.put(job)
    job.work()
    job.wait()


class _Job:
    """One `run` call: pieces handed out by a shared counter, completion counted under a lock."""

    def __init__(self, task: Callable[[int], None], pieces: int) -> None:
        self.task = task
        self.pieces = pieces
        self.next = itertools.count()  # next() is atomic under the GIL
        self.done = 0
        self.error: BaseException | None = None
        self.cond = threading.Condition()

    def work(self) -> None:
        while (i := next(self.next)) < self.pieces:
            try:
                self.task(i)
            except BaseException as exc:  # re-raised by the caller, not lost in a helper
                with self.cond:
                    self.error = self.error or exc
            with self.cond:
                self.done += 1
                if self.done == self.pieces:
                    self.cond.notify_all()

    def wait(self) -> None:
        with self.cond:
            self.cond.wait_for(lambda: self.done == self.pieces)
        if self.error is not None:
            raise self.error


def _helpers(n: int) -> list[queue.SimpleQueue]:
    """The first `n` helper threads' inboxes, started on first use (daemons: they never block
    exit). A helper that finds a job already taken finds its counter spent and moves on."""
    with _pool_lock:
        while len(_pool) < n:
            inbox: queue.SimpleQueue = queue.SimpleQueue()
            threading.Thread(target=_helper, args=(inbox,), name=f"termphong-raster-{len(_pool)}",
                             daemon=True).start()
            _pool.append(inbox)
        return _pool[:n]


def _helper(inbox: queue.SimpleQueue) -> None:
    while True:
        inbox.get().work()


if hasattr(os, "register_at_fork"):  # a forked child has none of its parent's helpers
    os.register_at_fork(after_in_child=_pool.clear)


# How a frame is cut up: pieces by item count, row bands by pixel count.
PIECES_PER_THREAD = 4  # pieces per thread: a core slowed by another process takes fewer
MIN_BAND_PIXELS = 32768
MIN_BAND_ROWS = 4
MIN_FACES = 2048  # faces (or vertices) per piece of per-face or per-vertex shading
# per piece of the rasterizer's per-vertex and per-face set-up, ~30 ns an item: below this,
# handing a piece to the other thread costs more than it saves (a 9k-triangle torus at 200x120)
MIN_SETUP = 16384
# ... of a mesh of at least MIN_SETUP faces in a frame cut into bands (the pool is woken for
# it anyway); a smaller mesh is set up in one call (raster.binned): the torus's 9k triangles,
# 0.12-0.16 ms a frame sooner than in two pieces, which had to wait for the helper to wake
MIN_BANDED_SETUP = 4096


def pieces(items: int, least: int, threads: int) -> int:
    """How many pieces to cut `items` into: none smaller than `least`, a few per thread."""
    return 1 if threads <= 1 else max(1, min(threads * PIECES_PER_THREAD, items // least))


def bands(width: int, height: int, threads: int) -> int:
    """How many row bands a width x height frame is cut into."""
    return min(pieces(width * height, MIN_BAND_PIXELS, threads),
               max(1, height // MIN_BAND_ROWS))


def bounds(items: int, pieces: int, i: int) -> tuple[int, int]:
    """[start, end) of piece `i` of `pieces` over `items`."""
    return items * i // pieces, items * (i + 1) // pieces


@njit(cache=True, nogil=True)
def balanced(weights: np.ndarray, pieces: int) -> np.ndarray:
    """Row bounds [0, ..., rows] cutting rows of these `weights` (a cost estimate per row) into
    up to `pieces` bands of about equal total weight. A torus in the middle of the frame puts
    nearly all the work in a few rows: bands of equal height would leave a thread idle while
    another fills them. Where a band begins changes no pixel, only who draws it."""
    rows = weights.shape[0]
    total = weights.sum()
    cuts = np.empty(max(pieces, 1) + 1, dtype=np.int64)
    cuts[0] = 0
    n = 1  # bands begun
    share = 1  # shares of the total the bands so far reach
    run = 0.0
    for y in range(rows - 1):  # a band ends after the row that reaches its share
        run += weights[y]
        if share < pieces and run >= total * share / pieces:
            cuts[n] = y + 1
            n += 1
            while share < pieces and run >= total * share / pieces:  # a row of several shares
                share += 1
    cuts[n] = rows
    return cuts[:n + 1] if rows > 0 else cuts[:1]
