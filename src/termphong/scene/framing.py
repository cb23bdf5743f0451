"""A default scene around one mesh file: the camera frames the mesh's bounding sphere.

Framing reads the same `Mesh` the renderer draws (`termphong.mesh.load_file`, cached), so what
is framed is exactly what is drawn: degenerate triangles already dropped, NaN vertices already
refused.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from termphong.mesh import MeshError, load_file, warn
from termphong.scene.model import (
    MAX_COORD,
    MAX_DEPTH_RATIO,
    Camera,
    Light,
    Scene,
    SceneError,
    SceneObject,
    Vec3,
    file_material,
)
from termphong.scene.validate import fmt


def bounding_sphere(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (of the bounding box) and radius enclosing all vertices; cheap and deterministic."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centre = (lo + hi) / 2.0
    return centre, float(np.sqrt(((vertices - centre) ** 2).sum(axis=1)).max())


def scene_from_mesh(path: str | Path) -> Scene:
    """A default scene around one mesh file: its own materials (pearl where it has none), one
    light behind the camera, framed view."""
    p = Path(path).expanduser()
    resolved = Path(os.path.abspath(p))  # links kept: the link's name gives the mesh's type
    try:
        mesh = load_file(resolved)  # smooth, as the object below: the renderer reuses it
    except MeshError as e:
        raise SceneError(f"{path}: {e.reason}") from None
    warn(mesh, path)
    used = np.zeros(len(mesh.positions), dtype=bool)
    used[mesh.faces.ravel()] = True  # the vertices the faces use, each once
    centre, radius = bounding_sphere(mesh.positions[used])
    if radius >= MAX_COORD / 10 or np.abs(centre).max() >= MAX_COORD / 10:
        raise SceneError(f"{path}: not a usable mesh: coordinates beyond {fmt(MAX_COORD / 10)}")
    camera = _framing_camera(centre, radius)
    eye = np.array(camera.position)
    offset = eye - centre
    light = eye + 0.5 * offset + np.array([0.3, 0.6, 0.0]) * np.linalg.norm(offset)
    return Scene(
        title=p.name,
        camera=camera,
        lights=[Light(position=_vec(light), lamp=0.0)],
        objects=[SceneObject(name=p.stem, mesh=p.name, material=file_material(),
                             mesh_path=resolved)],
        path=resolved,
    )


def _vec(v: np.ndarray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _framing_camera(centre: np.ndarray, radius: float, fov: float = 45.0,
                    margin: float = 1.15) -> Camera:
    """A camera slightly above the front, far enough that the sphere fits the vertical fov."""
    distance = margin * radius / math.sin(math.radians(fov) / 2.0)
    direction = np.array([0.0, 0.3, 1.0]) / math.hypot(0.3, 1.0)
    far = max(100.0, 10.0 * (distance + radius))
    near = max(min(0.1, 0.05 * radius), 2.0 * far / MAX_DEPTH_RATIO)  # the scene's own bound
    return Camera(position=_vec(centre + distance * direction), target=_vec(centre), fov=fov,
                  near=near, far=far)
