"""Scene files the tests and the benchmarks write: one copy of each.

`torus_scene` is issue 11's benchmark scene (benchmarks/bench_render.py); nothing in it moves,
so tests/test_turntable.py orbits it too. `dark_scene` is issue 22's dark still scene, where the
256-colour palette is sparsest (tests/test_quantize.py).
"""

from __future__ import annotations

from pathlib import Path

# Issue 11's torus: 9,216 triangles, scaled unevenly, under three coloured lights.
TORUS_SCENE = """
background = [0.1, 0.1, 0.12]
shader = "phong"
[camera]
position = [0.0, 1.2, 4.0]
[[lights]]
position = [3.0, 2.0, 3.0]
ambient = [0.1, 0.1, 0.1]
diffuse = [1.0, 0.3, 0.3]
lamp = 0.0
[[lights]]
position = [-3.0, 2.0, 2.0]
ambient = [0.1, 0.1, 0.1]
diffuse = [0.3, 1.0, 0.3]
lamp = 0.0
[[lights]]
position = [0.0, -3.0, 3.0]
ambient = [0.1, 0.1, 0.1]
diffuse = [0.3, 0.3, 1.0]
lamp = 0.0
[[objects]]
name = "torus"
mesh = "torus.obj"
material = "gold"
scale = [1.4, 1.0, 0.7]
axis = [1.0, 0.3, 0.0]
angle = 60.0
"""


# Issue 22's dark still scene: a torus and a sphere under two lights on a dark blue background
# (sRGB (39, 48, 97), 50-100 levels from every 256-colour entry). Ordered-dithered in 256
# colours at 100x56 pixels, 93.7% of its 4x4-cell blocks were within 6/255: the report's figure.
DARK_SCENE = """
background = [0.02, 0.03, 0.12]
gamma = "srgb"
shader = "phong"
[camera]
position = [0.0, 0.6, 4.2]
[[lights]]
position = [-4.0, 3.0, 3.0]
ambient = [0.05, 0.05, 0.08]
diffuse = [0.8, 0.8, 0.8]
specular = [0.6, 0.6, 0.6]
lamp = 0.0
[[lights]]
position = [4.0, -1.0, 2.0]
ambient = [0.02, 0.02, 0.05]
diffuse = [0.15, 0.2, 0.45]
specular = [0.3, 0.3, 0.5]
lamp = 0.0
[[objects]]
name = "torus"
mesh = "torus.obj"
material = "bronze"
position = [-1.0, 0.0, 0.0]
axis = [1.0, 0.2, 0.0]
angle = 65.0
[[objects]]
name = "sphere"
mesh = "sphere"
material = "pearl"
position = [1.6, 0.0, 0.0]
scale = 1.8
"""


def _with_torus(folder: Path, name: str, text: str) -> Path:
    """`name` holding `text`, and the torus.obj it names, written in `folder` (made if
    missing); the scene's path."""
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    trimesh.creation.torus(1.0, 0.35, major_sections=96, minor_sections=48).export(
        folder / "torus.obj")
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def torus_scene(folder: Path) -> Path:
    """torus.toml and its torus.obj, written in `folder` (made if missing); the scene's path."""
    return _with_torus(folder, "torus.toml", TORUS_SCENE)


def dark_scene(folder: Path) -> Path:
    """dark.toml (DARK_SCENE) and its torus.obj, written in `folder`; the scene's path."""
    return _with_torus(folder, "dark.toml", DARK_SCENE)
