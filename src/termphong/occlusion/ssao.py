"""Screen-space ambient occlusion: how open the hemisphere above each pixel is, from the
view-space position and normal buffers alone, cheap enough for every frame of a live view.

docs/ssao.md says what it computes (directions marched against the planes of the surfaces seen,
a range check, a blur within surfaces, coarser grids on large frames), what it misses and what
it costs. The passes run over row bands; a pixel's arithmetic is the same in any band, so the
result does not depend on the thread count.
"""

from __future__ import annotations

import functools
import math
import threading

import numpy as np
from numba import njit

from termphong.scene.model import MAX_AO_SAMPLES
from termphong.util import threads

PATTERN = 4
"""The kernel rotates over a PATTERN x PATTERN tile of pixels; the blur is that size."""
STEPS = 4
"""Points tested along each direction."""
BAND_PIXELS = 4096
"""Fewest pixels in a row band of the cheap passes (packing, blur, upsampling)..."""
OCCLUDE_BAND_PIXELS = 1024
"""...and of the occlusion, the costly pass: small enough that a small frame's half grid
still splits over two threads."""
HALF_ABOVE = 160 * 100
"""Frames of more pixels sample the occlusion on every other row and column and upsample it
within surfaces: a quarter of the work where the blur already spans several pixels, for about
the same error (docs/ssao.md). Smaller frames stay whole: there 8 pixels of blur are a large
share of an object."""
QUARTER_ABOVE = 400 * 300
"""Frames of more pixels sample it on every fourth row and column, again for about the same
error and less time (docs/ssao.md). The grid keeps at least 100 x 75 samples."""
NEAREST = 0.05
"""The nearest sample, as a fraction of `radius`: nearer ones test little but the surface."""
BIAS = 1e-4
"""Tolerance of the behind-the-surface test, as a fraction of the sample's depth."""
RANGE = 1.5
"""The range check: an occluder nearer the camera than p by up to `radius` counts, fading out
to nothing at RANGE radii. Cut at one radius, a thick occluder whose near side is out of reach
counts for nothing; faded out to two, halos come back; docs/ssao.md has the figures."""
GRAZING = 0.1
"""An occluder seen this edge-on (the cosine of its normal with its view ray) is skipped."""
BLUR_PLANE = 0.02
"""The blur keeps a neighbour within this fraction of p's depth of p's tangent plane..."""
BLUR_NORMAL = 0.8
"""...and whose normal has at least this cosine with p's."""

_FAR = np.float32(3e38)  # the plane offset of an uncovered pixel: nothing is ever behind it
_IDENTITY = np.eye(4)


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
    order = _bayer(PATTERN).ravel() / cells  # each cell's share of a turn, spread out
    golden = math.pi * (3.0 - math.sqrt(5.0))
    out = np.empty((cells, directions, 4))
    for c in range(cells):
        turn = 2.0 * math.pi * order[c]
        for i in range(directions):
            r2 = (i + 0.5) / directions  # equal-area rings: cosine-weighted once lifted
            phi = i * golden + turn
            r = math.sqrt(r2)
            u = (_radical_inverse(i) + order[c]) % 1.0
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
    if not (isinstance(samples, int | np.integer) and 1 <= samples <= MAX_AO_SAMPLES):
        raise ValueError(f"ssao: samples must be a whole number 1..{MAX_AO_SAMPLES}, "
                         f"not {samples!r}")
    if not (isinstance(radius, int | float | np.number) and math.isfinite(radius) and radius > 0):
        raise ValueError(f"ssao: radius must be a finite number > 0, not {radius!r}")
    if out is not None and (not isinstance(out, np.ndarray) or out.shape != (h, w)
                            or out.dtype != np.float32):
        raise ValueError(f"ssao: out must be a float32 array of shape {(h, w)}")
    return h, w


_scratch = threading.local()  # per calling thread: two renders may run at once


def _buffers(h: int, w: int, step: int) -> tuple[np.ndarray, ...]:
    """The passes' scratch arrays, kept between calls of one size: fresh ones cost page
    faults that take longer than a small frame's blur."""
    key = (h, w, step)
    if getattr(_scratch, "key", None) != key:
        lh, lw = -(-h // step), -(-w // step)
        _scratch.buffers = (np.empty((h, w, 8), dtype=np.float32),  # position, normal, d
                            *(np.empty((lh, lw), dtype=np.float32) for _ in range(3)))
        _scratch.key = key
    return _scratch.buffers


def ssao(position, normal, covered, proj, radius: float, samples: int,
         out: np.ndarray | None = None, view: np.ndarray | None = None) -> np.ndarray:
    """(H, W) float32 ambient occlusion in [0, 1] (1 = open; 1 where not covered) from
    view-space position and unit normal buffers, the coverage mask and the projection that
    made them; `radius` in view units, `samples` 1..MAX_AO_SAMPLES points per pixel (in
    samples // STEPS directions; fewer than STEPS: one direction of that many points).
    With `view` (4x4, a rotation and a shift: a camera's view matrix) position and normal are
    in the space it maps to view space (world space), and the first pass moves them there:
    cheaper than numpy's frame-sized temporaries."""
    h, w = _check(position, normal, covered, proj, radius, samples, out)
    if view is not None and np.shape(view) != (4, 4):
        raise ValueError(f"ssao: view must be 4x4, not {np.shape(view)}")
    if out is None:
        out = np.empty((h, w), dtype=np.float32)
    position = np.ascontiguousarray(position, dtype=np.float64)
    normal = np.ascontiguousarray(normal, dtype=np.float64)
    covered = np.ascontiguousarray(covered, dtype=np.bool_)
    proj = np.ascontiguousarray(proj, dtype=np.float64)
    view = _IDENTITY if view is None else np.ascontiguousarray(view, dtype=np.float64)
    steps = min(STEPS, int(samples))
    offsets = kernels(int(samples) // steps)
    step = 4 if h * w > QUARTER_ABOVE else 2 if h * w > HALF_ABOVE else 1  # the grid
    lh, lw = -(-h // step), -(-w // step)
    surface, raw, across, low = _buffers(h, w, step)
    low = out if step == 1 else low
    n = threads.count()

    def bands(rows: int, cols: int, least: int = BAND_PIXELS) -> list[tuple[int, int]]:
        count = min(threads.pieces(rows * cols, least, n), rows)
        return [threads.bounds(rows, count, i) for i in range(count)]

    full, grid, sampled = bands(h, w), bands(lh, lw), bands(lh, lw, OCCLUDE_BAND_PIXELS)
    passes = [
        (full, lambda y0, y1: pack_surface(position, normal, covered, view, y0, y1, surface)),
        (sampled, lambda y0, y1: occlude_rows(surface, covered, proj, float(radius), offsets,
                                              steps, step, False, y0, y1, raw)),
        (grid, lambda y0, y1: blur_rows(raw, surface, covered, step, 0, 1, y0, y1, across)),
        (grid, lambda y0, y1: blur_rows(across, surface, covered, step, 1, 0, y0, y1, low)),
    ]
    if step > 1:  # upsample, then fill the gaps it leaves at every pixel's own position
        passes.append((full, lambda y0, y1: upsample_rows(low, surface, covered, step, y0, y1,
                                                          out)))
        passes.append((full, lambda y0, y1: occlude_rows(surface, covered, proj,
                                                         float(radius), offsets, steps, 1, True,
                                                         y0, y1, out)))
    for rows, task in passes:  # each pass reads rows the previous one wrote
        threads.run(lambda i, rows=rows, task=task: task(*rows[i]), len(rows), n)
    return out


@njit(cache=True, nogil=True)
def pack_surface(position, normal, covered, view, y0, y1, surface):
    """Rows y0..y1 of the records the passes read, moved to view space by `view` (rotation
    and shift): position, normal and the offset d of the tangent plane n.x + d = 0 (an
    uncovered pixel: n = 0, d huge, never in front), float32, 32 bytes a pixel."""
    w = position.shape[1]
    for y in range(y0, y1):
        for x in range(w):
            if covered[y, x]:
                wx, wy, wz = position[y, x, 0], position[y, x, 1], position[y, x, 2]
                mx, my, mz = normal[y, x, 0], normal[y, x, 1], normal[y, x, 2]
                d = 0.0
                for k in range(3):
                    p = view[k, 0] * wx + view[k, 1] * wy + view[k, 2] * wz + view[k, 3]
                    n = view[k, 0] * mx + view[k, 1] * my + view[k, 2] * mz
                    surface[y, x, k] = p
                    surface[y, x, 3 + k] = n
                    d -= p * n
                surface[y, x, 6] = d
            else:
                for k in range(6):
                    surface[y, x, k] = 0.0
                surface[y, x, 6] = _FAR
            surface[y, x, 7] = 0.0


@njit(cache=True, nogil=True)
def _tangents(nx, ny, nz):
    """An orthonormal tangent pair for unit n, continuous except at nz = -0 (Duff et al. 2017)."""
    s = 1.0 if nz >= 0.0 else -1.0
    a = -1.0 / (s + nz)
    b = nx * ny * a
    return (1.0 + s * nx * nx * a, s * b, -s * nx), (b, s + ny * ny * a, -ny)


@njit(cache=True, nogil=True, fastmath=True)
def occlude_rows(surface, covered, proj, radius, offsets, steps, step, gaps, y0, y1,
                 raw):
    """Rows y0..y1 of the unblurred occlusion on the grid of every `step`-th pixel (`gaps`:
    only where `raw` is still negative, the pixels the upsampling found no value for): 1 minus
    the weighted share of directions along which one of `steps` points lies behind the scene.
    A point's clip coordinates are p's plus its distance times the direction's (projection is
    linear), so a step costs one division. One loop, no helper: a call per pixel (even inlined)
    counted references to every array it was passed, and cost more than the samples."""
    h, w = covered.shape
    directions = offsets.shape[1]
    half_w, half_h = 0.5 * w, 0.5 * h
    reach = 1.0 / radius
    fade = 1.0 / (RANGE - 1.0)
    stride = (1.0 - NEAREST) / steps
    for gy in range(y0, y1):
        for gx in range(raw.shape[1]):
            if gaps and raw[gy, gx] >= 0.0:
                continue
            y, x = gy * step, gx * step
            if not covered[y, x]:
                raw[gy, gx] = 1.0
                continue
            cell = (gy % PATTERN) * PATTERN + gx % PATTERN
            px, py, pz = float(surface[y, x, 0]), float(surface[y, x, 1]), float(surface[y, x, 2])
            nx, ny, nz = float(surface[y, x, 3]), float(surface[y, x, 4]), float(surface[y, x, 5])
            t, b = _tangents(nx, ny, nz)
            # p in clip space, x and y pre-scaled to pixels: pixel = clip / w + half (y down)
            pw = proj[3, 0] * px + proj[3, 1] * py + proj[3, 2] * pz + proj[3, 3]
            pcx = half_w * (proj[0, 0] * px + proj[0, 1] * py + proj[0, 2] * pz + proj[0, 3])
            pcy = -half_h * (proj[1, 0] * px + proj[1, 1] * py + proj[1, 2] * pz + proj[1, 3])
            hidden = 0.0
            for i in range(directions):  # indices, not row views: a view counts references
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
                    behind = (surface[qy, qx, 3] * sx + surface[qy, qx, 4] * sy
                              + surface[qy, qx, 5] * sz + surface[qy, qx, 6])
                    f += stride
                    if behind >= BIAS * sz:  # sz < 0: the tolerance grows with depth
                        continue
                    ox, oy, oz = surface[qy, qx, 0], surface[qy, qx, 1], surface[qy, qx, 2]
                    if surface[qy, qx, 6] < GRAZING * math.sqrt(ox * ox + oy * oy + oz * oz):
                        continue  # seen edge-on, its plane says little a pixel away
                    nearer = (oz - pz) * reach  # the occluder's lead, in radii
                    if nearer <= RANGE:
                        hidden += 1.0 if nearer <= 1.0 else (RANGE - nearer) * fade
                        break
            raw[gy, gx] = 1.0 - hidden / directions


@njit(cache=True, nogil=True, inline="always", fastmath=True)
def _same_surface(surface, y, x, j, i):
    """Whether pixel (j, i) lies near pixel (y, x)'s tangent plane and faces its way: what the
    blur and the upsampling may average, so that no value crosses a depth or crease edge."""
    off = (surface[y, x, 3] * surface[j, i, 0] + surface[y, x, 4] * surface[j, i, 1]
           + surface[y, x, 5] * surface[j, i, 2] + surface[y, x, 6])
    facing = (surface[y, x, 3] * surface[j, i, 3] + surface[y, x, 4] * surface[j, i, 4]
              + surface[y, x, 5] * surface[j, i, 5])
    return abs(off) <= BLUR_PLANE * abs(surface[y, x, 2]) and facing >= BLUR_NORMAL


@njit(cache=True, nogil=True, fastmath=True)
def blur_rows(src, surface, covered, step, dy, dx, y0, y1, out):
    """Rows y0..y1 of the PATTERN-tap average of `src` (on the grid of every `step`-th pixel)
    along (dy, dx) over the neighbours on the centre's surface. Run across, then down: one of
    each kernel angle on open ground, fewer across an edge, where nothing leaks over it."""
    h, w = src.shape
    lo = PATTERN // 2 - 1  # the window is centre - lo .. centre - lo + PATTERN - 1
    for y in range(y0, y1):
        for x in range(w):
            cy, cx = y * step, x * step
            if not covered[cy, cx]:
                out[y, x] = 1.0
                continue
            total = 0.0
            weight = 0.0
            for k in range(-lo, PATTERN - lo):
                j, i = y + k * dy, x + k * dx
                if k == 0 or (0 <= j < h and 0 <= i < w and covered[j * step, i * step]
                              and _same_surface(surface, cy, cx, j * step, i * step)):
                    total += src[j, i]  # the centre always counts (even with a zero normal)
                    weight += 1.0
            out[y, x] = total / weight


@njit(cache=True, nogil=True, fastmath=True)
def upsample_rows(low, surface, covered, step, y0, y1, out):
    """Rows y0..y1 of the frame from `low`, sampled on every `step`-th row and column (grid
    pixel (Y, X) is frame pixel (step Y, step X)): the bilinear blend of the up to 2 x 2
    nearest grid pixels on the pixel's own surface (as `_same_surface` tells, its weights
    renormalised), or -1 where none is (a thin or edge pixel: `occlude_rows` fills those in)."""
    lh, lw = low.shape
    inv = 1.0 / step
    for y in range(y0, y1):
        j0 = y // step
        ty = (y - j0 * step) * inv  # how far towards the grid row below
        j1 = min(lh - 1, j0 + 1) if ty > 0.0 else j0
        i0, r = 0, 0  # x = step * i0 + r, counted: a division per pixel cost a third
        for x in range(out.shape[1]):
            if r == step:
                i0, r = i0 + 1, 0
            r += 1
            if not covered[y, x]:
                out[y, x] = 1.0
                continue
            tx = (r - 1) * inv
            if ty == 0.0 and tx == 0.0:
                out[y, x] = low[j0, i0]  # a grid pixel: on its own surface
                continue
            i1 = min(lw - 1, i0 + 1) if tx > 0.0 else i0
            # the pixel's tangent plane and normal, loaded once for its up to 4 neighbours
            nx, ny, nz, d = surface[y, x, 3], surface[y, x, 4], surface[y, x, 5], surface[y, x, 6]
            near = BLUR_PLANE * abs(surface[y, x, 2])
            total = 0.0
            weight = 0.0
            for j in range(j0, j1 + 1):
                wy = 1.0 - ty if j == j0 else ty
                for i in range(i0, i1 + 1):
                    sy, sx = step * j, step * i
                    if not covered[sy, sx]:
                        continue
                    off = (nx * surface[sy, sx, 0] + ny * surface[sy, sx, 1]
                           + nz * surface[sy, sx, 2] + d)
                    facing = (nx * surface[sy, sx, 3] + ny * surface[sy, sx, 4]
                              + nz * surface[sy, sx, 5])
                    if abs(off) <= near and facing >= BLUR_NORMAL:  # as _same_surface
                        share = wy * (1.0 - tx if i == i0 else tx)
                        total += share * low[j, i]
                        weight += share
            out[y, x] = total / weight if weight > 0.0 else -1.0
