"""A virtual X display for tests that run a real graphical terminal, and its screenshots.

`XDisplay` starts ``Xvfb -displayfd`` (Xvfb picks a free display number and writes it back), so
parallel runs never collide, with ``-noreset`` (by default Xvfb resets whenever its last client
leaves, and a screenshot that connects during the reset fails: "X connection failed").
`screenshot` reads the root window through Pillow's XCB grabber. Everything started here is
stopped by its own PID.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest

INSTALL_HINT = ("DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "
                "xvfb xterm xfonts-base")


def missing(*tools: str) -> list[str]:
    """The programs (Xvfb and ``tools``) that are not installed."""
    return [t for t in ("Xvfb", *tools) if not shutil.which(t)]


def skip_reason(*tools: str) -> str | None:
    gone = missing(*tools)
    if gone:
        return f"not installed: {', '.join(gone)} ({INSTALL_HINT})"
    try:
        from PIL import features
    except ImportError:
        return "Pillow is not installed"
    return None if features.check("xcb") else "Pillow was built without XCB (no screenshots)"


def _stop(proc: subprocess.Popen, timeout: float = 5.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout)


class XDisplay:
    """Xvfb on a free display: ``with XDisplay() as x: x.run([...]); x.screenshot()``."""

    def __init__(self, width: int = 1280, height: int = 800) -> None:
        self.size = (width, height)
        self.name = ""
        self.proc: subprocess.Popen | None = None
        self.children: list[subprocess.Popen] = []

    def start(self, timeout: float = 10.0) -> XDisplay:
        read, write = os.pipe()
        w, h = self.size
        self.proc = subprocess.Popen(
            ["Xvfb", "-displayfd", str(write), "-screen", "0", f"{w}x{h}x24", "-nolisten", "tcp",
             "-noreset"],
            pass_fds=(write,), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True,
        )
        os.close(write)
        deadline = time.monotonic() + timeout
        data = b""
        try:
            while not data.endswith(b"\n") and time.monotonic() < deadline:
                chunk = os.read(read, 16)
                if not chunk:
                    break
                data += chunk
        finally:
            os.close(read)
        if not data.strip().isdigit():
            self.stop()
            raise RuntimeError("Xvfb did not report a display number")
        self.name = f":{int(data)}"
        return self

    def env(self, extra: Mapping[str, str | None] | None = None) -> dict[str, str]:
        """os.environ with DISPLAY set, plus ``extra`` (None removes a variable)."""
        out = dict(os.environ, DISPLAY=self.name)
        for key, value in (extra or {}).items():
            if value is None:
                out.pop(key, None)
            else:
                out[key] = value
        return out

    def run(self, argv: Sequence[str], env: Mapping[str, str | None] | None = None
            ) -> subprocess.Popen:
        """Start a program on this display; it is stopped with the display."""
        proc = subprocess.Popen(list(argv), env=self.env(env), stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        self.children.append(proc)
        return proc

    def screenshot(self) -> np.ndarray:
        """The whole screen as (H, W, 3) uint8."""
        from PIL import ImageGrab

        return np.asarray(ImageGrab.grab(xdisplay=self.name).convert("RGB"))

    def wait_for(self, check: Callable[[np.ndarray], object], timeout: float,
                 what: str = "the screen") -> object:
        """Take screenshots until ``check(shot)`` is truthy; return that value."""
        deadline = time.monotonic() + timeout
        while True:
            found = check(self.screenshot())
            if found:
                return found
            if time.monotonic() > deadline:
                raise TimeoutError(f"{what} did not appear within {timeout:g} s")
            time.sleep(0.2)

    def stop_children(self) -> None:
        """Stop the programs started with `run` (the display stays up)."""
        for proc in reversed(self.children):
            _stop(proc)
        self.children.clear()

    def stop(self) -> None:
        self.stop_children()
        if self.proc is not None:
            _stop(self.proc)
            self.proc = None

    def __enter__(self) -> XDisplay:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def xdisplay_fixture(*tools: str, scope: str = "module") -> Callable[..., Iterator[XDisplay]]:
    """A pytest fixture yielding a running XDisplay; skips when Xvfb or ``tools`` are missing."""

    @pytest.fixture(scope=scope)  # type: ignore[call-overload]
    def xdisplay() -> Iterator[XDisplay]:
        reason = skip_reason(*tools)
        if reason:
            pytest.skip(reason)
        with XDisplay() as display:
            yield display

    return xdisplay


def tty_size_command(path: Path) -> str:
    """A shell command that writes "cols rows cell_width cell_height" of its own tty to `path`,
    to run in the terminal before the viewer: the view's pixel size is what the viewer renders.
    Written to a side file and renamed, so a reader never sees it half written."""
    probe = ("import fcntl, os, struct, termios; r, c, x, y = struct.unpack('HHHH', fcntl.ioctl("
             "1, termios.TIOCGWINSZ, b'0' * 8)); "
             f"open({str(path)!r} + '.part', 'w').write(f'{{c}} {{r}} {{x // c}} {{y // r}}'); "
             f"os.replace({str(path)!r} + '.part', {str(path)!r})")
    return shlex.join([sys.executable, "-c", probe])


def read_tty_size(path: Path, timeout: float = 20.0) -> tuple[int, int, int, int]:
    """(cols, rows, cell width, cell height) once `tty_size_command` has written them."""
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert time.monotonic() < deadline, "the terminal did not start"
        time.sleep(0.1)
    cols, rows, cw, ch = map(int, path.read_text().split())
    return cols, rows, cw, ch
