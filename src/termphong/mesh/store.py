"""The content store: what is slow to make from a mesh file (its checked arrays, its detail
chain) kept as one .npz per file content under the user's cache folder. Entries are named by
a hash of the file's bytes, so a copy or a renamed file finds them and an edited one misses;
a damaged or unwritable entry only costs making it again.
"""

from __future__ import annotations

import hashlib
import io
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TypeVar

import numpy as np

from termphong.util.cache import data_dir
from termphong.util.files import atomic_write

T = TypeVar("T")


def file_digest(path: str | Path) -> str:
    """A hash of the file's content (cached by path, modification time and size)."""
    info = Path(path).stat()
    return _digest(Path(path), info.st_mtime_ns, info.st_size)


@lru_cache(maxsize=64)
def _digest(path: Path, mtime_ns: int, size: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:32]


@dataclass(frozen=True)
class Store:
    """One kind of entry: its folder under the cache (`data_dir`, which follows
    $TERMPHONG_CACHE_DIR) and the `version` of what it holds (bumped when that changes, so
    old entries are never read). `read` and `write` take the path `entry` gives."""

    folder: str
    version: int

    def entry(self, path: Path, smooth: bool) -> Path | None:
        """Where the entry of the file at `path` (loaded `smooth` or faceted) is, or None when
        there is no writable cache folder."""
        folder = data_dir(self.folder)
        if folder is None:
            return None
        kind = "smooth" if smooth else "faceted"
        return folder / f"{file_digest(path)}-{kind}-{self.version}.npz"


def read(entry: Path | None, parse: Callable[[Mapping[str, np.ndarray]], T]) -> T | None:
    """`parse` of the entry's arrays, or None when there is none or it is damaged (a missing
    array, a bad value: what `parse` raises as KeyError, ValueError or TypeError; an array
    that is not of numbers or text, which numpy would cast with a warning)."""
    if entry is None:
        return None
    try:
        with np.load(entry) as data:
            if any(data[name].dtype.kind not in "biufU" for name in data.files):
                return None
            return parse(data)
    except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile):
        return None


def write(entry: Path | None, arrays: Mapping[str, np.ndarray]) -> None:
    """Keep `arrays` as the entry, whole or not at all; a read-only cache is no error (this
    run still has what it made)."""
    if entry is None:
        return
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    try:
        atomic_write(entry, lambda f: f.write(buffer.getvalue()))
    except OSError:
        pass
