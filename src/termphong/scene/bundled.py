"""The bundled scenes: the top-level `scenes/` folder, shipped in the wheel as termphong/scenes.

A wheel carries them inside the package (pyproject's force-include); a source checkout, run
through PYTHONPATH or an editable install, reads the checkout's own `scenes/`, so there is
never a second copy to keep in sync. Everything that needs the folder asks `scenes_dir()`.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from termphong.scene.model import SceneError
from termphong.scene.validate import suggest

_PACKAGE = Path(__file__).resolve().parents[1]  # .../termphong


def scenes_dir() -> Path:
    """The folder of bundled scenes: the installed package's, else the source checkout's."""
    installed = _PACKAGE / "scenes"
    if installed.is_dir():
        return installed
    if _PACKAGE.parent.name == "src":  # a checkout: <root>/src/termphong beside <root>/scenes
        return _PACKAGE.parent.parent / "scenes"
    return installed  # missing: bundled_scenes() is empty and names are not found


def bundled_names() -> list[str]:
    """The names (file stems) of the bundled scenes, sorted."""
    folder = scenes_dir()
    return sorted(p.stem for p in folder.glob("*.toml")) if folder.is_dir() else []


def bundled_scenes() -> list[tuple[str, str]]:
    """(name, title) of every bundled scene, sorted by name; the title is the file's `title`."""
    out = []
    for name in bundled_names():
        try:
            raw = tomllib.loads((scenes_dir() / f"{name}.toml").read_text("utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            raw = {}
        out.append((name, str(raw.get("title", ""))))
    return out


def find_bundled(name: str) -> Path | None:
    """The file of a bundled scene by bare name ('seed' or 'seed.toml'), or None."""
    stem = name[:-5] if name.endswith(".toml") else name
    if not stem or "/" in stem or "\\" in stem or stem.startswith("."):
        return None
    path = scenes_dir() / f"{stem}.toml"
    return path if path.is_file() else None


def bundled_scene_path(name: str) -> Path:
    """The file of a bundled scene by name; SceneError (with the closest names) if none."""
    path = find_bundled(name)
    if path is None:
        raise unknown_name(name)
    return path


def unknown_name(name: str) -> SceneError:
    """The error for a name that is neither a file nor a bundled scene, with the closest names."""
    names = bundled_names()
    stem = name[:-5] if name.endswith(".toml") else name
    hint = suggest(stem, names, n=3) or f" (bundled: {', '.join(names)})"
    return SceneError(f'no such file or bundled scene "{name}"{hint}')
