"""How far a coarse level is from the file's mesh (`Deviation`), in object space: the
geometric error (the distance within which ERROR_QUANTILE of the vertices of both meshes lie
from the other mesh) and the normal errors the shading sees, each an upper bound, taken over
at most SAMPLES vertices and faces; `tessellation.lod_level` projects them onto the screen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from termphong.mesh import facets
from termphong.mesh.lod.distance import closest, nearest_collapsed, rings

# A level's error is the distance this fraction of the vertices (of both meshes) stay within.
# Not the maximum: a scan's few sliver and hole-rim vertices would keep every view at full size.
ERROR_QUANTILE = 0.99
SAMPLES = 100_000  # file vertices and faces the errors are measured on (means and a quantile)


@dataclass(frozen=True)
class Deviation:
    """How far a coarse mesh is from a fine one (the module docstring says how)."""

    error: float  # geometric: ERROR_QUANTILE of the vertices' distances, both ways
    normal_error: float  # mean |fine vertex normal - coarse normal interpolated at its image|
    facet_error: float  # area-weighted mean |fine face normal - the nearest coarse face's|


def unit(v: np.ndarray) -> np.ndarray:
    """Each row made unit length (a zero row stays zero)."""
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(length > 0.0, length, 1.0)


def face_normals(p: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit normals, areas) of the triangles (the kernel model.build compiled already)."""
    return facets.face_geometry(p, f)


class Fine:
    """The welded file mesh, with what every level's measurement reads from it computed once,
    and the samples the means and the quantile are taken over (SAMPLES at most, seeded)."""

    def __init__(self, p: np.ndarray, f: np.ndarray, n: np.ndarray) -> None:
        self.p = np.ascontiguousarray(p, dtype=np.float64)
        self.f = np.ascontiguousarray(f, dtype=np.int64)
        self.n = n
        self.ring_ptr, self.ring = rings(self.f, len(p))
        self.fn, self.area = face_normals(self.p, self.f)
        self.vertex_area = vertex_area(self.p, self.f)
        self.weighted_n = n * self.vertex_area[:, None]  # what a coarse vertex's normal sums
        rng = np.random.default_rng(0)
        self.vertices = np.sort(rng.permutation(len(p))[:SAMPLES])
        self.faces = np.sort(rng.permutation(len(f))[:SAMPLES])
        self.centres = np.ascontiguousarray(self.p[self.f[self.faces]].mean(axis=1))


def _interpolate(normals, faces, face, bary) -> np.ndarray:
    return unit(np.einsum("ij,ijk->ik", bary, normals[faces[face]]))


def measure(fine: Fine, coarse_p, coarse_f, owner, sources: bool = True
            ) -> tuple[np.ndarray, Deviation, np.ndarray | None]:
    """The coarse mesh's vertex normals, its deviation from the fine one, and (with `sources`)
    the fine face each coarse face lies on, where fine vertex i collapsed into coarse vertex
    owner[i]. Each distance is an upper bound (to some of the triangles only). A coarse
    vertex takes the area-weighted mean normal of the fine vertices collapsed into it (on the
    bunny it matched the file's shading better than the fine normal at the closest point)."""
    coarse_p = np.ascontiguousarray(coarse_p, dtype=np.float64)
    coarse_f = np.ascontiguousarray(coarse_f, dtype=np.int64)
    owner = np.ascontiguousarray(owner, dtype=np.int64)
    n_coarse = len(coarse_p)
    # coarse vertices onto the fine triangles around the nearest vertex collapsed into them
    # (a coarse vertex of a coarse level stands for thousands: their rings would cost more
    # than all the rest)
    nearest = nearest_collapsed(fine.p, coarse_p, owner, n_coarse)
    has = np.flatnonzero(nearest >= 0)
    back, _, _ = closest(coarse_p[has], np.arange(len(has) + 1, dtype=np.int64),
                         nearest[has], fine.p, fine.f, fine.ring_ptr, fine.ring)
    normals = unit(gather(fine.weighted_n, owner, n_coarse))
    # sampled fine vertices onto the coarse triangles around the vertex they collapsed into
    ring_ptr, ring = rings(coarse_f, n_coarse)
    k = len(fine.vertices)
    there, face, bary = closest(fine.p[fine.vertices], np.arange(k + 1, dtype=np.int64),
                                owner[fine.vertices], coarse_p, coarse_f, ring_ptr, ring)
    hit = face >= 0
    image = _interpolate(normals, coarse_f, face[hit], bary[hit])
    normal_error = float(np.linalg.norm(image - fine.n[fine.vertices][hit], axis=1).mean()) \
        if hit.any() else 2.0
    # sampled fine face centres onto the coarse triangles around their corners' images
    k = len(fine.faces)
    _, face, _ = closest(fine.centres, np.arange(0, 3 * k + 1, 3, dtype=np.int64),
                         owner[fine.f[fine.faces]].ravel(), coarse_p, coarse_f, ring_ptr, ring)
    coarse_fn, _ = face_normals(coarse_p, coarse_f)
    hit = face >= 0
    jump = np.linalg.norm(coarse_fn[face[hit]] - fine.fn[fine.faces][hit], axis=1)
    facet_error = float(np.average(jump, weights=fine.area[fine.faces][hit])) \
        if hit.any() and fine.area[fine.faces][hit].sum() > 0 else 2.0
    error = float(np.quantile(np.concatenate([there, back]), ERROR_QUANTILE))
    deviation = Deviation(error, normal_error, facet_error)
    if not sources:  # no materials, UVs or colours to carry: the costliest search is not needed
        return normals, deviation, None
    # every coarse face onto the fine triangles around its corners' nearest fine vertices:
    # the fine face it lies on gives it its material
    corners = np.maximum(nearest, 0)[coarse_f].ravel()
    centres = coarse_p[coarse_f].mean(axis=1)
    _, source, _ = closest(centres, np.arange(0, 3 * len(coarse_f) + 1, 3, dtype=np.int64),
                           corners, fine.p, fine.f, fine.ring_ptr, fine.ring)
    return normals, deviation, np.maximum(source, 0)


def vertex_area(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A third of the area of each vertex's triangles (weights for averaging normals)."""
    _, area = face_normals(positions, faces)
    return np.bincount(faces.ravel(), np.repeat(area / 3.0, 3), minlength=len(positions))


def gather(values: np.ndarray, owner: np.ndarray, n: int) -> np.ndarray:
    """Sum the rows of `values` into n rows by `owner`."""
    return np.stack([np.bincount(owner, values[:, k], minlength=n) for k in range(3)], axis=1)
