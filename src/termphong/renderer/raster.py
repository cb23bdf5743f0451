"""The rasterizer: clip-space triangles in, a visibility buffer out (numba).

It follows OpenGL's rules (docs/lighting.md, "Rasterization") so its pixels match a real GL on
the same triangles, and knows nothing about shading: per pixel it keeps the nearest triangle and
its perspective-correct barycentrics, so any model shades afterwards, once per visible pixel.
Its stages, which threads share without changing a bit: docs/design.md, "How a frame is drawn".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from termphong.util.threads import balanced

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


WIDE = 8  # columns from which a row's span is solved for instead of tested pixel by pixel
MAX_FANS = MAX_POLY - 2  # triangles a clipped polygon fans into, at most
# Per-triangle records, one row each, written by the setup pass and read by every band:
# int32 [x0, y0, x1, y1, x2, y2, bias0, bias1, bias2, c0, c1, r0, r1, kind] (positive winding,
# fixed point; the pixel box c0..c1 x r0..r1), floats [1/area, z0, z1, z2, 1/w0, 1/w1, 1/w2].
# The original triangle's barycentrics (b1, b2) at the three corners are (0, 0), (1, 0), (0, 1)
# for a triangle that was not clipped, the last two swapped where its winding was turned
# (`kind` UNCLIPPED or TURNED); only a clipped one (CLIPPED) keeps them, in its row of the
# third array [b1 at each corner, b2 at each corner]. A mesh of many triangles is set up
# mostly by writing its records: 208 bytes a record took the 69k-triangle bunny 3.9 ms, these
# 112 bytes 2.8 ms (the 9k-triangle torus: 0.36 and 0.33 ms).
REC_INTS = 14
REC_FLOATS = 7
REC_CLIPPED = 6
UNCLIPPED, TURNED, CLIPPED = 0, 1, 2
# int32 fixed-point x and y bound a frame's side: limits.MAX_FRAME_SIDE, checked by the pipeline


def empty_buffers(width: int, height: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Depth, triangle ids and barycentrics, uncleared: `fill_band` clears its own rows."""
    depth = np.empty((height, width), dtype=np.float64)
    tri_id = np.empty((height, width), dtype=np.int32)
    bary = np.empty((height, width, 2), dtype=np.float64)
    return depth, tri_id, bary


def new_records(capacity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Room for `capacity` triangle records (integers, floats, a clipped triangle's
    barycentrics, face index)."""
    return (np.empty((capacity, REC_INTS), np.int32), np.empty((capacity, REC_FLOATS)),
            np.empty((capacity, REC_CLIPPED)), np.empty(capacity, np.int32))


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
def _setup(v0, v1, v2, face, width, height, top_rule, rec_i, rec_f, rec_g, rec_face, slot,
           clipped):
    """Set up one screen-space triangle (already clipped) as record `slot`; False if it
    covers no pixel centre's box (zero area, or off screen). Each corner is `_project`'s
    (x, y, z, 1/w, b1, b2): snapped fixed-point position, window depth, and barycentrics
    relative to the original triangle."""
    x0, y0, x1, y1, x2, y2 = v0[0], v0[1], v1[0], v1[1], v2[0], v2[1]
    area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    if area == 0:
        return False
    turned = area < 0
    if turned:  # make the winding positive so "inside" means all edges >= 0
        x1, y1, x2, y2 = x2, y2, x1, y1
        v1, v2 = v2, v1
        area = -area
    half = SUBPIXEL // 2
    xmin = min(x0, min(x1, x2))
    xmax = max(x0, max(x1, x2))
    ymin = min(y0, min(y1, y2))
    ymax = max(y0, max(y1, y2))
    c0 = max(0, -((half - xmin) // SUBPIXEL))  # ceil((xmin - half) / SUBPIXEL)
    c1 = min(width - 1, (xmax - half) // SUBPIXEL)
    r0 = max(0, -((half - ymin) // SUBPIXEL))
    r1 = min(height - 1, (ymax - half) // SUBPIXEL)
    if c0 > c1 or r0 > r1:
        return False
    ri = (x0, y0, x1, y1, x2, y2,
          # Edge a->b; inside where (bx-ax)*(py-ay) - (by-ay)*(px-ax) > 0, or == 0 on a
          # top-left edge. Bias excludes the pixel centres exactly on edges not owning them.
          _edge_bias(x2 - x1, y2 - y1, top_rule),  # edge v1->v2, weight of v0
          _edge_bias(x0 - x2, y0 - y2, top_rule),  # edge v2->v0, weight of v1
          _edge_bias(x1 - x0, y1 - y0, top_rule),  # edge v0->v1, weight of v2
          c0, c1, r0, r1, CLIPPED if clipped else (TURNED if turned else UNCLIPPED))
    rf = (1.0 / area, v0[2], v1[2], v2[2], v0[3], v1[3], v2[3])
    # Element by element: a row view would cost an atomic reference count per triangle.
    for k in range(REC_INTS):
        rec_i[slot, k] = ri[k]
    for k in range(REC_FLOATS):
        rec_f[slot, k] = rf[k]
    if clipped:
        rg = (v0[4], v1[4], v2[4], v0[5], v1[5], v2[5])
        for k in range(REC_CLIPPED):
            rec_g[slot, k] = rg[k]
    rec_face[slot] = face
    return True


@njit(cache=True, nogil=True, inline="always")
def _span(e, d, bias, c0, c1):
    """Narrow [c0, c1] to the columns where e + (c - c0) * d + bias >= 0 (exact integers)."""
    if d == 0:
        return (c0, c1) if e + bias >= 0 else (c1 + 1, c1)
    if d > 0:
        return max(c0, c0 - ((e + bias) // d)), c1  # c - c0 >= ceil(-(e + bias) / d)
    return c0, min(c1, c0 + (e + bias) // (-d))  # c - c0 <= floor((e + bias) / -d)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _fill_rows(rec_i, rec_f, rec_g, t, face, ra, rb, y0, depth, tri_id, bary):
    """Fill rows ra..rb of record t into a band whose first row is frame row y0."""
    x0, y0_, x1, y1 = np.int64(rec_i[t, 0]), np.int64(rec_i[t, 1]), np.int64(rec_i[t, 2]), \
        np.int64(rec_i[t, 3])
    x2, y2 = np.int64(rec_i[t, 4]), np.int64(rec_i[t, 5])
    bias0, bias1, bias2 = np.int64(rec_i[t, 6]), np.int64(rec_i[t, 7]), np.int64(rec_i[t, 8])
    c0, c1 = np.int64(rec_i[t, 9]), np.int64(rec_i[t, 10])
    kind = rec_i[t, 13]
    inv_area = rec_f[t, 0]
    z0, z1, z2 = rec_f[t, 1], rec_f[t, 2], rec_f[t, 3]
    q0, q1, q2 = rec_f[t, 4], rec_f[t, 5], rec_f[t, 6]
    if kind == CLIPPED:
        a1, a2, a3 = rec_g[t, 0], rec_g[t, 1], rec_g[t, 2]
        g1, g2, g3 = rec_g[t, 3], rec_g[t, 4], rec_g[t, 5]
    else:  # the corners' own barycentrics, the same values a clipped record holds
        turned = kind == TURNED
        a1, a2, a3 = 0.0, 0.0 if turned else 1.0, 1.0 if turned else 0.0
        g1, g2, g3 = 0.0, 1.0 if turned else 0.0, 0.0 if turned else 1.0
    half = SUBPIXEL // 2
    d0 = -(y2 - y1) * SUBPIXEL
    d1 = -(y0_ - y2) * SUBPIXEL
    d2 = -(y1 - y0_) * SUBPIXEL
    px = c0 * SUBPIXEL + half
    wide = c1 - c0 >= WIDE  # three divisions per row pay off only on a wide row
    for r in range(ra, rb + 1):
        py = r * SUBPIXEL + half
        e0 = (x2 - x1) * (py - y1) - (y2 - y1) * (px - x1)
        e1 = (x0 - x2) * (py - y2) - (y0_ - y2) * (px - x2)
        e2 = (x1 - x0) * (py - y0_) - (y1 - y0_) * (px - x0)
        lo, hi = c0, c1
        if wide:  # only the columns inside all three edges (the same ones a test admits)
            lo, hi = _span(e0, d0, bias0, c0, c1)
            lo1, hi1 = _span(e1, d1, bias1, c0, c1)
            lo2, hi2 = _span(e2, d2, bias2, c0, c1)
            lo = max(lo, max(lo1, lo2))
            hi = min(hi, min(hi1, hi2))
            e0 += (lo - c0) * d0
            e1 += (lo - c0) * d1
            e2 += (lo - c0) * d2
        row = r - y0
        for c in range(lo, hi + 1):
            if not wide and (e0 + bias0 < 0 or e1 + bias1 < 0 or e2 + bias2 < 0):
                e0 += d0
                e1 += d1
                e2 += d2
                continue
            l0 = e0 * inv_area
            l1 = e1 * inv_area
            l2 = e2 * inv_area
            z = l0 * z0 + l1 * z1 + l2 * z2
            if z < depth[row, c]:
                depth[row, c] = z
                tri_id[row, c] = face
                p0 = l0 * q0
                p1 = l1 * q1
                p2 = l2 * q2
                s = 1.0 / (p0 + p1 + p2)
                p0 *= s
                p1 *= s
                p2 *= s
                bary[row, c, 0] = p0 * a1 + p1 * a2 + p2 * a3
                bary[row, c, 1] = p0 * g1 + p1 * g2 + p2 * g3
            e0 += d0
            e1 += d1
            e2 += d2


@njit(cache=True, nogil=True, inline="always")
def _edge_bias(dx, dy, top_rule):
    """0 if the edge owns pixel centres exactly on it (top-left rule), else -1. A left edge
    (interior to its right, y pointing down) owns them, and a top edge. Computed without a
    branch: a mesh's edges point every way, in no order a branch predictor could learn."""
    top = (dx > 0) if top_rule else (dx < 0)
    return np.int64((dy < 0) | ((dy == 0) & top)) - 1


@njit(cache=True, nogil=True, error_model="numpy")
def to_clip(positions, mvp, v0, v1, clip, codes):
    """Vertices v0..v1-1 to clip space (mvp @ [x, y, z, 1]) and their outcodes: bit p set
    where the vertex is outside clip plane p (NaN counts as outside)."""
    for i in range(v0, v1):
        x, y, z = positions[i, 0], positions[i, 1], positions[i, 2]
        for k in range(4):
            clip[i, k] = mvp[k, 0] * x + mvp[k, 1] * y + mvp[k, 2] * z + mvp[k, 3]
        c = 0
        for p in range(CLIP_PLANES.shape[0]):
            d = (CLIP_PLANES[p, 0] * clip[i, 0] + CLIP_PLANES[p, 1] * clip[i, 1]
                 + CLIP_PLANES[p, 2] * clip[i, 2] + CLIP_PLANES[p, 3] * clip[i, 3])
            if not d >= 0.0:
                c |= 1 << p
        codes[i] = c


@njit(cache=True, nogil=True, error_model="numpy")
def project_vertices(clip, codes, v0, v1, width, height, xy, zq):
    """Vertices v0..v1-1 inside every clip plane to the screen, once each (`_project`): their
    snapped position `xy` and (window depth, 1/w) `zq`. A vertex is shared by about six
    triangles; projecting it per corner was most of a triangle's set-up."""
    for i in range(v0, v1):
        if codes[i] == 0:
            x, y, z, q, _, _ = _project(clip[i, 0], clip[i, 1], clip[i, 2], clip[i, 3], 0.0, 0.0,
                                        width, height)
            xy[i, 0], xy[i, 1], zq[i, 0], zq[i, 1] = x, y, z, q


@njit(cache=True, nogil=True)
def crossing_faces(codes, faces):
    """The faces partly outside a clip plane (and not wholly outside one): they need clipping."""
    n = 0
    out = np.empty(faces.shape[0], dtype=np.int64)
    for f in range(faces.shape[0]):
        a, b, c = codes[faces[f, 0]], codes[faces[f, 1]], codes[faces[f, 2]]
        if (a | b | c) and not (a & b & c):
            out[n] = f
            n += 1
    return out[:n]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _project(x, y, z, w, b1, b2, width, height):
    """A clip-space corner to (x, y) snapped to 1/256 pixel, window depth z, 1/w, and its
    barycentrics b1, b2 relative to the original triangle, carried along."""
    inv_w = 1.0 / w
    xs = (x * inv_w * 0.5 + 0.5) * width
    ys = (0.5 - y * inv_w * 0.5) * height
    return (np.int64(math.floor(xs * SUBPIXEL + 0.5)),  # round to the nearest 1/256 pixel
            np.int64(math.floor(ys * SUBPIXEL + 0.5)),
            z * inv_w * 0.5 + 0.5, inv_w, b1, b2)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _corner(poly, k, width, height):
    """`_project` of row k of a clipped polygon [x, y, z, w, b0, b1, b2]."""
    return _project(poly[k, 0], poly[k, 1], poly[k, 2], poly[k, 3], poly[k, 5], poly[k, 6],
                    width, height)


@njit(cache=True, nogil=True, error_model="numpy")
def setup_faces(xy, zq, codes, faces, f0, f1, width, height, top_rule, rec_i, rec_f, rec_g,
                rec_face, first, count):
    """Set up faces f0..f1-1 that need no clipping (their corners projected by
    `project_vertices`), face f as record f (count 1, or 0 when it is culled or covers
    nothing). Faces that cross a plane get count -1: `setup_clipped`."""
    for f in range(f0, f1):
        i, j, k = faces[f, 0], faces[f, 1], faces[f, 2]
        a, b, c = codes[i], codes[j], codes[k]
        first[f] = f
        if a & b & c:  # wholly outside one plane
            count[f] = 0
            continue
        if a | b | c:
            count[f] = -1
            continue
        v0 = (xy[i, 0], xy[i, 1], zq[i, 0], zq[i, 1], 0.0, 0.0)
        v1 = (xy[j, 0], xy[j, 1], zq[j, 0], zq[j, 1], 1.0, 0.0)
        v2 = (xy[k, 0], xy[k, 1], zq[k, 0], zq[k, 1], 0.0, 1.0)
        ok = _setup(v0, v1, v2, f, width, height, top_rule, rec_i, rec_f, rec_g, rec_face, f,
                    False)
        count[f] = 1 if ok else 0


@njit(cache=True, nogil=True, error_model="numpy")
def setup_clipped(clip, faces, crossing, base, width, height, top_rule, rec_i, rec_f, rec_g,
                  rec_face, first, count):
    """Clip each face in `crossing` and fan the polygon into records from `base` on
    (MAX_FANS slots per face, in the order OpenGL would draw them)."""
    poly = np.empty((MAX_POLY, 7))
    tmp = np.empty((MAX_POLY, 7))
    for j in range(crossing.shape[0]):
        f = crossing[j]
        for k in range(3):
            i = faces[f, k]
            for m in range(4):
                poly[k, m] = clip[i, m]
            poly[k, 4] = 1.0 if k == 0 else 0.0
            poly[k, 5] = 1.0 if k == 1 else 0.0
            poly[k, 6] = 1.0 if k == 2 else 0.0
        n = 3
        for p in range(CLIP_PLANES.shape[0]):
            n = _clip_polygon(poly, n, CLIP_PLANES[p], tmp)
            poly[:n, :] = tmp[:n, :]
            if n < 3:
                break
        slot = base + j * MAX_FANS
        first[f] = slot
        m = 0
        for t in range(1, n - 1):  # fan-triangulate the (convex) clipped polygon
            if _setup(_corner(poly, 0, width, height), _corner(poly, t, width, height),
                      _corner(poly, t + 1, width, height), f, width, height, top_rule,
                      rec_i, rec_f, rec_g, rec_face, slot + m, True):
                m += 1
        count[f] = m


# What a band costs to fill, in the units of `row_work`: clearing a pixel is one, a triangle's
# row costs its box's width plus a fixed set-up (three edge functions, the span solve).
ROW_SETUP = 8


@njit(cache=True, nogil=True)
def row_work(first, count, rec_i, width, height):
    """An estimate of each row's fill cost, from the records' pixel boxes: for `threads.balanced`
    to cut bands of equal work rather than equal height."""
    diff = np.zeros(height + 1)
    for f in range(first.shape[0]):
        for s in range(count[f]):
            r = first[f] + s
            cost = rec_i[r, 10] - rec_i[r, 9] + 1 + ROW_SETUP
            diff[rec_i[r, 11]] += cost
            diff[rec_i[r, 12] + 1] -= cost
    out = np.empty(height)
    run = 0.0
    for y in range(height):
        run += diff[y]
        out[y] = run + width
    return out


@njit(cache=True, nogil=True)
def band_of_rows(cuts):
    """The band each row falls in, for band bounds `cuts` [0, ..., height]."""
    band = np.empty(cuts[-1], dtype=np.int64)
    for b in range(cuts.shape[0] - 1):
        band[cuts[b]:cuts[b + 1]] = b
    return band


@njit(cache=True, nogil=True)
def bin_count(first, count, rec_i, f0, f1, band, out):
    """How many records of faces f0..f1-1 each band receives (`out`, one per band). Counted
    in a local array: pieces' rows of `out` may share a cache line."""
    n = np.zeros(out.shape[0], dtype=np.int64)
    for f in range(f0, f1):
        for s in range(count[f]):
            r = first[f] + s
            for b in range(band[rec_i[r, 11]], band[rec_i[r, 12]] + 1):
                n[b] += 1
    out[:] = n


@njit(cache=True, nogil=True)
def bin_place(first, count, rec_i, f0, f1, band, fill, items):
    """Write the records of faces f0..f1-1 into their bands' runs of `items`, from `fill` (one
    start per band) on: pieces placed at disjoint starts keep submission order in every band."""
    at = fill.copy()  # a local cursor: pieces' rows of `fill` may share a cache line
    for f in range(f0, f1):
        for s in range(count[f]):
            r = first[f] + s
            for b in range(band[rec_i[r, 11]], band[rec_i[r, 12]] + 1):
                items[at[b]] = r
                at[b] += 1


@njit(cache=True, nogil=True)
def bin_rows(first, count, rec_i, cuts):
    """Records per band (bounds `cuts`), in submission order: (starts[bands + 1], items) with
    band b's records at items[starts[b]:starts[b + 1]]. `bin_count` and `bin_place` in one."""
    bands = cuts.shape[0] - 1
    band = band_of_rows(cuts)
    starts = np.zeros(bands + 1, dtype=np.int64)
    bin_count(first, count, rec_i, 0, first.shape[0], band, starts[1:])
    for b in range(bands):
        starts[b + 1] += starts[b]
    items = np.empty(starts[bands], dtype=np.int64)
    bin_place(first, count, rec_i, 0, first.shape[0], band, starts[:bands], items)
    return starts, items


@njit(cache=True, nogil=True, error_model="numpy")
def fill_band(items, y0, depth, tri_id, bary, rec_i, rec_f, rec_g, rec_face, clear_bary=True):
    """Clear a band (views of the buffers from frame row y0 on), then fill its records in
    order: depth LESS keeps the first of equal depths, as OpenGL does. Without `clear_bary`
    the barycentrics of pixels no triangle covers keep what they held (no shading reads them
    there): at 1920x1080 clearing them is 33 MB written per frame, half the fill's clear."""
    rows = depth.shape[0]
    for r in range(rows):
        for c in range(depth.shape[1]):
            depth[r, c] = 1.0  # glClearDepth(1.0)
            tri_id[r, c] = -1
        if clear_bary:
            for c in range(depth.shape[1]):
                bary[r, c, 0] = 0.0
                bary[r, c, 1] = 0.0
    for j in range(items.shape[0]):
        t = items[j]
        ra = max(rec_i[t, 11], y0)
        rb = min(rec_i[t, 12], y0 + rows - 1)
        _fill_rows(rec_i, rec_f, rec_g, t, rec_face[t], ra, rb, y0, depth, tri_id, bary)


@njit(cache=True, nogil=True, error_model="numpy")
def binned(positions, mvp, faces, width, height, top_rule, bands, rec_i, rec_f, rec_g, rec_face,
           first, count):
    """Every stage above up to the fill, on the calling thread, in one call, for a frame cut
    into up to `bands` bands of about equal fill work: the records (in new arrays where
    clipping made more triangles than the scratch holds), the bands' row bounds `cuts`, and
    band b's records at items[starts[b]:starts[b + 1]]. For a small mesh one call costs less
    than sharing its set-up out: the pool's helper would take longer to wake than the work."""
    nv = positions.shape[0]
    nf = faces.shape[0]
    clip = np.empty((nv, 4))
    codes = np.empty(nv, dtype=np.int32)
    to_clip(positions, mvp, 0, nv, clip, codes)
    xy = np.empty((nv, 2), dtype=np.int64)
    zq = np.empty((nv, 2))
    project_vertices(clip, codes, 0, nv, width, height, xy, zq)
    crossing = crossing_faces(codes, faces)
    need = nf + MAX_FANS * crossing.shape[0]
    if rec_i.shape[0] < need:  # clipping made more triangles than the scratch holds
        rec_i = np.empty((need, REC_INTS), dtype=np.int32)
        rec_f = np.empty((need, REC_FLOATS))
        rec_g = np.empty((need, REC_CLIPPED))
        rec_face = np.empty(need, dtype=np.int32)
    setup_faces(xy, zq, codes, faces, 0, nf, width, height, top_rule, rec_i, rec_f, rec_g,
                rec_face, first, count)
    setup_clipped(clip, faces, crossing, nf, width, height, top_rule, rec_i, rec_f, rec_g,
                  rec_face, first, count)
    if bands > 1:
        cuts = balanced(row_work(first, count, rec_i, width, height), bands)
    else:
        cuts = np.array([0, height], dtype=np.int64)
    starts, items = bin_rows(first, count, rec_i, cuts)
    return rec_i, rec_f, rec_g, rec_face, cuts, starts, items


@njit(cache=True, nogil=True, error_model="numpy")
def rasterize(positions, mvp, faces, width, height, top_rule, depth, tri_id, bary, rec_i, rec_f,
              rec_g, rec_face, first, count, clear_bary=True):
    """Every stage above, on the calling thread, in one call: the same records, filled in the
    same order, as the pieces that threads run. One call releases and re-takes the GIL once
    per frame; a UI thread holding it can make each re-take wait its switch interval."""
    rec_i, rec_f, rec_g, rec_face, _, _, items = binned(positions, mvp, faces, width, height,
                                                        top_rule, 1, rec_i, rec_f, rec_g,
                                                        rec_face, first, count)
    fill_band(items, 0, depth, tri_id, bary, rec_i, rec_f, rec_g, rec_face, clear_bary)


@njit(cache=True, nogil=True, error_model="numpy")
def place(positions, normals, model, normal_matrix, out_positions, out_normals, v0, v1):
    """Vertices v0..v1-1 to world space: positions by `model` (4x4), normals by `normal_matrix`
    (3x3, the inverse transpose), made unit again (a zero normal stays zero)."""
    for i in range(v0, v1):
        x, y, z = positions[i, 0], positions[i, 1], positions[i, 2]
        for k in range(3):
            out_positions[i, k] = model[k, 0] * x + model[k, 1] * y + model[k, 2] * z + model[k, 3]
        a, b, c = normals[i, 0], normals[i, 1], normals[i, 2]
        nx = normal_matrix[0, 0] * a + normal_matrix[0, 1] * b + normal_matrix[0, 2] * c
        ny = normal_matrix[1, 0] * a + normal_matrix[1, 1] * b + normal_matrix[1, 2] * c
        nz = normal_matrix[2, 0] * a + normal_matrix[2, 1] * b + normal_matrix[2, 2] * c
        length = math.sqrt(nx * nx + ny * ny + nz * nz)
        if length > 0.0:
            nx, ny, nz = nx / length, ny / length, nz / length
        out_normals[i, 0], out_normals[i, 1], out_normals[i, 2] = nx, ny, nz


@njit(cache=True, nogil=True, error_model="numpy")
def face_normals(positions, normals, faces, out, f0, f1):
    """Unit geometric normals of faces f0..f1-1, flipped to agree with the sum of the vertex
    normals."""
    for f in range(f0, f1):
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


@njit(cache=True, nogil=True)
def coverage(tri_id, row_step, col_step):
    """Covered pixels per row, counted on every `col_step`-th column of every `row_step`-th row
    and scaled up (the rows between take their sampled row's count): a cheap estimate of where
    a shading pass's work lies, for `threads.balanced`."""
    h, w = tri_id.shape
    out = np.zeros(h)
    for y0 in range(0, h, row_step):
        n = 0
        for x in range(0, w, col_step):
            n += tri_id[y0, x] >= 0
        out[y0:min(h, y0 + row_step)] = n * col_step
    return out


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
