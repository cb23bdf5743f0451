"""How a viewer session ends: `q`, --exit-after, a signal, or by force when a plugin call holds
it. A signal must neither leave the terminal in application mode nor lose unsaved edits (they
go to the recovery file), and a thread stuck in a plugin must never keep the process alive.
"""

from __future__ import annotations

import asyncio
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from textual.app import App
from textual.timer import Timer

from termphong.renderer.kernels import ShadingPass
from termphong.scene import Scene, SceneError
from termphong.tui.help import ConfirmQuit
from termphong.tui.recovery import Recovery
from termphong.tui.view import WATCH_PERIOD
from termphong.util import hang
from termphong.util.signals import TERMINATING
from termphong.util.text import safe_text

EXIT_GRACE = 5.0  # seconds after quitting before a thread stuck in a plugin is left behind
FIRST_FRAME_GRACE = 60.0  # seconds --exit-after waits for a first frame before it counts anyway
SIGNAL_GRACE = 10.0  # seconds a signalled viewer has to exit before it is ended by force
# What Textual's driver sends on exit, for the forced end: kitty keys, mouse, focus and paste
# reports off, the main screen back, the cursor shown.
RESTORE_TERMINAL = ("\x1b[<u\x1b[?1000l\x1b[?1002l\x1b[?1003l\x1b[?1015l\x1b[?1006l"
                    "\x1b[?1004l\x1b[?2004l\x1b[?1049l\x1b[?25h")


def _tty_attrs(fd: int | None) -> list[Any] | None:
    """The terminal's settings as they were, for a forced end to put back (None: no tty)."""
    if fd is None:
        return None
    import termios

    try:
        return termios.tcgetattr(fd)
    except (termios.error, OSError):
        return None


class Lifecycle:
    """The end of one viewer `app`'s session, and what run.py reports after it."""

    def __init__(self, app: App, *, recovery: Recovery | None, tty_fd: int | None,
                 unsaved: Callable[[], Scene | None], save: Callable[[], bool],
                 hang_seconds: Callable[[], float]) -> None:
        """`recovery`: where unsaved edits go when a signal ends the session, and what the
        start offers to restore (None: neither). `unsaved()`: the scene as ctrl+s would save
        it, None without edits; `save()` saves it (True: nothing left unsaved).
        `hang_seconds()`: how long a plugin call may run before it counts as hung."""
        self._app = app
        self.recovery = recovery
        self._unsaved, self._save, self._hang_seconds = unsaved, save, hang_seconds
        self.ended_by: int | None = None  # the signal that ended the session
        self.exit_note = ""  # what run.py prints once the terminal is restored
        self.stopped_at: float | None = None  # monotonic: the stats line's end
        self._tty_fd = tty_fd
        self._tty_attrs = _tty_attrs(tty_fd)  # before the driver makes it raw
        self._exit_after: float | None = None
        self._exit_timer: Timer | None = None

    def catch_signals(self) -> None:
        """Catch the signals that end a process before the terminal enters application mode:
        their default action would leave it in the alternate screen, cursor hidden, mouse on."""
        loop = asyncio.get_running_loop()
        for signum in (signal.SIGINT, *TERMINATING):
            try:
                loop.add_signal_handler(signum, self.end_by_signal, signum)
            except (ValueError, RuntimeError):  # not the main thread: Python cannot catch them
                return

    def end_after(self, seconds: float | None) -> None:
        """--exit-after: stop `seconds` after the first frame (see `frame_shown`), or after a
        grace for the first frame to come at all."""
        self._exit_after = seconds
        if seconds is not None:
            self._exit_timer = self._app.set_timer(seconds + FIRST_FRAME_GRACE, self.stop)

    def frame_shown(self, first: bool) -> None:
        """--exit-after S runs S seconds of frames, however long a cold start or a busy
        machine took to show the first one."""
        if first and self._exit_timer is not None and self._exit_after is not None:
            self._exit_timer.stop()
            self._exit_timer = self._app.set_timer(self._exit_after, self.stop)

    def quit(self) -> None:
        """`q`: end now, or first ask while edits are unsaved (save and quit, or quit)."""
        if self._unsaved() is None:
            self.stop()
            return

        def answer(choice: str | None) -> None:
            if choice == "quit" or (choice == "save" and self._save()):
                self.stop()

        self._app.push_screen(ConfirmQuit(), answer)

    def stop(self) -> None:
        """End the session now (what `q` does once nothing is left unsaved): exit status 0."""
        self.stopped_at = time.monotonic()
        threading.Thread(target=self._exit_if_stuck, daemon=True, name="termphong-exit").start()
        self._app.exit(0)

    def end_by_signal(self, signum: int) -> None:
        """End the session as `q` would, without the unsaved-edits question: the edits go to
        the recovery file instead (never silently over the scene). Exit status 128 + signum."""
        if self.ended_by is not None:
            return
        self.ended_by = signum
        self.exit_note = f"termphong: stopped by {signal.Signals(signum).name}"
        unsaved = self._unsaved()
        if unsaved is not None:
            self.exit_note += "; " + self._keep_edits(unsaved)
        if not self._app.is_headless:
            watchdog = threading.Timer(SIGNAL_GRACE, self._force_end, (128 + signum,))
            watchdog.daemon = True
            watchdog.start()
        self.stopped_at = time.monotonic()
        self._app.exit(128 + signum, return_code=128 + signum)

    def _keep_edits(self, scene: Scene) -> str:
        if self.recovery is None:
            return "the unsaved edits are lost (no recovery file in this session)"
        try:
            self.recovery.keep(scene)
        except (SceneError, OSError) as exc:
            return f"the unsaved edits are lost: {exc}"
        where = self.recovery.origin or "the default scene"
        return (f"the unsaved edits are kept in {self.recovery.path}; the next start on "
                f"{where} offers them")

    def kept_edits(self, restore: bool | None) -> Scene | None:
        """The start-up answer about kept edits: the kept scene to restore (its file then
        gone), or None once they are discarded, or could not be read (said so)."""
        assert self.recovery is not None
        if restore:
            try:
                kept = self.recovery.load()
            except SceneError as exc:  # the file stays where it is, for a look by hand
                self._app.notify(safe_text(exc), title="edits not restored", severity="error",
                                 timeout=8, markup=False)
                return None
            self.recovery.discard()
            return kept
        self.recovery.discard()
        return None

    def _force_end(self, status: int) -> None:
        """The last resort when a signalled session does not end (a plugin that never returns
        holds it): restore the terminal by hand and leave."""
        if self._tty_fd is not None:
            try:
                os.write(self._tty_fd, RESTORE_TERMINAL.encode())
                if self._tty_attrs is not None:
                    import termios

                    termios.tcsetattr(self._tty_fd, termios.TCSANOW, self._tty_attrs)
            except OSError:  # the terminal is gone (SIGHUP): nothing left to restore
                pass
        try:
            os.write(2, f"{self.exit_note} (forced after {SIGNAL_GRACE:g} s)\n".encode())
        except OSError:
            pass
        os._exit(status)

    def _exit_if_stuck(self) -> None:
        """`q` always exits. Python waits at exit for every Textual thread worker (an export,
        say), and one stuck in a plugin kernel never ends: EXIT_GRACE after quitting, once the
        terminal is restored, end the process if such a thread is still there."""
        done = threading.Event()
        done.wait(EXIT_GRACE)
        while self._app.is_running:
            done.wait(WATCH_PERIOD)
        watch = hang.Watch(self._hang_seconds())
        stuck = [watch.overdue(t) for t in threading.enumerate() if not t.daemon]
        if any(call is not None and isinstance(call.plugin, ShadingPass) for call in stuck):
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(self._app.return_code or 0)
