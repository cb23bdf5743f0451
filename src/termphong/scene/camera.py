"""Camera and object transforms, built with pyglm and handed to the rasterizer as numpy, and
camera navigation (fly, orbit, zoom) as pure functions on the scene's Camera.

All matrices are returned as float64 numpy arrays in math convention M[row, col] acting on
column vectors (clip = proj @ view @ world), the way the equations are written.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
from pyglm import glm

if TYPE_CHECKING:
    from termphong.scene import Camera

FOV_RANGE: tuple[float, float] = (5.0, 120.0)
"""Zoom's field-of-view range in degrees: always renders, never inside-out."""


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
    """An up vector that is not parallel to the view direction (lookAt would give NaN). With
    pyglm, not numpy: numpy's cross on three floats cost 0.1 ms of every frame."""
    d = _v(target) - _v(position)
    u = _v(up)
    if glm.length(glm.cross(d, u)) > 1e-9 * max(glm.length(d), 1e-300):
        return (u.x, u.y, u.z)
    for alt in ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)):
        if glm.length(glm.cross(d, glm.dvec3(*alt))) > 1e-6 * glm.length(d):
            return alt
    return (0.0, 1.0, 0.0)


# ------------------------------------------------------------------------------------------
# Navigation: each returns a new Camera, so a render thread never sees one half moved.


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


def _basis(cam: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, forward) unit vectors of the camera."""
    forward = _unit(np.subtract(cam.target, cam.position))
    right = _unit(np.cross(forward, cam.up))
    return right, np.cross(right, forward), forward


def _rotate(v: np.ndarray, axis: np.ndarray, degrees: float) -> np.ndarray:
    """v rotated about a unit axis (pyglm's rotate)."""
    r = glm.rotate(glm.dvec3(*v), math.radians(degrees), glm.dvec3(*axis))
    return np.array([r.x, r.y, r.z])


def _vec(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def fly(cam: Camera, right: float, up: float, forward: float) -> Camera:
    """Move eye and target together along the camera's axes (the original demo's keys)."""
    r, u, f = _basis(cam)
    distance = float(np.linalg.norm(np.subtract(cam.target, cam.position)))
    step = max(0.05, 0.04 * distance)
    d = step * (right * r + up * u + forward * f)
    return dataclasses.replace(cam, position=_vec(np.add(cam.position, d)),
                               target=_vec(np.add(cam.target, d)))


def orbit(cam: Camera, yaw: float, pitch: float) -> Camera:
    """Move the eye about the target: positive yaw to the right, positive pitch up (within
    +-89 degrees, so lookAt never degenerates)."""
    world_up = _unit(np.asarray(cam.up, dtype=float))
    offset = np.subtract(cam.position, cam.target)
    offset = _rotate(offset, world_up, yaw)
    length = float(np.linalg.norm(offset))
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, np.dot(offset, world_up) / length))))
    new = max(-89.0, min(89.0, elevation + pitch))
    axis = _unit(np.cross(world_up, offset))
    if np.linalg.norm(axis) > 0.5:
        offset = _rotate(offset, axis, -(new - elevation))
    return dataclasses.replace(cam, position=_vec(np.add(cam.target, offset)))


def zoom(cam: Camera, steps: int) -> Camera:
    """Each wheel step narrows (negative) or widens the field of view by 10 %, clamped."""
    fov = cam.fov * (1.1 ** steps)
    return dataclasses.replace(cam, fov=float(min(max(fov, FOV_RANGE[0]), FOV_RANGE[1])))


def turntable(cam: Camera, fraction: float) -> Camera:
    """The camera orbited about its `up` axis through the target by `fraction` of a turn (the
    eye moves right, as the viewer's orbit does); a whole turn returns the camera itself, so
    frame 0 of a turntable is exactly the unorbited render."""
    turn = fraction % 1.0
    return cam if turn == 0.0 else orbit(cam, 360.0 * turn, 0.0)
