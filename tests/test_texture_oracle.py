"""Textured frames against OpenGL (tests/gl_texture_oracle.py): spot with its own texture.

GL_LINEAR is exactly defined, so where the texture is magnified the frames must agree as
closely as untextured ones (issue 12's goal: 99% of interior pixels within 2/255 at 640x480).
With mipmaps GL may pick the level of detail by its own approximation (the spec allows it),
so trilinear frames are held to a looser bound. PLY vertex colours and a glTF's embedded
baseColorTexture go through the same oracle.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from PIL import Image

import termphong
from conftest import SCENES, without_mipmaps
from termphong.bench import gl_oracle
from termphong.mesh import textures
from termphong.renderer import pipeline, texturing
from termphong.shading.registry import get_shader

gto = pytest.importorskip("gl_texture_oracle")


@pytest.fixture(scope="module", autouse=True)
def need_gl():
    ok, why = gl_oracle.available()
    if not ok:
        pytest.skip(f"no OpenGL oracle here: {why}")


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))


def spot(camera=None):
    scene = termphong.load_scene(SCENES / "spot.toml")
    scene.objects[0].spin = 0.0
    if camera is not None:
        scene.camera.position = camera
    return scene


def frames(scene, w, h, model, texture=None, mipmaps=True):
    """(ours, GL's, the interior both cover, the setup, ours' tri ids) for one frame."""
    shader = get_shader(model)
    setup = pipeline.prepare(scene, w, h, shader)
    for item in setup.items:
        if item.texture is not None:
            item.texture = texture or item.texture
            if not mipmaps:
                item.texture = without_mipmaps(item.texture)
    packed = pipeline.pack(setup.items)
    _, tri_id, bary = pipeline.rasterize(setup, packed)
    ours = pipeline.shade(setup, packed, tri_id, bary, shader)
    gl, covered = gto.render_gl(setup.items, setup.view, setup.proj, setup.eye, setup.lights,
                                setup.background, w, h, model, mipmaps=mipmaps)
    inner = gl_oracle.interior(tri_id >= 0) & gl_oracle.interior(covered)
    assert inner.sum() > 1000 and ((tri_id >= 0) ^ covered).mean() < 1e-3
    return ours, gl, inner, setup, tri_id, bary


def within(ours, gl, inner, bound: float) -> float:
    d = np.abs(np.clip(ours, 0, 1) - np.clip(gl, 0, 1)).max(axis=2)[inner]
    return float((d <= bound).mean())


def magnified(setup, tri_id, bary) -> float:
    """The fraction of covered pixels where the texture is magnified (lambda <= 0)."""
    packed = pipeline.pack(setup.items)
    inv = np.empty((len(packed.faces), 9))
    texturing.face_inverse(packed.positions, setup.proj @ setup.view, packed.faces,
                           packed.face_obj, packed.surface.obj_texture, inv)
    size = packed.surface.atlas.levels[0, 1:]
    ys, xs = np.nonzero(tri_id >= 0)
    uv = packed.surface.uvs
    lams = []
    for y, x in zip(ys[::7], xs[::7], strict=True):
        i0, i1, i2 = packed.faces[tri_id[y, x]]
        lams.append(texturing.lod(inv, tri_id[y, x], x, y, setup.width, setup.height,
                                  *uv[i0], *uv[i1], *uv[i2], *size))
    return float((np.array(lams) <= 0.0).mean())


SMALL = (0.0, 0.5, 1.6)  # close up: spot fills the view


@pytest.mark.parametrize("model", ["phong", "blinn", "gouraud"])
def test_magnified_texture_matches_gl_linear_at_640x480(model):
    img = Image.open(SCENES / "spot_texture.png").resize((64, 64), Image.BOX)
    small = textures.from_image("spot 64", img)
    ours, gl, inner, setup, tri_id, bary = frames(spot(SMALL), 640, 480, model, small, False)
    assert magnified(setup, tri_id, bary) >= 0.99
    assert within(ours, gl, inner, 2 / 255) >= 0.99  # issue 12's goal; measured: all of them


@pytest.mark.parametrize("model", ["phong", "gouraud"])
def test_magnified_mipmapped_texture_samples_level_0_as_gl(model):
    img = Image.open(SCENES / "spot_texture.png").resize((64, 64), Image.BOX)
    small = textures.from_image("spot 64", img)
    ours, gl, inner, *_ = frames(spot(SMALL), 640, 480, model, small, True)
    assert within(ours, gl, inner, 2 / 255) >= 0.99


@pytest.mark.parametrize("size", [(640, 480), (200, 120)])
def test_trilinear_against_gl_within_a_looser_bound(size):
    """Minified (the bundled 512x512 texture): GL's level of detail is its own approximation
    (measured: 99.99% within 2/255 at 640x480, 98.8% at 200x120, 99.9% within 4/255)."""
    ours, gl, inner, *_ = frames(spot(), *size, "phong")
    assert within(ours, gl, inner, 2 / 255) >= 0.97
    assert within(ours, gl, inner, 4 / 255) >= 0.99
    # and without mipmaps the two agree as closely as when magnified
    ours, gl, inner, *_ = frames(spot(), *size, "phong", mipmaps=False)
    assert within(ours, gl, inner, 2 / 255) >= 0.99


def _coloured_ball(path):
    ball = trimesh.creation.icosphere(subdivisions=4)
    rgb = (np.stack([0.5 + 0.5 * ball.vertices[:, 0], 0.5 + 0.5 * ball.vertices[:, 1],
                     np.full(len(ball.vertices), 0.3)], axis=1) * 255).astype(np.uint8)
    ball.visual = trimesh.visual.ColorVisuals(ball, vertex_colors=rgb)
    ball.export(path)
    return rgb


@pytest.mark.parametrize("model", ["phong", "gouraud"])
def test_ply_vertex_colours_multiply_ambient_and_diffuse_as_gl(tmp_path, model):
    path = tmp_path / "ball.ply"
    rgb = _coloured_ball(path)
    mesh = termphong.mesh.load_file(path)
    np.testing.assert_allclose(mesh.colors, rgb[:, :3] / 255.0)
    scene = termphong.load_scene(path)
    ours, gl, inner, *_ = frames(scene, 320, 240, model)
    assert within(ours, gl, inner, 2 / 255) >= 0.99


def test_gltf_base_color_texture_draws_as_gl(tmp_path):
    ball = trimesh.creation.uv_sphere(count=[24, 24])
    theta = np.arctan2(ball.vertices[:, 0], ball.vertices[:, 2])
    uv = np.stack([(theta / (2 * np.pi)) % 1.0, 0.5 + ball.vertices[:, 1] / 2], axis=1)
    checker = np.kron(np.indices((8, 8)).sum(axis=0) % 2, np.ones((8, 8)))[..., None]
    image = Image.fromarray((np.array([40, 200, 90]) * checker + 30).astype(np.uint8))
    material = trimesh.visual.material.PBRMaterial(baseColorTexture=image, metallicFactor=0.0,
                                                   roughnessFactor=0.6)
    ball.visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    ball.export(tmp_path / "ball.glb")
    mesh = termphong.mesh.load_file(tmp_path / "ball.glb")
    assert mesh.uvs is not None and mesh.materials[0].texture == "baseColorTexture"
    scene = termphong.load_scene(tmp_path / "ball.glb")
    ours, gl, inner, setup, *_ = frames(scene, 320, 240, "phong", mipmaps=False)
    assert setup.items[0].texture is not None
    assert within(ours, gl, inner, 2 / 255) >= 0.99
