"""Texture coordinates and vertex colours carried onto a coarse level. The decimator sees
positions only, and a coarse vertex on a UV seam belongs to two pieces of the texture layout;
so each corner of a coarse face takes the UV (and colour) interpolated at the closest point of
the file's triangles in the UV chart of the file face it lies on, splitting a coarse vertex
once per chart its faces use: a face never stretches across the whole texture.
"""

from __future__ import annotations

import numpy as np

from termphong.mesh.lod.distance import closest, rings
from termphong.mesh.model import Mesh


class Charts:
    """The file's vertices (as a k-d tree) and the UV chart of each vertex and face: the
    connected pieces of the faces once vertices with equal position and UV are joined."""

    def __init__(self, mesh: Mesh) -> None:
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


def carry(mesh: Mesh, charts: Charts, p, f, normals, source):
    """The coarse level (p, f, normals), whose face i lies on the file's face source[i], with
    per-corner UVs and colours (the module docstring's rule): its vertices split by (coarse
    vertex, chart); (positions, faces, normals, uvs, colors)."""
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
    ring_ptr, ring = rings(faces, len(mesh.positions))
    # a writable copy: numba would compile _closest once more for a read-only array
    _, face, bary = closest(points, ptr, groups, np.array(mesh.positions), faces,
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
