"""Scenes: the model, its TOML schema and loader (with validation), framing, and the saver.

The TOML format is a contract (termphong's docs/scene-format.md). One concern per module:
`model` the dataclasses, `validate` the value checks, `schema` the section tables, `load`
reading files and bundled names, `bundled` the shipped scenes, `framing` the default scene
around a mesh, `save` writing (`toml_out` spells new text, `toml_edit` edits a file in place).
Bad input raises `SceneError`, one line for the user: the file, the key path (or the TOML line
and column), what was found and what is allowed, and the closest valid name where one exists.
It may import util and mesh (a scene object names its mesh); it knows no shading model and no
renderer.
"""

from termphong.scene.bundled import (
    bundled_names,
    bundled_scene_path,
    bundled_scenes,
    scenes_dir,
)
from termphong.scene.framing import bounding_sphere, scene_from_mesh
from termphong.scene.load import default_scene, load_scene
from termphong.scene.model import (
    DEFAULT_PRESET,
    GAMMAS,
    MAX_COORD,
    MAX_EXPONENT,
    MAX_LIGHT,
    MAX_SEGMENTS,
    MESH_EXTENSIONS,
    PRIMITIVES,
    RGB,
    Camera,
    Light,
    MaterialSpec,
    Scene,
    SceneError,
    SceneObject,
    Vec3,
)
from termphong.scene.save import save_scene, scene_to_toml

__all__ = [
    "DEFAULT_PRESET",
    "GAMMAS",
    "MAX_COORD",
    "MAX_EXPONENT",
    "MAX_LIGHT",
    "MAX_SEGMENTS",
    "MESH_EXTENSIONS",
    "PRIMITIVES",
    "RGB",
    "Camera",
    "Light",
    "MaterialSpec",
    "Scene",
    "SceneError",
    "SceneObject",
    "Vec3",
    "bounding_sphere",
    "bundled_names",
    "bundled_scene_path",
    "bundled_scenes",
    "default_scene",
    "load_scene",
    "save_scene",
    "scene_from_mesh",
    "scene_to_toml",
    "scenes_dir",
]
