"""Meshes: the original demo's procedural cube, pyramid and UV sphere, and files via trimesh.

Every mesh is a `Mesh` of contiguous read-only float64 object-space arrays, built once and
cached; per frame only the model matrix changes. `load_file` is THE mesh file loader: the scene
loader (which validates a scene's meshes) and the renderer both go through it, so a file gets
one set of checks and one error type, `MeshError`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import stat
import types
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from termphong.util.cache import data_dir
from termphong.util.files import atomic_write
from termphong.util.limits import limit, override_hint
from termphong.util.text import safe_text

PROCEDURAL = ("cube", "pyramid", "sphere", "plane")
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
DISK_CACHE_BYTES = 8 * 2**20  # files this big keep their checked mesh in the cache folder
DISK_FORMAT = 4  # bump when build() changes what it makes of a file
MAX_MESH_COORD = 1e12  # |x|, |y|, |z| of a mesh file's vertices


class MeshError(ValueError):
    """A mesh file that cannot be used. str() is "path: reason", one line for the user."""

    def __init__(self, path: object, reason: str) -> None:
        reason = safe_text(reason)  # a path or a parser's message quotes the file: escape it
        super().__init__(f"{safe_text(path)}: {reason}")
        self.path = path
        self.reason = reason


@dataclass(frozen=True)
class FileMaterial:
    """A material a mesh file defines (OBJ's MTL, glTF's PBR), as a Phong material.

    `exponent` is the Phong exponent itself (MTL's Ns), not a shininess fraction. `opacity`
    (MTL's d) is kept for what draws it (today every face is opaque). `texture` is the
    diffuse texture as the file names it (map_Kd, glTF's baseColorTexture) and `texture_path`
    where it is read from (for a glTF's embedded image, "FILE#material-index"; see
    textures.py), "" for none."""

    name: str
    ambient: tuple[float, float, float]
    diffuse: tuple[float, float, float]
    specular: tuple[float, float, float]
    exponent: float
    opacity: float = 1.0
    texture: str = ""
    texture_path: str = ""

    @classmethod
    def from_json(cls, d: dict) -> FileMaterial:
        """Back from dataclasses.asdict via JSON (which turns tuples into lists)."""
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})

    def as_array(self) -> np.ndarray:
        """The plugin contract's float64 [ka, kd, ks, exponent]."""
        return np.array([*self.ambient, *self.diffuse, *self.specular, self.exponent],
                        dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Mesh:
    positions: np.ndarray  # (n, 3) float64
    normals: np.ndarray  # (n, 3) float64, unit
    faces: np.ndarray  # (m, 3) int32
    face_material: np.ndarray | None = None  # (m,) int32 index into materials, or None
    materials: tuple[FileMaterial | None, ...] = ()  # None: faces the file gave none
    warnings: tuple[str, ...] = ()  # what the file asked for and did not get (a missing MTL)
    uvs: np.ndarray | None = None  # (n, 2) float64 texture coordinates (OBJ's v: 0 at the bottom)
    colors: np.ndarray | None = None  # (n, 3) float64 vertex colours in [0, 1] (PLY)

    @property
    def triangles(self) -> int:
        return int(self.faces.shape[0])


def make(positions, normals, faces, face_material=None, materials=(), warnings=(), uvs=None,
         colors=None) -> Mesh:
    """A Mesh of contiguous read-only arrays (no checks: `build` checks raw input)."""
    p = np.ascontiguousarray(positions, dtype=np.float64)
    n = np.ascontiguousarray(normals, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int32)
    fm = None if face_material is None or not materials \
        else np.ascontiguousarray(face_material, dtype=np.int32)
    uv = None if uvs is None else np.ascontiguousarray(uvs, dtype=np.float64).reshape(-1, 2)
    col = None if colors is None else np.ascontiguousarray(colors, dtype=np.float64).reshape(-1, 3)
    for a in (p, n, f, fm, uv, col):
        if a is not None:
            a.setflags(write=False)
    return Mesh(p, n, f, fm, tuple(materials) if fm is not None else (), tuple(warnings), uv, col)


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
    return make(positions, normals, faces)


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


@lru_cache(maxsize=1)
def plane() -> Mesh:
    """The unit square x, z in [-0.5, 0.5] at y = 0, facing +y: two triangles. Scaled, a floor
    (`scale = [20, 1, 20]`); what ambient occlusion needs under the objects resting on it."""
    h = 0.5
    return _faceted([[(-h, 0.0, -h), (-h, 0.0, h), (h, 0.0, h), (h, 0.0, -h)]])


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
    return make(normals * 0.5, normals, faces)


def load_file(path: str | Path, smooth: bool = True) -> Mesh:
    """Load OBJ/STL/PLY/GLB/glTF/OFF; the file's own normals where it has them, else smooth ones.

    The type comes from the name as given, so a link `bunny.obj` to an extensionless blob
    works. Only a regular file is read (never a device or FIFO), and at most MAX_MESH_BYTES of
    it; a glTF's external buffers and images likewise, the file and they together within
    MAX_MESH_BYTES (gltf_files.py states the rules). Cached by path, `smooth` and the file's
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
    draws). Through logging: with no handler set up, Python prints the bare line to stderr."""
    import logging

    for text in mesh.warnings:
        logging.getLogger("termphong").warning("warning: %s: %s", shown, text)


def file_digest(path: str | Path) -> str:
    """A hash of the file's content (cached by path, modification time and size)."""
    stat = Path(path).stat()
    return _digest(Path(path), stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=64)
def _digest(path: Path, mtime_ns: int, size: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:32]


def _disk_copy(path: Path, smooth: bool, size: int) -> Path | None:
    """Where a big file's checked mesh is kept (by content), or None (small, or no cache)."""
    if size < DISK_CACHE_BYTES:
        return None
    folder = data_dir("meshes")
    if folder is None:
        return None
    return folder / f"{file_digest(path)}-{'smooth' if smooth else 'faceted'}-{DISK_FORMAT}.npz"


@lru_cache(maxsize=16)
def _load_cached(path: Path, smooth: bool, mtime_ns: int, size: int, max_bytes: int,
                 max_faces: int) -> Mesh:
    """load_file's work; `mtime_ns` and `size` only key the cache. A big file's checked mesh
    is also kept on disk by content: reading it back skips parsing and the normals."""
    copy = _disk_copy(path, smooth, size)
    if copy is not None:
        try:
            with np.load(copy) as data:
                extra = json.loads(str(data["extra"]))
                checked = tuple(f"texture {m['texture']} of {m['name']}:"
                                for m in extra["materials"] if m and m["texture"])
                warnings = [w for w in extra["warnings"] if not w.startswith(checked or ("\0",))]
                materials = _usable_textures(
                    [_here(FileMaterial.from_json(m), path) if m else None
                     for m in extra["materials"]], warnings, bool(extra.get("uvs")))
                return make(data["positions"], data["normals"], data["faces"],
                             data["face_material"] if extra["materials"] else None,
                             materials, warnings, data["uvs"] if extra.get("uvs") else None,
                             data["colors"] if extra.get("colors") else None)
        except (OSError, KeyError, ValueError, TypeError):  # absent or damaged: read the file
            pass
    mesh = _parse(path, smooth, max_bytes, max_faces)
    if any(m is not None and "#" in m.texture_path for m in mesh.materials):
        copy = None  # an embedded image lives in memory only (textures.py): parse it each run
    if copy is not None:
        buffer = io.BytesIO()
        extra = {"materials": [dataclasses.asdict(m) if m else None for m in mesh.materials],
                 "warnings": list(mesh.warnings), "uvs": mesh.uvs is not None,
                 "colors": mesh.colors is not None}
        np.savez(buffer, positions=mesh.positions, normals=mesh.normals, faces=mesh.faces,
                 face_material=(mesh.face_material if mesh.face_material is not None
                                else np.zeros(0, np.int32)),
                 uvs=mesh.uvs if mesh.uvs is not None else np.zeros((0, 2)),
                 colors=mesh.colors if mesh.colors is not None else np.zeros((0, 3)),
                 extra=np.array(json.dumps(extra)))
        try:
            atomic_write(copy, lambda f: f.write(buffer.getvalue()))
        except OSError:  # a read-only cache: this run still has the mesh
            pass
    return mesh


def _usable_textures(materials, warnings: list[str], has_uvs: bool) -> list:
    """`materials` with each texture checked (read and decoded now, so that its warning comes
    with the file's other warnings); one that cannot be drawn is dropped with a warning."""
    from termphong.mesh import textures

    out = []
    for m in materials:
        if m is not None and m.texture_path:
            reason = "the mesh has no texture coordinates" if not has_uvs \
                else textures.problem(m.texture_path)
            if reason:
                warnings.append(f"texture {m.texture} of {m.name}: {reason}: drawn without it")
                m = dataclasses.replace(m, texture_path="")
        out.append(m)
    return out


def _here(material: FileMaterial, path: Path) -> FileMaterial:
    """A material from the disk cache (kept by content, so possibly of a copy elsewhere) with
    its texture looked for beside this file."""
    if not material.texture or "#" in material.texture_path:
        return material
    found = path.parent / material.texture
    return dataclasses.replace(material,
                               texture_path=str(found.absolute()) if found.is_file() else "")


def _parse(path: Path, smooth: bool, max_bytes: int, max_faces: int) -> Mesh:
    import trimesh  # imported here: it is slow to import and only mesh files need it

    data = _read_bytes(path, max_bytes)
    suffix = path.suffix.lower()
    file_normals, face_material, materials, warnings = None, None, [], []
    uvs = colors = None
    try:
        if suffix == ".obj":
            positions, faces, file_normals, face_material, materials, warnings, uvs = _load_obj(
                path, data)
        elif suffix in (".glb", ".gltf"):
            positions, faces, file_normals, face_material, materials, uvs, warnings = \
                _load_gltf(path, data, max_bytes)
        else:
            if suffix in _TEXT_HEADED:
                data = _utf8_text(data, _TEXT_HEADED[suffix])
            tm = trimesh.load(io.BytesIO(data), file_type=suffix[1:], force="mesh",
                              resolver=trimesh.resolvers.FilePathResolver(path), process=False)
            positions, faces = np.asarray(tm.vertices), np.asarray(tm.faces)
            if "vertex_normals" in tm._cache.cache:  # the file carried normals
                file_normals = np.asarray(tm.vertex_normals)
            pbr = _pbr_material(tm)
            if pbr is not None:
                materials, face_material = [pbr], np.zeros(len(faces), np.int32)
            colors = _vertex_colors(tm)
    except MeshError:
        raise
    except Exception as exc:  # trimesh raises many types for corrupt files
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise MeshError(path, f"cannot read mesh: {first}") from None
    materials = _usable_textures(materials, warnings, uvs is not None)
    count = len(faces)
    if count > max_faces:
        raise MeshError(path, f"{count} faces, over the limit of {max_faces} "
                              + override_hint("MAX_FACES"))
    return build(path, positions, faces, file_normals, smooth, face_material, materials,
                 warnings, uvs, colors)


def _vertex_colors(tm) -> np.ndarray | None:
    """A PLY's (or OFF's) per-vertex colours as [0, 1] RGB, used as stored (like texels: see
    docs/scene-format.md), or None when the file has none."""
    visual = getattr(tm, "visual", None)
    if getattr(visual, "kind", None) != "vertex":
        return None
    rgba = np.asarray(visual.vertex_colors)
    if rgba.ndim != 2 or len(rgba) != len(tm.vertices) or rgba.shape[1] < 3:
        return None
    return rgba[:, :3].astype(np.float64) / 255.0


def _uvs(g, count: int) -> np.ndarray | None:
    """trimesh's per-vertex texture coordinates (OBJ's convention: v = 0 at the image's
    bottom; trimesh turns glTF's around to it), or None."""
    uv = getattr(getattr(g, "visual", None), "uv", None)
    if uv is None:
        return None
    uv = np.asarray(uv, dtype=np.float64)
    return uv if uv.shape == (count, 2) and np.isfinite(uv).all() else None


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


def _rgb(values, default) -> tuple[float, float, float]:
    try:
        rgb = [min(max(float(x), 0.0), 1.0) for x in list(values)[:3]]
    except (TypeError, ValueError):
        return default
    return (rgb[0], rgb[1], rgb[2]) if len(rgb) == 3 else default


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
    material = FileMaterial(name, _rgb(kw.get("ka", ()), (0.0, 0.0, 0.0)),
                            _rgb(kw.get("kd", ()), (0.8, 0.8, 0.8)),
                            _rgb(kw.get("ks", ()), (0.0, 0.0, 0.0)),
                            min(max(number("ns", 1.0), 0.0), 1e5),
                            min(max(number("d", 1.0), 0.0), 1.0), texture, found)
    _warn_opacity(material, "d", warnings)
    return material


def _warn_opacity(material: FileMaterial, key: str, warnings: list[str]) -> None:
    """Every face is drawn opaque: a file that asks for transparency is told so."""
    if material.opacity < 1.0:
        warnings.append(f"material {material.name}: {key} {material.opacity:g} (transparency) "
                        "is not drawn: opaque")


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


def _pbr_material(tm, key: str = "") -> FileMaterial | None:
    """A glTF metallic-roughness material as Phong (docs/scene-format.md states the rule):
    kd = base * (1 - metallic), ks = 0.04 * (1 - metallic) + base * metallic,
    ka = 0.2 * kd, exponent = 2 / alpha^2 - 2 with alpha = roughness^2 (1 to 10^4).
    A baseColorTexture image (trimesh has it decoded) is kept under `key` (textures.py)."""
    material = getattr(getattr(tm, "visual", None), "material", None)
    if material is None or not hasattr(material, "baseColorFactor"):
        return None
    base = material.baseColorFactor
    base = np.array([1.0, 1.0, 1.0, 1.0]) if base is None else np.asarray(base, dtype=float)
    if base.max() > 1.0:  # trimesh may hand it over as 8-bit
        base = base / 255.0
    metal = float(material.metallicFactor if material.metallicFactor is not None else 1.0)
    rough = float(material.roughnessFactor if material.roughnessFactor is not None else 1.0)
    kd = base[:3] * (1.0 - metal)
    ks = 0.04 * (1.0 - metal) + base[:3] * metal
    alpha = max(rough, 1e-3) ** 2
    exponent = min(max(2.0 / alpha ** 2 - 2.0, 1.0), 1e4)
    name = str(getattr(material, "name", "") or "material")
    texture = texture_path = ""
    image = getattr(material, "baseColorTexture", None)
    if image is not None and key:
        from termphong.mesh import textures

        texture, texture_path = "baseColorTexture", key
        textures.keep_embedded(key, image)
    return FileMaterial(name, _rgb(0.2 * kd, ()), _rgb(kd, ()), _rgb(ks, ()), exponent,
                        float(base[3]) if len(base) > 3 else 1.0, texture, texture_path)


def _load_gltf(path: Path, data: bytes, max_bytes: int):
    """glTF/GLB: every mesh of the file's scene, placed by its node transform, each with its
    own metallic-roughness material (trimesh's force="mesh" would merge them into one).
    The files it references are read through gltf_files.CheckedResolver: relative paths only
    (`..` allowed), regular files only, the file and all of them within `max_bytes`. A missing
    buffer is an error; a missing image a warning (drawn without it)."""
    import trimesh

    from termphong.mesh.gltf_files import CheckedResolver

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
    positions, faces, normals, face_material, materials, uvs = [], [], [], [], [], []
    offset = 0
    for g in parts:
        uv = _uvs(g, len(g.vertices))
        if uvs is not None and uv is not None:
            uvs.append(uv)
        else:
            uvs = None
        positions.append(np.asarray(g.vertices, dtype=np.float64))
        faces.append(np.asarray(g.faces, dtype=np.int64) + offset)
        offset += len(g.vertices)
        if normals is not None and "vertex_normals" in g._cache.cache:  # the file's own
            normals.append(np.asarray(g.vertex_normals, dtype=np.float64))
        else:
            normals = None
        material = _pbr_material(g, f"{path}#{len(materials)}")
        index = -1
        if material is not None:
            _warn_opacity(material, "baseColorFactor alpha", warnings)
            materials.append(material)
            index = len(materials) - 1
        face_material.append(np.full(len(g.faces), index))
    return (np.concatenate(positions), np.concatenate(faces),
            np.concatenate(normals) if normals else None,
            np.concatenate(face_material) if materials else None, materials,
            np.concatenate(uvs) if uvs else None, warnings)


def _json_error(data: bytes) -> str:
    """Why trimesh could not read a .gltf's text (its own json.loads, decoded as it does)."""
    from trimesh.util import decode_text

    try:
        json.loads(decode_text(data))
    except Exception as exc:
        return f"invalid JSON: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
    return "invalid JSON"


def _load_obj(path: Path, data: bytes):
    """OBJ via trimesh's parser, keeping the file's vertex normals (trimesh.load drops them)
    and its MTL materials, one index per face; a missing MTL file is a warning."""
    import trimesh
    from trimesh.exchange.obj import load_obj

    warnings: list[str] = []
    textures: dict[str, str] = {}  # material -> map_Kd (trimesh's parser drops the name)
    text = _decode(data)
    for line in text.splitlines():
        if line.startswith("mtllib"):
            for name in line.split()[1:]:
                if not (path.parent / name).is_file():
                    warnings.append(f"material library {name} not found: drawn without it")
                else:
                    textures.update(_mtl_textures(path.parent / name))
    kwargs = load_obj(io.StringIO(text), resolver=trimesh.resolvers.FilePathResolver(path))
    geometries = kwargs.get("geometry", {kwargs.get("metadata", {}).get("name", "obj"): kwargs})
    positions, faces, normals, face_material, uvs = [], [], [], [], []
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
        uv = _uvs(types.SimpleNamespace(visual=geom.get("visual")), len(v))
        if uv is None:
            has_uvs = False
        else:
            uvs.append(uv)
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
    return (np.concatenate(positions), np.concatenate(faces),
            np.concatenate(normals) if has_normals and normals else None,
            np.concatenate(face_material) if materials else None, list(materials.values()),
            warnings, np.concatenate(uvs) if has_uvs and uvs else None)


def build(source, positions, faces, normals=None, smooth: bool = True, face_material=None,
          materials=(), warnings=(), uvs=None, colors=None) -> Mesh:
    """Validate raw arrays: reject NaN/inf vertices, drop degenerate triangles, fix normals.
    `face_material` (an index into `materials` per face, -1 for none) follows the faces;
    per-vertex `uvs` and `colors` follow the vertices."""
    from termphong.mesh import facets  # imported here: numba, which only mesh files need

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
    face_normals, area = facets.face_geometry(positions, faces)
    scale = max(float(np.ptp(positions, axis=0).max()), 1e-300)
    keep = 2.0 * area > (scale * 1e-12) ** 2
    faces = faces[keep]
    if not keep.all():
        face_normals = face_normals[keep]
    if faces.size == 0:
        raise MeshError(source, "every triangle is degenerate (zero area)")
    fm = None
    if face_material is not None and len(materials):
        fm = np.asarray(face_material, dtype=np.int32).reshape(-1)[keep]
        if (fm < 0).any():  # faces the file gave no material: the scene's fallback
            materials = (*materials, None)
            fm = np.where(fm < 0, len(materials) - 1, fm)
    extra = (fm, materials, warnings)
    uvs = None if uvs is None else np.asarray(uvs, dtype=np.float64).reshape(-1, 2)
    colors = None if colors is None else np.asarray(colors, dtype=np.float64).reshape(-1, 3)
    if not smooth:  # unshare vertices: three per face, each with the face normal
        return make(positions[faces].reshape(-1, 3), np.repeat(face_normals, 3, axis=0),
                     np.arange(faces.size).reshape(-1, 3), *extra,
                     None if uvs is None else uvs[faces].reshape(-1, 2),
                     None if colors is None else colors[faces].reshape(-1, 3))
    if normals is None or not np.isfinite(normals).all():  # trimesh's angle-weighted rule
        normals = facets.vertex_normals(positions, faces, face_normals)
    normals = np.array(normals, dtype=np.float64)
    length = np.linalg.norm(normals, axis=1)
    zero = length < 1e-12
    if zero.any():  # cancelling vertices borrow an adjacent face's normal; unused ones +z
        owner = np.tile([0.0, 0.0, 1.0], (len(positions), 1))
        owner[faces.ravel()] = np.repeat(face_normals, 3, axis=0)
        normals[zero] = owner[zero]
        length = np.linalg.norm(normals, axis=1)
    return make(positions, normals / length[:, None], faces, *extra, uvs, colors)
