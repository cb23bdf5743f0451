"""Distances from points to a mesh's triangles (numba): for each point, the nearest triangle
among those around a few vertices it names (a vertex's ring), not among all of them. Why: a
level of detail is measured and carried against the triangles near where each vertex went, so
every search is a handful of triangles, and each distance found is an upper bound.
"""

from __future__ import annotations

import numpy as np
from numba import njit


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
def nearest_collapsed(fine_p, coarse_p, owner, n_coarse):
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


def rings(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each vertex's incident triangles, as CSR."""
    ptr, order = _csr(faces.ravel(), n)
    return ptr, order // 3


def closest(points, groups_ptr, groups, p, f, ring_ptr, ring
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distance, triangle or -1, barycentric coordinates) of each point's nearest triangle
    of (p, f) among the rings (ring_ptr, ring: `rings`) of the vertices
    groups[groups_ptr[i]:groups_ptr[i + 1]] (the kernel `_closest` says the rule)."""
    dist, face = np.empty(len(points)), np.empty(len(points), dtype=np.int64)
    bary = np.empty((len(points), 3))
    _closest(np.ascontiguousarray(points), groups_ptr, np.ascontiguousarray(groups), p, f,
             ring_ptr, ring, dist, face, bary)
    return dist, face, bary
