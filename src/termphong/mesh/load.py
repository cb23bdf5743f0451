"""`load_file`, THE mesh file loader: the scene loader (which validates a scene's meshes), the
renderer and the detail chain all go through it, so a file gets one set of checks, one error
type (`MeshError`) and one read per edit (cached in memory; a big file's checked mesh also in
the content store, so a later start skips parsing it).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import stat
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path

import numpy as np

from termphong.mesh import formats
from termphong.mesh.model import FileMaterial, Mesh, MeshError, build, check, make
from termphong.mesh.store import Store, read, write
from termphong.util import signals
from termphong.util.files import NotRegularFile, kind_of, read_regular
from termphong.util.limits import limit, override_hint
from termphong.util.text import safe_text

DISK_CACHE_BYTES = 8 * 2**20  # files this big keep their checked mesh in the content store
TEXTURE_BUDGET = 4  # a file's textures together: at most this many MAX_TEXTURE_PIXELS
MESH_STORE = Store("meshes", 4)  # bump the version when build() changes what it makes of a file


def load_file(path: str | Path, smooth: bool = True) -> Mesh:
    """Load OBJ/STL/PLY/GLB/glTF/OFF; the file's own normals where it has them, else smooth ones.

    The type comes from the name as given, so a link `bunny.obj` to an extensionless blob
    works. Only a regular file is read (never a device or FIFO), and at most MAX_MESH_BYTES of
    it; a glTF's external buffers and images likewise, the file and they together within
    MAX_MESH_BYTES (formats/gltf.py states the rules). Cached by path, `smooth` and the file's
    modification time and size, so the scene loader's check and the renderer's first frame
    read a file once, and an edited file is read again (a glTF's edited .bin alone is not
    noticed: only the file itself keys the cache)."""
    path = Path(path)
    try:
        info = path.stat()
    except OSError:
        raise MeshError(path, "no such mesh file") from None
    if not stat.S_ISREG(info.st_mode):
        raise MeshError(path, "not a mesh file: it is a directory, device, FIFO or socket")
    most = limit("MAX_MESH_BYTES")
    if info.st_size > most:
        raise MeshError(path, f"the file is {info.st_size} bytes, over the limit of {most} "
                              + override_hint("MAX_MESH_BYTES"))
    return _load_cached(path, smooth, info.st_mtime_ns, info.st_size, most, limit("MAX_FACES"))


def warn(mesh: Mesh, shown: object) -> None:
    """Tell the user, one line each, what the file asked for and did not get (the mesh still
    draws). Through logging: with no handler set up, Python prints the bare line to stderr.
    A warning quotes names from the file (a texture, a material): escaped here, the edge."""
    for text in mesh.warnings:
        logging.getLogger("termphong").warning("warning: %s: %s", safe_text(shown),
                                               safe_text(text))


@lru_cache(maxsize=16)
def _load_cached(path: Path, smooth: bool, mtime_ns: int, size: int, max_bytes: int,
                 max_faces: int) -> Mesh:
    """load_file's work; `mtime_ns` and `size` only key the cache. A big file's checked mesh
    is also kept in the content store: reading it back skips parsing and the normals."""
    entry = MESH_STORE.entry(path, smooth) if size >= DISK_CACHE_BYTES else None
    kept = read(entry, lambda data: _from_store(data, path))
    if kept is not None:
        return kept
    mesh = _parse(path, smooth, max_bytes, max_faces)
    if any(m is not None and "#" in m.texture_path for m in mesh.materials):
        entry = None  # an embedded image lives in memory only (textures.py): parse it each run
    if entry is not None:
        write(entry, _to_store(mesh))
    return mesh


def _to_store(mesh: Mesh) -> dict[str, np.ndarray]:
    extra = {"materials": [dataclasses.asdict(m) if m else None for m in mesh.materials],
             "warnings": list(mesh.warnings), "uvs": mesh.uvs is not None,
             "colors": mesh.colors is not None}
    return {"positions": mesh.positions, "normals": mesh.normals, "faces": mesh.faces,
            "face_material": (mesh.face_material if mesh.face_material is not None
                              else np.zeros(0, np.int32)),
            "uvs": mesh.uvs if mesh.uvs is not None else np.zeros((0, 2)),
            "colors": mesh.colors if mesh.colors is not None else np.zeros((0, 3)),
            "extra": np.array(json.dumps(extra))}


def _from_store(data: Mapping[str, np.ndarray], path: Path) -> Mesh:
    """The mesh `_to_store` kept, its textures checked again (a warning about one is dropped
    and made again if it still applies: the texture may have been fixed or broken since)."""
    extra = json.loads(str(data["extra"]))
    checked = tuple(f"texture {m['texture']} of "
                    for m in extra["materials"] if m and m["texture"])
    warnings = [str(w) for w in extra["warnings"] if not w.startswith(checked or ("\0",))]
    materials = _usable_textures(
        [_here(FileMaterial.from_json(m), path) if m else None for m in extra["materials"]],
        warnings, bool(extra.get("uvs")))
    return check(make(data["positions"], data["normals"], data["faces"],
                      data["face_material"] if extra["materials"] else None,
                      materials, warnings, data["uvs"] if extra.get("uvs") else None,
                      data["colors"] if extra.get("colors") else None))


def _usable_textures(materials, warnings: list[str], has_uvs: bool) -> list:
    """`materials` with each texture checked (read and decoded now, so that its warning comes
    with the file's other warnings); one that cannot be drawn is dropped with one warning
    for all the materials that use it. Each image is decoded once, and the file's images
    together within TEXTURE_BUDGET times MAX_TEXTURE_PIXELS (a 4 KB glTF can name forty
    4096x4096 images: 10 GB of texels)."""
    from termphong.mesh import textures

    budget = TEXTURE_BUDGET * limit("MAX_TEXTURE_PIXELS")
    used, reasons, users = 0, {}, {}
    for m in materials:
        if m is None or not m.texture_path or m.texture_path in reasons:
            continue
        reason = "the mesh has no texture coordinates" if not has_uvs else ""
        count = 0 if reason else textures.pixels(m.texture_path)
        if not reason and count <= limit("MAX_TEXTURE_PIXELS") and used + count > budget:
            reason = (f"the file's textures together pass {budget} pixels "
                      + override_hint("MAX_TEXTURE_PIXELS"))
        reason = reason or textures.problem(m.texture_path)
        used += 0 if reason else count
        reasons[m.texture_path] = reason
    for m in materials:
        if m is not None and reasons.get(m.texture_path):
            users.setdefault((m.texture, m.texture_path), []).append(m.name)
    for (texture, path), names in users.items():
        more = f" and {len(names) - 1} more materials" if len(names) > 1 else ""
        warnings.append(f"texture {texture} of {names[0]}{more}: {reasons[path]}: "
                        "drawn without it")
    return [dataclasses.replace(m, texture_path="")
            if m is not None and reasons.get(m.texture_path) else m for m in materials]


def _here(material: FileMaterial, path: Path) -> FileMaterial:
    """A material from the content store (kept by content, so possibly of a copy elsewhere)
    with its texture looked for beside this file."""
    if not material.texture or "#" in material.texture_path:
        return material
    found = path.parent / material.texture
    return dataclasses.replace(material,
                               texture_path=str(found.absolute()) if found.is_file() else "")


def _parse(path: Path, smooth: bool, max_bytes: int, max_faces: int) -> Mesh:
    data = _read_bytes(path, max_bytes)
    reader = formats.reader(path.suffix.lower())
    try:
        raw = reader(path, data, max_bytes)
    except MeshError:
        raise
    except Exception as exc:  # trimesh raises many types for corrupt files
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise MeshError(path, f"cannot read mesh: {first}") from None
    finally:
        signals.check()  # a signal trimesh swallowed (it catches BaseException) ends us now
    raw.materials = _usable_textures(raw.materials, raw.warnings, raw.uvs is not None)
    count = len(raw.faces)
    if count > max_faces:
        raise MeshError(path, f"{count} faces, over the limit of {max_faces} "
                              + override_hint("MAX_FACES"))
    return build(path, raw, smooth)


def _read_bytes(path: Path, most: int) -> bytes:
    """The file's bytes, refusing one that grew past `most` since it was measured."""
    try:
        data = read_regular(path, most)
    except NotRegularFile as exc:  # swapped for a FIFO since load_file's stat
        raise MeshError(path, f"not a mesh file: it is {kind_of(exc.mode)}") from None
    except OSError as exc:
        raise MeshError(path, f"cannot read: {exc.strerror or exc}") from None
    if len(data) > most:
        raise MeshError(path, f"the file is over the limit of {most} bytes "
                              + override_hint("MAX_MESH_BYTES"))
    return data
