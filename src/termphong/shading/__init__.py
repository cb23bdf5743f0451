"""Shading models: the plugin interface (`model`), the lighting equations the built-ins share
(`lighting`) and the registry of entry points (`registry`). It may import `termphong.util`;
plugin authors import `termphong.shading` itself, which re-exports the first two.
"""

from termphong.shading.lighting import (
    EPS,
    blinn_lighting,
    blinn_specular,
    dot,
    light_sum,
    normalize,
    phong_lighting,
    phong_specular,
    reflection_lighting,
    to_light,
)
from termphong.shading.model import ShadingModel, Stage, expect_model

__all__ = [
    "EPS",
    "ShadingModel",
    "Stage",
    "blinn_lighting",
    "blinn_specular",
    "dot",
    "expect_model",
    "light_sum",
    "normalize",
    "phong_lighting",
    "phong_specular",
    "reflection_lighting",
    "to_light",
]
