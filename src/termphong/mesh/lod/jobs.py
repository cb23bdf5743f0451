"""The detail chains of this process (`CHAINS`): built on demand, or in the background while
the viewer draws the file's own mesh. A background build runs in a child process, because the
decimation holds the GIL for seconds at a time, which would freeze the viewer's keys and
frames; the child hands the chain over through the content store.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from termphong.mesh.load import load_file
from termphong.mesh.lod.levels import Chain, Level
from termphong.mesh.lod.store import CHAIN_STORE, load_or_build
from termphong.mesh.model import MeshError

Report = Callable[[float], None]
# A job's work: (path, smooth, report a fraction done, build in a child process) -> the chain
Work = Callable[[Path, bool, Report, bool], Chain]


def build_chain(path: Path, smooth: bool, report: Report, elsewhere: bool) -> Chain:
    """The chain of the file at `path`, built in a child process first if `elsewhere` (then
    read back from the store), else read or built here."""
    if elsewhere:
        _build_elsewhere(path, smooth, report)
    return load_or_build(path, smooth, report)


@dataclass
class _Job:
    name: str
    thread: threading.Thread
    fraction: float = 0.0


class Chains:
    """Chains in memory by (path, smooth, modification time, size), each built once by `work`
    (a test holds it back); a failure is kept and raised again to every caller."""

    def __init__(self, work: Work = build_chain) -> None:
        self._work = work
        self._lock = threading.Lock()
        self._done: dict[tuple, Chain | BaseException] = {}
        self._jobs: dict[tuple, _Job] = {}

    def get(self, path: str | Path, smooth: bool = True, wait: bool = True) -> Chain | None:
        """The chain of a mesh file. With `wait=False` a chain neither in memory nor in the
        store yet is built in the background and None is returned meanwhile (draw the file's
        own mesh); one in the store is read at once."""
        path = Path(path)
        key = _key(path, smooth)
        with self._lock:
            if key in self._done:
                return _result(self._done[key])
            job = self._jobs.get(key)
        if job is None and not wait:
            entry = CHAIN_STORE.entry(path, smooth)
            wait = entry is not None and entry.exists()
        with self._lock:
            job = self._jobs.get(key)
            if key in self._done:
                return _result(self._done[key])
            if job is None:
                thread = threading.Thread(target=self._run, args=(key, path, smooth, not wait),
                                          name=f"lod {path.name}", daemon=True)
                job = self._jobs[key] = _Job(path.name, thread)
                thread.start()
        if not wait:
            return None
        job.thread.join()
        with self._lock:
            return _result(self._done[key])

    def progress(self) -> list[tuple[str, float]]:
        """(file name, fraction done) of every chain being built now."""
        with self._lock:
            return [(job.name, job.fraction) for job in self._jobs.values()]

    def _run(self, key: tuple, path: Path, smooth: bool, elsewhere: bool) -> None:
        job = self._jobs[key]

        def report(fraction: float) -> None:
            job.fraction = fraction

        built: Chain | BaseException
        try:
            built = self._work(path, smooth, report, elsewhere)
        except MeshError as exc:  # the file itself is broken: the caller reports it
            built = exc
        except Exception:  # never let a failed decimation stop the drawing: the file's mesh only
            built = Chain((Level(load_file(path, smooth)),), np.zeros(3), 0.0)
        with self._lock:
            self._done[key] = built
            del self._jobs[key]


def _key(path: Path, smooth: bool) -> tuple:
    info = path.stat()
    return (str(path), smooth, info.st_mtime_ns, info.st_size)


def _result(result: Chain | BaseException) -> Chain:
    if isinstance(result, BaseException):
        raise result
    return result


CHAINS = Chains()


def chain(path: str | Path, smooth: bool = True, wait: bool = True) -> Chain | None:
    """`CHAINS.get`: the chain of a mesh file (None while it is built, with `wait=False`)."""
    return CHAINS.get(path, smooth, wait)


def progress() -> list[tuple[str, float]]:
    """`CHAINS.progress`: (file name, fraction done) of every chain being built now."""
    return CHAINS.progress()


def _build_elsewhere(path: Path, smooth: bool, report: Report) -> None:
    """Build and store the chain in a child process, reporting its progress. Does nothing
    when there is no store to hand the chain over (or the chain is there already)."""
    import subprocess
    import sys

    entry = CHAIN_STORE.entry(path, smooth)
    if entry is None or entry.exists():
        return
    child = subprocess.Popen(
        [sys.executable, "-c", "from termphong.mesh.lod.jobs import child; child()", str(path),
         "1" if smooth else "0"],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        text=True)
    assert child.stdout is not None
    for line in child.stdout:  # one fraction per line
        try:
            report(float(line))
        except ValueError:
            pass
    child.wait()


def child() -> None:
    """The child process of _build_elsewhere: argv is [-c, PATH, SMOOTH (1 or 0)]."""
    import sys

    load_or_build(Path(sys.argv[1]), sys.argv[2] == "1",
                  lambda fraction: print(f"{fraction:.4f}", flush=True))
