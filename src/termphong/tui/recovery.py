"""Unsaved edits kept across a lost session, and the start-up question that brings them back.
A signal (a closed SSH connection's SIGHUP, a SIGTERM) ends the viewer without asking: saving
over the user's scene would be a silent save, dropping the edits a silent loss, so they go to
a recovery file of that scene in the user's cache, and the next start on it asks.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from datetime import datetime
from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Label

from termphong.scene import Scene, load_scene, save_scene
from termphong.util.text import safe_text


def recovery_dir() -> Path:
    """$XDG_CACHE_HOME/termphong/recovery (~/.cache/termphong/recovery)."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "termphong" / "recovery"


@dataclasses.dataclass(frozen=True)
class Recovery:
    """The recovery file of one scene: `origin` is the scene's own file (None: the default)."""

    path: Path
    origin: Path | None

    @classmethod
    def of(cls, scene: Scene, folder: Path | None = None) -> Recovery:
        """The recovery file for `scene`, named after its path (a hash keeps names apart)."""
        origin = scene.path.resolve() if scene.path is not None else None
        key = str(origin) if origin is not None else "<default scene>"
        digest = hashlib.sha256(key.encode("utf-8", "surrogateescape")).hexdigest()[:16]
        stem = origin.stem if origin is not None else "default"
        return cls((folder or recovery_dir()) / f"{stem}-{digest}.toml", origin)

    def exists(self) -> bool:
        return self.path.is_file()

    def keep(self, scene: Scene) -> None:
        """Write `scene` to the recovery file, atomically; raises SceneError if it cannot."""
        self.path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        self.path.unlink(missing_ok=True)  # written whole, never an edit of an older one
        save_scene(scene, self.path)

    def load(self) -> Scene:
        """The kept scene, its path the original's again (so ctrl+s saves where it would)."""
        scene = load_scene(self.path)
        scene.path = self.origin
        return scene

    def discard(self) -> None:
        self.path.unlink(missing_ok=True)

    def describe(self) -> str:
        when = datetime.fromtimestamp(self.path.stat().st_mtime).strftime("%Y-%m-%d %H:%M:%S")
        return f"{self.origin or 'the default scene'}, kept {when}"


class RecoverScreen(ModalScreen[bool]):
    """Asks whether to restore kept edits; dismisses with True (restore) or False (discard).

    There is no "later": edits made meanwhile would overwrite the kept ones at the next signal.
    """

    BINDINGS = [
        Binding("r,y", "choose(True)", "Restore the edits"),
        Binding("d,n", "choose(False)", "Discard them"),
    ]

    def __init__(self, what: str) -> None:
        super().__init__()
        self.what = what

    def compose(self) -> ComposeResult:
        with Vertical(id="confirm"):
            yield Label("Unsaved edits from a session ended by a signal:", classes="title")
            yield Label(safe_text(self.what), markup=False)  # a scene path
            yield Label("[b]r[/b] restore them    [b]d[/b] discard them", markup=True)

    def action_choose(self, restore: bool) -> None:
        self.dismiss(restore)
