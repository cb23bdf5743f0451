"""termphong: flat, Gouraud, Phong and Blinn-Phong shading, rendered in the terminal.

The public API is a scene loader, `render` (scene -> float32 linear frame), `to_rgb8`,
`shaders()` and `occlusion_term` (the ambient occlusion alone); the viewer and the CLI are
built on these alone.
"""

from termphong.util.cache import configure as _configure_cache

_configure_cache()  # before anything imports numba

from termphong.renderer.image import save_image, to_rgb8  # noqa: E402
from termphong.renderer.pipeline import occlusion_term, render  # noqa: E402
from termphong.scene import Scene, SceneError, load_scene, save_scene  # noqa: E402
from termphong.scene.materials import PRESETS, Material, mix  # noqa: E402
from termphong.shading.registry import shaders  # noqa: E402

__version__ = "0.1.0"
__all__ = [
    "PRESETS",
    "Material",
    "Scene",
    "SceneError",
    "load_scene",
    "mix",
    "occlusion_term",
    "render",
    "save_image",
    "save_scene",
    "shaders",
    "to_rgb8",
]
