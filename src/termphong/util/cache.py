"""Where compiled kernels live: a per-user cache that works when the package is read-only.

numba writes its cache beside the source unless NUMBA_CACHE_DIR is set, and checks only each
jitted function's own file for changes. We point it at a folder named after a hash of
termphong's numba sources, so an upgrade never loads machine code built from older helpers.
This must run before numba is first imported.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path


def _base() -> Path:
    if os.environ.get("TERMPHONG_CACHE_DIR"):
        return Path(os.environ["TERMPHONG_CACHE_DIR"])
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "termphong"


PACKAGE = Path(__file__).resolve().parents[1]  # src/termphong: every layer's kernels


def numba_sources() -> list[Path]:
    """The package's modules with jitted functions or intrinsics (compiled into their callers,
    across packages), in a fixed order."""
    return [path for path in sorted(PACKAGE.rglob("*.py"))
            if b"@njit" in (text := path.read_bytes()) or b"@intrinsic" in text]


def _sources_digest() -> str:
    """A hash of the package's numba code, so an edit anywhere in it gets a fresh cache."""
    h = hashlib.sha256()
    for path in numba_sources():
        h.update(path.relative_to(PACKAGE).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def configure() -> Path:
    """Set NUMBA_CACHE_DIR (unless the user did) to a writable folder and return it."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    for base in (_base(), Path(tempfile.gettempdir()) / f"termphong-{os.getuid()}"):
        folder = base / f"numba-{_sources_digest()}"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            probe = folder / ".write-test"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError:
            continue
        os.environ["NUMBA_CACHE_DIR"] = str(folder)
        _prune(folder)
        return folder
    return Path(tempfile.gettempdir())


def _prune(keep: Path, days: float = 30.0) -> None:
    """Forget caches of other termphong versions unused for `days` (each edit makes one)."""
    import shutil
    import time

    os.utime(keep)
    cutoff = time.time() - days * 86400.0
    for old in keep.parent.glob("numba-*"):
        try:
            if old != keep and old.stat().st_mtime < cutoff:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass


def data_dir(name: str) -> Path | None:
    """A writable folder `name` under termphong's cache for data (mesh levels of detail), or
    None when there is none: the caller then works without a disk cache."""
    for base in (_base(), Path(tempfile.gettempdir()) / f"termphong-{os.getuid()}"):
        folder = base / name
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK):
            return folder
    return None
