"""What a frame is made of on its way through the renderer, in one module both sides import.

The pipeline places draw items (`FrameSetup`) and packs them end to end (`Packed`); the shading
passes read them. Here, not in the pipeline, so the passes can name their arguments' types
without importing the pipeline that calls them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from termphong.mesh import textures


@dataclass
class DrawItem:
    """One object in world space: the unit the pipeline and the GL oracle both draw."""

    positions: np.ndarray  # (n, 3) float64
    normals: np.ndarray  # (n, 3) float64, unit
    faces: np.ndarray  # (m, 3) int32
    material: np.ndarray  # (10,) float64
    unlit: tuple[float, float, float] | None = None
    name: str = ""
    uvs: np.ndarray | None = None  # (n, 2) float64, with `texture`
    colors: np.ndarray | None = None  # (n, 3) float64 vertex colours
    texture: textures.Texture | None = None  # multiplies ambient and diffuse (texturing.py)


@dataclass
class FrameSetup:
    items: list[DrawItem]
    view: np.ndarray
    proj: np.ndarray
    eye: np.ndarray
    lights: np.ndarray  # (k, 12)
    background: np.ndarray  # (3,)
    width: int
    height: int

    @property
    def triangles(self) -> int:
        return sum(int(i.faces.shape[0]) for i in self.items)


@dataclass
class Packed:
    """All items concatenated into one set of arrays, as the kernels take them."""

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    face_obj: np.ndarray
    vertex_obj: np.ndarray
    face_normals: np.ndarray
    materials: np.ndarray
    unlit: np.ndarray  # (k, 4): flag, r, g, b
    surface: Surface | None = None  # textures and vertex colours; None for a plain frame


@dataclass
class Surface:
    """What a frame with textures or vertex colours adds (texturing.py reads it)."""

    uvs: np.ndarray  # (n, 2) per packed vertex (zeros where untextured)
    colors: np.ndarray  # (n, 3) per packed vertex (ones where none)
    obj_texture: np.ndarray  # (k,) int32 index into the atlas, -1 for none
    atlas: textures.Atlas
    lit_materials: np.ndarray  # (k, 10) the materials with ks zeroed: ambient + diffuse
    spec_materials: np.ndarray  # (k, 10) with ka and kd zeroed: specular alone
    spec_unlit: np.ndarray  # (k, 4) unlit flags with black colours (a lamp has no specular)
