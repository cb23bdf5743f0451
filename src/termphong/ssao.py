"""Screen-space ambient occlusion: how open the hemisphere above each pixel is, from the
view-space position and normal buffers alone.

Each covered pixel p with normal n sends `samples` points into its hemisphere: directions
cosine-weighted about n (a Vogel spiral on the unit disk lifted to the hemisphere, so every
sample weighs the same and an open point is exactly 1), each at its own distance up to `radius`.
A point is occluded when it lies behind the surface seen at the pixel it projects to; that
surface is taken as the plane through its position with its normal, so a flat surface never
occludes itself at any angle and no depth-dependent bias has to hide acne on planes. An
occluder nearer the camera than p by more than `radius` fades out by twice `radius` (the range
check against halos). The spiral is turned by one of PATTERN**2 angles in an interleaved
PATTERN x PATTERN tile, and a PATTERN x PATTERN blur that skips neighbours off p's plane or
facing elsewhere averages the tile's angles back together without crossing depth edges.

Both passes run in numba over row bands on the frame's threads; every pixel is computed by
the same arithmetic whichever band holds it, so the result does not depend on the count.
See docs/ssao.md for what it misses.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from termphong import threads

PATTERN = 4
"""The kernel rotates over a PATTERN x PATTERN tile of pixels; the blur is that size."""
MAX_SAMPLES = 1024
STEPS = 4
"""Points tested along each direction."""
BAND_PIXELS = 4096
"""Fewest pixels in a row band: the occlusion costs far more per pixel than the raster."""
HALF_ABOVE = 320 * 240
"""Frames of more pixels sample the occlusion on every other row and column and upsample it
within surfaces: a quarter of the work where the blur already spans several pixels."""
NEAREST = 0.05
"""The nearest sample, as a fraction of `radius`: nearer ones test little but the surface."""
BIAS = 1e-4
"""Tolerance of the behind-the-surface test, as a fraction of the sample's depth."""
BLUR_PLANE = 0.02
"""The blur keeps a neighbour within this fraction of p's depth of p's tangent plane..."""
BLUR_NORMAL = 0.8
"""...and whose normal has at least this cosine with p's."""

_FAR = np.float32(3e38)  # the plane offset of an uncovered pixel: nothing is ever behind it


def _bayer(n: int) -> np.ndarray:
    """The n x n ordered-dither matrix (n a power of 2): neighbours get far-apart indices."""
    m = np.zeros((1, 1), dtype=np.int64)
    while m.shape[0] < n:
        m = np.block([[4 * m, 4 * m + 2], [4 * m + 3, 4 * m + 1]])
    return m


def _radical_inverse(i: int) -> float:
    """Van der Corput in base 2: the sample distances, uncorrelated with the spiral's angle."""
    x, f = 0.0, 0.5
    while i:
        x += f * (i & 1)
        i >>= 1
        f *= 0.5
    return x


@functools.lru_cache(maxsize=16)
def kernels(directions: int) -> np.ndarray:
    """(PATTERN**2, directions, 4) tangent-space unit directions and the first step's distance
    fraction, one kernel per tile cell: the spiral turned by the cell's angle, its distances
    shifted by the cell's fraction, so the tile together holds PATTERN**2 times as many."""
    cells = PATTERN * PATTERN
    golden = math.pi * (3.0 - math.sqrt(5.0))
    out = np.empty((cells, directions, 4))
    for c in range(cells):
        turn = 2.0 * math.pi * c / cells
        for i in range(directions):
            r2 = (i + 0.5) / directions  # equal-area rings: cosine-weighted once lifted
            phi = i * golden + turn
            r = math.sqrt(r2)
            u = (_radical_inverse(i) + c / cells) % 1.0
            out[c, i] = (r * math.cos(phi), r * math.sin(phi), math.sqrt(1.0 - r2),
                         u + 0.5 / (directions * cells))
    return out


def _check(position, normal, covered, proj, radius, samples, out) -> tuple[int, int]:
    """The frame size; ValueError with a one-line message on anything ssao cannot use."""
    position, normal, covered = np.asarray(position), np.asarray(normal), np.asarray(covered)
    if position.ndim != 3 or position.shape[2] != 3:
        raise ValueError(f"ssao: position must be (H, W, 3), not {position.shape}")
    h, w = position.shape[:2]
    if normal.shape != position.shape:
        raise ValueError(f"ssao: normal is {normal.shape}, position is {position.shape}")
    if covered.shape != (h, w):
        raise ValueError(f"ssao: covered must be {(h, w)}, not {covered.shape}")
    if np.shape(proj) != (4, 4):
        raise ValueError(f"ssao: proj must be 4x4, not {np.shape(proj)}")
    if not (isinstance(samples, int | np.integer) and 1 <= samples <= MAX_SAMPLES):
        raise ValueError(f"ssao: samples must be a whole number 1..{MAX_SAMPLES}, not {samples!r}")
    if not (isinstance(radius, int | float | np.number) and math.isfinite(radius) and radius > 0):
        raise ValueError(f"ssao: radius must be a finite number > 0, not {radius!r}")
    if out is not None and (not isinstance(out, np.ndarray) or out.shape != (h, w)
                            or out.dtype != np.float32):
        raise ValueError(f"ssao: out must be a float32 array of shape {(h, w)}")
    return h, w


def ssao(position, normal, covered, proj, radius: float, samples: int,
         out: np.ndarray | None = None) -> np.ndarray:
    """(H, W) float32 ambient occlusion in [0, 1] (1 = open; 1 where not covered) from
    view-space position and unit normal buffers, the coverage mask and the projection that
    made them; `radius` in view units, `samples` 1..MAX_SAMPLES per pixel."""
    h, w = _check(position, normal, covered, proj, radius, samples, out)
    if out is None:
        out = np.empty((h, w), dtype=np.float32)
    position = np.ascontiguousarray(position, dtype=np.float64)
    normal = np.ascontiguousarray(normal, dtype=np.float64)
    covered = np.ascontiguousarray(covered, dtype=np.bool_)
    proj = np.ascontiguousarray(proj, dtype=np.float64)
    surface = np.empty((h, w, 8), dtype=np.float32)
    plane = np.empty((h, w, 4), dtype=np.float32)
    steps = min(STEPS, int(samples))
    offsets = kernels(int(samples) // steps)
    step = 2 if h * w > HALF_ABOVE else 1  # the grid the occlusion is sampled on
    lh, lw = -(-h // step), -(-w // step)
    raw = np.empty((lh, lw), dtype=np.float32)
    low = out if step == 1 else np.empty((lh, lw), dtype=np.float32)
    n = threads.count()

    def bands(rows: int, cols: int) -> list[tuple[int, int]]:
        count = min(threads.pieces(rows * cols, BAND_PIXELS, n), rows)
        return [threads.bounds(rows, count, i) for i in range(count)]

    full, grid = bands(h, w), bands(lh, lw)
    passes = [
        (full, lambda y0, y1: pack_surface(position, normal, covered, y0, y1, surface, plane)),
        (grid, lambda y0, y1: occlude_rows(surface, plane, covered, proj, float(radius), offsets,
                                           steps, step, y0, y1, raw)),
        (grid, lambda y0, y1: blur_rows(raw, surface, covered, step, y0, y1, low)),
    ]
    if step > 1:
        passes.append((full, lambda y0, y1: upsample_rows(low, surface, plane, covered, proj,
                                                          float(radius), offsets, steps, y0, y1,
                                                          out)))
    for rows, task in passes:  # each pass reads rows the previous one wrote
        threads.run(lambda i, rows=rows, task=task: task(*rows[i]), len(rows), n)
    return out


@njit(cache=True, nogil=True)
def pack_surface(position, normal, covered, y0, y1, surface, plane):
    """Rows y0..y1 of the float32 records the passes read: `surface` position, normal and the
    offset d of the tangent plane n.x + d = 0 (an uncovered pixel: n = 0, d huge, never in
    front), and `plane`, its last four, the half that the occlusion's scattered reads need."""
    w = position.shape[1]
    for y in range(y0, y1):
        for x in range(w):
            if covered[y, x]:
                d = 0.0
                for k in range(3):
                    surface[y, x, k] = position[y, x, k]
                    surface[y, x, 3 + k] = normal[y, x, k]
                    d -= position[y, x, k] * normal[y, x, k]
                surface[y, x, 6] = d
            else:
                for k in range(6):
                    surface[y, x, k] = 0.0
                surface[y, x, 6] = _FAR
            surface[y, x, 7] = 0.0
            for k in range(4):
                plane[y, x, k] = surface[y, x, 3 + k]


@njit(cache=True, nogil=True)
def _tangents(nx, ny, nz):
    """An orthonormal tangent pair for unit n, continuous except at nz = -0 (Duff et al. 2017)."""
    s = 1.0 if nz >= 0.0 else -1.0
    a = -1.0 / (s + nz)
    b = nx * ny * a
    return (1.0 + s * nx * nx * a, s * b, -s * nx), (b, s + ny * ny * a, -ny)


@njit(cache=True, nogil=True)
def occlude_rows(surface, plane, covered, proj, radius, offsets, steps, step, y0, y1, raw):
    """Rows y0..y1 of the unblurred occlusion on the grid of every `step`-th pixel."""
    for y in range(y0, y1):
        for x in range(raw.shape[1]):
            raw[y, x] = _occlusion(surface, plane, covered, proj, radius, offsets, steps,
                                   y * step, x * step, (y % PATTERN) * PATTERN + x % PATTERN)


@njit(cache=True, nogil=True)
def _occlusion(surface, plane, covered, proj, radius, offsets, steps, y, x, cell):
    """1 minus the weighted share of pixel (y, x)'s directions along which one of `steps`
    points lies behind the scene, with the kernel of tile cell `cell`. A point's clip
    coordinates are p's plus its distance times the direction's (projection is linear), so
    each step costs one division."""
    if not covered[y, x]:
        return 1.0
    h, w = covered.shape
    directions = offsets.shape[1]
    half_w, half_h = 0.5 * w, 0.5 * h
    reach = 1.0 / radius
    stride = (1.0 - NEAREST) / steps
    px, py, pz = float(surface[y, x, 0]), float(surface[y, x, 1]), float(surface[y, x, 2])
    nx, ny, nz = float(surface[y, x, 3]), float(surface[y, x, 4]), float(surface[y, x, 5])
    t, b = _tangents(nx, ny, nz)
    # p in clip space, x and y pre-scaled to pixels: pixel = clip / w + half (y down)
    pw = proj[3, 0] * px + proj[3, 1] * py + proj[3, 2] * pz + proj[3, 3]
    pcx = half_w * (proj[0, 0] * px + proj[0, 1] * py + proj[0, 2] * pz + proj[0, 3])
    pcy = -half_h * (proj[1, 0] * px + proj[1, 1] * py + proj[1, 2] * pz + proj[1, 3])
    hidden = 0.0
    for i in range(directions):  # indices, not row views: a view costs a reference count
        u, v, k = offsets[cell, i, 0], offsets[cell, i, 1], offsets[cell, i, 2]
        dx = radius * (u * t[0] + v * b[0] + k * nx)
        dy = radius * (u * t[1] + v * b[1] + k * ny)
        dz = radius * (u * t[2] + v * b[2] + k * nz)
        dw = proj[3, 0] * dx + proj[3, 1] * dy + proj[3, 2] * dz
        dcx = half_w * (proj[0, 0] * dx + proj[0, 1] * dy + proj[0, 2] * dz)
        dcy = -half_h * (proj[1, 0] * dx + proj[1, 1] * dy + proj[1, 2] * dz)
        f = NEAREST + stride * offsets[cell, i, 3]
        for _ in range(steps):
            cw = pw + f * dw
            if cw <= 0.0:
                break  # behind the camera: nothing seen there
            inv = 1.0 / cw
            fx = (pcx + f * dcx) * inv + half_w  # the raster's mapping: row 0 on top
            fy = (pcy + f * dcy) * inv + half_h
            if not (0.0 <= fx < w and 0.0 <= fy < h):
                break  # off screen: unknown, counted open
            qy, qx = int(fy), int(fx)
            sx, sy, sz = px + f * dx, py + f * dy, pz + f * dz
            behind = (plane[qy, qx, 0] * sx + plane[qy, qx, 1] * sy
                      + plane[qy, qx, 2] * sz + plane[qy, qx, 3])
            f += stride
            if behind >= BIAS * sz:  # sz < 0: the tolerance grows with depth
                continue
            nearer = (surface[qy, qx, 2] - pz) * reach  # the occluder's lead, in radii
            if nearer <= 2.0:
                hidden += 1.0 if nearer <= 1.0 else 2.0 - nearer
                break
    return 1.0 - hidden / directions


@njit(cache=True, nogil=True)
def _same_surface(surface, y, x, j, i):
    """Whether pixel (j, i) lies near pixel (y, x)'s tangent plane and faces its way: what the
    blur and the upsampling may average, so that no value crosses a depth or crease edge."""
    off = (surface[y, x, 3] * surface[j, i, 0] + surface[y, x, 4] * surface[j, i, 1]
           + surface[y, x, 5] * surface[j, i, 2] + surface[y, x, 6])
    facing = (surface[y, x, 3] * surface[j, i, 3] + surface[y, x, 4] * surface[j, i, 4]
              + surface[y, x, 5] * surface[j, i, 5])
    return abs(off) <= BLUR_PLANE * abs(surface[y, x, 2]) and facing >= BLUR_NORMAL


@njit(cache=True, nogil=True)
def blur_rows(raw, surface, covered, step, y0, y1, out):
    """Rows y0..y1 of the PATTERN x PATTERN average of `raw` (on the grid of every `step`-th
    pixel) over the neighbours on the centre's surface: one of each kernel angle on open
    ground, fewer across an edge, where no value from the other side leaks in."""
    h, w = raw.shape
    lo = PATTERN // 2 - 1  # the window is x - lo .. x - lo + PATTERN - 1
    for y in range(y0, y1):
        for x in range(w):
            cy, cx = y * step, x * step
            if not covered[cy, cx]:
                out[y, x] = 1.0
                continue
            total = 0.0
            weight = 0.0
            for j in range(max(0, y - lo), min(h, y - lo + PATTERN)):
                for i in range(max(0, x - lo), min(w, x - lo + PATTERN)):
                    if covered[j * step, i * step] and _same_surface(surface, cy, cx,
                                                                     j * step, i * step):
                        total += raw[j, i]
                        weight += 1.0
            out[y, x] = total / weight  # the centre always counts


@njit(cache=True, nogil=True)
def upsample_rows(low, surface, plane, covered, proj, radius, offsets, steps, y0, y1, out):
    """Rows y0..y1 of the frame from the half-resolution `low` (grid pixel (Y, X) is frame
    pixel (2Y, 2X)): the mean of the up to 2 x 2 nearest grid pixels on the same surface, or,
    where none is (a thin or edge pixel), the pixel's own unblurred occlusion."""
    lh, lw = low.shape
    for y in range(y0, y1):
        for x in range(out.shape[1]):
            if not covered[y, x]:
                out[y, x] = 1.0
                continue
            total = 0.0
            weight = 0.0
            for j in range(y // 2, min(lh, (y + 1) // 2 + 1)):
                for i in range(x // 2, min(lw, (x + 1) // 2 + 1)):
                    if covered[2 * j, 2 * i] and _same_surface(surface, y, x, 2 * j, 2 * i):
                        total += low[j, i]
                        weight += 1.0
            if weight > 0.0:
                out[y, x] = total / weight
            else:
                out[y, x] = _occlusion(surface, plane, covered, proj, radius, offsets, steps,
                                       y, x, (y % PATTERN) * PATTERN + x % PATTERN)
