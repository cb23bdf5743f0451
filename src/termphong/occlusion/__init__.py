"""Ambient occlusion: the plugin interface and registry (`api`), and the two built-in methods'
engines, screen-space (`ssao`) and ray-traced (`raytrace`, over the `bvh`). It may import util,
mesh, scene and shading; the renderer calls it, never the other way.
"""

from termphong.occlusion.api import (
    GROUP,
    Occlusion,
    OcclusionFailed,
    OcclusionInput,
    OcclusionMethod,
    OcclusionPluginError,
    UnknownOcclusion,
    discover,
    get_method,
    mark_hung,
    methods,
    names,
    occlude,
)

__all__ = [
    "GROUP",
    "Occlusion",
    "OcclusionFailed",
    "OcclusionInput",
    "OcclusionMethod",
    "OcclusionPluginError",
    "UnknownOcclusion",
    "discover",
    "get_method",
    "mark_hung",
    "methods",
    "names",
    "occlude",
]
