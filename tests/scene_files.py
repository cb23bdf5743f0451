"""Scene files the tests and the benchmarks write: one copy of each.

`torus_scene` is issue 11's benchmark scene (benchmarks/bench_render.py); nothing in it moves,
so tests/test_turntable.py orbits it too.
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


def torus_scene(folder: Path) -> Path:
    """torus.toml and its torus.obj, written in `folder` (made if missing); the scene's path."""
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    trimesh.creation.torus(1.0, 0.35, major_sections=96, minor_sections=48).export(
        folder / "torus.obj")
    path = folder / "torus.toml"
    path.write_text(TORUS_SCENE, encoding="utf-8")
    return path
