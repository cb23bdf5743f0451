"""Triangle normals and areas, and angle-weighted vertex normals, in one pass each (numba).

Why: numpy's version of these makes a dozen temporary arrays of a row per triangle, which on a
big file costs seconds when it is loaded and when its detail chain is measured. `vertex_normals`
is trimesh's rule (Thürrner and Wüthrich 1998: each face's normal weighted by its corner angle
at the vertex), so a file shades as it did when trimesh computed them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

DEGENERATE_ANGLE = 1e-8  # trimesh's tol.merge: a face with a smaller angle weighs nothing
ZERO = 1e-13  # trimesh's TOL_ZERO: a shorter vector is not made unit


@njit(cache=True, nogil=True)
def _face_geometry(p, f, normals, areas) -> None:
    for i in range(f.shape[0]):
        a, b, c = f[i, 0], f[i, 1], f[i, 2]
        u0, u1, u2 = p[b, 0] - p[a, 0], p[b, 1] - p[a, 1], p[b, 2] - p[a, 2]
        v0, v1, v2 = p[c, 0] - p[a, 0], p[c, 1] - p[a, 1], p[c, 2] - p[a, 2]
        n0, n1, n2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
        length = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        areas[i] = 0.5 * length
        if length > 0.0:
            n0, n1, n2 = n0 / length, n1 / length, n2 / length
        normals[i, 0], normals[i, 1], normals[i, 2] = n0, n1, n2


def _writable(a: np.ndarray, dtype) -> np.ndarray:
    """`a` contiguous and writable: numba compiles a kernel again for a read-only array (a
    Mesh's), seconds on a first run, where a copy takes milliseconds."""
    a = np.ascontiguousarray(a, dtype=dtype)
    return a if a.flags.writeable else a.copy()


def face_geometry(p: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit normals, areas) of the triangles f of positions p; a degenerate triangle's
    normal is zero."""
    normals, areas = np.empty((len(f), 3)), np.empty(len(f))
    _face_geometry(_writable(p, np.float64), _writable(f, np.int64), normals, areas)
    return normals, areas


@njit(cache=True, nogil=True, inline="always")
def _unit3(x0, x1, x2):
    length = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if length > ZERO:
        return x0 / length, x1 / length, x2 / length
    return x0, x1, x2


@njit(cache=True, nogil=True, inline="always")
def _angle(x0, x1, x2, y0, y1, y2):
    return math.acos(min(max(x0 * y0 + x1 * y1 + x2 * y2, -1.0), 1.0))


@njit(cache=True, nogil=True)
def _corner_angles(p, f, angles) -> None:
    for i in range(f.shape[0]):
        a, b, c = f[i, 0], f[i, 1], f[i, 2]
        u0, u1, u2 = _unit3(p[b, 0] - p[a, 0], p[b, 1] - p[a, 1], p[b, 2] - p[a, 2])
        v0, v1, v2 = _unit3(p[c, 0] - p[a, 0], p[c, 1] - p[a, 1], p[c, 2] - p[a, 2])
        w0, w1, w2 = _unit3(p[c, 0] - p[b, 0], p[c, 1] - p[b, 1], p[c, 2] - p[b, 2])
        alpha = _angle(u0, u1, u2, v0, v1, v2)
        beta = _angle(-u0, -u1, -u2, w0, w1, w2)
        gamma = np.pi - alpha - beta
        if alpha < DEGENERATE_ANGLE or beta < DEGENERATE_ANGLE or gamma < DEGENERATE_ANGLE:
            alpha = beta = gamma = 0.0
        angles[i, 0], angles[i, 1], angles[i, 2] = alpha, beta, gamma


@njit(cache=True, nogil=True)
def _weighted_sum(f, face_normals, angles, weight, out) -> None:
    for i in range(f.shape[0]):
        for k in range(3):
            v = f[i, k]
            w = angles[i, k]
            if w == 0.0 and weight[v] <= 0.0:  # a thin face where nothing else weighs
                w = 1.0
            out[v, 0] += w * face_normals[i, 0]
            out[v, 1] += w * face_normals[i, 1]
            out[v, 2] += w * face_normals[i, 2]
    for v in range(out.shape[0]):
        out[v, 0], out[v, 1], out[v, 2] = _unit3(out[v, 0], out[v, 1], out[v, 2])


def vertex_normals(p: np.ndarray, f: np.ndarray, face_normals: np.ndarray) -> np.ndarray:
    """Unit vertex normals: the face normals around each vertex weighted by their corner
    angles there (zero for a vertex no face uses, or where they cancel)."""
    p, f = _writable(p, np.float64), _writable(f, np.int64)
    angles = np.empty((len(f), 3))
    _corner_angles(p, f, angles)
    weight = np.bincount(f.ravel(), weights=angles.ravel(), minlength=len(p))
    out = np.zeros((len(p), 3))
    _weighted_sum(f, np.ascontiguousarray(face_normals, dtype=np.float64), angles, weight, out)
    return out
