"""Camera and object transforms, built with pyglm and handed to the rasterizer as numpy.

All matrices are returned as float64 numpy arrays in math convention M[row, col] acting on
column vectors (clip = proj @ view @ world), the way the equations are written.
"""

from __future__ import annotations

import math

import numpy as np
from pyglm import glm


def to_numpy(m) -> np.ndarray:
    """pyglm stores columns, but its array interface already yields M[row, col]."""
    return np.array(m, dtype=np.float64)


def _v(x) -> glm.dvec3:
    return glm.dvec3(float(x[0]), float(x[1]), float(x[2]))


def view_matrix(position, target, up) -> np.ndarray:
    return to_numpy(glm.lookAt(_v(position), _v(target), _v(up)))


def projection_matrix(fov_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective: vertical field of view in degrees, width/height aspect."""
    return to_numpy(glm.perspective(math.radians(fov_deg), aspect, near, far))


def model_matrix(position, scale, axis, angle_deg: float) -> np.ndarray:
    """translate * scale * rotate, as the original demo composes them."""
    m = glm.translate(glm.dmat4(1.0), _v(position))
    m = glm.scale(m, _v(scale))
    m = glm.rotate(m, math.radians(angle_deg), glm.normalize(_v(axis)))
    return to_numpy(m)


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """Inverse transpose of the upper 3x3: keeps normals perpendicular under non-uniform scale."""
    return np.linalg.inv(model[:3, :3]).T


def safe_up(position, target, up) -> tuple[float, float, float]:
    """An up vector that is not parallel to the view direction (lookAt would give NaN)."""
    d = np.asarray(target, float) - np.asarray(position, float)
    u = np.asarray(up, float)
    if np.linalg.norm(np.cross(d, u)) > 1e-9 * max(np.linalg.norm(d), 1e-300):
        return tuple(u)
    for alt in ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)):
        if np.linalg.norm(np.cross(d, alt)) > 1e-6 * np.linalg.norm(d):
            return alt
    return (0.0, 1.0, 0.0)


def turntable(cam, fraction: float):
    """A scene Camera orbited about its `up` axis through the target by `fraction` of a turn
    (the eye moves right, as the viewer's orbit does). Fraction 0, or a whole turn, returns the
    camera itself, so frame 0 of a turntable is exactly the unorbited render."""
    import dataclasses

    turn = fraction % 1.0
    up = glm.dvec3(*(float(v) for v in cam.up))
    if turn == 0.0 or glm.length(up) == 0.0:
        return cam
    offset = _v(cam.position) - _v(cam.target)
    r = glm.rotate(offset, 2.0 * math.pi * turn, glm.normalize(up)) + _v(cam.target)
    return dataclasses.replace(cam, position=(r.x, r.y, r.z))
