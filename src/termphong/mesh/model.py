"""The mesh model: `Mesh` (contiguous read-only float64 arrays, made once, shared by every
frame), `RawMesh` (what a file reader or the decimator hands over, unchecked), and `build`,
the one place raw arrays are checked and repaired, so every source gets the same rules and
the same error type, `MeshError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from termphong.util.text import safe_text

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


@dataclass
class RawMesh:
    """A mesh as its source gives it, before `build`: `normals` None where the source has none
    (they are then computed), `face_material` an index into `materials` per face (-1 for
    none), `uvs` and `colors` per vertex; `warnings` what the file asked for and did not get."""

    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    face_material: np.ndarray | None = None
    materials: list[FileMaterial] | tuple[FileMaterial | None, ...] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    uvs: np.ndarray | None = None
    colors: np.ndarray | None = None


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


def check(mesh: Mesh) -> Mesh:
    """`mesh` if its arrays are what the kernels may index blindly (shapes, finite values,
    face and material indices in range), else ValueError: for what comes back from the
    content store, which anyone can write to (a face index past the end is a SIGSEGV)."""
    n, m = len(mesh.positions), len(mesh.faces)

    def shaped(a, rows: int, cols: int, what: str) -> None:
        if a.shape != (rows, cols) or not np.isfinite(a).all():
            raise ValueError(f"stored {what}: shape {a.shape} or values not finite")

    shaped(mesh.positions, n, 3, "positions")
    shaped(mesh.normals, n, 3, "normals")
    if mesh.faces.ndim != 2 or mesh.faces.shape[1] != 3 or m == 0:
        raise ValueError(f"stored faces: shape {mesh.faces.shape}")
    if mesh.faces.min() < 0 or mesh.faces.max() >= n:
        raise ValueError("stored faces refer to vertices that do not exist")
    if float(np.abs(mesh.positions).max()) > MAX_MESH_COORD:
        raise ValueError("stored positions out of range")
    if mesh.face_material is not None:
        fm = mesh.face_material
        if fm.shape != (m,) or fm.min() < 0 or fm.max() >= len(mesh.materials):
            raise ValueError("stored material indices out of range")
    if mesh.uvs is not None:
        shaped(mesh.uvs, n, 2, "texture coordinates")
    if mesh.colors is not None:
        shaped(mesh.colors, n, 3, "colours")
    for material in mesh.materials:
        if material is not None and not np.isfinite(material.as_array()).all():
            raise ValueError(f"stored material {material.name}: values not finite")
    return mesh


def build(source: object, raw: RawMesh, smooth: bool = True) -> Mesh:
    """Validate `raw` (`source` names it in errors): reject NaN/inf vertices, drop degenerate
    triangles, fix normals (one per face, vertices unshared, unless `smooth`)."""
    from termphong.mesh import facets  # imported here: numba, which only mesh files need

    positions = np.asarray(raw.positions, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(raw.faces, dtype=np.int64).reshape(-1, 3)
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
    fm, materials = None, raw.materials
    if raw.face_material is not None and len(materials):
        fm = np.asarray(raw.face_material, dtype=np.int32).reshape(-1)[keep]
        if (fm < 0).any():  # faces the file gave no material: the scene's fallback
            materials = (*materials, None)
            fm = np.where(fm < 0, len(materials) - 1, fm)
    extra = (fm, materials, raw.warnings)
    uvs = None if raw.uvs is None else np.asarray(raw.uvs, dtype=np.float64).reshape(-1, 2)
    colors = None if raw.colors is None \
        else np.asarray(raw.colors, dtype=np.float64).reshape(-1, 3)
    if not smooth:  # unshare vertices: three per face, each with the face normal
        return make(positions[faces].reshape(-1, 3), np.repeat(face_normals, 3, axis=0),
                    np.arange(faces.size).reshape(-1, 3), *extra,
                    None if uvs is None else uvs[faces].reshape(-1, 2),
                    None if colors is None else colors[faces].reshape(-1, 3))
    normals = raw.normals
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
