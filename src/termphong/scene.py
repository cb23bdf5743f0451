"""The scene model, its TOML loader (with validation) and its saver.

The TOML format is a contract (DESIGN.md, "Scene files"). The schema lives in ONE place, the
`_Section` tables below: each key names a dataclass field and the function that validates it.
Defaults come from the dataclasses themselves, so the loader, the saver (which writes only keys
that differ from their defaults), the docs and the side panel cannot disagree.

Bad input raises `SceneError` with one human message: the file, the key path (or the TOML line
and column), what was found and what is allowed, and the closest valid name where one exists.
"""

from __future__ import annotations

import difflib
import importlib.resources
import json
import math
import os
import re
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from termphong.image import atomic_write
from termphong.materials import PRESETS, Material, mix

RGB = tuple[float, float, float]
Vec3 = tuple[float, float, float]

PRIMITIVES: tuple[str, ...] = ("cube", "pyramid", "sphere")
MESH_EXTENSIONS: tuple[str, ...] = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
GAMMAS: tuple[str, ...] = ("linear", "srgb")
DEFAULT_PRESET = "pearl"  # soft and light: reads well on any mesh under any shader

# Bounds. Generous, but they keep NaN, absurd sizes and overflowing exponents out of the renderer.
MAX_COORD = 1e6  # positions, scales
MAX_LIGHT = 100.0  # light colours may exceed 1 (an HDR-ish intensity); materials may not
MAX_EXPONENT = 1e5  # shininess * shininess_scale
MAX_SEGMENTS = 1024


class SceneError(Exception):
    """Bad scene or mesh input: the message is complete and meant for the user, no traceback."""


# --------------------------------------------------------------------------------------------
# The data model. Mutable: the live side panel edits it in place and the next frame reads it.


@dataclass
class MaterialSpec:
    """A material as the scene file gave it, so saving writes it back the same way."""

    kind: str  # 'preset' | 'mix' | 'custom'
    preset: str = ""
    mix_a: str = ""
    mix_b: str = ""
    t: float = 0.5
    custom: Material | None = None

    def resolve(self) -> Material:
        """The effective Material (mix follows materials.mix: a*t + b*(1-t))."""
        if self.kind == "preset":
            return PRESETS[self.preset]
        if self.kind == "mix":
            return mix(PRESETS[self.mix_a], PRESETS[self.mix_b], self.t)
        if self.kind == "custom" and self.custom is not None:
            return self.custom
        raise ValueError(f"incomplete material spec: {self!r}")


def _default_material() -> MaterialSpec:
    return MaterialSpec("preset", preset=DEFAULT_PRESET)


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


@dataclass(eq=False)
class SceneObject:
    """One drawn object: model = translate(position) * scale * rotate(axis, angle + spin*t)."""

    name: str = "cube"
    mesh: str = "cube"  # 'cube' | 'pyramid' | 'sphere' | a mesh file path as written
    material: MaterialSpec = field(default_factory=_default_material)
    position: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    axis: Vec3 = (0.0, 0.0, 1.0)  # unit length (normalised on load)
    angle: float = 0.0  # degrees at time 0
    spin: float = 0.0  # degrees per second
    segments: tuple[int, int] | str = "auto"  # spheres only: (rings, sectors) or 'auto'
    smooth: bool = True  # mesh files only
    mesh_path: Path | None = None  # mesh files only: the resolved absolute path

    @property
    def is_mesh_file(self) -> bool:
        return self.mesh not in PRIMITIVES

    def _identity(self) -> tuple[Any, ...]:
        # A mesh file is identified by where it is, not by how the path was spelled: a scene
        # saved elsewhere spells it relative to its new directory but draws the same thing.
        mesh = self.mesh_path if self.mesh_path is not None else self.mesh
        return (self.name, mesh, self.material, self.position, self.scale, self.axis,
                self.angle, self.spin, self.segments, self.smooth)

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
    path: Path | None = field(default=None, compare=False)

    def material_array(self, obj: SceneObject) -> np.ndarray:
        """The plugin contract's float64 (10,) [ka, kd, ks, exponent] for one object."""
        return obj.material.resolve().as_array(self.shininess_scale)

    def lights_array(self) -> np.ndarray:
        """The plugin contract's float64 (k, 12) [x, y, z, ambient, diffuse, specular]."""
        rows = [[*li.position, *li.ambient, *li.diffuse, *li.specular] for li in self.lights]
        return np.array(rows, dtype=np.float64).reshape(len(rows), 12)


# --------------------------------------------------------------------------------------------
# Validators: (TOML value, key path) -> model value, or raise _Invalid.


class _Invalid(Exception):
    """A semantic error at a key path; load_scene prefixes the file name."""

    def __init__(self, where: str, message: str) -> None:
        super().__init__(f"{where}: {message}" if where else message)


def _show(value: Any) -> str:
    """A value as the user wrote it (TOML spelling), with its kind when that helps."""
    text = _toml_value(value, lenient=True)
    if len(text) > 60:
        text = text[:57] + "..."
    if isinstance(value, str):
        return f"{text} (a string)"
    if isinstance(value, bool):
        return f"{text} (a boolean)"
    if isinstance(value, dict):
        return "a table" if not value else f"a table {text}"
    if isinstance(value, list):
        return f"{text} ({len(value)} value{'s' if len(value) != 1 else ''})"
    return text


def _expected(where: str, what: str, found: Any) -> _Invalid:
    return _Invalid(where, f"expected {what}, found {_show(found)}")


def _suggest(word: str, options: Iterable[str]) -> str:
    """'; did you mean "x"?' for the closest option (ignoring case), or ''."""
    by_folded = {o.casefold(): o for o in options}
    close = difflib.get_close_matches(word.casefold(), list(by_folded), n=1, cutoff=0.6)
    return f'; did you mean "{by_folded[close[0]]}"?' if close else ""


def _fmt(x: float) -> str:
    """A bound or value for a message: 1e6 rather than 1000000.0, 45 rather than 45.0."""
    if x >= 1e4 and math.log10(x).is_integer():
        return f"1e{int(math.log10(x))}"
    return f"{x:g}".replace("e+0", "e").replace("e+", "e")


def _as_float(value: Any) -> float | None:
    """A finite float, or None (bools are not numbers; huge ints overflow to None)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        x = float(value)
    except OverflowError:
        return None
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class _Range:
    """An interval of finite numbers that can describe itself in a message."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def __contains__(self, x: float) -> bool:
        lo_ok = self.lo is None or (x > self.lo if self.lo_open else x >= self.lo)
        hi_ok = self.hi is None or (x < self.hi if self.hi_open else x <= self.hi)
        return lo_ok and hi_ok

    def describe(self) -> str:
        if self.lo is None and self.hi is None:
            return "finite"
        if self.lo is not None and self.hi is not None and not self.lo_open and not self.hi_open:
            return f"in [{_fmt(self.lo)}, {_fmt(self.hi)}]"
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {_fmt(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {_fmt(self.hi)}")
        return " and ".join(parts)


_COORD = _Range(-MAX_COORD, MAX_COORD, True, True)
_SIZE = _Range(0.0, MAX_COORD, True, True)


def _number(rng: _Range = _Range()) -> Callable[[Any, str], float]:
    what = f"a number {rng.describe()}"

    def parse(value: Any, where: str) -> float:
        x = _as_float(value)
        if x is None or x not in rng:
            raise _expected(where, what, value)
        return x

    return parse


def _triple(rng: _Range, what: str) -> Callable[[Any, str], Vec3]:
    def parse(value: Any, where: str) -> Vec3:
        if not isinstance(value, list) or len(value) != 3:
            raise _expected(where, what, value)
        xs = [_as_float(v) for v in value]
        if any(x is None or x not in rng for x in xs):
            raise _expected(where, what, value)
        return (xs[0], xs[1], xs[2])  # type: ignore[return-value]

    return parse


def _colour(hi: float) -> Callable[[Any, str], RGB]:
    return _triple(_Range(0.0, hi), f"a colour: 3 numbers in [0, {_fmt(hi)}]")


_vector = _triple(_COORD, f"a point: 3 numbers with |x| < {_fmt(MAX_COORD)}")


def _normalise(v: Vec3) -> Vec3:
    """Unit vector; an already-unit vector is returned unchanged so save/load round-trips."""
    n = math.sqrt(sum(c * c for c in v))
    if abs(n - 1.0) <= 1e-12:
        return v
    return (v[0] / n, v[1] / n, v[2] / n)


def _axis(value: Any, where: str) -> Vec3:
    v = _vector(value, where)
    if math.sqrt(sum(c * c for c in v)) < 1e-12:
        raise _expected(where, "a non-zero rotation axis", value)
    return _normalise(v)


def _scale(value: Any, where: str) -> Vec3:
    what = f"a number or [x, y, z], each > 0 and < {_fmt(MAX_COORD)}"
    if not isinstance(value, list):
        x = _as_float(value)
        if x is None or x not in _SIZE:
            raise _expected(where, what, value)
        return (x, x, x)
    return _triple(_SIZE, what)(value, where)


def _segments(value: Any, where: str) -> tuple[int, int] | str:
    what = (f'"auto" or [rings, sectors] with 2 <= rings <= {MAX_SEGMENTS} '
            f"and 3 <= sectors <= {MAX_SEGMENTS}")
    if value == "auto":
        return "auto"
    if (isinstance(value, list) and len(value) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
            and 2 <= value[0] <= MAX_SEGMENTS and 3 <= value[1] <= MAX_SEGMENTS):
        return (value[0], value[1])
    raise _expected(where, what, value)


def _text(nonempty: bool = False) -> Callable[[Any, str], str]:
    what = "a non-empty string" if nonempty else "a string"

    def parse(value: Any, where: str) -> str:
        if not isinstance(value, str) or (nonempty and not value.strip()):
            raise _expected(where, what, value)
        return value

    return parse


def _choice(options: tuple[str, ...]) -> Callable[[Any, str], str]:
    def parse(value: Any, where: str) -> str:
        allowed = ", ".join(f'"{o}"' for o in options)
        if not isinstance(value, str):
            raise _expected(where, f"one of {allowed}", value)
        if value not in options:
            raise _Invalid(where, f'unknown value "{value}"{_suggest(value, options)} '
                                  f"(allowed: {allowed})")
        return value

    return parse


def _boolean(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise _expected(where, "true or false", value)
    return value


def _mesh(value: Any, where: str) -> str:
    what = "cube, pyramid, sphere or a mesh file (" + " ".join(MESH_EXTENSIONS) + ")"
    if not isinstance(value, str) or not value.strip():
        raise _expected(where, what, value)
    if value in PRIMITIVES or Path(value).suffix.lower() in MESH_EXTENSIONS:
        return value
    raise _Invalid(where, f'unknown mesh "{value}"{_suggest(value, PRIMITIVES)} '
                          f"(allowed: {what})")


def _preset(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise _expected(where, "a preset name", value)
    if value not in PRESETS:
        raise _Invalid(where, f'unknown preset "{value}"{_suggest(value, PRESETS)} '
                              f"(termphong materials lists all {len(PRESETS)})")
    return value


_MIX_KEYS = ("mix", "t")
_CUSTOM_KEYS = ("ambient", "diffuse", "specular", "shininess")
_MATERIAL_COLOUR = _colour(1.0)
_SHININESS = _number(_Range(0.0, MAX_EXPONENT))
_MIX_T = _number(_Range(0.0, 1.0))


def _material(value: Any, where: str) -> MaterialSpec:
    """A preset name, { mix = [a, b], t = 0.5 }, or { ambient, diffuse, specular, shininess }."""
    if isinstance(value, str):
        return MaterialSpec("preset", preset=_preset(value, where))
    if not isinstance(value, dict):
        raise _expected(where, "a preset name or an inline table", value)
    kind_keys = _MIX_KEYS if "mix" in value else _CUSTOM_KEYS
    _check_keys(value, where, kind_keys, also=_MIX_KEYS + _CUSTOM_KEYS)
    if "mix" in value:
        parents = value["mix"]
        if not isinstance(parents, list) or len(parents) != 2:
            raise _expected(f"{where}.mix", "two preset names [a, b]", parents)
        a = _preset(parents[0], f"{where}.mix[0]")
        b = _preset(parents[1], f"{where}.mix[1]")
        t = _MIX_T(value["t"], f"{where}.t") if "t" in value else 0.5
        return MaterialSpec("mix", mix_a=a, mix_b=b, t=t)
    missing = [k for k in _CUSTOM_KEYS if k not in value]
    if missing:
        raise _Invalid(where, "a custom material needs ambient, diffuse, specular and "
                              f"shininess; missing {', '.join(missing)}")
    custom = Material(
        _MATERIAL_COLOUR(value["ambient"], f"{where}.ambient"),
        _MATERIAL_COLOUR(value["diffuse"], f"{where}.diffuse"),
        _MATERIAL_COLOUR(value["specular"], f"{where}.specular"),
        _SHININESS(value["shininess"], f"{where}.shininess"),
    )
    return MaterialSpec("custom", custom=custom)


def _dump_material(spec: MaterialSpec) -> Any:
    if spec.kind == "preset":
        return spec.preset
    if spec.kind == "mix":
        return {"mix": [spec.mix_a, spec.mix_b], "t": spec.t}
    m = spec.resolve()
    return {"ambient": list(m.ambient), "diffuse": list(m.diffuse),
            "specular": list(m.specular), "shininess": m.shininess}


# --------------------------------------------------------------------------------------------
# The schema: one table per section. Keys are the dataclass field names.


@dataclass
class _Context:
    base: Path  # the directory mesh paths are relative to


def _plain(value: Any) -> Any:
    """Model value -> TOML value (tuples become arrays)."""
    return list(value) if isinstance(value, tuple) else value


@dataclass(frozen=True)
class _Key:
    parse: Callable[[Any, str, _Context], Any]
    dump: Callable[[Any, _Context], Any] = lambda value, ctx: _plain(value)
    always: bool = False  # written on save even when it equals the default


def _simple(parse: Callable[[Any, str], Any], **kw: Any) -> _Key:
    return _Key(lambda value, where, ctx: parse(value, where), **kw)


@dataclass(frozen=True)
class _Section:
    cls: type
    keys: dict[str, _Key]
    finish: Callable[[Any, dict[str, Any], str, _Context], None] | None = None
    finish_dump: Callable[[Any, dict[str, Any], _Context], None] | None = None


def _defaults(cls: type) -> dict[str, Any]:
    out = {}
    for f in fields(cls):
        if f.default is not MISSING:
            out[f.name] = f.default
        elif f.default_factory is not MISSING:
            out[f.name] = f.default_factory()
    return out


def _check_keys(raw: dict[str, Any], where: str, allowed: Iterable[str],
                also: Iterable[str] = ()) -> None:
    allowed = list(allowed)
    for key in raw:
        if key not in allowed:
            hint = _suggest(key, list(allowed) + [k for k in also if k not in allowed])
            listing = ", ".join(allowed)
            raise _Invalid(where, f'unknown key "{key}"{hint} (allowed: {listing})')


def _parse_table(raw: Any, where: str, section: _Section, ctx: _Context) -> Any:
    if not isinstance(raw, dict):
        raise _expected(where, "a table", raw)
    _check_keys(raw, where, section.keys)
    values = {k: section.keys[k].parse(v, _join(where, k), ctx) for k, v in raw.items()}
    obj = section.cls(**values)
    if section.finish is not None:
        section.finish(obj, raw, where, ctx)
    return obj


def _dump_table(obj: Any, section: _Section, ctx: _Context) -> dict[str, Any]:
    defaults = _defaults(section.cls)
    out: dict[str, Any] = {}
    for key, spec in section.keys.items():
        value = getattr(obj, key)
        if spec.always or value != defaults.get(key, MISSING):
            out[key] = spec.dump(value, ctx)
    if section.finish_dump is not None:
        section.finish_dump(obj, out, ctx)
    return out


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _table_key(section: _Section, always: bool = False) -> _Key:
    return _Key(lambda value, where, ctx: _parse_table(value, where, section, ctx),
                lambda value, ctx: _dump_table(value, section, ctx), always=always)


def _array_key(section: _Section, always: bool = False) -> _Key:
    def parse(value: Any, where: str, ctx: _Context) -> list[Any]:
        if not isinstance(value, list):
            raise _expected(where, f"an array of tables ([[{where}]])", value)
        return [_parse_table(item, f"{where}[{i}]", section, ctx)
                for i, item in enumerate(value)]

    return _Key(parse, lambda value, ctx: [_dump_table(v, section, ctx) for v in value],
                always=always)


def _finish_camera(cam: Camera, raw: dict[str, Any], where: str, ctx: _Context) -> None:
    if not cam.near < cam.far:
        raise _Invalid(where, f"near ({_fmt(cam.near)}) must be less than far ({_fmt(cam.far)})")
    view = np.subtract(cam.target, cam.position)
    if np.linalg.norm(view) < 1e-9:
        raise _Invalid(_join(where, "target"), "the camera's target equals its position")
    if np.linalg.norm(np.cross(view / np.linalg.norm(view), cam.up)) < 1e-6:
        raise _Invalid(_join(where, "up"), "up is zero or parallel to the view direction")


def _finish_object(obj: SceneObject, raw: dict[str, Any], where: str, ctx: _Context) -> None:
    if "name" not in raw:
        obj.name = Path(obj.mesh).stem if obj.is_mesh_file else obj.mesh
    if "segments" in raw and obj.mesh != "sphere":
        raise _Invalid(_join(where, "segments"),
                       f'only spheres have segments (this mesh is "{obj.mesh}")')
    if "smooth" in raw and not obj.is_mesh_file:
        raise _Invalid(_join(where, "smooth"),
                       f'only mesh files have smooth (this mesh is "{obj.mesh}")')
    if obj.is_mesh_file:
        resolved = (ctx.base / Path(obj.mesh).expanduser()).resolve()
        if not resolved.exists():
            raise _Invalid(_join(where, "mesh"), f"no such mesh file {resolved}")
        if not resolved.is_file():
            raise _Invalid(_join(where, "mesh"), f"not a file: {resolved}")
        obj.mesh_path = resolved


def _finish_dump_object(obj: SceneObject, out: dict[str, Any], ctx: _Context) -> None:
    if obj.mesh_path is not None:
        try:
            out["mesh"] = Path(os.path.relpath(obj.mesh_path, ctx.base)).as_posix()
        except ValueError:  # another drive (Windows): keep it absolute
            out["mesh"] = obj.mesh_path.as_posix()


_CAMERA = _Section(Camera, {
    "position": _simple(_vector, always=True),
    "target": _simple(_vector, always=True),
    "up": _simple(_vector),
    "fov": _simple(_number(_Range(1.0, 170.0))),
    "near": _simple(_number(_Range(0.0, MAX_COORD, lo_open=True))),
    "far": _simple(_number(_Range(0.0, MAX_COORD, lo_open=True))),
}, finish=_finish_camera)

_LIGHT = _Section(Light, {
    "position": _simple(_vector, always=True),
    "ambient": _simple(_colour(MAX_LIGHT)),
    "diffuse": _simple(_colour(MAX_LIGHT)),
    "specular": _simple(_colour(MAX_LIGHT)),
    "lamp": _simple(_number(_Range(0.0, MAX_COORD, hi_open=True))),
})

_OBJECT = _Section(SceneObject, {
    "name": _simple(_text(nonempty=True), always=True),
    "mesh": _simple(_mesh, always=True),
    "material": _Key(lambda v, where, ctx: _material(v, where),
                     lambda v, ctx: _dump_material(v), always=True),
    "position": _simple(_vector),
    "scale": _Key(lambda v, where, ctx: _scale(v, where),
                  lambda v, ctx: v[0] if v[0] == v[1] == v[2] else list(v)),
    "axis": _simple(_axis),
    "angle": _simple(_number(_COORD)),
    "spin": _simple(_number(_COORD)),
    "segments": _simple(_segments),
    "smooth": _simple(_boolean),
}, finish=_finish_object, finish_dump=_finish_dump_object)


def _finish_scene(scene: Scene, raw: dict[str, Any], where: str, ctx: _Context) -> None:
    for i, obj in enumerate(scene.objects):
        exponent = obj.material.resolve().shininess * scene.shininess_scale
        if exponent > MAX_EXPONENT:
            raise _Invalid(f"objects[{i}].material",
                           f"exponent shininess * shininess_scale = {_fmt(exponent)} "
                           f"exceeds {_fmt(MAX_EXPONENT)}")


_SCENE = _Section(Scene, {
    "title": _simple(_text()),
    "background": _simple(_colour(1.0)),
    "shininess_scale": _simple(_number(_Range(0.0, MAX_EXPONENT, lo_open=True))),
    "gamma": _simple(_choice(GAMMAS)),
    "shader": _simple(_text(nonempty=True)),
    "camera": _table_key(_CAMERA, always=True),
    "lights": _array_key(_LIGHT, always=True),
    "objects": _array_key(_OBJECT),
}, finish=_finish_scene)


# --------------------------------------------------------------------------------------------
# Loading.

_TOML_POSITION = re.compile(r"\s*\(at line (\d+), column (\d+)\)$")
_TOML_AT_END = re.compile(r"\s*\(at end of document\)$")


def _parse_text(text: str, shown: str, base: Path) -> Scene:
    """TOML text -> validated Scene; every error becomes SceneError naming `shown`."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        line, col = getattr(e, "lineno", None), getattr(e, "colno", None)
        if (m := _TOML_POSITION.search(msg)) is not None:
            line, col = int(m[1]), int(m[2])
        elif _TOML_AT_END.search(msg) is not None:
            lines = text.split("\n")
            line, col = len(lines), len(lines[-1]) + 1
        msg = _TOML_AT_END.sub("", _TOML_POSITION.sub("", msg))
        where = f"line {line}, column {col}: " if line is not None else ""
        raise SceneError(f"{shown}: {where}invalid TOML: {msg}") from None
    try:
        return _parse_table(raw, "", _SCENE, _Context(base))
    except _Invalid as e:
        raise SceneError(f"{shown}: {e}") from None


def load_scene(path: str | Path) -> Scene:
    """Load a scene (TOML) or a mesh file (which gets a default scene around it)."""
    p = Path(path).expanduser()
    shown = str(path)
    if not p.exists():
        raise SceneError(f"{shown}: no such file")
    if p.is_dir():
        raise SceneError(f"{shown}: is a directory, not a scene or mesh file")
    if p.suffix.lower() in MESH_EXTENSIONS:
        return scene_from_mesh(p)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise SceneError(f"{shown}: cannot read: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError(f"{shown}: not a scene file: byte {e.start} is not UTF-8 text "
                         f"(scene files are TOML; mesh files need one of "
                         f"{' '.join(MESH_EXTENSIONS)})") from None
    scene = _parse_text(text, shown, p.resolve().parent)
    scene.path = p.resolve()
    return scene


def read_mesh(path: str | Path, shown: str | None = None) -> Any:
    """trimesh.load(path, force='mesh'), every failure a SceneError naming `shown` (or path)."""
    import trimesh  # slow to import; only mesh files need it

    p = Path(shown if shown is not None else path)
    path = Path(path)
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as e:  # trimesh raises many kinds; all mean "cannot read this mesh"
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise SceneError(f"{p}: cannot read mesh: {first}") from None
    faces = getattr(mesh, "faces", None)
    if faces is None or len(faces) == 0:
        raise SceneError(f"{p}: not a usable mesh: it has no faces")
    if not np.all(np.isfinite(mesh.vertices)):
        raise SceneError(f"{p}: not a usable mesh: it has non-finite vertex coordinates")
    return mesh


def bounding_sphere(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (of the bounding box) and radius enclosing all vertices; cheap and deterministic."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centre = (lo + hi) / 2.0
    return centre, float(np.sqrt(((vertices - centre) ** 2).sum(axis=1)).max())


def scene_from_mesh(path: str | Path) -> Scene:
    """A default scene around one mesh file: pearl, one light behind the camera, framed view."""
    p = Path(path).expanduser()
    if not p.exists():
        raise SceneError(f"{path}: no such file")
    if p.is_dir():
        raise SceneError(f"{path}: is a directory, not a scene or mesh file")
    resolved = p.resolve()
    mesh = read_mesh(resolved, str(path))
    used = np.asarray(mesh.vertices, dtype=np.float64)[np.asarray(mesh.faces).ravel()]
    centre, radius = bounding_sphere(used)
    if not radius > 0:
        raise SceneError(f"{path}: not a usable mesh: all its vertices are one point")
    if radius >= MAX_COORD / 10 or np.abs(centre).max() >= MAX_COORD / 10:
        raise SceneError(f"{path}: not a usable mesh: coordinates beyond {_fmt(MAX_COORD / 10)}")
    camera = _framing_camera(centre, radius)
    eye = np.array(camera.position)
    offset = eye - centre
    light = eye + 0.5 * offset + np.array([0.3, 0.6, 0.0]) * np.linalg.norm(offset)
    return Scene(
        title=p.name,
        camera=camera,
        lights=[Light(position=_vec(light), lamp=0.0)],
        objects=[SceneObject(name=p.stem, mesh=p.name, material=_default_material(),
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
    return Camera(position=_vec(centre + distance * direction), target=_vec(centre), fov=fov,
                  near=min(0.1, 0.05 * radius), far=max(100.0, 10.0 * (distance + radius)))


# --------------------------------------------------------------------------------------------
# Bundled scenes.


def _scenes_dir() -> Path:
    return Path(str(importlib.resources.files("termphong") / "scenes"))


def bundled_scenes() -> list[str]:
    """Names (without .toml) of the scenes shipped inside the package."""
    return sorted(p.stem for p in _scenes_dir().glob("*.toml"))


def bundled_scene_path(name: str) -> Path:
    """The path of a bundled scene by name ('seed' or 'seed.toml')."""
    stem = name[:-5] if name.endswith(".toml") else name
    path = _scenes_dir() / f"{stem}.toml"
    if not path.is_file():
        names = bundled_scenes()
        raise SceneError(f'no bundled scene "{name}"{_suggest(stem, names)} '
                         f"(bundled: {', '.join(names)})")
    return path


def default_scene() -> Scene:
    """The report's demo (bundled seed.toml)."""
    return load_scene(bundled_scene_path("seed"))


# --------------------------------------------------------------------------------------------
# Saving: a hand-written emitter for this small format (floats by repr: exact round trip).


def _toml_string(s: str) -> str:
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(value: Any, lenient: bool = False) -> str:
    """One TOML value. `lenient` renders anything (for error messages) instead of raising."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v, lenient) for v in value) + "]"
    if isinstance(value, dict):
        body = ", ".join(f"{_toml_key(k)} = {_toml_value(v, lenient)}" for k, v in value.items())
        return "{ " + body + " }" if body else "{}"
    if lenient:
        return repr(value)
    raise TypeError(f"cannot write {value!r} as TOML")


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_string(key)


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _toml_document(doc: dict[str, Any]) -> str:
    """Top-level values, then [tables], then [[arrays of tables]]; deeper tables go inline."""
    lines = ["# termphong scene (format: DESIGN.md, 'Scene files')"]
    for key, value in doc.items():
        if not isinstance(value, dict) and not _is_table_array(value):
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    for key, value in doc.items():
        if isinstance(value, dict):
            lines += ["", f"[{_toml_key(key)}]"]
            lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()]
    for key, value in doc.items():
        if _is_table_array(value):
            for item in value:
                lines += ["", f"[[{_toml_key(key)}]]"]
                lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


def scene_to_toml(scene: Scene, base: Path) -> str:
    """The scene as TOML text, mesh paths relative to `base`; only non-default keys."""
    return _toml_document(_dump_table(scene, _SCENE, _Context(base)))


def save_scene(scene: Scene, path: str | Path) -> None:
    """Write the scene as TOML, atomically (temporary file, then rename). `scene` is unchanged.

    The text is validated by the loader before anything is written, so a saved file always
    loads again, and load_scene(path) == scene.
    """
    p = Path(path).expanduser()
    shown = str(path)
    parent = p.resolve().parent
    if not parent.is_dir():
        raise SceneError(f"{shown}: cannot save: no such directory {parent}")
    if p.is_dir():
        raise SceneError(f"{shown}: cannot save: is a directory")
    try:
        text = scene_to_toml(scene, parent)
    except (TypeError, ValueError, AttributeError, KeyError) as e:
        raise SceneError(f"{shown}: cannot save: the scene is not valid: {e}") from None
    try:
        _parse_text(text, shown, parent)
    except SceneError as e:
        raise SceneError(f"cannot save, the scene is not valid: {e}") from None
    _write_atomic(p, text.encode("utf-8"), shown)


def _write_atomic(p: Path, data: bytes, shown: str) -> None:
    try:
        atomic_write(p, lambda f: f.write(data))
    except OSError as e:
        raise SceneError(f"{shown}: cannot save: {e.strerror or e}") from None
