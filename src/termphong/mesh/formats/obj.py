"""OBJ with its MTL materials, through trimesh's OBJ parser rather than trimesh.load: the
parser's output keeps the file's own vertex normals and each face's material, which the
loader would drop. A missing MTL file or texture is a warning, not an error.
"""

from __future__ import annotations

import io
import types
from pathlib import Path

import numpy as np
import trimesh
from trimesh.exchange.obj import load_obj

from termphong.mesh.formats.common import decode, rgb, uvs, warn_opacity
from termphong.mesh.model import FileMaterial, MeshError, RawMesh


def read(path: Path, data: bytes, max_bytes: int) -> RawMesh:
    """The OBJ `data` of the file at `path` (its MTL files are looked for beside it), one
    material index per face."""
    warnings: list[str] = []
    textures: dict[str, str] = {}  # material -> map_Kd (trimesh's parser drops the name)
    text = decode(data)
    for line in text.splitlines():
        if line.startswith("mtllib"):
            for name in line.split()[1:]:
                if not (path.parent / name).is_file():
                    warnings.append(f"material library {name} not found: drawn without it")
                else:
                    textures.update(_mtl_textures(path.parent / name))
    kwargs = load_obj(io.StringIO(text), resolver=trimesh.resolvers.FilePathResolver(path))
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
                materials[name] = _mtl_material(name, kw, path.parent, warnings)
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


def _mtl_material(name: str, kw: dict, folder: Path, warnings: list[str]) -> FileMaterial:
    """An MTL material (trimesh keeps its values, lower-cased, in `kwargs`); Ns is the exponent
    itself. A map_Kd file that is not there is a warning."""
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
    if texture and not (folder / texture).is_file():
        warnings.append(f"texture {texture} (map_Kd of {name}) not found: drawn without it")
    elif texture:
        found = str((folder / texture).absolute())
    material = FileMaterial(name, rgb(kw.get("ka", ()), (0.0, 0.0, 0.0)),
                            rgb(kw.get("kd", ()), (0.8, 0.8, 0.8)),
                            rgb(kw.get("ks", ()), (0.0, 0.0, 0.0)),
                            min(max(number("ns", 1.0), 0.0), 1e5),
                            min(max(number("d", 1.0), 0.0), 1.0), texture, found)
    warn_opacity(material, "d", warnings)
    return material


def _mtl_textures(mtl: Path) -> dict[str, str]:
    """Each material's map_Kd file name (its last word: options such as -s come first)."""
    out, current = {}, ""
    for line in mtl.read_text("utf-8", "replace").splitlines():
        words = line.split()
        if len(words) >= 2 and words[0] == "newmtl":
            current = words[1]
        elif len(words) >= 2 and words[0].lower() == "map_kd":
            out[current] = words[-1]
    return out
