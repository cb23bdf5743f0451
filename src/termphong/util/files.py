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
    """The path is, or links to, something other than a regular file (to be replaced by an
    output, or read as input: `action` says which)."""

    def __init__(self, path: str | Path, target: Path, mode: int,
                 action: str = "replaced") -> None:
        link = f" ({target})" if Path(os.path.abspath(path)) != target else ""
        super().__init__(errno.EEXIST, f"it is {kind_of(mode)}{link}, not a regular file; "
                                       f"only regular files are {action}")
        self.filename = str(path)
        self.mode = mode


def kind_of(mode: int) -> str:
    """What a file that is not regular is ("a FIFO"), for messages (meshes' too)."""
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "a special file"


def regular_target(path: str | Path) -> Path:
    """The file `path` names, links followed; NotRegularFile if it exists and is not regular,
    an OSError naming `path` when its links go round in a loop (ELOOP)."""
    try:
        target = Path(path).resolve()
    except RuntimeError:  # Python 3.11's resolve() reports a loop so; 3.13 raises OSError
        raise OSError(errno.ELOOP, os.strerror(errno.ELOOP), str(path)) from None
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    if not stat.S_ISREG(mode):
        raise NotRegularFile(path, target, mode)
    return target


def read_regular(path: str | Path, most: int) -> bytes:
    """At most `most` + 1 bytes of the regular file at `path`: anything else (a FIFO, device,
    socket, directory) is refused with NotRegularFile before it is opened, and opened without
    waiting (O_NONBLOCK) in case it was swapped for a FIFO since, so a read never hangs."""
    mode = os.stat(path).st_mode
    if not stat.S_ISREG(mode):
        raise NotRegularFile(path, Path(os.path.abspath(path)), mode, "read")
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    with os.fdopen(fd, "rb") as f:
        mode = os.fstat(f.fileno()).st_mode
        if not stat.S_ISREG(mode):  # replaced since the stat
            raise NotRegularFile(path, Path(os.path.abspath(path)), mode, "read")
        return f.read(most + 1)


def atomic_write(path: str | Path, write) -> Path:
    """Call write(file_object) on a temporary file beside `path`, then rename it into place.

    A failure leaves no partial file; the data is on disk before the rename, and the file gets
    the permissions the old one had (or 0644: mkstemp's 0600 would hide it from other users).
    A symbolic link is written through, not replaced. Only a regular file is ever replaced: a
    device, FIFO, socket or directory at `path` (or behind its link) is refused with
    NotRegularFile before anything is written, so `-o` naming /dev/full cannot turn it into a PNG.
    """
    target = regular_target(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:  # it names the temporary file: the user gave `path`
        raise OSError(exc.errno, exc.strerror, str(path)) from None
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
        if isinstance(exc, OSError):  # ENOSPC names no file, a rename the temporary one
            exc.filename, exc.filename2 = str(path), None
        raise
    return Path(path)
