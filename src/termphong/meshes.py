"""Meshes: the original demo's procedural cube, pyramid and UV sphere, and files via trimesh.

Every mesh is a `Mesh` of contiguous read-only float64 object-space arrays, built once and
cached; per frame only the model matrix changes. `load_file` is THE mesh file loader: the scene
loader (which validates a scene's meshes) and the renderer both go through it, so a file gets
one set of checks and one error type, `MeshError`.
"""

from __future__ import annotations

import io
import math
import stat
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from termphong.limits import limit, override_hint
from termphong.text import safe_text

PROCEDURAL = ("cube", "pyramid", "sphere")
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
MAX_MESH_COORD = 1e12  # |x|, |y|, |z| of a mesh file's vertices


class MeshError(ValueError):
    """A mesh file that cannot be used. str() is "path: reason", one line for the user."""

    def __init__(self, path: object, reason: str) -> None:
        reason = safe_text(reason)  # a path or a parser's message quotes the file: escape it
        super().__init__(f"{safe_text(path)}: {reason}")
        self.path = path
        self.reason = reason


@dataclass(frozen=True)
class Mesh:
    positions: np.ndarray  # (n, 3) float64
    normals: np.ndarray  # (n, 3) float64, unit
    faces: np.ndarray  # (m, 3) int32

    @property
    def triangles(self) -> int:
        return int(self.faces.shape[0])


def _make(positions, normals, faces) -> Mesh:
    p = np.ascontiguousarray(positions, dtype=np.float64)
    n = np.ascontiguousarray(normals, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int32)
    for a in (p, n, f):
        a.setflags(write=False)
    return Mesh(p, n, f)


def _faceted(corners: list[list[tuple[float, float, float]]]) -> Mesh:
    """Polygons given by their corners (counter-clockwise from outside), one normal per face."""
    positions, normals, faces = [], [], []
    for poly in corners:
        p = np.array(poly, dtype=np.float64)
        n = np.cross(p[1] - p[0], p[2] - p[0])
        n /= np.linalg.norm(n)
        base = len(positions)
        positions.extend(p)
        normals.extend([n] * len(p))
        faces.extend([base, base + i, base + i + 1] for i in range(1, len(p) - 1))
    return _make(positions, normals, faces)


@lru_cache(maxsize=1)
def cube() -> Mesh:
    """Edge 1, centred at the origin: 24 vertices, 12 triangles, one normal per face."""
    h = 0.5
    return _faceted([
        [(h, -h, -h), (h, h, -h), (h, h, h), (h, -h, h)],  # +x
        [(-h, -h, -h), (-h, -h, h), (-h, h, h), (-h, h, -h)],  # -x
        [(-h, h, -h), (-h, h, h), (h, h, h), (h, h, -h)],  # +y
        [(-h, -h, -h), (h, -h, -h), (h, -h, h), (-h, -h, h)],  # -y
        [(-h, -h, h), (h, -h, h), (h, h, h), (-h, h, h)],  # +z
        [(-h, -h, -h), (-h, h, -h), (h, h, -h), (h, -h, -h)],  # -z
    ])


@lru_cache(maxsize=1)
def pyramid() -> Mesh:
    """A 1 x 1 square base at z = -0.5 and the apex at (0, 0, 0.5), as in the original."""
    h = 0.5
    apex = (0.0, 0.0, h)
    a, b, c, d = (-h, -h, -h), (h, -h, -h), (h, h, -h), (-h, h, -h)
    return _faceted([[a, b, apex], [b, c, apex], [c, d, apex], [d, a, apex], [a, d, c, b]])


@lru_cache(maxsize=64)
def sphere(rings: int, sectors: int) -> Mesh:
    """UV sphere of diameter 1, poles on y, smooth normals; 2 * sectors * (rings - 1) triangles."""
    theta = np.linspace(0.0, math.pi, rings + 1)  # from the north pole down
    phi = np.linspace(0.0, 2.0 * math.pi, sectors + 1)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    sp, cp = np.sin(phi)[None, :], np.cos(phi)[None, :]
    normals = np.stack(np.broadcast_arrays(st * sp, ct + 0 * sp, st * cp), axis=-1).reshape(-1, 3)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    row = sectors + 1
    i, j = np.meshgrid(np.arange(rings), np.arange(sectors), indexing="ij")
    a, b = i * row + j, (i + 1) * row + j  # a above b
    upper = np.stack([a, b, a + 1], axis=-1)[1:]  # the pole rows have one triangle per quad
    lower = np.stack([a + 1, b, b + 1], axis=-1)[:-1]
    faces = np.concatenate([upper.reshape(-1, 3), lower.reshape(-1, 3)])
    return _make(normals * 0.5, normals, faces)


def load_file(path: str | Path, smooth: bool = True) -> Mesh:
    """Load OBJ/STL/PLY/GLB/glTF/OFF; the file's own normals where it has them, else smooth ones.

    The type comes from the name as given, so a link `bunny.obj` to an extensionless blob
    works. Only a regular file is read (never a device or FIFO), and at most MAX_MESH_BYTES of
    it. Cached by path, `smooth` and the file's modification time and size, so the scene
    loader's check and the renderer's first frame read a file once, and an edited file is read
    again.
    """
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
    return _load_cached(path, smooth, info.st_mtime_ns, info.st_size, most,
                        limit("MAX_FACES"))


@lru_cache(maxsize=16)
def _load_cached(path: Path, smooth: bool, mtime_ns: int, size: int, max_bytes: int,
                 max_faces: int) -> Mesh:
    """load_file's work; `mtime_ns` and `size` only key the cache."""
    import trimesh  # imported here: it is slow to import and only mesh files need it

    data = _read_bytes(path, max_bytes)
    suffix = path.suffix.lower()
    file_normals = None
    try:
        if suffix == ".obj":
            positions, faces, file_normals = _load_obj(path, data)
        else:
            if suffix in _TEXT_HEADED:
                data = _utf8_text(data, _TEXT_HEADED[suffix])
            tm = trimesh.load(io.BytesIO(data), file_type=suffix[1:], force="mesh",
                              resolver=trimesh.resolvers.FilePathResolver(path), process=False)
            positions, faces = np.asarray(tm.vertices), np.asarray(tm.faces)
            if "vertex_normals" in tm._cache.cache:  # the file carried normals
                file_normals = np.asarray(tm.vertex_normals)
    except MeshError:
        raise
    except Exception as exc:  # trimesh raises many types for corrupt files
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise MeshError(path, f"cannot read mesh: {first}") from None
    count = len(faces)
    if count > max_faces:
        raise MeshError(path, f"{count} faces, over the limit of {max_faces} "
                              + override_hint("MAX_FACES"))
    return build(path, positions, faces, file_normals, smooth)


def _read_bytes(path: Path, most: int) -> bytes:
    """The file's bytes, refusing one that grew past `most` since it was measured."""
    try:
        with open(path, "rb") as f:
            data = f.read(most + 1)
    except OSError as exc:
        raise MeshError(path, f"cannot read: {exc.strerror or exc}") from None
    if len(data) > most:
        raise MeshError(path, f"the file is over the limit of {most} bytes "
                              + override_hint("MAX_MESH_BYTES"))
    return data


# Formats whose text (all of an OFF; a PLY's header, up to end_header) trimesh decodes as UTF-8,
# failing or guessing on anything else: given as UTF-8 always (see _decode).
_TEXT_HEADED = {".off": None, ".ply": b"end_header"}


def _utf8_text(data: bytes, end: bytes | None) -> bytes:
    """`data` with its text part (up to `end`, or all of it) re-encoded from _decode's guess."""
    cut = len(data) if end is None else data.find(end)
    if cut < 0:
        return data
    return _decode(data[:cut]).encode("utf-8") + data[cut:]


def _decode(data: bytes) -> str:
    """UTF-8, else Latin-1: OBJ's syntax is ASCII, so only comments and names can differ, and
    Latin-1 maps every byte (trimesh would ask charset_normalizer to guess instead)."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _load_obj(path: Path, data: bytes):
    """OBJ via trimesh's parser, keeping the file's vertex normals (trimesh.load drops them)."""
    from trimesh.exchange.obj import load_obj

    kwargs = load_obj(io.StringIO(_decode(data)))
    geometries = kwargs.get("geometry", {kwargs.get("metadata", {}).get("name", "obj"): kwargs})
    positions, faces, normals = [], [], []
    offset = 0
    has_normals = True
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
        positions.append(v)
        faces.append(f.reshape(-1, 3) + offset)
        offset += len(v)
    if not positions:
        raise MeshError(path, "the mesh has no faces")
    return (np.concatenate(positions), np.concatenate(faces),
            np.concatenate(normals) if has_normals and normals else None)


def build(source, positions, faces, normals=None, smooth: bool = True) -> Mesh:
    """Validate raw arrays: reject NaN/inf vertices, drop degenerate triangles, fix normals."""
    import trimesh

    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    bad = int(np.count_nonzero(~np.isfinite(positions).all(axis=1)))
    if bad:
        raise MeshError(source, f"{bad} {'vertex has' if bad == 1 else 'vertices have'} NaN "
                                "or infinite coordinates")
    big = float(np.abs(positions).max(initial=0.0))
    if big > MAX_MESH_COORD:  # beyond it areas and normals overflow (numpy would warn)
        raise MeshError(source, f"coordinates up to {big:.3g}: at most {MAX_MESH_COORD:.0e} "
                                "in magnitude".replace("e+", "e"))
    if faces.size == 0:
        raise MeshError(source, "the mesh has no faces")
    if faces.min() < 0 or faces.max() >= len(positions):
        raise MeshError(source, "faces refer to vertices that do not exist")
    tri = positions[faces]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    scale = max(float(np.ptp(positions, axis=0).max()), 1e-300)
    keep = area2 > (scale * 1e-12) ** 2
    faces = faces[keep]
    if faces.size == 0:
        raise MeshError(source, "every triangle is degenerate (zero area)")
    face_normals = np.cross(tri[keep, 1] - tri[keep, 0], tri[keep, 2] - tri[keep, 0])
    face_normals /= np.linalg.norm(face_normals, axis=1, keepdims=True)
    if not smooth:  # unshare vertices: three per face, each with the face normal
        return _make(positions[faces].reshape(-1, 3), np.repeat(face_normals, 3, axis=0),
                     np.arange(faces.size).reshape(-1, 3))
    if normals is None or not np.isfinite(normals).all():
        tm = trimesh.Trimesh(positions, faces, face_normals=face_normals, process=False)
        normals = np.asarray(tm.vertex_normals, dtype=np.float64)
    normals = np.array(normals, dtype=np.float64)
    length = np.linalg.norm(normals, axis=1)
    zero = length < 1e-12
    if zero.any():  # cancelling vertices borrow an adjacent face's normal; unused ones +z
        owner = np.tile([0.0, 0.0, 1.0], (len(positions), 1))
        owner[faces.ravel()] = np.repeat(face_normals, 3, axis=0)
        normals[zero] = owner[zero]
        length = np.linalg.norm(normals, axis=1)
    return _make(positions, normals / length[:, None], faces)
