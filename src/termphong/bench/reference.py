"""Float64 ground truth: ray-cast the true surfaces that the procedural meshes approximate.

Pixels are ray-cast analytically against spheres, boxes and pyramids and shaded by the model's
OWN `illuminate` in float64, so the reference cannot drift from the model it measures. Its
conventions follow OpenGL's on the tessellated meshes (docs/speed-accuracy.md, "The reference").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

__all__ = [
    "GBuffer",
    "Primitive",
    "raycast",
    "shade",
]

KINDS = ("sphere", "cube", "pyramid")

# Pyramid faces as half-spaces n . p <= h in object space (n not normalised; h = 0.5 for all):
# four slanted faces through the base edges and the apex (0, 0, 0.5), then the base z = -0.5.
_PYRAMID_PLANES = np.array(
    [[2.0, 0.0, 1.0], [-2.0, 0.0, 1.0], [0.0, 2.0, 1.0], [0.0, -2.0, 1.0], [0.0, 0.0, -1.0]]
)
_PYRAMID_OFFSET = 0.5


@dataclass
class Primitive:
    """One true surface: a unit shape in object space placed in the world by ``model``.

    ``kind`` is ``'sphere'`` (radius 0.5 at the origin), ``'cube'`` ([-0.5, 0.5]^3) or
    ``'pyramid'`` (base [-0.5, 0.5]^2 at z = -0.5, apex (0, 0, 0.5)) -- the same unit shapes as
    the procedural meshes, so the same model matrix places both.
    """

    kind: str
    model: np.ndarray  # (4, 4) float64 object -> world, M[row, col], column vectors
    material: np.ndarray  # (10,) float64 ka_rgb, kd_rgb, ks_rgb, exponent
    unlit: tuple[float, float, float] | None = None  # flat colour, no lighting (the lamp cube)


@dataclass
class GBuffer:
    """Per-pixel nearest hit of the ray cast."""

    position: np.ndarray  # (h, w, 3) float64 world hit point, NaN where no hit
    normal: np.ndarray  # (h, w, 3) float64 world unit outward true normal, NaN where no hit
    object_id: np.ndarray  # (h, w) int32 index into prims, -1 = background
    depth: np.ndarray  # (h, w) float64 view depth (-z in view space), inf where no hit


def pixel_rays(
    view: np.ndarray, proj: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """World rays through the pixel centres: origin on the near plane, origin + dir on the far.

    Returns ``(origin, direction)``, each (3, height * width): one contiguous row per axis
    (fast column access), pixels in image order (top row first).
    """
    inv = np.linalg.inv(np.asarray(proj, np.float64) @ np.asarray(view, np.float64))
    xs = 2.0 * (np.arange(width, dtype=np.float64) + 0.5) / width - 1.0
    ys = 1.0 - 2.0 * (np.arange(height, dtype=np.float64) + 0.5) / height
    x = np.tile(xs, height)
    y = np.repeat(ys, width)
    ends = []
    for z_ndc in (-1.0, 1.0):
        # inv @ [x, y, z, 1] column by column: much faster than an (N, 4) matmul.
        hom = x[None, :] * inv[:, 0:1] + y[None, :] * inv[:, 1:2] + (z_ndc * inv[:, 2:3]
                                                                     + inv[:, 3:4])
        ends.append(hom[:3] / hom[3])
    return ends[0], ends[1] - ends[0]


def _sphere_hits(o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameter and object-space outward normal for the sphere |p| = 0.5.

    Near root if it is at or beyond the near plane (t >= 0), else the far root (the camera or
    the near plane is inside the sphere). Uses the cancellation-free form of the quadratic.
    """
    a = np.einsum("ij,ij->i", d, d)
    b = np.einsum("ij,ij->i", o, d)  # half of the usual b
    c = np.einsum("ij,ij->i", o, o) - 0.25
    disc = b * b - a * c
    ok = disc >= 0.0
    s = np.sqrt(np.where(ok, disc, 0.0))
    q = -(b + np.copysign(s, b))  # |q| = |b| + s: no cancellation
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = q / a
        r2 = np.where(q != 0.0, c / q, r1)  # q == 0 only when b == disc == 0: a double root
    t_near = np.minimum(r1, r2)
    t_far = np.maximum(r1, r2)
    t = np.where(t_near >= 0.0, t_near, t_far)
    t = np.where(ok & (t >= 0.0), t, np.inf)
    with np.errstate(invalid="ignore"):  # misses give inf * 0; they are never used
        p = o + t[:, None] * d
    return t, 2.0 * p  # gradient of |p|^2 - 0.25


def _convex_hits(
    o: np.ndarray, d: np.ndarray, normals: np.ndarray, offset: float
) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameter and object-space face normal for the polyhedron {p : n_k . p <= offset}.

    Kay-Kajiya: entry = max of the entering planes' t, exit = min of the exiting planes' t.
    The hit is the entry if it is at or beyond the near plane, else the exit (inside view), and
    its normal is that plane's outward normal.
    """
    n_rays = o.shape[0]
    entry = np.full(n_rays, -np.inf)
    exit_ = np.full(n_rays, np.inf)
    entry_k = np.zeros(n_rays, np.intp)
    exit_k = np.zeros(n_rays, np.intp)
    miss = np.zeros(n_rays, bool)
    for k, nk in enumerate(normals):
        denom = d @ nk
        num = offset - o @ nk  # > 0 where the origin is inside this half-space
        with np.errstate(divide="ignore", invalid="ignore"):
            tk = num / denom
        entering = denom < 0.0
        exiting = denom > 0.0
        miss |= (denom == 0.0) & (num < 0.0)  # parallel to the plane and outside it
        better_in = entering & (tk > entry)
        entry = np.where(better_in, tk, entry)
        entry_k = np.where(better_in, k, entry_k)
        better_out = exiting & (tk < exit_)
        exit_ = np.where(better_out, tk, exit_)
        exit_k = np.where(better_out, k, exit_k)
    use_entry = entry >= 0.0
    t = np.where(use_entry, entry, exit_)
    k = np.where(use_entry, entry_k, exit_k)
    valid = ~miss & (entry <= exit_) & (t >= 0.0) & np.isfinite(t)
    return np.where(valid, t, np.inf), normals[k]


_CUBE_PLANES = np.array(
    [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0],
     [0.0, 0.0, -1.0]]
)


_UNIT_BOX_CORNERS = np.array(
    [[x, y, z, 1.0] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
)


def _screen_rect(
    clip_from_object: np.ndarray, width: int, height: int
) -> tuple[int, int, int, int] | None:
    """Pixel rectangle (x0, x1, y0, y1), half-open, that holds the object's whole projection.

    The projection of a convex body lying in front of the eye is inside the hull of its
    projected corners, so the unit box's 8 corners bound every shape. None when a corner is
    at or behind the eye plane (w <= 0): then no rectangle is safe and every pixel is tried.
    """
    clip = _UNIT_BOX_CORNERS @ clip_from_object.T
    w = clip[:, 3]
    if np.any(w <= 1e-12):
        return None
    x = clip[:, 0] / w
    y = clip[:, 1] / w
    # Pixel centre px maps to x_ndc = 2 (px + 0.5) / width - 1; keep one pixel of margin.
    x0 = max(int(math.floor((x.min() + 1.0) * width / 2.0 - 0.5)) - 1, 0)
    x1 = min(int(math.ceil((x.max() + 1.0) * width / 2.0 - 0.5)) + 2, width)
    y0 = max(int(math.floor((1.0 - y.max()) * height / 2.0 - 0.5)) - 1, 0)
    y1 = min(int(math.ceil((1.0 - y.min()) * height / 2.0 - 0.5)) + 2, height)
    return x0, max(x1, x0), y0, max(y1, y0)


def _bounding_candidates(
    model: np.ndarray, origin: np.ndarray, direction: np.ndarray, dd: np.ndarray
) -> np.ndarray:
    """Which of these rays' [0, 1] segments meet the primitive's world bounding sphere.

    All three unit shapes fit in |p| <= sqrt(3)/2; the model matrix stretches that by at most
    its largest singular value. Testing this sphere first keeps the exact (costlier)
    intersection to the few rays near the object. ``origin`` and ``direction`` are (3, n);
    ``dd`` is each direction's squared length. Returns a boolean mask.
    """
    radius = 0.5 * math.sqrt(3.0) * np.linalg.norm(model[:3, :3], 2) * (1.0 + 1e-9)
    oc = [origin[k] - model[k, 3] for k in range(3)]
    b = oc[0] * direction[0] + oc[1] * direction[1] + oc[2] * direction[2]
    c = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - radius * radius
    disc = b * b - dd * c
    s = np.sqrt(np.maximum(disc, 0.0))
    # Roots (-b -+ s) / dd with dd > 0: the segment [0, 1] must overlap [t_near, t_far].
    return (disc >= 0.0) & (s >= b) & (-b - s <= dd)


def _object_hits(kind: str, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if kind == "sphere":
        return _sphere_hits(o, d)
    if kind == "cube":
        # The slab method is the six-plane convex case with paired planes.
        return _convex_hits(o, d, _CUBE_PLANES, 0.5)
    if kind == "pyramid":
        return _convex_hits(o, d, _PYRAMID_PLANES, _PYRAMID_OFFSET)
    raise ValueError(f"unknown primitive kind {kind!r}; allowed: {', '.join(KINDS)}")


def raycast(
    prims: list[Primitive], view: np.ndarray, proj: np.ndarray, width: int, height: int
) -> GBuffer:
    """Nearest true-surface hit for every pixel centre, clipped to the near and far planes."""
    origin_rows, direction_rows = pixel_rays(view, proj, width, height)
    origin, direction = origin_rows.T, direction_rows.T  # (n, 3) views for per-object subsets
    n = width * height
    best_t = np.full(n, np.inf)
    best_id = np.full(n, -1, np.int32)
    normal = np.full((n, 3), np.nan)
    dd = np.einsum("ij,ij->j", direction_rows, direction_rows)
    clip_from_world = np.asarray(proj, np.float64) @ np.asarray(view, np.float64)
    for i, prim in enumerate(prims):
        model = np.asarray(prim.model, np.float64)
        try:
            inv = np.linalg.inv(model)
        except np.linalg.LinAlgError:  # a zero scale: the object has no area to see
            continue
        rect = _screen_rect(clip_from_world @ model, width, height)
        if rect is None:
            rays = np.arange(n)
        else:
            x0, x1, y0, y1 = rect
            rays = (np.arange(y0, y1)[:, None] * width + np.arange(x0, x1)[None, :]).ravel()
        if rays.size == 0:
            continue
        rays = rays[_bounding_candidates(model, origin_rows[:, rays], direction_rows[:, rays],
                                         dd[rays])]
        if rays.size == 0:
            continue
        o = origin[rays] @ inv[:3, :3].T + inv[:3, 3]
        d = direction[rays] @ inv[:3, :3].T
        t, n_obj = _object_hits(prim.kind, o, d)
        win = (t <= 1.0) & (t < best_t[rays])  # t > 1 lies beyond the far plane
        if not win.any():
            continue
        idx = rays[win]
        best_t[idx] = t[win]
        best_id[idx] = i
        # Normals transform with the inverse transpose: n_world = inv[:3, :3].T @ n_obj.
        n_world = n_obj[win] @ inv[:3, :3]
        normal[idx] = n_world / np.linalg.norm(n_world, axis=1, keepdims=True)
    hit = best_id >= 0
    position = np.full((n, 3), np.nan)
    position[hit] = origin[hit] + best_t[hit, None] * direction[hit]
    depth = np.full(n, np.inf)
    view64 = np.asarray(view, np.float64)
    depth[hit] = -(position[hit] @ view64[2, :3] + view64[2, 3])
    return GBuffer(
        position=position.reshape(height, width, 3),
        normal=normal.reshape(height, width, 3),
        object_id=best_id.reshape(height, width),
        depth=depth.reshape(height, width),
    )


# --- shading -------------------------------------------------------------------------------


@numba.njit(error_model="numpy")
def _shade_kernel(illuminate, position, normal, mat_index, materials, eye, lights, out):
    """Evaluate a plugin's ``illuminate`` per covered pixel (numba specialises per function)."""
    for i in range(position.shape[0]):
        px, py, pz = position[i, 0], position[i, 1], position[i, 2]
        vx, vy, vz = eye[0] - px, eye[1] - py, eye[2] - pz
        vl = math.sqrt(vx * vx + vy * vy + vz * vz)
        if vl > 0.0:
            vx, vy, vz = vx / vl, vy / vl, vz / vl
        r, g, b = illuminate(
            (px, py, pz),
            (normal[i, 0], normal[i, 1], normal[i, 2]),
            (vx, vy, vz),
            materials[mat_index[i]],
            lights,
        )
        out[i, 0] = r
        out[i, 1] = g
        out[i, 2] = b


def _shade_python(illuminate, position, normal, mat_index, materials, eye, lights, out) -> None:
    """Same loop in Python, for an ``illuminate`` that numba cannot take as an argument."""
    view = eye[None, :] - position
    lengths = np.linalg.norm(view, axis=1, keepdims=True)
    view = np.divide(view, lengths, out=view, where=lengths > 0.0)
    for i in range(position.shape[0]):
        out[i] = illuminate(
            tuple(position[i].tolist()),
            tuple(normal[i].tolist()),
            tuple(view[i].tolist()),
            materials[mat_index[i]],
            lights,
        )


def shade(
    gbuf: GBuffer,
    prims: list[Primitive],
    eye: np.ndarray,
    lights: np.ndarray,
    background: np.ndarray,
    illuminate: Callable,
) -> np.ndarray:
    """Linear, unclamped (h, w, 3) float64 image of ``gbuf`` lit by ``illuminate``.

    ``illuminate`` follows the plugin contract. A numba dispatcher runs inside one njit loop
    (about 1 s to compile per function per process, then milliseconds per frame); anything else
    runs in a Python loop (seconds per frame at 640x480).
    """
    h, w = gbuf.object_id.shape
    ids = gbuf.object_id.ravel()
    out = np.empty((h * w, 3))
    out[:] = np.asarray(background, np.float64)[:3]
    if not prims:
        return out.reshape(h, w, 3)
    lit = np.array([p.unlit is None for p in prims])
    for i, prim in enumerate(prims):
        if prim.unlit is not None:
            out[ids == i] = np.asarray(prim.unlit, np.float64)
    covered = np.flatnonzero((ids >= 0) & lit[np.maximum(ids, 0)])
    if covered.size == 0:
        return out.reshape(h, w, 3)
    position = np.ascontiguousarray(gbuf.position.reshape(-1, 3)[covered], np.float64)
    normal = np.ascontiguousarray(gbuf.normal.reshape(-1, 3)[covered], np.float64)
    mat_index = ids[covered].astype(np.int64)
    materials = np.ascontiguousarray([np.asarray(p.material, np.float64)[:10] for p in prims])
    eye64 = np.ascontiguousarray(np.asarray(eye, np.float64)[:3])
    lights64 = np.ascontiguousarray(np.asarray(lights, np.float64).reshape(-1, 12))
    colours = np.empty((covered.size, 3))
    args = (illuminate, position, normal, mat_index, materials, eye64, lights64, colours)
    if isinstance(illuminate, numba.core.registry.CPUDispatcher):
        try:
            _shade_kernel(*args)
        except numba.core.errors.TypingError:  # njit, but not callable with these types
            _shade_python(*args)
    else:
        _shade_python(*args)
    out[covered] = colours
    return out.reshape(h, w, 3)
