"""The scene model: plain dataclasses, mutable so the live side panel can edit them in place.

Defaults live here and only here: the loader, the saver (which writes only keys that differ
from these defaults), the docs and the side panel all read them from the dataclasses.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from termphong.mesh import MESH_SUFFIXES, PROCEDURAL, FileMaterial
from termphong.scene.materials import PRESETS, Material, mix
from termphong.util.text import safe_text

RGB = tuple[float, float, float]
Vec3 = tuple[float, float, float]

PRIMITIVES: tuple[str, ...] = PROCEDURAL
MESH_EXTENSIONS: tuple[str, ...] = MESH_SUFFIXES
GAMMAS: tuple[str, ...] = ("linear", "srgb")
DEFAULT_PRESET = "pearl"  # soft and light: reads well on any mesh under any shader

# Bounds. Generous, but they keep NaN, absurd sizes and overflowing exponents out of the renderer.
MAX_COORD = 1e6  # positions, scales
MIN_SCALE = 1.0 / MAX_COORD  # smaller, the model matrix's inverse overflows
MAX_DEPTH_RATIO = 1e9  # far / near; beyond it depth values collapse and objects vanish
MAX_LIGHT = 100.0  # light colours may exceed 1 (an HDR-ish intensity); materials may not
MAX_EXPONENT = 1e5  # shininess * shininess_scale
MAX_SEGMENTS = 1024  # rings and sectors a scene's `segments` may give (auto picks its own)
MAX_TRIANGLES = 10**9  # a lod triangle count
MAX_AO_SAMPLES = 1024  # ambient occlusion samples per pixel (and frame)
AO_OFF = "off"  # the ambient occlusion method that is none: every other name is a plugin's


class SceneError(Exception):
    """Bad scene or mesh input: the message is complete and meant for the user, no traceback.

    It quotes file text (key names, paths, values), so its control characters are escaped here,
    once for every message: a scene cannot send escape sequences to the terminal.
    """

    def __init__(self, message: str) -> None:
        super().__init__(safe_text(message))


FILE_EDIT_FIELDS: tuple[str, ...] = ("ambient", "diffuse", "specular", "exponent")
"""What a scene may change of a file's material (`[objects.file_materials.NAME]`)."""


@dataclass(frozen=True)
class FileEdit:
    """The fields of one of a mesh file's materials that the scene overrides; None keeps the
    file's value. `exponent` is the Phong exponent itself, as the file's (MTL's Ns) is."""

    ambient: RGB | None = None
    diffuse: RGB | None = None
    specular: RGB | None = None
    exponent: float | None = None

    def apply(self, material: FileMaterial) -> FileMaterial:
        return dataclasses.replace(material, **{k: getattr(self, k) for k in FILE_EDIT_FIELDS
                                                if getattr(self, k) is not None})

    @property
    def empty(self) -> bool:
        return all(getattr(self, k) is None for k in FILE_EDIT_FIELDS)


@dataclass
class MaterialSpec:
    """A material as the scene file gave it, so saving writes it back the same way."""

    kind: str  # 'preset' | 'mix' | 'custom' | 'file' (a mesh file's own materials)
    preset: str = ""
    mix_a: str = ""
    mix_b: str = ""
    t: float = 0.5
    custom: Material | None = None
    # kind "file": edits of the file's materials, by material name. Replaced, never mutated
    # (a render thread may be reading the old dict).
    file_edits: dict[str, FileEdit] = field(default_factory=dict)

    def edited(self, material: FileMaterial) -> FileMaterial:
        """One of the file's materials as this spec draws it: with the scene's edits of it."""
        edit = self.file_edits.get(material.name)
        return material if edit is None else edit.apply(material)

    def resolve(self) -> Material:
        """The effective Material (mix follows materials.mix: a*t + b*(1-t)); for "file", what
        faces the file gives no material get (and what the panel starts editing from)."""
        if self.kind == "file":
            return PRESETS[DEFAULT_PRESET]
        if self.kind == "preset":
            return PRESETS[self.preset]
        if self.kind == "mix":
            return mix(PRESETS[self.mix_a], PRESETS[self.mix_b], self.t)
        if self.kind == "custom" and self.custom is not None:
            return self.custom
        raise ValueError(f"incomplete material spec: {self!r}")


def default_material() -> MaterialSpec:
    return MaterialSpec("preset", preset=DEFAULT_PRESET)


def file_material() -> MaterialSpec:
    """A mesh file's default: the materials the file defines (pearl where it defines none)."""
    return MaterialSpec("file")


@dataclass
class Camera:
    """A look-at camera. fov is vertical, in degrees."""

    position: Vec3 = (0.0, 0.0, 8.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov: float = 45.0
    near: float = 0.1
    far: float = 100.0


@dataclass
class Light:
    """A point light. The default sits above, right of and behind the default camera."""

    position: Vec3 = (4.0, 6.0, 10.0)
    ambient: RGB = (1.0, 1.0, 1.0)
    diffuse: RGB = (1.0, 1.0, 1.0)
    specular: RGB = (1.0, 1.0, 1.0)
    lamp: float = 0.25  # edge of the unlit cube drawn at the light; 0 draws none


@dataclass
class AmbientOcclusion:
    """How the ambient term is occluded (docs/scene-format.md). `method` is "off" or the name of
    a `termphong.occlusion` plugin ("ssao", "raytraced", ...): it is resolved where plugins
    are (`occlusion.get_method`), like a shader name, not when the scene loads."""

    method: str = AO_OFF
    radius: float = 1.0  # world units: geometry farther than this along a ray does not occlude
    samples: int = 16  # per pixel (ssao) or per point and frame (raytraced)


@dataclass(eq=False)
class SceneObject:
    """One drawn object: model = translate(position) * scale * rotate(axis, angle + spin*t)."""

    name: str = "cube"
    mesh: str = "cube"  # 'cube' | 'pyramid' | 'sphere' | 'plane' | a mesh file path as written
    material: MaterialSpec = field(default_factory=default_material)
    position: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    axis: Vec3 = (0.0, 0.0, 1.0)  # unit length (normalised on load)
    angle: float = 0.0  # degrees at time 0
    spin: float = 0.0  # degrees per second
    segments: tuple[int, int] | str = "auto"  # spheres only: (rings, sectors) or 'auto'
    smooth: bool = True  # mesh files only
    lod: int | str = "auto"  # mesh files only: 'auto' | 'full' | a triangle count
    mesh_path: Path | None = None  # mesh files only: the resolved absolute path

    @property
    def is_mesh_file(self) -> bool:
        return self.mesh not in PRIMITIVES

    def _identity(self) -> tuple[Any, ...]:
        # A mesh file is identified by where it is, not by how the path was spelled: a scene
        # saved elsewhere spells it relative to its new directory but draws the same thing.
        mesh = self.mesh_path if self.mesh_path is not None else self.mesh
        return (self.name, mesh, self.material, self.position, self.scale, self.axis,
                self.angle, self.spin, self.segments, self.smooth, self.lod)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SceneObject):
            return NotImplemented
        return self._identity() == other._identity()

    __hash__ = None  # type: ignore[assignment]  # mutable


@dataclass
class Scene:
    """A whole scene. `path` (the source file) takes no part in equality."""

    title: str = ""
    background: RGB = (0.2, 0.3, 0.3)  # the original demo's
    shininess_scale: float = 128.0  # exponent = shininess * this (the material table's convention)
    gamma: str = "linear"  # 'linear' (as the original) | 'srgb'
    shader: str = "blinn"  # the original demo's default
    camera: Camera = field(default_factory=Camera)
    lights: list[Light] = field(default_factory=lambda: [Light()])
    objects: list[SceneObject] = field(default_factory=list)
    ambient_occlusion: AmbientOcclusion = field(default_factory=AmbientOcclusion)
    path: Path | None = field(default=None, compare=False)

    def material_array(self, obj: SceneObject) -> np.ndarray:
        """The plugin contract's float64 (10,) [ka, kd, ks, exponent] for one object."""
        return obj.material.resolve().as_array(self.shininess_scale)

    def lights_array(self) -> np.ndarray:
        """The plugin contract's float64 (k, 12) [x, y, z, ambient, diffuse, specular]."""
        rows = [[*li.position, *li.ambient, *li.diffuse, *li.specular] for li in self.lights]
        return np.array(rows, dtype=np.float64).reshape(len(rows), 12)


