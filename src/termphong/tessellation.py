"""How finely to tessellate a procedural sphere: no finer than the view can show."""

from __future__ import annotations

import math

import numpy as np

MIN_SEGMENTS = 8
MAX_SEGMENTS = 256


def projected_radius_px(scene, obj, height: int) -> float:
    """Radius of the object's bounding sphere on screen, in pixels (at its centre's depth)."""
    cam = scene.camera
    radius = 0.5 * float(max(obj.scale))
    dist = float(np.linalg.norm(np.asarray(obj.position) - np.asarray(cam.position)))
    if dist <= radius:
        return float(height)  # the camera is inside or touching it: treat as full screen
    focal = 0.5 * height / math.tan(math.radians(cam.fov) / 2.0)
    return focal * radius / math.sqrt(dist * dist - radius * radius)


def auto_segments(scene, obj, width: int, height: int) -> tuple[int, int]:
    """Coarsest (rings, sectors) whose silhouette deviates from the circle by < 0.5 px.

    A regular n-gon inscribed in a circle of radius r misses it by r (1 - cos(pi / n)).
    """
    r = projected_radius_px(scene, obj, height)
    if r <= 1.0:
        n = MIN_SEGMENTS
    else:
        n = math.ceil(math.pi / math.acos(max(1.0 - 0.5 / r, -1.0)))
    sectors = int(min(max(n, MIN_SEGMENTS), MAX_SEGMENTS))
    rings = int(min(max(math.ceil(sectors / 2), MIN_SEGMENTS), MAX_SEGMENTS))
    return rings, sectors
