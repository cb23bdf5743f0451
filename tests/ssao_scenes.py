"""View-space G-buffers of analytic scenes (spheres and planes, ray cast exactly in numpy), and
the sphere-on-plane AO formula: what the ssao tests and benchmark feed and compare against."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from termphong.scene.camera import projection_matrix, view_matrix


@dataclass(frozen=True)
class GBuffer:
    position: np.ndarray  # (H, W, 3) view space
    normal: np.ndarray  # (H, W, 3) unit, view space
    covered: np.ndarray  # (H, W) bool
    proj: np.ndarray  # (4, 4)
    view: np.ndarray  # (4, 4) world -> view
    world: np.ndarray  # (H, W, 3) world-space positions (for the analytic comparison)
    hit: np.ndarray  # (H, W) int: index of the primitive seen, -1 for none


def pixel_rays(width: int, height: int, proj: np.ndarray) -> np.ndarray:
    """(H, W, 3) view-space directions through the pixel centres, as termphong's raster maps
    them: pixel (x, y) at NDC ((x + 0.5) / W * 2 - 1, 1 - (y + 0.5) / H * 2), row 0 on top."""
    xs = (np.arange(width) + 0.5) / width * 2.0 - 1.0
    ys = 1.0 - (np.arange(height) + 0.5) / height * 2.0
    nx, ny = np.meshgrid(xs, ys)
    ndc = np.stack([nx, ny, -np.ones_like(nx), np.ones_like(nx)], axis=-1)
    near = ndc @ np.linalg.inv(proj).T
    d = near[..., :3] / near[..., 3:]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def render(width: int, height: int, eye, target, spheres=(), planes=(), fov: float = 45.0,
           near: float = 0.1, far: float = 100.0) -> GBuffer:
    """Ray cast `spheres` [(centre, radius)] and infinite `planes` [(point, normal)] (world
    space, normals facing the camera) from a camera at `eye` looking at `target`, y up."""
    view = view_matrix(eye, target, (0.0, 1.0, 0.0))
    proj = projection_matrix(fov, width / height, near, far)
    rays = pixel_rays(width, height, proj)
    best = np.full((height, width), np.inf)
    normal = np.zeros((height, width, 3))
    hit = np.full((height, width), -1)
    to_view = view[:3, :3]
    for k, (centre, radius) in enumerate(spheres):
        c = to_view @ np.asarray(centre, float) + view[:3, 3]
        b = rays @ c
        disc = b * b - (c @ c - radius * radius)
        t = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0)), np.inf)
        closer = (t > 0) & (t < best)
        best[closer] = t[closer]
        normal[closer] = (rays[closer] * t[closer, None] - c) / radius
        hit[closer] = k
    for k, (point, n) in enumerate(planes, start=len(spheres)):
        p = to_view @ np.asarray(point, float) + view[:3, 3]
        nv = to_view @ np.asarray(n, float)
        nv = nv / np.linalg.norm(nv)
        denom = rays @ nv
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(denom < 0, (p @ nv) / denom, np.inf)
        closer = (t > 0) & (t < best)
        best[closer] = t[closer]
        normal[closer] = nv
        hit[closer] = k
    covered = np.isfinite(best)
    position = np.where(covered[..., None], rays * np.where(covered, best, 0.0)[..., None], 0.0)
    inverse = np.linalg.inv(view)
    world = position @ inverse[:3, :3].T + inverse[:3, 3]
    return GBuffer(position, normal, covered, proj, view, world, hit)


def sphere_on_plane(width: int, height: int, sphere: float = 1.0,
                    elevation: float = 55.0, distance: float = 9.0) -> GBuffer:
    """A sphere of radius `sphere` resting on the plane y = 0 at the origin (the plane is
    primitive 1), seen from `elevation` degrees above the plane."""
    a = np.radians(elevation)
    eye = (0.0, distance * np.sin(a), distance * np.cos(a))
    return render(width, height, eye, (0.0, 0.0, 0.0),
                  spheres=[((0.0, sphere, 0.0), sphere)], planes=[((0, 0, 0), (0, 1, 0))])


def analytic_ao(r: np.ndarray, sphere: float = 1.0) -> np.ndarray:
    """AO on the plane at distance r from where a sphere of radius R rests on it, for a radius
    that reaches the sphere: the sphere's cosine-weighted solid angle is (R/D)^3."""
    return 1.0 - (sphere / np.hypot(r, sphere)) ** 3


RINGS = np.arange(1.05, 3.0 - 1e-9, 0.1)
"""Inner edges of the rings (0.1 R wide, 1.05 R to 3 R) the issue measures AO over."""


def ring_errors(ao: np.ndarray, g: GBuffer, sphere: float = 1.0) -> np.ndarray:
    """|mean ssao - mean formula| on the plane pixels of each ring (NaN for an empty ring)."""
    on_plane = g.hit == 1
    r = np.hypot(g.world[..., 0], g.world[..., 2]) / sphere
    errors = []
    for lo in RINGS:
        m = on_plane & (r >= lo) & (r < lo + 0.1)
        errors.append(abs(ao[m].mean() - analytic_ao(r[m]).mean()) if m.any() else np.nan)
    return np.array(errors)
