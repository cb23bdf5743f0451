"""A bounding volume hierarchy over triangles, and the one query ambient occlusion asks of it:
does a ray meet any triangle within a distance? Built top down in numba with a binned surface
area heuristic, so a big triangle (a floor under a detailed mesh) gets its own branch near the
root instead of inflating every box; nodes are flat arrays (docs/design.md, "How a frame is
drawn").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

LEAF = 2  # a node of this many triangles or fewer is always a leaf
MAX_LEAF = 8  # ... and one of more than this is always split (when it can be)
BINS = 16  # candidate split planes per axis
TRAVERSAL = 0.125  # the cost of visiting a node, relative to one triangle test
STACK = 128  # traversal stack size: more than the deepest tree the build makes
MAX_DEPTH = STACK - 8  # a node this deep is a leaf, however many triangles it holds


@dataclass(frozen=True)
class BVH:
    lo: np.ndarray  # (nodes, 3) float64
    hi: np.ndarray  # (nodes, 3) float64
    first: np.ndarray  # (nodes,) int32: first child, or first triangle of a leaf
    count: np.ndarray  # (nodes,) int32: triangles in a leaf, 0 for an inner node
    v0: np.ndarray  # (triangles, 3) float64, in tree order
    e1: np.ndarray  # (triangles, 3) float64: v1 - v0
    e2: np.ndarray  # (triangles, 3) float64: v2 - v0
    extent: float  # the diagonal of the whole box (rays offset by a fraction of it)

    @property
    def triangles(self) -> int:
        return int(self.v0.shape[0])


@njit(cache=True, nogil=True, inline="always")
def _area(lo0, lo1, lo2, hi0, hi1, hi2):
    """Half the surface area of a box (what a ray's chance of meeting it is proportional to)."""
    dx, dy, dz = hi0 - lo0, hi1 - lo1, hi2 - lo2
    if dx < 0.0:
        return 0.0
    return dx * dy + dy * dz + dz * dx


@njit(cache=True, nogil=True)
def _best_split(tri_lo, tri_hi, centroid, order, start, end, clo, chi):
    """(axis, bin, cost) of the cheapest binned surface-area split of order[start:end]: a
    triangle goes left when its centroid's bin is below `bin`. cost = sum over both sides of
    (box area x triangles); axis -1 when no axis can split."""
    best_axis, best_bin, best_cost = -1, 0, np.inf
    count = np.zeros(BINS, np.int64)
    blo = np.empty((BINS, 3))
    bhi = np.empty((BINS, 3))
    right_cost = np.empty(BINS)
    for axis in range(3):
        extent = chi[axis] - clo[axis]
        if extent <= 0.0:
            continue
        scale = BINS / extent
        count[:] = 0
        blo[:] = np.inf
        bhi[:] = -np.inf
        for i in range(start, end):
            t = order[i]
            b = min(BINS - 1, int((centroid[t, axis] - clo[axis]) * scale))
            count[b] += 1
            for k in range(3):
                blo[b, k] = min(blo[b, k], tri_lo[t, k])
                bhi[b, k] = max(bhi[b, k], tri_hi[t, k])
        # sweep from the right: right_cost[b] = area x count of bins b .. BINS-1
        lo0 = lo1 = lo2 = np.inf
        hi0 = hi1 = hi2 = -np.inf
        n = 0
        for b in range(BINS - 1, 0, -1):
            lo0, lo1, lo2 = min(lo0, blo[b, 0]), min(lo1, blo[b, 1]), min(lo2, blo[b, 2])
            hi0, hi1, hi2 = max(hi0, bhi[b, 0]), max(hi1, bhi[b, 1]), max(hi2, bhi[b, 2])
            n += count[b]
            right_cost[b] = _area(lo0, lo1, lo2, hi0, hi1, hi2) * n
        lo0 = lo1 = lo2 = np.inf
        hi0 = hi1 = hi2 = -np.inf
        n = 0
        for b in range(1, BINS):  # split between bin b - 1 and bin b
            lo0, lo1, lo2 = (min(lo0, blo[b - 1, 0]), min(lo1, blo[b - 1, 1]),
                             min(lo2, blo[b - 1, 2]))
            hi0, hi1, hi2 = (max(hi0, bhi[b - 1, 0]), max(hi1, bhi[b - 1, 1]),
                             max(hi2, bhi[b - 1, 2]))
            n += count[b - 1]
            if n == 0 or n == end - start:
                continue
            cost = _area(lo0, lo1, lo2, hi0, hi1, hi2) * n + right_cost[b]
            if cost < best_cost:
                best_axis, best_bin, best_cost = axis, b, cost
    return best_axis, best_bin, best_cost


@njit(cache=True, nogil=True)
def _build(tri_lo, tri_hi, centroid, order, lo, hi, first, count):
    """Fill the node arrays; returns how many nodes were used. `order` is permuted in place
    into the tree's triangle order."""
    n = order.shape[0]
    stack = np.empty((STACK, 4), np.int64)  # (node, start, end, depth): at most depth + 1
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3] = 0, 0, n, 0
    top = 1
    used = 1
    clo = np.empty(3)
    chi = np.empty(3)
    while top > 0:
        top -= 1
        node, start, end, depth = stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3]
        for k in range(3):
            lo[node, k], hi[node, k] = np.inf, -np.inf
            clo[k], chi[k] = np.inf, -np.inf
        for i in range(start, end):
            t = order[i]
            for k in range(3):
                lo[node, k] = min(lo[node, k], tri_lo[t, k])
                hi[node, k] = max(hi[node, k], tri_hi[t, k])
                clo[k] = min(clo[k], centroid[t, k])
                chi[k] = max(chi[k], centroid[t, k])
        size = end - start
        axis, split, cost = (-1, 0, 0.0) if size <= LEAF or depth >= MAX_DEPTH else \
            _best_split(tri_lo, tri_hi, centroid, order, start, end, clo, chi)
        area = _area(lo[node, 0], lo[node, 1], lo[node, 2], hi[node, 0], hi[node, 1],
                     hi[node, 2])
        # a leaf: too few triangles, too deep, no axis to split, or (small enough and) no
        # split pays for the extra node
        if axis < 0 or (size <= MAX_LEAF and cost + TRAVERSAL * area >= area * size):
            first[node] = start
            count[node] = size
            continue
        scale = BINS / (chi[axis] - clo[axis])
        mid = start
        for i in range(start, end):  # partition: bins below `split` first
            t = order[i]
            if min(BINS - 1, int((centroid[t, axis] - clo[axis]) * scale)) < split:
                order[i], order[mid] = order[mid], t
                mid += 1
        first[node] = used
        count[node] = 0
        stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3] = used, start, mid, depth + 1
        stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = used + 1, mid, end
        stack[top + 1, 3] = depth + 1
        top += 2
        used += 2
    return used


def build(vertices: np.ndarray, faces: np.ndarray) -> BVH:
    """The tree over triangles `faces` (m, 3) of `vertices` (n, 3); m may be 0."""
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
    m = len(faces)
    corners = vertices[faces] if m else np.zeros((0, 3, 3))  # (m, 3 corners, 3)
    tri_lo, tri_hi = corners.min(axis=1), corners.max(axis=1)
    centroid = corners.mean(axis=1)
    order = np.arange(m, dtype=np.int64)
    size = max(1, 2 * m)  # a binary tree with leaves of >= 1 triangle has < 2m nodes
    lo, hi = np.zeros((size, 3)), np.zeros((size, 3))
    first, count = np.zeros(size, np.int32), np.zeros(size, np.int32)
    used = _build(tri_lo, tri_hi, centroid, order, lo, hi, first, count) if m else 1
    tree = corners[order]
    extent = float(np.linalg.norm(tri_hi.max(axis=0) - tri_lo.min(axis=0))) if m else 0.0
    return BVH(lo[:used], hi[:used], first[:used], count[:used],
               np.ascontiguousarray(tree[:, 0]), np.ascontiguousarray(tree[:, 1] - tree[:, 0]),
               np.ascontiguousarray(tree[:, 2] - tree[:, 0]), extent)


@njit(cache=True, nogil=True, inline="always")
def _hits_box(lo, hi, node, ox, oy, oz, ix, iy, iz, t_max):
    """Whether the ray (origin o, inverse direction i) meets node's box within [0, t_max]."""
    t0 = (lo[node, 0] - ox) * ix
    t1 = (hi[node, 0] - ox) * ix
    near, far = min(t0, t1), max(t0, t1)
    t0 = (lo[node, 1] - oy) * iy
    t1 = (hi[node, 1] - oy) * iy
    near, far = max(near, min(t0, t1)), min(far, max(t0, t1))
    t0 = (lo[node, 2] - oz) * iz
    t1 = (hi[node, 2] - oz) * iz
    near, far = max(near, min(t0, t1)), min(far, max(t0, t1))
    return near <= far and far >= 0.0 and near <= t_max


@njit(cache=True, nogil=True)
def any_hit(lo, hi, first, count, v0, e1, e2, ox, oy, oz, dx, dy, dz, t_min, t_max, stack):
    """Whether the ray o + t d (d unit) meets a triangle, either side, for t in
    (t_min, t_max]. `stack` is scratch of STACK int32."""
    if v0.shape[0] == 0:
        return False
    big = 1e300
    ix = 1.0 / dx if dx != 0.0 else big
    iy = 1.0 / dy if dy != 0.0 else big
    iz = 1.0 / dz if dz != 0.0 else big
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        node = stack[top]
        if not _hits_box(lo, hi, node, ox, oy, oz, ix, iy, iz, t_max):
            continue
        c = count[node]
        if c == 0:
            stack[top] = first[node]
            stack[top + 1] = first[node] + 1
            top += 2
            continue
        for t in range(first[node], first[node] + c):
            # Moller-Trumbore: p = d x e2, det = e1 . p
            px = dy * e2[t, 2] - dz * e2[t, 1]
            py = dz * e2[t, 0] - dx * e2[t, 2]
            pz = dx * e2[t, 1] - dy * e2[t, 0]
            det = e1[t, 0] * px + e1[t, 1] * py + e1[t, 2] * pz
            if det == 0.0:
                continue
            inv = 1.0 / det
            sx, sy, sz = ox - v0[t, 0], oy - v0[t, 1], oz - v0[t, 2]
            u = (sx * px + sy * py + sz * pz) * inv
            if u < 0.0 or u > 1.0:
                continue
            qx = sy * e1[t, 2] - sz * e1[t, 1]
            qy = sz * e1[t, 0] - sx * e1[t, 2]
            qz = sx * e1[t, 1] - sy * e1[t, 0]
            v = (dx * qx + dy * qy + dz * qz) * inv
            if v < 0.0 or u + v > 1.0:
                continue
            dist = (e2[t, 0] * qx + e2[t, 1] * qy + e2[t, 2] * qz) * inv
            if t_min < dist <= t_max:
                return True
    return False
