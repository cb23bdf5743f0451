"""Value validators: (TOML value, key path) -> model value, or raise `Invalid`.

Each message says what was found and what is allowed, with the closest valid name where one
exists; the loader prefixes the file name, so the whole line reads as one complete error.
"""

from __future__ import annotations

import datetime
import difflib
import math
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from termphong.scene.materials import PRESETS, Material
from termphong.scene.model import (
    FILE_EDIT_FIELDS,
    MAX_COORD,
    MAX_EXPONENT,
    MAX_SEGMENTS,
    MAX_TRIANGLES,
    MESH_EXTENSIONS,
    MIN_SCALE,
    PRIMITIVES,
    RGB,
    FileEdit,
    MaterialSpec,
    Vec3,
)
from termphong.scene.toml_out import toml_value


class Invalid(Exception):
    """A semantic error at a key path; load_scene prefixes the file name."""

    def __init__(self, where: str, message: str) -> None:
        super().__init__(f"{where}: {message}" if where else message)


def _show(value: Any) -> str:
    """A value as the user wrote it (TOML spelling), with its kind when that helps."""
    text = toml_value(value, lenient=True)
    if len(text) > 60:
        text = text[:57] + "..."
    if isinstance(value, str):
        return f"{text} (a string)"
    if isinstance(value, bool):
        return f"{text} (a boolean)"
    if isinstance(value, datetime.date | datetime.time):
        return f"{text} (a date or time)"
    if isinstance(value, dict):
        return "a table" if not value else f"a table {text}"
    if isinstance(value, list):
        return f"{text} ({len(value)} value{'s' if len(value) != 1 else ''})"
    return text


def expected(where: str, what: str, found: Any) -> Invalid:
    return Invalid(where, f"expected {what}, found {_show(found)}")


def suggest(word: str, options: Iterable[str], n: int = 1) -> str:
    """'; did you mean "x"?' (or "x" or "y") for the n closest options, ignoring case, or ''."""
    by_folded = {o.casefold(): o for o in options}
    close = difflib.get_close_matches(word.casefold(), list(by_folded), n=n, cutoff=0.6)
    if not close:
        return ""
    names = [f'"{by_folded[c]}"' for c in close]
    listed = names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"
    return f"; did you mean {listed}?"


def fmt(x: float) -> str:
    """A bound or value for a message: 1e6 rather than 1000000.0, 45 rather than 45.0."""
    if x > 0 and (x >= 1e4 or x <= 1e-4) and math.log10(x).is_integer():
        return f"1e{int(math.log10(x))}"
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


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
class Range:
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
            return f"in [{fmt(self.lo)}, {fmt(self.hi)}]"
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {fmt(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {fmt(self.hi)}")
        return " and ".join(parts)


COORD = Range(-MAX_COORD, MAX_COORD, True, True)
SIZE = Range(MIN_SCALE, MAX_COORD, False, True)


def number(rng: Range = Range()) -> Callable[[Any, str], float]:
    what = f"a number {rng.describe()}"

    def parse(value: Any, where: str) -> float:
        x = _as_float(value)
        if x is None or x not in rng:
            raise expected(where, what, value)
        return x

    return parse


def triple(rng: Range, what: str) -> Callable[[Any, str], Vec3]:
    def parse(value: Any, where: str) -> Vec3:
        if not isinstance(value, list) or len(value) != 3:
            raise expected(where, what, value)
        xs = [_as_float(v) for v in value]
        if any(x is None or x not in rng for x in xs):
            raise expected(where, what, value)
        return (xs[0], xs[1], xs[2])  # type: ignore[return-value]

    return parse


def colour(hi: float) -> Callable[[Any, str], RGB]:
    return triple(Range(0.0, hi), f"a colour: 3 numbers in [0, {fmt(hi)}]")


vector = triple(COORD, f"a point: 3 numbers with |x| < {fmt(MAX_COORD)}")


def normalise(v: Vec3) -> Vec3:
    """Unit vector; an already-unit vector is returned unchanged so save/load round-trips."""
    n = math.sqrt(sum(c * c for c in v))
    if abs(n - 1.0) <= 1e-12:
        return v
    return (v[0] / n, v[1] / n, v[2] / n)


def axis(value: Any, where: str) -> Vec3:
    v = vector(value, where)
    if math.sqrt(sum(c * c for c in v)) < 1e-12:
        raise expected(where, "a non-zero rotation axis", value)
    return normalise(v)


def scale(value: Any, where: str) -> Vec3:
    what = f"a number or [x, y, z], each {SIZE.describe()}"
    if not isinstance(value, list):
        x = _as_float(value)
        if x is None or x not in SIZE:
            raise expected(where, what, value)
        return (x, x, x)
    return triple(SIZE, what)(value, where)


def integer(lo: int, hi: int) -> Callable[[Any, str], int]:
    what = f"a whole number in [{lo}, {hi}]"

    def parse(value: Any, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise expected(where, what, value)
        return value

    return parse


def segments(value: Any, where: str) -> tuple[int, int] | str:
    what = (f'"auto" or [rings, sectors] with 2 <= rings <= {MAX_SEGMENTS} '
            f"and 3 <= sectors <= {MAX_SEGMENTS}")
    if value == "auto":
        return "auto"
    if (isinstance(value, list) and len(value) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
            and 2 <= value[0] <= MAX_SEGMENTS and 3 <= value[1] <= MAX_SEGMENTS):
        return (value[0], value[1])
    raise expected(where, what, value)


def lod(value: Any, where: str) -> int | str:
    what = f'"auto", "full" or a triangle count in [1, {fmt(MAX_TRIANGLES)}]'
    if value in ("auto", "full"):
        return value
    if isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= MAX_TRIANGLES:
        return value
    if isinstance(value, str):
        raise Invalid(where, f'unknown value "{value}"{suggest(value, ("auto", "full"))} '
                              f"(allowed: {what})")
    raise expected(where, what, value)


def text(nonempty: bool = False) -> Callable[[Any, str], str]:
    what = "a non-empty string" if nonempty else "a string"

    def parse(value: Any, where: str) -> str:
        if not isinstance(value, str) or (nonempty and not value.strip()):
            raise expected(where, what, value)
        return value

    return parse


def choice(options: tuple[str, ...]) -> Callable[[Any, str], str]:
    def parse(value: Any, where: str) -> str:
        allowed = ", ".join(f'"{o}"' for o in options)
        if not isinstance(value, str):
            raise expected(where, f"one of {allowed}", value)
        if value not in options:
            raise Invalid(where, f'unknown value "{value}"{suggest(value, options)} '
                                  f"(allowed: {allowed})")
        return value

    return parse


def boolean(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise expected(where, "true or false", value)
    return value


def mesh(value: Any, where: str) -> str:
    what = ", ".join(PRIMITIVES) + " or a mesh file (" + " ".join(MESH_EXTENSIONS) + ")"
    if not isinstance(value, str) or not value.strip():
        raise expected(where, what, value)
    if value in PRIMITIVES or Path(value).suffix.lower() in MESH_EXTENSIONS:
        return value
    raise Invalid(where, f'unknown mesh "{value}"{suggest(value, PRIMITIVES)} '
                          f"(allowed: {what})")


def preset(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise expected(where, "a preset name", value)
    if value not in PRESETS:
        raise Invalid(where, f'unknown preset "{value}"{suggest(value, PRESETS)} '
                              f"(termphong materials lists all {len(PRESETS)})")
    return value


_MIX_KEYS = ("mix", "t")
_CUSTOM_KEYS = ("ambient", "diffuse", "specular", "shininess")
_MIX_PLACE = "a mixed material { mix = [a, b], t = 0.5 }, not beside ambient/diffuse/..."
_CUSTOM_PLACE = ("a custom material { ambient, diffuse, specular, shininess }, not beside "
                 "mix (a material is one or the other)")
_MATERIAL_COLOUR = colour(1.0)
_SHININESS = number(Range(0.0, MAX_EXPONENT))
_MIX_T = number(Range(0.0, 1.0))
_FILE_EXPONENT = number(Range(0.0, MAX_EXPONENT))


def material(value: Any, where: str) -> MaterialSpec:
    """A preset name, "file", { mix = [a, b], t = 0.5 }, or { ambient, diffuse, specular,
    shininess }."""
    if value == "file":
        return MaterialSpec("file")
    if isinstance(value, str):
        return MaterialSpec("preset", preset=preset(value, where))
    if not isinstance(value, dict):
        raise expected(where, "a preset name or an inline table", value)
    kind_keys, other, place = ((_MIX_KEYS, _CUSTOM_KEYS, _CUSTOM_PLACE) if "mix" in value
                               else (_CUSTOM_KEYS, _MIX_KEYS, _MIX_PLACE))
    check_keys(value, where, kind_keys, elsewhere=dict.fromkeys(other, place))
    if "mix" in value:
        parents = value["mix"]
        if not isinstance(parents, list) or len(parents) != 2:
            raise expected(f"{where}.mix", "two preset names [a, b]", parents)
        a = preset(parents[0], f"{where}.mix[0]")
        b = preset(parents[1], f"{where}.mix[1]")
        t = _MIX_T(value["t"], f"{where}.t") if "t" in value else 0.5
        return MaterialSpec("mix", mix_a=a, mix_b=b, t=t)
    missing = [k for k in _CUSTOM_KEYS if k not in value]
    if missing:
        raise Invalid(where, "a custom material needs ambient, diffuse, specular and "
                              f"shininess; missing {', '.join(missing)}")
    custom = Material(
        _MATERIAL_COLOUR(value["ambient"], f"{where}.ambient"),
        _MATERIAL_COLOUR(value["diffuse"], f"{where}.diffuse"),
        _MATERIAL_COLOUR(value["specular"], f"{where}.specular"),
        _SHININESS(value["shininess"], f"{where}.shininess"),
    )
    return MaterialSpec("custom", custom=custom)


def key_path(where: str, key: str) -> str:
    """`where.key`, the key quoted as TOML quotes it where it is not a bare key."""
    return f"{where}.{key}" if re.fullmatch(r"[A-Za-z0-9_-]+", key) else \
        f"{where}.{toml_value(key)}"


def file_materials(value: Any, where: str) -> dict[str, FileEdit]:
    """{ NAME = { ambient, diffuse, specular, exponent } }: any of the four per material."""
    if not isinstance(value, dict):
        raise expected(where, "a table of the file's materials by name "
                              "([objects.file_materials.NAME])", value)
    edits = {}
    for name, fields in value.items():
        at = key_path(where, name)
        if not isinstance(fields, dict):
            raise expected(at, "a table of " + ", ".join(FILE_EDIT_FIELDS), fields)
        check_keys(fields, at, FILE_EDIT_FIELDS)
        edit = FileEdit(**{k: (_FILE_EXPONENT if k == "exponent" else _MATERIAL_COLOUR)(
            fields[k], f"{at}.{k}") for k in fields})
        if not edit.empty:
            edits[name] = edit
    return edits


def check_keys(raw: dict[str, Any], where: str, allowed: Iterable[str],
                elsewhere: Mapping[str, str] | None = None) -> None:
    """Refuse a key not in `allowed`: say where it belongs if `elsewhere` (key -> the places
    that take it) knows it, else suggest the closest allowed key."""
    allowed = list(allowed)
    for key in raw:
        if key not in allowed:
            place = (elsewhere or {}).get(key)
            hint = f"; it belongs in {place}" if place else suggest(key, allowed)
            listing = ", ".join(allowed)
            raise Invalid(where, f'unknown key "{key}"{hint} (allowed: {listing})')
