"""What a frame is made of on its way through the renderer, in one module both sides import.

The pipeline places draw items (`FrameSetup`) and packs them end to end (`Packed`); the shading
kernels read them as one bundle (`ShadingFrame`, `AlbedoInputs`) built here once per frame, so a
new per-pixel input is a field and a line here. Apart from the pipeline, so that the passes can
name these types without importing the pipeline that calls them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from termphong.mesh import textures
from termphong.renderer import texturing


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


class ShadingFrame(NamedTuple):
    """What every shading kernel (shade_kernels.py) reads of one frame, shared by its threads
    and never written. numba takes it as one argument and compiles for its fields' types."""

    positions: np.ndarray  # (n, 3) float64, world
    normals: np.ndarray  # (n, 3) float64, world, unit
    faces: np.ndarray  # (m, 3) int32
    face_obj: np.ndarray  # (m,) int32: the draw item of each face
    vertex_obj: np.ndarray  # (n,) int32: the draw item of each vertex
    face_normals: np.ndarray  # (m, 3) float64
    materials: np.ndarray  # (k, 10) float64: the material each item is lit with
    unlit: np.ndarray  # (k, 4): flag, r, g, b
    eye: np.ndarray  # (3,) float64
    lights: np.ndarray  # (l, 12) float64, C-contiguous
    background: np.ndarray  # (3,) float64


class AlbedoInputs(NamedTuple):
    """What a textured frame's albedo reads (texturing.albedo, in its argument order)."""

    uvs: np.ndarray
    colors: np.ndarray
    obj_texture: np.ndarray
    first: np.ndarray  # the atlas's
    texels: np.ndarray
    levels: np.ndarray
    inv: np.ndarray  # (m, 9): each face's inverse corner matrix (texturing.face_inverse)
    width: int
    height: int


def shading_frame(setup: FrameSetup, packed: Packed,
                  materials: np.ndarray | None = None) -> ShadingFrame:
    """The kernels' view of a frame, lit with `materials` (default: the packed ones)."""
    return ShadingFrame(
        packed.positions, packed.normals, packed.faces, packed.face_obj, packed.vertex_obj,
        packed.face_normals, packed.materials if materials is None else materials,
        packed.unlit, setup.eye,
        np.ascontiguousarray(setup.lights, dtype=np.float64).reshape(-1, 12), setup.background)


def albedo_inputs(setup: FrameSetup, packed: Packed) -> AlbedoInputs:
    """A textured frame's albedo inputs; each face's inverse corner matrix made here."""
    surface = packed.surface
    atlas = surface.atlas
    inv = np.empty((len(packed.faces), 9))
    mvp = np.ascontiguousarray(setup.proj @ setup.view, dtype=np.float64)
    texturing.face_inverse(packed.positions, mvp, packed.faces, packed.face_obj,
                           surface.obj_texture, inv)
    return AlbedoInputs(surface.uvs, surface.colors, surface.obj_texture, atlas.first,
                        atlas.texels, atlas.levels, inv, setup.width, setup.height)
