"""The procedural meshes (the original demo's cube, pyramid and UV sphere, and a floor plane)
in one table, `SHAPES`, with their triangle counts: the renderer draws from it and the scene
loader counts its triangle budget from it, so the two cannot disagree.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from termphong.mesh.model import Mesh, make


def _faceted(corners: list[list[tuple[float, float, float]]]) -> Mesh:
    """Polygons given by their corners (counter-clockwise from outside), one normal per face."""
    positions, normals, faces = [], [], []
    for poly in corners:
        p = np.array(poly, dtype=np.float64)
        n = np.cross(p[1] - p[0], p[2] - p[0])
        n /= np.linalg.norm(n)
        base = len(positions)
        positions.extend(p)
        normals.extend([n] * len(p))
        faces.extend([base, base + i, base + i + 1] for i in range(1, len(p) - 1))
    return make(positions, normals, faces)


@lru_cache(maxsize=1)
def cube() -> Mesh:
    """Edge 1, centred at the origin: 24 vertices, 12 triangles, one normal per face."""
    h = 0.5
    return _faceted([
        [(h, -h, -h), (h, h, -h), (h, h, h), (h, -h, h)],  # +x
        [(-h, -h, -h), (-h, -h, h), (-h, h, h), (-h, h, -h)],  # -x
        [(-h, h, -h), (-h, h, h), (h, h, h), (h, h, -h)],  # +y
        [(-h, -h, -h), (h, -h, -h), (h, -h, h), (-h, -h, h)],  # -y
        [(-h, -h, h), (h, -h, h), (h, h, h), (-h, h, h)],  # +z
        [(-h, -h, -h), (-h, h, -h), (h, h, -h), (h, -h, -h)],  # -z
    ])


@lru_cache(maxsize=1)
def pyramid() -> Mesh:
    """A 1 x 1 square base at z = -0.5 and the apex at (0, 0, 0.5), as in the original."""
    h = 0.5
    apex = (0.0, 0.0, h)
    a, b, c, d = (-h, -h, -h), (h, -h, -h), (h, h, -h), (-h, h, -h)
    return _faceted([[a, b, apex], [b, c, apex], [c, d, apex], [d, a, apex], [a, d, c, b]])


@lru_cache(maxsize=1)
def plane() -> Mesh:
    """The unit square x, z in [-0.5, 0.5] at y = 0, facing +y: two triangles. Scaled, a floor
    (`scale = [20, 1, 20]`); what ambient occlusion needs under the objects resting on it."""
    h = 0.5
    return _faceted([[(-h, 0.0, -h), (-h, 0.0, h), (h, 0.0, h), (h, 0.0, -h)]])


@lru_cache(maxsize=64)
def sphere(rings: int, sectors: int) -> Mesh:
    """UV sphere of diameter 1, poles on y, smooth normals; `sphere_triangles` triangles."""
    theta = np.linspace(0.0, math.pi, rings + 1)  # from the north pole down
    phi = np.linspace(0.0, 2.0 * math.pi, sectors + 1)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    sp, cp = np.sin(phi)[None, :], np.cos(phi)[None, :]
    normals = np.stack(np.broadcast_arrays(st * sp, ct + 0 * sp, st * cp), axis=-1).reshape(-1, 3)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    row = sectors + 1
    i, j = np.meshgrid(np.arange(rings), np.arange(sectors), indexing="ij")
    a, b = i * row + j, (i + 1) * row + j  # a above b
    upper = np.stack([a, b, a + 1], axis=-1)[1:]  # the pole rows have one triangle per quad
    lower = np.stack([a + 1, b, b + 1], axis=-1)[:-1]
    faces = np.concatenate([upper.reshape(-1, 3), lower.reshape(-1, 3)])
    return make(normals * 0.5, normals, faces)


def sphere_triangles(rings: int, sectors: int) -> int:
    """What `sphere(rings, sectors)` has: one triangle per quad in the two pole rows."""
    return 2 * sectors * (rings - 1)


@dataclass(frozen=True)
class Shape:
    """A procedural mesh. A `segmented` one is made at the scene's (rings, sectors) and counted
    in closed form (a scene may ask for one too fine to build just to count it); the others
    have one size and count their own mesh."""

    make: Callable[..., Mesh]
    count: Callable[[int, int], int] | None = None  # triangles at (rings, sectors)

    @property
    def segmented(self) -> bool:
        return self.count is not None

    def mesh(self, segments: tuple[int, int] | None = None) -> Mesh:
        """The mesh (a segmented shape's at `segments`, which the others ignore)."""
        if self.count is None:
            return self.make()
        rings, sectors = _pair(segments)
        return self.make(rings, sectors)

    def triangles(self, segments: tuple[int, int] | None = None) -> int:
        """How many triangles `mesh(segments)` has, without making a segmented one."""
        if self.count is None:
            return self.make().triangles
        return self.count(*_pair(segments))


def _pair(segments: tuple[int, int] | None) -> tuple[int, int]:
    if segments is None or isinstance(segments, str):
        raise ValueError(f"a segmented shape needs (rings, sectors), not {segments!r}")
    return int(segments[0]), int(segments[1])


SHAPES: dict[str, Shape] = {
    "cube": Shape(cube),
    "pyramid": Shape(pyramid),
    "sphere": Shape(sphere, sphere_triangles),
    "plane": Shape(plane),
}
PROCEDURAL: tuple[str, ...] = tuple(SHAPES)
