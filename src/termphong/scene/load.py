"""Reading scenes: a TOML file, a mesh file (framed in a default scene) or a bundled name.

Every failure is one SceneError naming the file and the key path (or the TOML line and column).
"""

from __future__ import annotations

import os
import re
import stat
import tomllib
from pathlib import Path

from termphong.scene.bundled import bundled_scene_path, find_bundled, unknown_name
from termphong.scene.framing import scene_from_mesh
from termphong.scene.model import MESH_EXTENSIONS, Scene, SceneError
from termphong.scene.schema import SCENE, Context, parse_table
from termphong.scene.validate import Invalid
from termphong.util.limits import limit, override_hint

_TOML_POSITION = re.compile(r"\s*\(at line (\d+), column (\d+)\)$")
_TOML_AT_END = re.compile(r"\s*\(at end of document\)$")


def parse_text(text: str, shown: str, base: Path) -> Scene:
    """TOML text -> validated Scene; every error becomes SceneError naming `shown`."""
    try:
        raw = tomllib.loads(text)
    except RecursionError:  # tomllib recurses once per level of nested arrays and tables
        raise SceneError(f"{shown}: invalid TOML: arrays or tables nested too deeply") from None
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        line, col = getattr(e, "lineno", None), getattr(e, "colno", None)
        if (m := _TOML_POSITION.search(msg)) is not None:
            line, col = int(m[1]), int(m[2])
        elif _TOML_AT_END.search(msg) is not None:
            lines = text.split("\n")
            line, col = len(lines), len(lines[-1]) + 1
        msg = _TOML_AT_END.sub("", _TOML_POSITION.sub("", msg))
        where = f"line {line}, column {col}: " if line is not None else ""
        raise SceneError(f"{shown}: {where}invalid TOML: {msg}") from None
    try:
        return parse_table(raw, "", SCENE, Context(base))
    except Invalid as e:
        raise SceneError(f"{shown}: {e}") from None
    except RecursionError:  # a deep value that tomllib took but a message could not show
        raise SceneError(f"{shown}: arrays or tables nested too deeply") from None


def _read_scene_bytes(p: Path, shown: str) -> bytes:
    """A scene file's bytes: a regular file only (never a device or FIFO), at most
    MAX_SCENE_BYTES of it."""
    most = limit("MAX_SCENE_BYTES")
    try:
        info = p.stat()
        if not stat.S_ISREG(info.st_mode):
            raise SceneError(f"{shown}: not a scene or mesh file: it is a device, FIFO or "
                             "socket, and termphong reads only regular files")
        if info.st_size > most:
            raise SceneError(f"{shown}: the scene file is {info.st_size} bytes, over the limit "
                             f"of {most} {override_hint('MAX_SCENE_BYTES')}")
        with open(p, "rb") as f:
            data = f.read(most + 1)
    except OSError as e:
        raise SceneError(f"{shown}: cannot read: {e.strerror or e}") from None
    if len(data) > most:  # it grew after the stat
        raise SceneError(f"{shown}: the scene file is over the limit of {most} bytes "
                         + override_hint("MAX_SCENE_BYTES"))
    return data


def _is_name(text: str) -> bool:
    """Whether `text` reads as a bundled scene's name rather than a path ('mix', 'mix.toml')."""
    return (bool(text) and not any(sep in text for sep in ("/", os.sep, "\\"))
            and not text.startswith(("~", ".")) and Path(text).suffix in ("", ".toml"))


def load_scene(path: str | Path) -> Scene:
    """Load a scene (TOML), a mesh file (framed in a default scene) or a bundled scene by name.

    An existing file wins over a bundled name, so a `seed.toml` of one's own stays one's own; a
    folder never does (a folder `ao/` in the working directory is not the scene "ao").
    """
    p = Path(path).expanduser()
    shown = str(path)
    if not p.exists() or p.is_dir():
        bundled = find_bundled(shown) if _is_name(shown) else None
        if bundled is not None:
            return load_scene(bundled)
    if not p.exists():
        if _is_name(shown):
            raise unknown_name(shown)
        raise SceneError(f"{shown}: no such file")
    if p.is_dir():
        raise SceneError(f"{shown}: is a directory, not a scene or mesh file")
    if p.suffix.lower() in MESH_EXTENSIONS:
        return scene_from_mesh(p)
    data = _read_scene_bytes(p, shown)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError(f"{shown}: not a scene file: byte {e.start} is not UTF-8 text "
                         f"(scene files are TOML; mesh files need one of "
                         f"{' '.join(MESH_EXTENSIONS)})") from None
    scene = parse_text(text, shown, p.resolve().parent)
    scene.path = p.resolve()
    return scene


def default_scene() -> Scene:
    """The report's demo (bundled seed.toml): what the viewer opens without a SCENE."""
    return load_scene(bundled_scene_path("seed"))
