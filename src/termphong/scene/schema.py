"""The scene schema: one `_Section` table per TOML section, keys named after dataclass fields.

Parsing, saving (only keys that differ from the dataclass defaults) and the defaults themselves
all come from these tables, so they cannot disagree. A mesh file an object names is loaded here
(through `termphong.mesh.load_file`, cached), so a broken mesh is reported at its key path.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from termphong.mesh import SHAPES, MeshError, load_file, warn
from termphong.scene import validate as v
from termphong.scene.model import (
    FILE_EDIT_FIELDS,
    GAMMAS,
    MAX_AO_SAMPLES,
    MAX_COORD,
    MAX_DEPTH_RATIO,
    MAX_EXPONENT,
    MAX_LIGHT,
    AmbientOcclusion,
    Camera,
    FileEdit,
    Light,
    MaterialSpec,
    Scene,
    SceneObject,
    file_material,
)
from termphong.util.limits import limit, override_hint


@dataclass
class Context:
    base: Path  # the directory mesh paths are relative to


def _plain(value: Any) -> Any:
    """Model value -> TOML value (tuples become arrays)."""
    return list(value) if isinstance(value, tuple) else value


@dataclass(frozen=True)
class _Key:
    parse: Callable[[Any, str, Context], Any]
    dump: Callable[[Any, Context], Any] = lambda value, ctx: _plain(value)
    always: bool = False  # written on save even when it equals the default
    # A key that is no field of the section's dataclass: `read` gets its value (written on
    # save when not empty), `apply(obj, value, where)` sets it once the rest is parsed.
    read: Callable[[Any], Any] | None = None
    apply: Callable[[Any, Any, str], None] | None = None
    section: _Section | None = None  # a table's or an array of tables' own keys


def _simple(parse: Callable[[Any, str], Any], **kw: Any) -> _Key:
    return _Key(lambda value, where, ctx: parse(value, where), **kw)


@dataclass(frozen=True)
class _Section:
    cls: type
    keys: dict[str, _Key]
    finish: Callable[[Any, dict[str, Any], str, Context], None] | None = None
    finish_dump: Callable[[Any, dict[str, Any], Context], None] | None = None
    label: str = ""  # where its keys go, as a message says it: "[camera]"


def _defaults(cls: type) -> dict[str, Any]:
    out = {}
    for f in fields(cls):
        if f.default is not MISSING:
            out[f.name] = f.default
        elif f.default_factory is not MISSING:
            out[f.name] = f.default_factory()
    return out


def parse_table(raw: Any, where: str, section: _Section, ctx: Context) -> Any:
    if not isinstance(raw, dict):
        raise v.expected(where, "a table", raw)
    v.check_keys(raw, where, section.keys, _elsewhere(section))
    values = {k: section.keys[k].parse(v, _join(where, k), ctx) for k, v in raw.items()}
    later = {k: values.pop(k) for k in list(values) if section.keys[k].apply is not None}
    obj = section.cls(**values)
    if section.finish is not None:
        section.finish(obj, raw, where, ctx)
    for k, value in later.items():
        section.keys[k].apply(obj, value, _join(where, k))  # type: ignore[misc]
    return obj


def _elsewhere(section: _Section) -> dict[str, str]:
    """key -> the other sections that take it ("[camera] or [[lights]]"), for messages."""
    places: dict[str, list[str]] = {}
    for other in (SCENE, _CAMERA, _LIGHT, _OBJECT, _OCCLUSION):
        if other is not section:
            for key in other.keys:
                places.setdefault(key, []).append(other.label)
    return {key: " or ".join(labels) for key, labels in places.items()}


def dump_table(obj: Any, section: _Section, ctx: Context) -> dict[str, Any]:
    defaults = _defaults(section.cls)
    out: dict[str, Any] = {}
    for key, spec in section.keys.items():
        if spec.read is not None:
            value = spec.read(obj)
            if value:
                out[key] = spec.dump(value, ctx)
            continue
        value = getattr(obj, key)
        if spec.always or value != defaults.get(key, MISSING):
            out[key] = spec.dump(value, ctx)
    if section.finish_dump is not None:
        section.finish_dump(obj, out, ctx)
    return out


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _table_key(section: _Section, always: bool = False) -> _Key:
    return _Key(lambda value, where, ctx: parse_table(value, where, section, ctx),
                lambda value, ctx: dump_table(value, section, ctx), always=always,
                section=section)


def _array_key(section: _Section, most: str, always: bool = False) -> _Key:
    """An array of tables of at most limit(`most`) items, counted before any is parsed."""

    def parse(value: Any, where: str, ctx: Context) -> list[Any]:
        if not isinstance(value, list):
            raise v.expected(where, f"an array of tables ([[{where}]])", value)
        if len(value) > limit(most):
            raise v.Invalid(where, f"{len(value)} {where}, over the limit of {limit(most)} "
                                   + override_hint(most))
        return [parse_table(item, f"{where}[{i}]", section, ctx)
                for i, item in enumerate(value)]

    return _Key(parse, lambda value, ctx: [dump_table(v, section, ctx) for v in value],
                always=always, section=section)


def _finish_camera(cam: Camera, raw: dict[str, Any], where: str, ctx: Context) -> None:
    if not cam.near < cam.far:
        raise v.Invalid(where, f"near ({v.fmt(cam.near)}) must be less than far "
                               f"({v.fmt(cam.far)})")
    if cam.near * MAX_DEPTH_RATIO < cam.far:
        raise v.Invalid(_join(where, "near"),
                        f"near ({v.fmt(cam.near)}) must be at least far / {v.fmt(MAX_DEPTH_RATIO)}"
                        f" ({v.fmt(cam.far / MAX_DEPTH_RATIO)}): closer, the depth buffer "
                        "cannot tell surfaces apart and objects vanish")
    view = np.subtract(cam.target, cam.position)
    if np.linalg.norm(view) < 1e-9:
        raise v.Invalid(_join(where, "target"), "the camera's target equals its position")
    if np.linalg.norm(np.cross(view / np.linalg.norm(view), cam.up)) < 1e-6:
        raise v.Invalid(_join(where, "up"), "up is zero or parallel to the view direction")


def _finish_object(obj: SceneObject, raw: dict[str, Any], where: str, ctx: Context) -> None:
    if "name" not in raw:
        obj.name = Path(obj.mesh).stem if obj.is_mesh_file else obj.mesh
    if "segments" in raw and obj.mesh != "sphere":
        raise v.Invalid(_join(where, "segments"),
                        f'only spheres have segments (this mesh is "{obj.mesh}")')
    if obj.is_mesh_file and "material" not in raw:
        obj.material = file_material()
    if obj.material.kind == "file" and not obj.is_mesh_file:
        raise v.Invalid(_join(where, "material"),
                        f'only mesh files have their own materials (this mesh is "{obj.mesh}")')
    for key in ("smooth", "lod"):
        if key in raw and not obj.is_mesh_file:
            raise v.Invalid(_join(where, key),
                            f'only mesh files have {key} (this mesh is "{obj.mesh}")')
    if obj.is_mesh_file:
        # absolute, links kept: a link's name gives the mesh's type
        resolved = Path(os.path.abspath(ctx.base / Path(obj.mesh).expanduser()))
        try:
            mesh = load_file(resolved, obj.smooth)  # cached: the renderer gets this very Mesh
        except MeshError as e:
            raise v.Invalid(_join(where, "mesh"), str(e)) from None
        warn(mesh, resolved)
        obj.mesh_path = resolved


def _finish_dump_object(obj: SceneObject, out: dict[str, Any], ctx: Context) -> None:
    if obj.mesh_path is not None:
        try:
            out["mesh"] = Path(os.path.relpath(obj.mesh_path, ctx.base)).as_posix()
        except ValueError:  # another drive (Windows): keep it absolute
            out["mesh"] = obj.mesh_path.as_posix()


def _apply_file_materials(obj: SceneObject, edits: dict[str, FileEdit], where: str) -> None:
    """Edits of the file's own materials: only with material = "file", and only of materials
    the file defines (a misspelt name would otherwise be an edit silently dropped)."""
    if obj.material.kind != "file":
        raise v.Invalid(where, 'only with material = "file" (a preset, mix or custom '
                               "material overrides all of the file's materials)")
    assert obj.mesh_path is not None  # "file" is refused for anything but a mesh file
    names = [m.name for m in load_file(obj.mesh_path, obj.smooth).materials if m is not None]
    for name in edits:
        if name not in names:
            listing = ", ".join(f'"{n}"' for n in dict.fromkeys(names)) or "none"
            raise v.Invalid(v.key_path(where, name),
                            f'the mesh file defines no material "{name}"'
                            f"{v.suggest(name, names)} (it defines: {listing})")
    obj.material.file_edits = edits


def _dump_file_materials(edits: dict[str, FileEdit]) -> dict[str, Any]:
    return {name: {k: _plain(getattr(edit, k)) for k in FILE_EDIT_FIELDS
                   if getattr(edit, k) is not None}
            for name, edit in edits.items() if not edit.empty}


def _dump_material(spec: MaterialSpec) -> Any:
    if spec.kind == "file":
        return "file"
    if spec.kind == "preset":
        return spec.preset
    if spec.kind == "mix":
        return {"mix": [spec.mix_a, spec.mix_b], "t": spec.t}
    m = spec.resolve()
    return {"ambient": list(m.ambient), "diffuse": list(m.diffuse),
            "specular": list(m.specular), "shininess": m.shininess}


_CAMERA = _Section(Camera, {
    "position": _simple(v.vector, always=True),
    "target": _simple(v.vector, always=True),
    "up": _simple(v.vector),
    "fov": _simple(v.number(v.Range(1.0, 170.0))),
    "near": _simple(v.number(v.Range(0.0, MAX_COORD, lo_open=True))),
    "far": _simple(v.number(v.Range(0.0, MAX_COORD, lo_open=True))),
}, finish=_finish_camera, label="[camera]")

_LIGHT = _Section(Light, {
    "position": _simple(v.vector, always=True),
    "ambient": _simple(v.colour(MAX_LIGHT)),
    "diffuse": _simple(v.colour(MAX_LIGHT)),
    "specular": _simple(v.colour(MAX_LIGHT)),
    "lamp": _simple(v.number(v.Range(0.0, MAX_COORD, hi_open=True))),
}, label="[[lights]]")

_OBJECT = _Section(SceneObject, {
    "name": _simple(v.text(nonempty=True), always=True),
    "mesh": _simple(v.mesh, always=True),
    "material": _Key(lambda value, where, ctx: v.material(value, where),
                     lambda value, ctx: _dump_material(value), always=True),
    "position": _simple(v.vector),
    "scale": _Key(lambda value, where, ctx: v.scale(value, where),
                  lambda s, ctx: s[0] if s[0] == s[1] == s[2] else list(s)),
    "axis": _simple(v.axis),
    "angle": _simple(v.number(v.COORD)),
    "spin": _simple(v.number(v.COORD)),
    "segments": _simple(v.segments),
    "smooth": _simple(v.boolean),
    "lod": _simple(v.lod),
    "file_materials": _Key(lambda value, where, ctx: v.file_materials(value, where),
                           lambda value, ctx: _dump_file_materials(value),
                           read=lambda obj: obj.material.file_edits
                           if obj.material.kind == "file" else {},
                           apply=_apply_file_materials),
}, finish=_finish_object, finish_dump=_finish_dump_object, label="[[objects]]")


_OCCLUSION = _Section(AmbientOcclusion, {
    "method": _simple(v.text(nonempty=True)),  # a plugin's name: resolved where plugins are
    "radius": _simple(v.number(v.Range(0.0, MAX_COORD, lo_open=True))),
    "samples": _simple(v.integer(1, MAX_AO_SAMPLES)),
}, label="[ambient_occlusion]")


def _triangles(obj: SceneObject) -> int:
    """Triangles of an object whose size does not depend on the frame ("auto" spheres do)."""
    shape = SHAPES.get(obj.mesh)
    if shape is not None:
        return 0 if shape.segmented and obj.segments == "auto" else shape.triangles(obj.segments)
    if obj.mesh_path is not None:
        return load_file(obj.mesh_path, obj.smooth).triangles  # cached: already loaded
    return 0


def _finish_scene(scene: Scene, raw: dict[str, Any], where: str, ctx: Context) -> None:
    total, most = sum(_triangles(obj) for obj in scene.objects), limit("MAX_FACES")
    if total > most:
        raise v.Invalid("objects", f"{total} triangles in all, over the limit of {most} "
                                   + override_hint("MAX_FACES"))
    for i, obj in enumerate(scene.objects):
        exponent = obj.material.resolve().shininess * scene.shininess_scale
        if exponent > MAX_EXPONENT:
            raise v.Invalid(f"objects[{i}].material",
                            f"exponent shininess * shininess_scale = {v.fmt(exponent)} "
                            f"exceeds {v.fmt(MAX_EXPONENT)}")


SCENE = _Section(Scene, {
    "title": _simple(v.text()),
    "background": _simple(v.colour(1.0)),
    "shininess_scale": _simple(v.number(v.Range(0.0, MAX_EXPONENT, lo_open=True))),
    "gamma": _simple(v.choice(GAMMAS)),
    "shader": _simple(v.text(nonempty=True)),
    "camera": _table_key(_CAMERA, always=True),
    "lights": _array_key(_LIGHT, "MAX_LIGHTS", always=True),
    "objects": _array_key(_OBJECT, "MAX_OBJECTS"),
    "ambient_occlusion": _table_key(_OCCLUSION),
}, finish=_finish_scene, label="the top level (before any [table])")
