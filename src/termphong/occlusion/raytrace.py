"""Ray-traced ambient occlusion: the reference the screen-space method is measured against.

Cosine-weighted directions make the estimate the fraction of rays that meet nothing within
`radius`; each pixel walks a rotated Halton (2, 3) sequence, so the estimate improves call after
call and is the same on any number of threads. Rays start a tiny offset off the surface, so a
flat surface never occludes itself (docs/ambient-occlusion.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from termphong.occlusion import bvh
from termphong.occlusion.bvh import BVH, STACK, any_hit
from termphong.util import threads
from termphong.util.borrow import borrowed

OFFSET = 1e-6  # ray start offset and minimum hit distance, as a fraction of the scene's size


@njit(cache=True, nogil=True, inline="always")
def _radical_inverse(i, base):
    """The van der Corput radical inverse of `i` in `base`: Halton's coordinate."""
    inv = 1.0 / base
    f = inv
    r = 0.0
    while i > 0:
        r += f * (i % base)
        i //= base
        f *= inv
    return r


@njit(cache=True, nogil=True, inline="always")
def _hash(x, y, seed):
    """A 32-bit integer hash of a pixel and seed (lowbias32 of their mix), in [0, 1)."""
    h = (x * 73856093) ^ (y * 19349663) ^ (seed * 83492791) ^ 0x9E3779B9
    h &= 0xFFFFFFFF
    h ^= h >> 16
    h = (h * 0x7FEB352D) & 0xFFFFFFFF
    h ^= h >> 15
    h = (h * 0x846CA68B) & 0xFFFFFFFF
    h ^= h >> 16
    return h / 4294967296.0


@njit(cache=True, nogil=True)
def occlusion_rows(y0, position, normal, covered, lo, hi, first, count, v0, e1, e2, radius,
                   eps, samples, seed, rays, open_rays):
    """Trace `samples` more rays from every covered pixel of these rows, numbered on from the
    pixel's own count so far `rays[y, x]` (a pixel a spinning lamp cube hid for a while has
    fewer); add them to `rays` and those that met nothing to `open_rays`. `y0` is the band's
    first row in the frame (the per-pixel offsets are the frame's, not the band's)."""
    position, normal, covered = borrowed(position), borrowed(normal), borrowed(covered)
    lo, hi, first, count = borrowed(lo), borrowed(hi), borrowed(first), borrowed(count)
    v0, e1, e2 = borrowed(v0), borrowed(e1), borrowed(e2)
    stack = np.empty(STACK, np.int32)
    h, w = covered.shape
    for y in range(h):
        for x in range(w):
            if not covered[y, x]:
                continue
            nx, ny, nz = normal[y, x, 0], normal[y, x, 1], normal[y, x, 2]
            # An orthonormal basis (t, b, n) without a branch on n (Duff et al. 2017).
            sign = 1.0 if nz >= 0.0 else -1.0
            a = -1.0 / (sign + nz)
            c = nx * ny * a
            tx, ty, tz = 1.0 + sign * nx * nx * a, sign * c, -sign * nx
            bx, by, bz = c, sign + ny * ny * a, -ny
            ox = position[y, x, 0] + eps * nx
            oy = position[y, x, 1] + eps * ny
            oz = position[y, x, 2] + eps * nz
            du = _hash(x, y0 + y, seed)
            dv = _hash(x + 7919, y0 + y, seed + 1)
            hits = 0
            start = rays[y, x]
            for i in range(start, start + samples):
                u = _radical_inverse(i + 1, 2) + du
                v = _radical_inverse(i + 1, 3) + dv
                u -= math.floor(u)
                v -= math.floor(v)
                r = math.sqrt(u)  # cosine-weighted: uniform on the disc, lifted to the dome
                phi = 2.0 * math.pi * v
                lx, ly = r * math.cos(phi), r * math.sin(phi)
                lz = math.sqrt(max(0.0, 1.0 - u))
                dx = lx * tx + ly * bx + lz * nx
                dy = lx * ty + ly * by + lz * ny
                dz = lx * tz + ly * bz + lz * nz
                if any_hit(lo, hi, first, count, v0, e1, e2, ox, oy, oz, dx, dy, dz, eps,
                           radius, stack):
                    hits += 1
            rays[y, x] = start + samples
            open_rays[y, x] += samples - hits


def trace(tree: BVH, position: np.ndarray, normal: np.ndarray, covered: np.ndarray,
          radius: float, samples: int, seed: int, rays: np.ndarray,
          open_rays: np.ndarray) -> None:
    """Trace `samples` more rays per covered pixel, counted in `rays` and `open_rays` (both
    (h, w) int64), in row bands on the frame's threads."""
    h, w = covered.shape
    eps = OFFSET * max(tree.extent, 1.0)
    n = threads.count()
    bands = min(h, max(1, threads.pieces(w * h, 1024, n)))  # a ray costs far more than a pixel

    def band(b: int) -> None:
        y0, y1 = threads.bounds(h, bands, b)
        occlusion_rows(y0, position[y0:y1], normal[y0:y1], covered[y0:y1], tree.lo, tree.hi,
                       tree.first, tree.count, tree.v0, tree.e1, tree.e2, float(radius), eps,
                       samples, seed, rays[y0:y1], open_rays[y0:y1])

    threads.run(band, bands, n)


SEED = 0  # the sample pattern's seed: the same frame converges to the same picture every run
GOAL = 256  # rays per pixel at which a view counts as converged (docs/cli.md: export's budget)


def samples_goal(samples: int) -> int:
    """Rays per pixel after which the estimate counts as converged: the whole number of calls
    of `samples` rays that first reaches 256. On the sphere-on-plane case 256 stratified rays
    put 99% of the pixels within 0.015 of the exact AO (RMS 0.005), and every ring's mean
    within 0.002; 16 rays already put the ring means within 0.02 (tests/test_occlusion.py)."""
    return samples * -(-GOAL // samples)


def call_samples(samples: int, done: int, goal: int, pixels: int, budget: int | None) -> int:
    """Rays per pixel for one call: `samples`, or with a `budget` (rays per call, the
    viewer's bound on a frame's work) as many as it pays for over `pixels` covered pixels,
    at least one; never past the goal. Every pixel numbers its rays on from its own count,
    so any split of the 256 rays gives the same converged picture, bit for bit."""
    step = samples if not budget else max(1, min(samples, budget // max(pixels, 1)))
    return min(step, goal - done) if done < goal else step


def occlusion(frame, settings, state: dict) -> np.ndarray:
    """The `raytraced` method (occlusion.Occlude): `settings.samples` more rays per covered
    pixel (fewer under the state's "ray_budget": `call_samples`), added to the sums
    `state` keeps while the frame's key (occluders, camera and size, radius) is unchanged.
    The tree is kept while the occluders are unchanged.

    State entries: "tree" and "tree_key" (the BVH and its geometry key), "key", "rays" and
    "open_rays" (h, w) int64 per pixel, and the protocol's "samples_done" (calls x samples:
    what every pixel not hidden meanwhile by a lamp cube has had) and "samples_goal"."""
    if state.get("tree_key") != frame.geometry_key:
        state["tree"] = bvh.build(frame.vertices, frame.faces)
        state["tree_key"] = frame.geometry_key
    key = (frame.geometry_key, frame.camera_key, float(settings.radius))
    if state.get("key") != key:
        state["key"] = key
        state["rays"] = np.zeros((frame.height, frame.width), np.int64)
        state["open_rays"] = np.zeros((frame.height, frame.width), np.int64)
        state["samples_done"] = 0
    rays, open_rays = state["rays"], state["open_rays"]
    goal = samples_goal(settings.samples)
    step = call_samples(settings.samples, state["samples_done"], goal,
                        int(np.count_nonzero(frame.covered)), state.get("ray_budget"))
    trace(state["tree"], frame.position, frame.normal, frame.covered, settings.radius, step,
          SEED, rays, open_rays)
    state["samples_done"] += step
    state["samples_goal"] = goal
    return (open_rays / np.maximum(rays, 1)).astype(np.float32)
