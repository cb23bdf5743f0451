"""Files written whole or not at all, and only over regular files.

Every output of termphong (images, scenes, caches, benchmark results) goes through
`atomic_write`, so an interrupted write never leaves half a file and `-o /dev/full` never
turns a device into a PNG.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path


class NotRegularFile(OSError):
    """The output path is, or links to, something other than a regular file."""

    def __init__(self, path: str | Path, target: Path, mode: int) -> None:
        link = f" ({target})" if Path(os.path.abspath(path)) != target else ""
        super().__init__(errno.EEXIST, f"it is {kind_of(mode)}{link}, not a regular file; "
                                       "only regular files are replaced")
        self.filename = str(path)


def kind_of(mode: int) -> str:
    """What a file that is not regular is ("a FIFO"), for messages (meshes' too)."""
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "a special file"


def regular_target(path: str | Path) -> Path:
    """The file `path` names, links followed; NotRegularFile if it exists and is not regular."""
    target = Path(path).resolve()
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        return target
    if not stat.S_ISREG(mode):
        raise NotRegularFile(path, target, mode)
    return target


def atomic_write(path: str | Path, write) -> Path:
    """Call write(file_object) on a temporary file beside `path`, then rename it into place.

    A failure leaves no partial file; the data is on disk before the rename, and the file gets
    the permissions the old one had (or 0644: mkstemp's 0600 would hide it from other users).
    A symbolic link is written through, not replaced. Only a regular file is ever replaced: a
    device, FIFO, socket or directory at `path` (or behind its link) is refused with
    NotRegularFile before anything is written, so `-o` naming /dev/full cannot turn it into a PNG.
    """
    target = regular_target(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, target.stat().st_mode & 0o777 if target.exists() else 0o644)
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and exc.filename is None:  # a write's ENOSPC names none
            exc.filename = str(path)
        raise
    return Path(path)
