"""OBJ with its MTL materials, through trimesh's OBJ parser rather than trimesh.load: the
parser's output keeps the file's own vertex normals and each face's material, which the
loader would drop. A missing MTL file or texture is a warning, not an error. The MTL files
are read here, through `CheckedResolver` (a FIFO or device is refused, never opened), and
trimesh is handed their bytes only: it opens no file, and decodes no image (textures.py does).
"""

from __future__ import annotations

import io
import math
import os
import stat
import types
from pathlib import Path

import numpy as np
from trimesh.exchange.obj import load_obj
from trimesh.resolvers import Resolver

from termphong.mesh.formats.common import decode, rgb, uvs, warn_opacity
from termphong.mesh.formats.resolver import CheckedResolver
from termphong.mesh.model import FileMaterial, MeshError, RawMesh
from termphong.util.files import kind_of

NUMERIC_KEYS = ("ka", "kd", "ks", "ns", "d")  # the MTL values termphong uses


def read(path: Path, data: bytes, max_bytes: int) -> RawMesh:
    """The OBJ `data` of the file at `path` (its MTL files are looked for beside it), one
    material index per face."""
    warnings: list[str] = []
    textures: dict[str, str] = {}  # material -> map_Kd (trimesh's parser drops the name)
    libraries: list[bytes] = []
    resolver = CheckedResolver(path, len(data), max_bytes, absolute=True)
    text = decode(data)
    for line in text.splitlines():
        if line.startswith("mtllib"):
            for name in line.split()[1:]:
                try:
                    library = resolver.get(name)
                except MeshError:
                    if name not in resolver.missing:
                        raise
                    warnings.append(f"material library {name} not found: drawn without it")
                    continue
                libraries.append(library)
                textures.update(_mtl_textures(path, name, library))
    kwargs = load_obj(io.StringIO(text), resolver=_Given(b"\n".join(libraries)))
    geometries = kwargs.get("geometry", {kwargs.get("metadata", {}).get("name", "obj"): kwargs})
    positions, faces, normals, face_material, coords = [], [], [], [], []
    materials: dict[str, FileMaterial] = {}
    offset = 0
    has_normals = has_uvs = True
    for geom in geometries.values():
        v = np.asarray(geom.get("vertices", np.zeros((0, 3))), dtype=np.float64)
        f = np.asarray(geom.get("faces", np.zeros((0, 3))), dtype=np.int64)
        if v.size == 0 or f.size == 0:
            continue
        n = geom.get("vertex_normals")
        if n is None or len(n) != len(v):
            has_normals = False
        else:
            normals.append(np.asarray(n, dtype=np.float64))
        uv = uvs(types.SimpleNamespace(visual=geom.get("visual")), len(v))
        if uv is None:
            has_uvs = False
        else:
            coords.append(uv)
        material = getattr(geom.get("visual"), "material", None)
        index = -1
        if material is not None and getattr(material, "kwargs", None) is not None:
            name = str(getattr(material, "name", "") or f"material {len(materials)}")
            if name not in materials:
                kw = dict(material.kwargs, map_kd=textures.get(name, ""))
                materials[name] = _mtl_material(path, name, kw, warnings)
            index = list(materials).index(name)
        positions.append(v)
        faces.append(f.reshape(-1, 3) + offset)
        face_material.append(np.full(len(faces[-1]), index, np.int32))
        offset += len(v)
    if not positions:
        raise MeshError(path, "the mesh has no faces")
    return RawMesh(np.concatenate(positions), np.concatenate(faces),
                   np.concatenate(normals) if has_normals and normals else None,
                   np.concatenate(face_material) if materials else None,
                   list(materials.values()), warnings,
                   np.concatenate(coords) if has_uvs and coords else None)


def _mtl_material(path: Path, name: str, kw: dict, warnings: list[str]) -> FileMaterial:
    """An MTL material (trimesh keeps its values, lower-cased, in `kwargs`); Ns is the exponent
    itself. A map_Kd file that is not there is a warning, one that is not a regular file
    (a FIFO, a device) an error: it is never opened."""
    folder = path.parent
    def number(key: str, default: float) -> float:
        value = kw.get(key, default)
        value = value[0] if isinstance(value, list | tuple) and value else value
        try:
            return float(value)
        except (TypeError, ValueError):
            return default

    texture = kw.get("map_kd", "")
    texture = texture[-1] if isinstance(texture, list | tuple) and texture else texture
    texture = str(texture or "")
    found = ""
    try:
        mode = os.stat(folder / texture).st_mode if texture else 0
    except (OSError, ValueError):
        mode = 0
        warnings.append(f"texture {texture} (map_Kd of {name}) not found: drawn without it")
    if mode and not stat.S_ISREG(mode):
        raise MeshError(path, f"references {texture} (map_Kd of {name}), which is "
                              f"{kind_of(mode)}, not a regular file")
    if mode:
        found = str((folder / texture).absolute())
    material = FileMaterial(name, rgb(kw.get("ka", ()), (0.0, 0.0, 0.0)),
                            rgb(kw.get("kd", ()), (0.8, 0.8, 0.8)),
                            rgb(kw.get("ks", ()), (0.0, 0.0, 0.0)),
                            min(max(number("ns", 1.0), 0.0), 1e5),
                            min(max(number("d", 1.0), 0.0), 1.0), texture, found)
    warn_opacity(material, "d", warnings)
    return material


def _mtl_textures(path: Path, mtl: str, data: bytes) -> dict[str, str]:
    """Each material's map_Kd file name (its last word: options such as -s come first) in
    the MTL file `mtl`; a value termphong uses that is NaN is refused by file, material and
    key (it would reach every frame, and the viewer's colour swatch, as NaN)."""
    out, current = {}, ""
    for line in data.decode("utf-8", "replace").splitlines():
        words = line.split()
        if len(words) >= 2 and words[0] == "newmtl":
            current = words[1]
        elif len(words) >= 2 and words[0].lower() == "map_kd":
            out[current] = words[-1]
        elif len(words) >= 2 and words[0].lower() in NUMERIC_KEYS and _has_nan(words[1:]):
            raise MeshError(path, f"{mtl}: material {current}: {' '.join(words)}: "
                                  "NaN where a number belongs")
    return out


def _has_nan(words: list[str]) -> bool:
    for word in words:
        try:
            if math.isnan(float(word)):
                return True
        except ValueError:
            continue
    return False


class _Given(Resolver):
    """What trimesh's OBJ parser may read: the material libraries, already read and checked,
    all of them as the one it asks for first (it reads the first `mtllib` line's alone); any
    later name (a texture: textures.py decodes those) is not there."""

    def __init__(self, libraries: bytes) -> None:
        self.libraries: bytes | None = libraries or None

    def get(self, name: str) -> bytes:
        libraries, self.libraries = self.libraries, None
        if libraries is None:
            raise FileNotFoundError(name)
        return libraries

    def write(self, name: str, data) -> None:
        raise FileNotFoundError(name)

    def namespaced(self, namespace: str) -> _Given:
        return self

    def keys(self):
        return iter(())
