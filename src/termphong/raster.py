"""The rasterizer: clip-space triangles in, a visibility buffer out (numba).

It follows OpenGL's rules so that its pixels match a real GL on the same triangles:
clipping against the near and far planes (and a guard band, so fixed point never overflows),
vertices snapped to 1/256 pixel, samples at pixel centres, a top-left fill rule decided with
exact integer edge functions, and a depth test LESS.

The rasterizer knows nothing about shading. Per pixel it keeps the nearest triangle and
that pixel's perspective-correct barycentric coordinates relative to the *original*
triangle (clipping included), so any shading model can be applied afterwards, once per
visible pixel ("deferred" shading: no work is wasted on hidden surfaces).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

SUBPIXEL = 256  # 8 sub-pixel bits, as llvmpipe
GUARD = 4.0  # guard band: clip |x|, |y| > GUARD * w, far outside any viewport
MAX_POLY = 12  # a triangle clipped by 6 planes has at most 9 vertices

# Clip planes as (a, b, c, d) with inside = a*x + b*y + c*z + d*w >= 0.
CLIP_PLANES = np.array(
    [
        [0.0, 0.0, 1.0, 1.0],  # near:   z >= -w
        [0.0, 0.0, -1.0, 1.0],  # far:    z <= w
        [1.0, 0.0, 0.0, GUARD],
        [-1.0, 0.0, 0.0, GUARD],
        [0.0, 1.0, 0.0, GUARD],
        [0.0, -1.0, 0.0, GUARD],
    ]
)


def new_buffers(width: int, height: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cleared depth (1.0, as glClearDepth), triangle ids (-1) and barycentrics."""
    depth = np.ones((height, width), dtype=np.float64)
    tri_id = np.full((height, width), -1, dtype=np.int32)
    bary = np.zeros((height, width, 2), dtype=np.float64)
    return depth, tri_id, bary


@njit(cache=True, nogil=True)
def _plane_distance(plane, v):
    return plane[0] * v[0] + plane[1] * v[1] + plane[2] * v[2] + plane[3] * v[3]


@njit(cache=True, nogil=True, error_model="numpy")
def _clip_polygon(poly, n, plane, out):
    """Sutherland-Hodgman against one plane; rows are [x, y, z, w, b0, b1, b2]."""
    m = 0
    for i in range(n):
        j = (i + 1) % n
        di = _plane_distance(plane, poly[i])
        dj = _plane_distance(plane, poly[j])
        if di >= 0.0:
            out[m, :] = poly[i, :]
            m += 1
        if (di >= 0.0) != (dj >= 0.0):
            t = di / (di - dj)
            for k in range(7):
                out[m, k] = poly[i, k] + t * (poly[j, k] - poly[i, k])
            m += 1
    return m


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _fill(sx, sy, sz, rw, bo, face, width, height, top_rule, depth, tri_id, bary):
    """Fill one screen-space triangle (already clipped) into the visibility buffer.

    sx, sy: snapped fixed-point positions (int64[3]); sz: window depth; rw: 1/w;
    bo: (3, 3) barycentrics of each vertex relative to the original triangle.
    """
    x0, y0, x1, y1, x2, y2 = sx[0], sy[0], sx[1], sy[1], sx[2], sy[2]
    area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    if area == 0:
        return
    i1, i2 = 1, 2
    if area < 0:  # make the winding positive so "inside" means all edges >= 0
        x1, y1, x2, y2 = x2, y2, x1, y1
        i1, i2 = 2, 1
        area = -area
    # Edge a->b; inside where (bx-ax)*(py-ay) - (by-ay)*(px-ax) > 0, or == 0 on a top-left edge.
    # Bias excludes the pixel centres lying exactly on edges that do not own them.
    ax = (x0, x1, x2)
    ay = (y0, y1, y2)
    bias0 = _edge_bias(x2 - x1, y2 - y1, top_rule)  # edge v1->v2, weight of v0
    bias1 = _edge_bias(x0 - x2, y0 - y2, top_rule)  # edge v2->v0, weight of v1
    bias2 = _edge_bias(x1 - x0, y1 - y0, top_rule)  # edge v0->v1, weight of v2
    half = SUBPIXEL // 2
    xmin = min(ax[0], min(ax[1], ax[2]))
    xmax = max(ax[0], max(ax[1], ax[2]))
    ymin = min(ay[0], min(ay[1], ay[2]))
    ymax = max(ay[0], max(ay[1], ay[2]))
    c0 = max(0, -((half - xmin) // SUBPIXEL))  # ceil((xmin - half) / SUBPIXEL)
    c1 = min(width - 1, (xmax - half) // SUBPIXEL)
    r0 = max(0, -((half - ymin) // SUBPIXEL))
    r1 = min(height - 1, (ymax - half) // SUBPIXEL)
    if c0 > c1 or r0 > r1:
        return
    inv_area = 1.0 / area
    z0, z1, z2 = sz[0], sz[i1], sz[i2]
    q0, q1, q2 = rw[0], rw[i1], rw[i2]
    for r in range(r0, r1 + 1):
        py = r * SUBPIXEL + half
        px = c0 * SUBPIXEL + half
        e0 = (x2 - x1) * (py - y1) - (y2 - y1) * (px - x1)
        e1 = (x0 - x2) * (py - y2) - (y0 - y2) * (px - x2)
        e2 = (x1 - x0) * (py - y0) - (y1 - y0) * (px - x0)
        d0 = -(y2 - y1) * SUBPIXEL
        d1 = -(y0 - y2) * SUBPIXEL
        d2 = -(y1 - y0) * SUBPIXEL
        for c in range(c0, c1 + 1):
            if e0 + bias0 >= 0 and e1 + bias1 >= 0 and e2 + bias2 >= 0:
                l0 = e0 * inv_area
                l1 = e1 * inv_area
                l2 = e2 * inv_area
                z = l0 * z0 + l1 * z1 + l2 * z2
                if z < depth[r, c]:
                    depth[r, c] = z
                    tri_id[r, c] = face
                    p0 = l0 * q0
                    p1 = l1 * q1
                    p2 = l2 * q2
                    s = 1.0 / (p0 + p1 + p2)
                    p0 *= s
                    p1 *= s
                    p2 *= s
                    bary[r, c, 0] = p0 * bo[0, 1] + p1 * bo[i1, 1] + p2 * bo[i2, 1]
                    bary[r, c, 1] = p0 * bo[0, 2] + p1 * bo[i1, 2] + p2 * bo[i2, 2]
            e0 += d0
            e1 += d1
            e2 += d2


@njit(cache=True, nogil=True)
def _edge_bias(dx, dy, top_rule):
    """0 if the edge owns pixel centres exactly on it (top-left rule), else -1."""
    if dy < 0:  # a left edge (interior to its right, y pointing down)
        return 0
    if dy == 0 and ((dx > 0) if top_rule else (dx < 0)):
        return 0
    return -1


@njit(cache=True, nogil=True)
def _outcodes(clip):
    """Bit p set where vertex i is outside clip plane p (NaN counts as outside)."""
    codes = np.zeros(clip.shape[0], dtype=np.int32)
    for i in range(clip.shape[0]):
        c = 0
        for p in range(CLIP_PLANES.shape[0]):
            d = (CLIP_PLANES[p, 0] * clip[i, 0] + CLIP_PLANES[p, 1] * clip[i, 1]
                 + CLIP_PLANES[p, 2] * clip[i, 2] + CLIP_PLANES[p, 3] * clip[i, 3])
            if not d >= 0.0:
                c |= 1 << p
        codes[i] = c
    return codes


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _emit(poly, idx, k, width, height, sx, sy, sz, rw, bo):
    """Project polygon vertex `idx` to snapped screen coordinates as triangle corner `k`."""
    inv_w = 1.0 / poly[idx, 3]
    xs = (poly[idx, 0] * inv_w * 0.5 + 0.5) * width
    ys = (0.5 - poly[idx, 1] * inv_w * 0.5) * height
    sx[k] = np.int64(math.floor(xs * SUBPIXEL + 0.5))  # round to the nearest 1/256 pixel
    sy[k] = np.int64(math.floor(ys * SUBPIXEL + 0.5))
    sz[k] = poly[idx, 2] * inv_w * 0.5 + 0.5
    rw[k] = inv_w
    bo[k, 0] = poly[idx, 4]
    bo[k, 1] = poly[idx, 5]
    bo[k, 2] = poly[idx, 6]


@njit(cache=True, nogil=True, error_model="numpy")
def rasterize(clip, faces, width, height, top_rule, depth, tri_id, bary):
    """Rasterize every face of `clip` (n, 4) into the buffers from `new_buffers`."""
    codes = _outcodes(clip)
    poly = np.empty((MAX_POLY, 7))
    tmp = np.empty((MAX_POLY, 7))
    sx = np.empty(3, dtype=np.int64)
    sy = np.empty(3, dtype=np.int64)
    sz = np.empty(3)
    rw = np.empty(3)
    bo = np.empty((3, 3))
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        if codes[a] & codes[b] & codes[c]:
            continue  # wholly outside one plane
        for k in range(3):
            i = faces[f, k]
            for j in range(4):
                poly[k, j] = clip[i, j]
            poly[k, 4] = 1.0 if k == 0 else 0.0
            poly[k, 5] = 1.0 if k == 1 else 0.0
            poly[k, 6] = 1.0 if k == 2 else 0.0
        n = 3
        if codes[a] | codes[b] | codes[c]:  # crosses a plane: clip (the rare, slow path)
            for p in range(CLIP_PLANES.shape[0]):
                n = _clip_polygon(poly, n, CLIP_PLANES[p], tmp)
                poly[:n, :] = tmp[:n, :]
                if n < 3:
                    break
        # Fan-triangulate the (convex) clipped polygon; an unclipped triangle is one fan.
        for t in range(1, n - 1):
            _emit(poly, 0, 0, width, height, sx, sy, sz, rw, bo)
            _emit(poly, t, 1, width, height, sx, sy, sz, rw, bo)
            _emit(poly, t + 1, 2, width, height, sx, sy, sz, rw, bo)
            _fill(sx, sy, sz, rw, bo, f, width, height, top_rule, depth, tri_id, bary)


@njit(cache=True, nogil=True, error_model="numpy")
def face_normals(positions, normals, faces, out):
    """Unit geometric normals, flipped to agree with the sum of the vertex normals."""
    for f in range(faces.shape[0]):
        i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
        ux = positions[i1, 0] - positions[i0, 0]
        uy = positions[i1, 1] - positions[i0, 1]
        uz = positions[i1, 2] - positions[i0, 2]
        vx = positions[i2, 0] - positions[i0, 0]
        vy = positions[i2, 1] - positions[i0, 1]
        vz = positions[i2, 2] - positions[i0, 2]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        if length > 0.0:
            nx, ny, nz = nx / length, ny / length, nz / length
        agree = 0.0
        for k in range(3):
            i = faces[f, k]
            agree += nx * normals[i, 0] + ny * normals[i, 1] + nz * normals[i, 2]
        s = -1.0 if agree < 0.0 else 1.0
        out[f, 0], out[f, 1], out[f, 2] = s * nx, s * ny, s * nz


@njit(cache=True, nogil=True, error_model="numpy")
def resolve_faces(tri_id, face_colors, background, out):
    """Flat stage: each pixel takes its triangle's colour."""
    h, w = tri_id.shape
    for y in range(h):
        for x in range(w):
            t = tri_id[y, x]
            for k in range(3):
                out[y, x, k] = background[k] if t < 0 else face_colors[t, k]


@njit(cache=True, nogil=True, error_model="numpy")
def resolve_vertices(tri_id, bary, faces, vertex_colors, background, out):
    """Vertex stage: the vertex colours, interpolated perspective-correctly."""
    h, w = tri_id.shape
    for y in range(h):
        for x in range(w):
            t = tri_id[y, x]
            if t < 0:
                for k in range(3):
                    out[y, x, k] = background[k]
                continue
            b1 = bary[y, x, 0]
            b2 = bary[y, x, 1]
            b0 = 1.0 - b1 - b2
            i0, i1, i2 = faces[t, 0], faces[t, 1], faces[t, 2]
            for k in range(3):
                out[y, x, k] = (b0 * vertex_colors[i0, k] + b1 * vertex_colors[i1, k]
                                + b2 * vertex_colors[i2, k])
