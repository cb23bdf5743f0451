"""Level of detail for mesh files: a chain of ever coarser versions, each with its error bound.

Why: a 1M-triangle scan in a 200x120 view is dozens of triangles per pixel, drawn every frame.
The chain is built once per file by quadric decimation (fast_simplification, what trimesh's
`simplify_quadric_decimation` uses), halving the triangle count per level, and cached on disk
by the file's content hash, so a second start only reads it back.

Each level records its errors against the file's mesh (object space; `Deviation`): the
geometric error, a Hausdorff estimate (the distance within which 99% of the vertices of both
meshes lie from the other mesh), and the normal errors the shading sees. Every distance is an
upper bound: a file vertex is measured against the coarse triangles around the vertex it
collapsed into, a coarse vertex against the file's triangles around the nearest vertex
collapsed into it. The means and the quantile are taken over at most SAMPLES vertices and faces.
`tessellation.lod_level` projects them onto the screen.

Normals are carried through: a coarse vertex gets the area-weighted mean of the file normals of
the vertices collapsed into it (so a scan keeps its own shading, not a coarse recomputation);
with `smooth = false` coarse levels get one normal per face, as the file's level does. A
coarse face takes the material of the file's face it lies on (meshes.Mesh.face_material).

Texture coordinates are carried per corner (`_carry`): the decimator sees positions only, and a
coarse vertex on a UV seam belongs to two pieces of the texture layout. So each corner of a
coarse face takes the UV (and vertex colour), interpolated at the closest point, of the file's
triangles around the nearest file vertices in the UV chart (a connected piece of the file's
layout) of the file face the coarse face lies on; a coarse vertex is split once per chart its
faces use, as the file's vertices are at seams. All three corners of a face so map into one
chart, and a face never stretches across the whole texture.

In the viewer the chain is built in a child process (`chain(..., wait=False)` draws the
file's own mesh until it is ready; `progress()` tells the status bar how far it is).
"""

from __future__ import annotations

import io
import threading
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from numba import njit

from termphong.mesh import facets, meshes
from termphong.util.cache import data_dir
from termphong.util.files import atomic_write

FORMAT = 8  # bump when the chain or its error bound changes: old cache files are ignored
MIN_TRIANGLES = 256  # the coarsest level has about this many
STEP = 0.5  # each level keeps this fraction of the previous level's triangles
MIN_GAIN = 0.9  # stop when a decimation removes less than 10% (it is stuck)
# A level's error is the distance this fraction of the vertices (of both meshes) stay within.
# Not the maximum: a scan's few sliver and hole-rim vertices would keep every view at full size.
ERROR_QUANTILE = 0.99
SAMPLES = 100_000  # file vertices and faces the errors are measured on (means and a quantile)


@dataclass(frozen=True)
class Level:
    mesh: meshes.Mesh
    error: float = 0.0  # object space: see Deviation.error (against the file's mesh)
    normal_error: float = 0.0  # Deviation.normal_error: what per-vertex and per-pixel models see
    facet_error: float = 0.0  # Deviation.facet_error: what flat shading sees


@dataclass(frozen=True)
class Chain:
    """The file's mesh (error 0) first, then ever coarser levels."""

    levels: tuple[Level, ...]
    centre: np.ndarray  # object-space bounding sphere of the file's mesh
    radius: float

    @property
    def file_triangles(self) -> int:
        return self.levels[0].mesh.triangles

    @cached_property
    def area(self) -> float:
        """The surface area of the file's mesh (object space): how many pixels it covers."""
        mesh = self.levels[0].mesh
        _, areas = _face_normals(mesh.positions, mesh.faces)
        return float(areas.sum())


# ------------------------------------------------------------------------------------------
# Distances (numba): point to triangle, over the triangles a vertex's neighbourhood offers.


@njit(cache=True, nogil=True, inline="always")
def _closest_on_triangle(p, a, b, c):
    """(squared distance, v, w) from p to triangle abc, the closest point a + v ab + w ac
    (Ericson, Real-Time Collision Detection 5.1.5)."""
    ab0, ab1, ab2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    ac0, ac1, ac2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    ap0, ap1, ap2 = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    d1 = ab0 * ap0 + ab1 * ap1 + ab2 * ap2
    d2 = ac0 * ap0 + ac1 * ap1 + ac2 * ap2
    if d1 <= 0.0 and d2 <= 0.0:
        v, w = 0.0, 0.0
    else:
        bp0, bp1, bp2 = p[0] - b[0], p[1] - b[1], p[2] - b[2]
        d3 = ab0 * bp0 + ab1 * bp1 + ab2 * bp2
        d4 = ac0 * bp0 + ac1 * bp1 + ac2 * bp2
        cp0, cp1, cp2 = p[0] - c[0], p[1] - c[1], p[2] - c[2]
        d5 = ab0 * cp0 + ab1 * cp1 + ab2 * cp2
        d6 = ac0 * cp0 + ac1 * cp1 + ac2 * cp2
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            v, w = 1.0, 0.0
        elif d6 >= 0.0 and d5 <= d6:
            v, w = 0.0, 1.0
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            v, w = d1 / (d1 - d3), 0.0
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            v, w = 0.0, d2 / (d2 - d6)
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            v = 1.0 - w
        else:
            denom = va + vb + vc
            if denom <= 0.0:  # degenerate: take the first corner
                v, w = 0.0, 0.0
            else:
                v, w = vb / denom, vc / denom
    e0 = p[0] - (a[0] + v * ab0 + w * ac0)
    e1 = p[1] - (a[1] + v * ab1 + w * ac1)
    e2 = p[2] - (a[2] + v * ab2 + w * ac2)
    return e0 * e0 + e1 * e1 + e2 * e2, v, w


@njit(cache=True, nogil=True)
def _closest(points, groups_ptr, groups, positions, faces, ring_ptr, ring,
             dist, face, bary) -> None:
    """For each point i, the nearest triangle among those around the vertices
    groups[groups_ptr[i]:groups_ptr[i + 1]] of (positions, faces): its distance, its index
    (-1 if there is none: then the distance is to the nearest of those vertices) and the
    barycentric coordinates of the closest point."""
    for i in range(points.shape[0]):
        best, best_f, best_v, best_w = np.inf, -1, 0.0, 0.0
        for g in range(groups_ptr[i], groups_ptr[i + 1]):
            vertex = groups[g]
            seen = False  # a face's corners often share a coarse vertex: its ring once
            for h in range(groups_ptr[i], g):
                if groups[h] == vertex:
                    seen = True
                    break
            if seen:
                continue
            for k in range(ring_ptr[vertex], ring_ptr[vertex + 1]):
                f = ring[k]
                d, v, w = _closest_on_triangle(points[i], positions[faces[f, 0]],
                                               positions[faces[f, 1]], positions[faces[f, 2]])
                if d < best:
                    best, best_f, best_v, best_w = d, f, v, w
        if best_f < 0:
            for g in range(groups_ptr[i], groups_ptr[i + 1]):
                q = positions[groups[g]]
                d = (points[i, 0] - q[0]) ** 2 + (points[i, 1] - q[1]) ** 2 \
                    + (points[i, 2] - q[2]) ** 2
                if d < best:
                    best = d
        dist[i] = np.sqrt(best)
        face[i] = best_f
        bary[i, 0] = 1.0 - best_v - best_w
        bary[i, 1] = best_v
        bary[i, 2] = best_w


@njit(cache=True, nogil=True)
def _counting_sort(keys, ptr, order) -> None:
    """order[ptr[k]:ptr[k + 1]] = the indices i with keys[i] == k, ascending (a stable argsort
    in one pass: the keys are small integers)."""
    fill = ptr[:-1].copy()
    for i in range(keys.shape[0]):
        k = keys[i]
        order[fill[k]] = i
        fill[k] += 1


def _csr(keys: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(ptr, order) such that order[ptr[k]:ptr[k + 1]] are the indices i with keys[i] == k."""
    keys = np.ascontiguousarray(keys, dtype=np.int64)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys, minlength=n), out=ptr[1:])
    order = np.empty(len(keys), dtype=np.int64)
    _counting_sort(keys, ptr, order)
    return ptr, order


@njit(cache=True, nogil=True)
def _nearest_collapsed(fine_p, coarse_p, owner, n_coarse):
    """For each coarse vertex, the fine vertex collapsed into it that lies nearest (the
    lowest index among equals; -1 if none did)."""
    nearest = np.full(n_coarse, -1, dtype=np.int64)
    best = np.full(n_coarse, np.inf)
    for i in range(owner.shape[0]):
        o = owner[i]
        d = ((fine_p[i, 0] - coarse_p[o, 0]) ** 2 + (fine_p[i, 1] - coarse_p[o, 1]) ** 2
             + (fine_p[i, 2] - coarse_p[o, 2]) ** 2)
        if d < best[o]:
            best[o] = d
            nearest[o] = i
    return nearest


def _rings(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each vertex's incident triangles, as CSR."""
    ptr, order = _csr(faces.ravel(), n)
    return ptr, order // 3


@dataclass(frozen=True)
class Deviation:
    """How far a coarse mesh is from a fine one (module docstring)."""

    error: float  # geometric: ERROR_QUANTILE of the vertices' distances, both ways
    normal_error: float  # mean |fine vertex normal - coarse normal interpolated at its image|
    facet_error: float  # area-weighted mean |fine face normal - the nearest coarse face's|


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(length > 0.0, length, 1.0)


def _face_normals(p: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit normals, areas) of the triangles (the kernel meshes.build compiled already)."""
    return facets.face_geometry(p, f)


class _Fine:
    """The welded file mesh, with what every level's measurement reads from it computed once,
    and the samples the means and the quantile are taken over (SAMPLES at most, seeded)."""

    def __init__(self, p: np.ndarray, f: np.ndarray, n: np.ndarray) -> None:
        self.p = np.ascontiguousarray(p, dtype=np.float64)
        self.f = np.ascontiguousarray(f, dtype=np.int64)
        self.n = n
        self.ring_ptr, self.ring = _rings(self.f, len(p))
        self.fn, self.area = _face_normals(self.p, self.f)
        self.vertex_area = _vertex_area(self.p, self.f)
        self.weighted_n = n * self.vertex_area[:, None]  # what a coarse vertex's normal sums
        rng = np.random.default_rng(0)
        self.vertices = np.sort(rng.permutation(len(p))[:SAMPLES])
        self.faces = np.sort(rng.permutation(len(f))[:SAMPLES])
        self.centres = np.ascontiguousarray(self.p[self.f[self.faces]].mean(axis=1))


def _closest_of(points, groups_ptr, groups, p, f, ring_ptr, ring):
    dist, face = np.empty(len(points)), np.empty(len(points), dtype=np.int64)
    bary = np.empty((len(points), 3))
    _closest(np.ascontiguousarray(points), groups_ptr, np.ascontiguousarray(groups), p, f,
             ring_ptr, ring, dist, face, bary)
    return dist, face, bary


def _interpolate(normals, faces, face, bary) -> np.ndarray:
    return _unit(np.einsum("ij,ijk->ik", bary, normals[faces[face]]))


def measure(fine: _Fine, coarse_p, coarse_f, owner, sources: bool = True
            ) -> tuple[np.ndarray, Deviation, np.ndarray | None]:
    """The coarse mesh's vertex normals, its deviation from the fine one, and (with `sources`)
    the fine face each coarse face lies on, where fine vertex i collapsed into coarse vertex
    owner[i]. Each distance is an upper bound (to some of the triangles only). A coarse
    vertex takes the area-weighted mean normal of the fine vertices collapsed into it (it
    matched the file's shading better than the fine normal at the closest point: bunny,
    200x120, half the triangles, 2.81/255 against 2.84/255)."""
    coarse_p = np.ascontiguousarray(coarse_p, dtype=np.float64)
    coarse_f = np.ascontiguousarray(coarse_f, dtype=np.int64)
    owner = np.ascontiguousarray(owner, dtype=np.int64)
    n_coarse = len(coarse_p)
    # coarse vertices onto the fine triangles around the nearest vertex collapsed into them
    # (a coarse vertex of a coarse level stands for thousands: their rings would cost more
    # than all the rest)
    nearest = _nearest_collapsed(fine.p, coarse_p, owner, n_coarse)
    has = np.flatnonzero(nearest >= 0)
    back, _, _ = _closest_of(coarse_p[has], np.arange(len(has) + 1, dtype=np.int64),
                             nearest[has], fine.p, fine.f, fine.ring_ptr, fine.ring)
    normals = _unit(_gather(fine.weighted_n, owner, n_coarse))
    # sampled fine vertices onto the coarse triangles around the vertex they collapsed into
    ring_ptr, ring = _rings(coarse_f, n_coarse)
    k = len(fine.vertices)
    there, face, bary = _closest_of(fine.p[fine.vertices], np.arange(k + 1, dtype=np.int64),
                                    owner[fine.vertices], coarse_p, coarse_f, ring_ptr, ring)
    hit = face >= 0
    image = _interpolate(normals, coarse_f, face[hit], bary[hit])
    normal_error = float(np.linalg.norm(image - fine.n[fine.vertices][hit], axis=1).mean()) \
        if hit.any() else 2.0
    # sampled fine face centres onto the coarse triangles around their corners' images
    k = len(fine.faces)
    _, face, _ = _closest_of(fine.centres, np.arange(0, 3 * k + 1, 3, dtype=np.int64),
                             owner[fine.f[fine.faces]].ravel(), coarse_p, coarse_f,
                             ring_ptr, ring)
    coarse_fn, _ = _face_normals(coarse_p, coarse_f)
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
    _, source, _ = _closest_of(centres, np.arange(0, 3 * len(coarse_f) + 1, 3, dtype=np.int64),
                               corners, fine.p, fine.f, fine.ring_ptr, fine.ring)
    return normals, deviation, np.maximum(source, 0)


def _owners(collapses: np.ndarray, faces: np.ndarray, n: int) -> np.ndarray:
    """Vertex -> index in the decimated mesh, from fast_simplification's collapse history
    ([kept, removed] pairs). The decimated mesh lists, in order, the kept vertices that a
    surviving triangle uses; a vertex no triangle uses any more maps to the nearest index."""
    parent = np.arange(n, dtype=np.int64)
    if len(collapses):
        parent[collapses[:, 1]] = collapses[:, 0]
    while True:  # pointer jumping: a kept vertex may itself be removed later
        nxt = parent[parent]
        if np.array_equal(nxt, parent):
            break
        parent = nxt
    corners = parent[faces]
    alive = ((corners[:, 0] != corners[:, 1]) & (corners[:, 1] != corners[:, 2])
             & (corners[:, 0] != corners[:, 2]))
    kept = np.unique(corners[alive])
    return np.minimum(np.searchsorted(kept, parent), len(kept) - 1)


# ------------------------------------------------------------------------------------------
# Building a chain.


def _weld(mesh: meshes.Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One vertex per position (a faceted or seamed mesh is otherwise a heap of separate
    triangles to the decimator): (positions, faces, normals, vertex -> welded vertex)."""
    positions, inverse = _unique_rows(mesh.positions)
    faces = inverse[mesh.faces]
    weight = _vertex_area(mesh.positions, mesh.faces)
    normals = _gather(mesh.normals * weight[:, None], inverse, len(positions))
    return positions, faces, normals, inverse


def _unique_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(a, axis=0, return_inverse=True) for (n, 3) floats, in a third less time
    (a lexsort of the columns instead of a sort of structured rows)."""
    order = np.lexsort((a[:, 2], a[:, 1], a[:, 0]))
    rows = a[order]
    new = np.ones(len(rows), dtype=bool)
    new[1:] = (rows[1:] != rows[:-1]).any(axis=1)
    inverse = np.empty(len(a), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return rows[new], inverse


def _vertex_area(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A third of the area of each vertex's triangles (weights for averaging normals)."""
    _, area = _face_normals(positions, faces)
    return np.bincount(faces.ravel(), np.repeat(area / 3.0, 3), minlength=len(positions))


def _gather(values: np.ndarray, owner: np.ndarray, n: int) -> np.ndarray:
    """Sum the rows of `values` into n rows by `owner`."""
    return np.stack([np.bincount(owner, values[:, k], minlength=n) for k in range(3)], axis=1)


class _Charts:
    """The file's vertices (as a k-d tree) and the UV chart of each vertex and face: the
    connected pieces of the faces once vertices with equal position and UV are joined."""

    def __init__(self, mesh: meshes.Mesh) -> None:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
        from scipy.spatial import cKDTree

        uv = mesh.uvs if mesh.uvs is not None else np.zeros((len(mesh.positions), 2))
        _, joined = np.unique(np.concatenate([mesh.positions, uv], axis=1), axis=0,
                              return_inverse=True)
        joined = joined.reshape(-1)
        f = joined[mesh.faces]
        n = int(joined.max()) + 1
        edges = coo_matrix((np.ones(f.size), (f.ravel(), f[:, [1, 2, 0]].ravel())), shape=(n, n))
        _, piece = connected_components(edges, directed=False)
        self.vertex = piece[joined]
        self.face = piece[f[:, 0]]
        self.tree = cKDTree(mesh.positions)


def _carry(mesh: meshes.Mesh, charts: _Charts, p, f, normals, source):
    """A coarse level with per-corner UVs and colours (the module docstring's rule): its
    vertices split by (coarse vertex, chart); (positions, faces, normals, uvs, colors)."""
    f = np.asarray(f, dtype=np.int64)
    corner_vertex = f.ravel()
    corner_chart = np.repeat(charts.face[source], 3)
    pairs, first, wedge = np.unique(np.stack([corner_vertex, corner_chart], axis=1), axis=0,
                                    return_index=True, return_inverse=True)
    base, chart = pairs[:, 0], pairs[:, 1]
    points = np.ascontiguousarray(p[base], dtype=np.float64)
    k = min(16, len(mesh.positions))
    _, near = charts.tree.query(points, k=k)
    near = near.reshape(len(points), k)
    match = charts.vertex[near] == chart[:, None]
    # no vertex of the chart among the nearest: the corners of the face it came from
    lost = np.flatnonzero(~match.any(axis=1))
    r, c = np.nonzero(match)
    rows = np.concatenate([r, np.repeat(lost, 3)])
    candidates = np.concatenate([near[r, c], mesh.faces[np.repeat(source, 3)[first[lost]]].ravel()])
    order = np.argsort(rows, kind="stable")
    groups = np.ascontiguousarray(candidates[order], dtype=np.int64)
    ptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=len(points)))])
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    ring_ptr, ring = _rings(faces, len(mesh.positions))
    # a writable copy: numba would compile _closest once more for a read-only array
    _, face, bary = _closest_of(points, ptr, groups, np.array(mesh.positions), faces,
                                ring_ptr, ring)
    nearest = groups[ptr[:-1]]  # where no triangle was found: the first candidate's values

    def carried(values: np.ndarray | None) -> np.ndarray | None:
        if values is None:
            return None
        out = values[nearest].astype(np.float64)
        hit = face >= 0
        out[hit] = np.einsum("ij,ijk->ik", bary[hit], values[faces[face[hit]]])
        return out

    return (p[base], wedge.reshape(-1, 3), normals[base], carried(mesh.uvs),
            carried(mesh.colors))


def _level(mesh: meshes.Mesh, fine: _Fine, carried: _Charts | None, smooth: bool, p, f,
           owner) -> tuple[meshes.Mesh, Deviation] | None:
    """One decimation's level (normals, materials, UVs carried) and its deviation from the
    file's mesh, or None when nothing but slivers is left (the chain ends there)."""
    normals, dev, source = measure(fine, p, f, owner,
                                   mesh.face_material is not None or carried is not None)
    materials = None if mesh.face_material is None else mesh.face_material[source]
    lp, lf, ln, uvs, colors = p, f, normals, None, None
    if carried is not None:
        lp, lf, ln, uvs, colors = _carry(mesh, carried, p, f, normals, source)
    try:
        coarse = meshes.build("decimated", lp, lf, ln if smooth else None, smooth,
                              materials, mesh.materials, uvs=uvs, colors=colors)
    except meshes.MeshError:
        return None
    if not smooth:  # every model then shades with face normals
        dev = Deviation(dev.error, dev.facet_error, dev.facet_error)
    return coarse, dev


def build(mesh: meshes.Mesh, smooth: bool = True, progress=None) -> Chain:
    """The chain for `mesh` (the file's own mesh as loaded with `smooth`); `progress(f)` is
    called with the fraction done.

    Each level is measured (`_level`) in a second thread while the next one is decimated:
    fast_simplification holds the GIL, but the distance kernels do not, so on two cores the
    measuring costs little more than the decimation alone."""
    from concurrent.futures import ThreadPoolExecutor

    import fast_simplification

    lo, hi = mesh.positions.min(axis=0), mesh.positions.max(axis=0)
    centre = (lo + hi) / 2.0
    radius = float(np.sqrt(((mesh.positions - centre) ** 2).sum(axis=1)).max())
    levels = [Level(mesh)]
    weld_p, weld_f, weld_n, _ = _weld(mesh)
    weld_n = _unit(weld_n)
    fine = _Fine(weld_p, weld_f, weld_n)
    carried = _Charts(mesh) if mesh.uvs is not None or mesh.colors is not None else None
    cur_p, cur_f = weld_p, weld_f.astype(np.int32)
    owner = np.arange(len(weld_p), dtype=np.int64)  # welded vertex -> current level's vertex
    total = max(2.0 * len(cur_f), 1.0)  # the halving series sums to twice the first count
    done = 0.0
    pending = None  # the previous level being measured: (future, triangles decimated so far)

    def collect() -> bool:
        """Append the pending level; False when it ended the chain."""
        future, fraction = pending
        made = future.result()
        if made is None:
            return False
        coarse, dev = made
        last = levels[-1]
        levels.append(Level(coarse, max(dev.error, last.error),
                            max(dev.normal_error, last.normal_error),
                            max(dev.facet_error, last.facet_error)))
        if progress is not None:
            progress(fraction)
        return True

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="lod measure") as worker:
        while len(cur_f) * STEP >= MIN_TRIANGLES:
            p, f, collapses = fast_simplification.simplify(
                np.ascontiguousarray(cur_p, dtype=np.float64), np.ascontiguousarray(cur_f),
                target_count=int(len(cur_f) * STEP), return_collapses=True)
            if len(f) == 0 or len(f) > MIN_GAIN * len(cur_f):
                break
            step_owner = _owners(np.asarray(collapses, dtype=np.int64), cur_f, len(cur_p))
            if step_owner.max() >= len(p):  # not the history we know how to read: stop here
                break
            owner = step_owner[owner]
            done += len(cur_f)
            if pending is not None and not collect():
                pending = None
                break
            pending = (worker.submit(_level, mesh, fine, carried, smooth, p, f, owner),
                       min(done / total, 1.0))
            cur_p, cur_f = p, np.asarray(f, dtype=np.int32)
        if pending is not None:
            collect()
    if progress is not None:
        progress(1.0)
    return Chain(tuple(levels), centre, radius)


# ------------------------------------------------------------------------------------------
# The disk cache: one .npz per (file content, smooth), the coarse levels only.


def _cache_path(path: Path, smooth: bool) -> Path | None:
    folder = data_dir("lod")
    if folder is None:
        return None
    name = f"{meshes.file_digest(path)}-{'smooth' if smooth else 'faceted'}-{FORMAT}.npz"
    return folder / name


def _save(target: Path, chain: Chain) -> None:
    arrays: dict[str, np.ndarray] = {
        "errors": np.array([(lv.error, lv.normal_error, lv.facet_error)
                            for lv in chain.levels[1:]]).reshape(-1, 3),
        "sphere": np.array([*chain.centre, chain.radius]),
    }
    for i, lv in enumerate(chain.levels[1:]):
        arrays[f"p{i}"], arrays[f"n{i}"], arrays[f"f{i}"] = (
            lv.mesh.positions, lv.mesh.normals, lv.mesh.faces)
        if lv.mesh.face_material is not None:
            arrays[f"m{i}"] = lv.mesh.face_material
        if lv.mesh.uvs is not None:
            arrays[f"u{i}"] = lv.mesh.uvs
        if lv.mesh.colors is not None:
            arrays[f"c{i}"] = lv.mesh.colors
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    atomic_write(target, lambda f: f.write(buffer.getvalue()))


def _load(source: Path, mesh: meshes.Mesh) -> Chain | None:
    try:
        with np.load(source) as data:
            errors = data["errors"]
            sphere = data["sphere"]
            levels = [Level(mesh)]
            for i, e in enumerate(errors):
                fm = data[f"m{i}"] if mesh.face_material is not None else None
                coarse = meshes.make(data[f"p{i}"], data[f"n{i}"], data[f"f{i}"], fm,
                                      mesh.materials,
                                      uvs=data[f"u{i}"] if mesh.uvs is not None else None,
                                      colors=data[f"c{i}"] if mesh.colors is not None else None)
                levels.append(Level(coarse, *map(float, e)))
    except (OSError, KeyError, ValueError, TypeError):  # absent or damaged: build it again
        return None
    return Chain(tuple(levels), sphere[:3].copy(), float(sphere[3]))


def load_or_build(path: Path, smooth: bool, progress=None) -> Chain:
    """The chain for the mesh file at `path`: from the disk cache, or built and cached."""
    mesh = meshes.load_file(path, smooth)
    cached = _cache_path(path, smooth)
    if cached is not None and (chain := _load(cached, mesh)) is not None:
        if progress is not None:
            progress(1.0)
        return chain
    chain = build(mesh, smooth, progress)
    if cached is not None:
        try:
            _save(cached, chain)
        except OSError:  # a read-only cache: the chain still works for this run
            pass
    return chain


# ------------------------------------------------------------------------------------------
# Chains in memory, built on demand or in the background.

_lock = threading.Lock()
_chains: dict[tuple, Chain | BaseException] = {}
_jobs: dict[tuple, _Job] = {}


@dataclass
class _Job:
    name: str
    thread: threading.Thread
    fraction: float = 0.0


def _key(path: Path, smooth: bool) -> tuple:
    stat = path.stat()
    return (str(path), smooth, stat.st_mtime_ns, stat.st_size)


def chain(path: str | Path, smooth: bool = True, wait: bool = True) -> Chain | None:
    """The chain of a mesh file. With `wait=False` a chain neither in memory nor on disk yet
    is built in the background and None is returned meanwhile (draw the file's own mesh); one
    on disk is read at once (a fraction of a second even for a 1M-triangle file)."""
    path = Path(path)
    key = _key(path, smooth)
    with _lock:
        if key in _chains:
            return _done(_chains[key])
        job = _jobs.get(key)
    if job is None and not wait:
        cached = _cache_path(path, smooth)
        wait = cached is not None and cached.exists()
    with _lock:
        job = _jobs.get(key)
        if key in _chains:
            return _done(_chains[key])
        if job is None:
            job = _Job(path.name, threading.Thread(target=_run, args=(key, path, smooth, not wait),
                                                   name=f"lod {path.name}", daemon=True))
            _jobs[key] = job
            job.thread.start()
    if not wait:
        return None
    job.thread.join()
    with _lock:
        return _done(_chains[key])


def _done(result: Chain | BaseException) -> Chain:
    if isinstance(result, BaseException):
        raise result
    return result


def _run(key: tuple, path: Path, smooth: bool, elsewhere: bool) -> None:
    job = _jobs[key]

    def report(fraction: float) -> None:
        job.fraction = fraction

    built: Chain | BaseException
    try:
        if elsewhere:
            _build_elsewhere(path, smooth, report)
        built = load_or_build(path, smooth, report)  # read back, if that went well
    except meshes.MeshError as exc:  # the file itself is broken: the caller reports it
        built = exc
    except Exception:  # never let a failed decimation stop the drawing: the file's mesh only
        mesh = meshes.load_file(path, smooth)
        built = Chain((Level(mesh),), np.zeros(3), 0.0)
    with _lock:
        _chains[key] = built
        del _jobs[key]


def _build_elsewhere(path: Path, smooth: bool, report) -> None:
    """Build and cache the chain in a child process, reporting its progress. Why: the
    decimation holds the GIL for seconds at a time, which would freeze the viewer's keys and
    frames. Does nothing when there is no cache to hand the chain over (or it is there)."""
    import subprocess
    import sys

    cached = _cache_path(path, smooth)
    if cached is None or cached.exists():
        return
    child = subprocess.Popen(
        [sys.executable, "-c", "from termphong.mesh.lod import _child; _child()", str(path),
         "1" if smooth else "0"],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        text=True)
    assert child.stdout is not None
    for line in child.stdout:  # one fraction per line
        try:
            report(float(line))
        except ValueError:
            pass
    child.wait()


def _child() -> None:
    """The child process of _build_elsewhere: argv is [-c, PATH, SMOOTH (1 or 0)]."""
    import sys

    load_or_build(Path(sys.argv[1]), sys.argv[2] == "1",
                  lambda fraction: print(f"{fraction:.4f}", flush=True))


def progress() -> list[tuple[str, float]]:
    """(file name, fraction done) of every chain being built now."""
    with _lock:
        return [(job.name, job.fraction) for job in _jobs.values()]
