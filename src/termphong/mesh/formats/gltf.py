"""glTF and GLB: every mesh of the file's scene, placed by its node transform, with its own
material; the files a glTF references are read through `CheckedResolver`, because a 1 KB
`.gltf` can name `/dev/zero`, a FIFO or a 40 GB `.bin`, which trimesh's own resolver would
read. Every file trimesh asks for passes through `CheckedResolver.get`, so what is checked is
exactly what is read (docs/hardening.md lists the rules).
"""

from __future__ import annotations

import io
import json
import os
import stat
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import trimesh
from trimesh.resolvers import FilePathResolver

from termphong.mesh.formats.common import pbr_material, uvs, warn_opacity
from termphong.mesh.model import MeshError, RawMesh
from termphong.util.files import kind_of
from termphong.util.limits import override_hint


def read(path: Path, data: bytes, max_bytes: int) -> RawMesh:
    """The glTF or GLB `data` of the file at `path`, its references and it within `max_bytes`.
    A missing buffer is an error, a missing image a warning (drawn without it). trimesh's
    force="mesh" would merge the meshes into one material, so the scene is dumped instead;
    the dump drops the file's vertex normals, so a glTF is drawn with computed ones."""
    resolver = CheckedResolver(path, len(data), max_bytes)
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=path.suffix.lower()[1:],
                              process=False, resolver=resolver)
    except Exception:
        if resolver.text and resolver.asked[:1] == ["model.gltf"]:  # see CheckedResolver.get
            raise MeshError(path, f"cannot read mesh: not glTF: {_json_error(data)}") from None
        if resolver.refusal is not None:  # trimesh may have wrapped it
            raise resolver.refusal from None
        raise
    if resolver.refusal is not None:  # an image's: trimesh went on without it
        raise resolver.refusal
    warnings = [f"image {name} not found: drawn without it" for name in resolver.missing]
    parts = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]
    parts = [g for g in parts if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    if not parts:
        raise MeshError(path, "the mesh has no faces")
    positions, faces, face_material, materials = [], [], [], []
    coords: list[np.ndarray] | None = []
    offset = 0
    for g in parts:
        uv = uvs(g, len(g.vertices))
        if coords is not None and uv is not None:
            coords.append(uv)
        else:
            coords = None
        positions.append(np.asarray(g.vertices, dtype=np.float64))
        faces.append(np.asarray(g.faces, dtype=np.int64) + offset)
        offset += len(g.vertices)
        material = pbr_material(g, f"{path}#{len(materials)}")
        index = -1
        if material is not None:
            warn_opacity(material, "baseColorFactor alpha", warnings)
            materials.append(material)
            index = len(materials) - 1
        face_material.append(np.full(len(g.faces), index))
    return RawMesh(np.concatenate(positions), np.concatenate(faces), None,
                   np.concatenate(face_material) if materials else None, materials, warnings,
                   np.concatenate(coords) if coords else None)


def _json_error(data: bytes) -> str:
    """Why trimesh could not read a .gltf's text (its own json.loads, decoded as it does)."""
    from trimesh.util import decode_text

    try:
        json.loads(decode_text(data))
    except Exception as exc:
        return f"invalid JSON: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
    return "invalid JSON"


class CheckedResolver(FilePathResolver):
    """trimesh's resolver for the glTF at `path`, allowed `most` bytes with the glTF's own
    `used`. A refusal is a MeshError naming the reference; it is also kept in `refusal`,
    because trimesh swallows every error of an image (and draws without it).

    The rules: a reference is a relative path (`..` allowed: a user's file may keep its
    textures in `../textures/`), resolved against the folder of the glTF as named; absolute
    paths and URIs with a scheme are refused (base64 `data:` URIs never reach a resolver).
    Only a regular file is opened, without waiting (O_NONBLOCK, in case a FIFO appeared since
    the stat), and the glTF with every file it references stays within `most` bytes; a file
    named twice is read and counted once."""

    def __init__(self, path: Path, used: int, most: int) -> None:
        super().__init__(path)
        self.text = path.suffix.lower() == ".gltf"
        self.path = path
        self.folder = Path(os.path.abspath(path)).parent
        self.used = used
        self.most = most
        self.read: dict[str, bytes] = {}
        self.asked: list[str] = []  # every name, in order (see `read` above)
        self.missing: list[str] = []  # names of files that are not there
        self.refusal: MeshError | None = None  # the first reference refused for another reason

    def get(self, name: str) -> bytes:
        self.asked.append(name)
        if self.text and self.asked == ["model.gltf"]:
            # trimesh's second guess when the text is not JSON: never another file's mesh
            raise MeshError(self.path, "cannot read mesh: not glTF: invalid JSON")
        if name not in self.read:
            self.read[name] = self._read(name)
        return self.read[name]

    def write(self, name: str, data) -> None:
        raise MeshError(self.path, f"not writing {name}: termphong only reads mesh files")

    def keys(self):  # trimesh's walks the whole folder; no loader here needs a listing
        return iter(())

    def _refuse(self, name: str, why: str) -> MeshError:
        error = MeshError(self.path, f"references {name}, which {why}")
        if self.refusal is None:
            self.refusal = error
        return error

    def _read(self, name: str) -> bytes:
        name = str(name)
        if os.path.isabs(name) or name.startswith("\\") or urlparse(name).scheme:
            raise self._refuse(name, "is not a relative path: a glTF's files are named "
                                     "relative to it (or embedded as base64 data: URIs)")
        file, info = self.folder / name, None
        for candidate in dict.fromkeys((name, unquote(name))):  # URIs may be %-escaped
            try:
                file, info = self.folder / candidate, os.stat(self.folder / candidate)
                break
            except (FileNotFoundError, NotADirectoryError):
                continue
            except (OSError, ValueError) as exc:  # no permission to look, a NUL byte
                raise self._refuse(name, f"cannot be read: {_reason(exc)}") from None
        if info is None:
            self.missing.append(name)
            raise MeshError(self.path, f"references {name}, which is missing")
        if not stat.S_ISREG(info.st_mode):
            raise self._refuse(name, f"is {kind_of(info.st_mode)}, not a regular file")
        self._check_total(name, info.st_size)
        try:
            fd = os.open(file, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
            with os.fdopen(fd, "rb") as f:
                mode = os.fstat(f.fileno()).st_mode
                if not stat.S_ISREG(mode):  # replaced since the stat
                    raise self._refuse(name, f"is {kind_of(mode)}, not a regular file")
                data = f.read(self.most - self.used + 1)
        except OSError as exc:
            raise self._refuse(name, f"cannot be read: {_reason(exc)}") from None
        self._check_total(name, len(data))  # it grew since the stat
        self.used += len(data)
        return data

    def _check_total(self, name: str, size: int) -> None:
        if self.used + size > self.most:
            raise self._refuse(name, f"is {size} bytes: {self.used + size} bytes with the "
                                     f"file, over the limit of {self.most} "
                                     + override_hint("MAX_MESH_BYTES"))


def _reason(exc: Exception) -> str:
    return (exc.strerror if isinstance(exc, OSError) else None) or str(exc)
