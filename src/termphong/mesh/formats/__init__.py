"""Mesh file readers, one module per format, found through one table (`READERS`) from a
file's suffix to its module. Every reader has the same shape, `read(path, data, max_bytes) ->
RawMesh`, and none checks the arrays: `model.build` does that for all. A reader's module is
imported when a file of its type is first read (trimesh, which they all use, is slow to import).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

from termphong.mesh.model import RawMesh

Reader = Callable[[Path, bytes, int], RawMesh]

# suffix -> the module of termphong.mesh.formats that reads it (the order is the one messages use)
READERS: dict[str, str] = {
    ".obj": "obj",
    ".stl": "generic",
    ".ply": "generic",
    ".glb": "gltf",
    ".gltf": "gltf",
    ".off": "generic",
}
MESH_SUFFIXES: tuple[str, ...] = tuple(READERS)


def reader(suffix: str) -> Reader:
    """The reader for files ending in `suffix` (lower case); any other suffix goes to trimesh's
    own loaders, as `generic` reads them (a scene names only MESH_SUFFIXES)."""
    module = importlib.import_module(f"{__name__}.{READERS.get(suffix, 'generic')}")
    return module.read
