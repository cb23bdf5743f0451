"""Our rasterizer against a real OpenGL (Mesa llvmpipe) on the same world-space triangles.

Tolerances (issue 2): on interior pixels (both coverage masks eroded by 1 px) max |diff| <=
2/255 and mean <= 0.25/255 per channel; pixels covered by one renderer only <= 0.2%.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import termphong
from conftest import BUILTIN, SCENES, mesh_file
from termphong.bench import gl_oracle
from termphong.renderer import pipeline
from termphong.scene import Light, SceneObject
from termphong.shading.registry import get_shader

W, H = 640, 480


@pytest.fixture(scope="module", autouse=True)
def need_gl():
    ok, why = gl_oracle.available()
    if not ok:
        pytest.skip(f"no OpenGL oracle here: {why}")


def check(scene, model: str, time: float = 0.0):
    setup = pipeline.prepare(scene, W, H, get_shader(model), time)
    ours = pipeline.render_setup(setup, get_shader(model))
    _, tri_id, _ = pipeline.rasterize(setup, pipeline.pack(setup.items))
    gl_rgb, gl_mask = gl_oracle.render_gl(setup.items, setup.view, setup.proj, setup.eye,
                                          setup.lights, setup.background, W, H, model)
    stats = gl_oracle.compare(ours, tri_id >= 0, gl_rgb, gl_mask)
    assert stats["interior_pixels"] > 1000, "the view shows too little to compare"
    assert stats["max_abs"] <= 2 / 255, stats
    assert stats["mean_abs"] <= 0.25 / 255, stats
    assert stats["coverage_mismatch_fraction"] <= 0.002, stats
    return stats


@pytest.mark.parametrize("model", BUILTIN)
def test_seed_scene(seed_scene, model):
    check(seed_scene, model, time=1.3)


def three_lights_scene():
    scene = termphong.load_scene(SCENES / "lights.toml")
    return scene


@pytest.mark.parametrize("model", BUILTIN)
def test_smooth_sphere_three_coloured_lights(model):
    scene = termphong.load_scene(SCENES / "seed.toml")
    scene.objects = [SceneObject(name="ball", mesh="sphere", material=scene.objects[2].material,
                                 scale=(3.0, 3.0, 3.0), segments=(24, 32))]
    scene.lights = [
        Light(position=(4.0, 3.0, 4.0), ambient=(0.1, 0.0, 0.0), diffuse=(1.0, 0.2, 0.2),
              specular=(1.0, 0.5, 0.5), lamp=0.0),
        Light(position=(-4.0, 2.0, 3.0), ambient=(0.0, 0.1, 0.0), diffuse=(0.2, 1.0, 0.2),
              specular=(0.5, 1.0, 0.5), lamp=0.2),
        Light(position=(0.0, -4.0, 4.0), ambient=(0.0, 0.0, 0.1), diffuse=(0.2, 0.2, 1.0),
              specular=(0.5, 0.5, 1.0), lamp=0.0),
    ]
    scene.shininess_scale = 128.0
    check(scene, model)


@pytest.mark.parametrize("model", BUILTIN)
def test_triangles_crossing_the_near_plane(seed_scene, model):
    scene = copy.deepcopy(seed_scene)
    cube = scene.objects[0]
    cube.scale = (6.0, 6.0, 6.0)
    cube.position = (0.0, 0.0, 6.5)  # the camera (z = 8.5) looks into the cube's front faces
    scene.camera.near = 1.0
    setup = pipeline.prepare(scene, W, H, get_shader(model), 0.4)
    clip_w = [np.c_[i.positions, np.ones(len(i.positions))] @ (setup.proj @ setup.view).T
              for i in setup.items]
    z_minus_w = np.concatenate([c[:, 2] + c[:, 3] for c in clip_w])
    assert (z_minus_w < 0).any() and (z_minus_w > 0).any(), "no triangle crosses the near plane"
    check(scene, model, time=0.4)


@pytest.mark.parametrize("model", BUILTIN)
def test_loaded_mesh(model):
    scene = termphong.load_scene(mesh_file("suzanne.obj"))
    check(scene, model)


def test_bunny_blinn():
    scene = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    check(scene, "blinn")
