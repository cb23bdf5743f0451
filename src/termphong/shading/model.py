"""The shading plugin interface: what a `termphong.shading` entry point names.

A shading model is an `illuminate` function plus the `Stage` at which the pipeline calls it;
the core knows no model by name, so a third party's plugin is registered exactly like Phong.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass


class Stage(enum.Enum):
    """Where the pipeline evaluates `illuminate`."""

    FACE = "face"  # once per triangle, at its centroid, with its geometric normal
    VERTEX = "vertex"  # once per vertex; colours interpolated perspective-correctly
    PIXEL = "pixel"  # once per pixel, from interpolated position and normal


@dataclass(frozen=True)
class ShadingModel:
    """A shading plugin: what `termphong.shading` entry points name."""

    name: str
    title: str
    stage: Stage
    illuminate: Callable
    description: str = ""
    order: int = 100  # sort key for `termphong shaders` and the 1..9 keys (built-ins: 10..40)
    distribution: str = ""  # filled in by discovery: which package provided it


def expect_model(model: object) -> ShadingModel:
    """`model`, checked: below the edges (CLI, viewer, `render()`) only ShadingModels travel,
    so a name arriving here is a caller's mistake, not something to look up again."""
    if not isinstance(model, ShadingModel):
        raise TypeError(f"expected a ShadingModel, not {type(model).__name__} {model!r} "
                        "(resolve a name once with termphong.plugins.get_shader)")
    return model


