"""Saving scenes: only keys that differ from their defaults, written atomically.

The text is validated by the loader before anything is written, so a saved file always loads
again, and load_scene(path) == scene.
"""

from __future__ import annotations

from pathlib import Path

from termphong.scene.load import parse_text
from termphong.scene.model import Scene, SceneError
from termphong.scene.schema import SCENE, Context, dump_table
from termphong.scene.toml_out import toml_document
from termphong.util.files import atomic_write


def scene_to_toml(scene: Scene, base: Path) -> str:
    """The scene as TOML text, mesh paths relative to `base`; only non-default keys."""
    return toml_document(dump_table(scene, SCENE, Context(base)))


def save_scene(scene: Scene, path: str | Path) -> None:
    """Write the scene as TOML, atomically (temporary file, then rename). `scene` is unchanged."""
    p = Path(path).expanduser()
    shown = str(path)
    parent = p.resolve().parent
    if not parent.is_dir():
        raise SceneError(f"{shown}: cannot save: no such directory {parent}")
    if p.is_dir():
        raise SceneError(f"{shown}: cannot save: is a directory")
    try:
        text = scene_to_toml(scene, parent)
    except (TypeError, ValueError, AttributeError, KeyError) as e:
        raise SceneError(f"{shown}: cannot save: the scene is not valid: {e}") from None
    try:
        parse_text(text, shown, parent)
    except SceneError as e:
        raise SceneError(f"cannot save, the scene is not valid: {e}") from None
    _write_atomic(p, text.encode("utf-8"), shown)


def _write_atomic(p: Path, data: bytes, shown: str) -> None:
    try:
        atomic_write(p, lambda f: f.write(data))
    except OSError as e:
        raise SceneError(f"{shown}: cannot save: {e.strerror or e}") from None
