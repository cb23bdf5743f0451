"""The visible surfaces of a frame, per pixel: what ambient occlusion works from.

From the visibility buffer (triangle ids and barycentrics) each pixel gets its world position
and unit normal, interpolated by the same `surface_point` that Stage.PIXEL shading uses, and
whether it shows a lit surface at all (not the background, not a lamp).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from termphong.shading.lighting import EPS  # below it, the interpolated normal cancelled out
from termphong.util import threads
from termphong.util.borrow import borrowed


@njit(cache=True, nogil=True, error_model="numpy")
def surface_rows(tri_id, bary, positions, normals, faces, face_obj, face_normals, unlit,
                 covered, position, normal):
    """Fill `covered`, `position` and `normal` for these rows (a band of the frame)."""
    positions, normals, faces = borrowed(positions), borrowed(normals), borrowed(faces)
    h, w = tri_id.shape
    for y in range(h):
        for x in range(w):
            t = tri_id[y, x]
            if t < 0 or unlit[face_obj[t], 0] > 0.0:
                covered[y, x] = False
                for k in range(3):
                    position[y, x, k] = 0.0
                    normal[y, x, k] = 0.0
                continue
            covered[y, x] = True
            p, n = surface_point(t, bary[y, x, 0], bary[y, x, 1], positions, normals, faces,
                                 face_normals)
            for k in range(3):
                position[y, x, k] = p[k]
                normal[y, x, k] = n[k]


@njit(cache=True, nogil=True, error_model="numpy")
def surface_point(t, b1, b2, positions, normals, faces, face_normals):
    """World position and unit normal at barycentrics (b1, b2) of triangle `t`: the one
    interpolation that Stage.PIXEL shading (shade_kernels) and ambient occlusion share; where
    the vertex normals cancel out, the face normal."""
    b0 = 1.0 - b1 - b2
    i0, i1, i2 = faces[t, 0], faces[t, 1], faces[t, 2]
    p = (
        b0 * positions[i0, 0] + b1 * positions[i1, 0] + b2 * positions[i2, 0],
        b0 * positions[i0, 1] + b1 * positions[i1, 1] + b2 * positions[i2, 1],
        b0 * positions[i0, 2] + b1 * positions[i1, 2] + b2 * positions[i2, 2],
    )
    nx = b0 * normals[i0, 0] + b1 * normals[i1, 0] + b2 * normals[i2, 0]
    ny = b0 * normals[i0, 1] + b1 * normals[i1, 1] + b2 * normals[i2, 1]
    nz = b0 * normals[i0, 2] + b1 * normals[i1, 2] + b2 * normals[i2, 2]
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    if length > EPS:
        return p, (nx / length, ny / length, nz / length)
    return p, (face_normals[t, 0], face_normals[t, 1], face_normals[t, 2])


def surfaces(tri_id: np.ndarray, bary: np.ndarray, positions: np.ndarray, normals: np.ndarray,
             faces: np.ndarray, face_obj: np.ndarray, face_normals: np.ndarray,
             unlit: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(covered (h, w) bool, position (h, w, 3), normal (h, w, 3)) in row bands on the
    frame's threads; each pixel is one band's alone, so the result ignores the count."""
    h, w = tri_id.shape
    covered = np.empty((h, w), dtype=np.bool_)
    position = np.empty((h, w, 3))
    normal = np.empty((h, w, 3))
    n = threads.count()
    bands = threads.bands(w, h, n)

    def band(b: int) -> None:
        y0, y1 = threads.bounds(h, bands, b)
        surface_rows(tri_id[y0:y1], bary[y0:y1], positions, normals, faces, face_obj,
                     face_normals, unlit, covered[y0:y1], position[y0:y1], normal[y0:y1])

    threads.run(band, bands, n)
    return covered, position, normal
