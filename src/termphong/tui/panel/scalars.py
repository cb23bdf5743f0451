"""Every scalar slider of the side panel, declared once: id, label, range, step, getter and
setter. An editor composes its sliders from this table, shows the scene in them and applies a
user's change through one handler, so a new slider is one row here; a row reads and writes
what its editor edits: the picked object, the picked light, or the scene.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from termphong.scene import MAX_EXPONENT, Light, Scene, SceneObject
from termphong.scene.camera import FOV_RANGE

AXES = "xyz"
SPIN_LIMIT = 360.0  # degrees per second, either way
SIZE_RANGE = (0.01, 5.0)  # the object size slider (widened to show a bigger object)

Bounds = Callable[[float, Scene, float], tuple[float, float, float]]
"""(value shown, scene, position limit) -> the slider's (min, max, step)."""


def scene_radius(scene: Scene) -> float:
    """Radius around the origin holding every object (roughly) and every light."""
    radius = 0.0
    for obj in scene.objects:
        # Procedural meshes fill [-0.5, 0.5]^3: half a diagonal per unit of scale.
        radius = max(radius, math.dist(obj.position, (0, 0, 0)) + 0.5 * math.sqrt(3)
                     * max(abs(s) for s in obj.scale))
    for light in scene.lights:
        radius = max(radius, math.dist(light.position, (0, 0, 0)))
    return radius


def position_limit(scene: Scene) -> float:
    """Position sliders span +-this: max(10, twice the scene's radius), a whole number."""
    return float(math.ceil(max(10.0, 2.0 * scene_radius(scene))))


def position_step(limit: float) -> float:
    """A round step giving 1000-10000 steps across +-limit (0.01 for +-10), so the value shown
    is the scene's; shift+arrow moves ten steps."""
    return 10.0 ** math.floor(math.log10(limit / 500.0))


def _position(value: float, scene: Scene, limit: float) -> tuple[float, float, float]:
    return -limit, limit, position_step(limit)


def _widened(lo: float, hi: float, step: float) -> Bounds:
    """A fixed range, widened to show a value outside it (a scene may hold one)."""
    return lambda value, scene, limit: (min(lo, value), max(hi, value), step)


def _shininess(value: float, scene: Scene, limit: float) -> tuple[float, float, float]:
    """Up to 1, or less where the scene's shininess_scale would pass MAX_EXPONENT."""
    return 0.0, max(value, min(1.0, MAX_EXPONENT / scene.shininess_scale)), 0.001


def _with(vector: tuple[float, ...], axis: int, value: float) -> Any:
    out = list(vector)
    out[axis] = value
    return tuple(out)


def _set_position(item: SceneObject | Light, axis: int, value: float) -> None:
    item.position = _with(item.position, axis, value)


def _set_size(obj: SceneObject, value: float) -> None:
    """The largest component becomes the value; the others keep their proportions."""
    old = max(obj.scale)
    obj.scale = tuple(value if c == old else c * value / old for c in obj.scale)  # type: ignore[assignment]


def _mix_t(obj: SceneObject) -> float | None:
    return obj.material.t if obj.material.kind == "mix" else None


def _set_mix_t(obj: SceneObject, value: float) -> None:
    obj.material.t = value


def _shine(obj: SceneObject) -> float | None:
    custom = obj.material.custom
    return custom.shininess if obj.material.kind == "custom" and custom is not None else None


def _set_shine(obj: SceneObject, value: float) -> None:
    assert obj.material.custom is not None
    obj.material.custom = dataclasses.replace(obj.material.custom, shininess=value)


def _set_fov(scene: Scene, value: float) -> None:
    scene.camera.fov = value


def _set_spin(obj: SceneObject, value: float) -> None:
    obj.spin = value


@dataclass(frozen=True)
class Scalar:
    """One slider: how it looks, and the one scene field it shows and edits."""

    id: str
    label: str
    bounds: Bounds
    get: Callable[[Any], float | None]
    """The field's value in the subject; None where the subject has no such field now (the
    shininess of a preset material): the slider is hidden then, and a change writes nothing."""
    set: Callable[[Any, float], None]
    what: str
    """How the edit is described in SceneEdited."""
    format: str = "{:.2f}"


def _position_rows(prefix: str) -> list[Scalar]:
    return [Scalar(f"{prefix}-{axis}", axis, _position,
                   lambda item, i=i: item.position[i],
                   lambda item, value, i=i: _set_position(item, i, value),
                   "position", "{:+.2f}")
            for i, axis in enumerate(AXES)]


OBJECT_SCALARS: tuple[Scalar, ...] = (
    Scalar("mix-t", "t", _widened(0.0, 1.0, 0.01), _mix_t, _set_mix_t, "mix t"),
    Scalar("shininess", "shine", _shininess, _shine, _set_shine, "shininess", "{:.3f}"),
    *_position_rows("object"),
    Scalar("size", "size", _widened(*SIZE_RANGE, 0.01), lambda obj: max(obj.scale), _set_size,
           "size"),
    Scalar("spin", "spin", _widened(-SPIN_LIMIT, SPIN_LIMIT, 1.0), lambda obj: obj.spin,
           _set_spin, "spin", "{:+.0f}°/s"),
)
"""Subject: the picked SceneObject."""

LIGHT_SCALARS: tuple[Scalar, ...] = tuple(_position_rows("light"))
"""Subject: the picked Light."""

VIEW_SCALARS: tuple[Scalar, ...] = (
    Scalar("fov", "fov", _widened(*FOV_RANGE, 0.5), lambda scene: scene.camera.fov, _set_fov,
           "fov", "{:.1f}°"),
)
"""Subject: the Scene."""

def _set_ao_radius(scene: Scene, value: float) -> None:
    scene.ambient_occlusion.radius = value


def _set_ao_samples(scene: Scene, value: float) -> None:
    scene.ambient_occlusion.samples = int(round(value))


AO_RADIUS_RANGE = (0.05, 10.0)  # world units (widened to show a scene's own value)
AO_SAMPLES_RANGE = (1, 128)  # per pixel and frame; the scene format allows up to 1024

OCCLUSION_SCALARS: tuple[Scalar, ...] = (
    Scalar("ao-radius", "r", _widened(*AO_RADIUS_RANGE, 0.05),
           lambda scene: scene.ambient_occlusion.radius, _set_ao_radius, "AO radius"),
    Scalar("ao-samples", "spp", _widened(*AO_SAMPLES_RANGE, 1.0),
           lambda scene: scene.ambient_occlusion.samples, _set_ao_samples, "AO samples",
           "{:.0f}"),
)
"""Subject: the Scene (its [ambient_occlusion])."""

SCALARS: dict[str, Scalar] = {row.id: row for row in
                              (*OBJECT_SCALARS, *LIGHT_SCALARS, *VIEW_SCALARS,
                               *OCCLUSION_SCALARS)}
"""Every scalar slider of the panel, by widget id."""
