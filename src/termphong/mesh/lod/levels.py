"""Building a detail chain: quadric decimation (fast_simplification, what trimesh's
`simplify_quadric_decimation` uses) halves the triangle count level by level, and each level
carries the file's normals (the area-weighted mean of the file normals collapsed into each
vertex, so a scan keeps its own shading), materials, UVs and colours, with its errors
measured against the file's mesh (measure.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from termphong.mesh.lod.carry import Charts, carry
from termphong.mesh.lod.measure import (
    Deviation,
    Fine,
    face_normals,
    gather,
    measure,
    unit,
    vertex_area,
)
from termphong.mesh.model import Mesh, MeshError, RawMesh
from termphong.mesh.model import build as build_mesh

MIN_TRIANGLES = 256  # the coarsest level has about this many
STEP = 0.5  # each level keeps this fraction of the previous level's triangles
MIN_GAIN = 0.9  # stop when a decimation removes less than 10% (it is stuck)


@dataclass(frozen=True)
class Level:
    mesh: Mesh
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
        _, areas = face_normals(mesh.positions, mesh.faces)
        return float(areas.sum())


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


def _weld(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One vertex per position (a faceted or seamed mesh is otherwise a heap of separate
    triangles to the decimator): (positions, faces, normals, vertex -> welded vertex)."""
    positions, inverse = _unique_rows(mesh.positions)
    faces = inverse[mesh.faces]
    weight = vertex_area(mesh.positions, mesh.faces)
    normals = gather(mesh.normals * weight[:, None], inverse, len(positions))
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


def _level(mesh: Mesh, fine: Fine, carried: Charts | None, smooth: bool, p, f,
           owner) -> tuple[Mesh, Deviation] | None:
    """One decimation's level (normals, materials, UVs carried) and its deviation from the
    file's mesh, or None when nothing but slivers is left (the chain ends there)."""
    normals, dev, source = measure(fine, p, f, owner,
                                   mesh.face_material is not None or carried is not None)
    materials = None if mesh.face_material is None else mesh.face_material[source]
    lp, lf, ln, uvs, colors = p, f, normals, None, None
    if carried is not None:
        lp, lf, ln, uvs, colors = carry(mesh, carried, p, f, normals, source)
    try:
        raw = RawMesh(lp, lf, ln if smooth else None, materials, mesh.materials, uvs=uvs,
                      colors=colors)
        coarse = build_mesh("decimated", raw, smooth)
    except MeshError:
        return None
    if not smooth:  # every model then shades with face normals
        dev = Deviation(dev.error, dev.facet_error, dev.facet_error)
    return coarse, dev


def build(mesh: Mesh, smooth: bool = True, progress=None) -> Chain:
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
    weld_n = unit(weld_n)
    fine = Fine(weld_p, weld_f, weld_n)
    carried = Charts(mesh) if mesh.uvs is not None or mesh.colors is not None else None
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
