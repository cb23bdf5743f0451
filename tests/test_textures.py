"""Textures and vertex colours without GL: the pyramid, the sampler's rules, the lighting split
(albedo x (ambient + diffuse) + specular at every stage), warnings for bad textures, UVs through
the disk cache and the level-of-detail chain, the albedo buffer, and shimmer with mipmaps."""

from __future__ import annotations

import logging
import shutil

import numpy as np
import pytest

import termphong
from conftest import BUILTIN, SCENES, from_the_store, without_mipmaps
from termphong.mesh import load, load_file, lod, textures
from termphong.renderer import pipeline, texturing
from termphong.shading.registry import get_shader


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))


def spot_files(tmp_path, mtl_extra: str = "", texture: bytes | None = None) -> None:
    """The bundled spot files in tmp_path (the texture replaced by `texture` bytes if given)."""
    for name in ("spot.obj", "spot.mtl", "spot.toml", "spot_texture.png"):
        shutil.copy(SCENES / name, tmp_path / name)
    if texture is not None:
        (tmp_path / "spot_texture.png").write_bytes(texture)
    if mtl_extra:
        with open(tmp_path / "spot.mtl", "a") as f:
            f.write(mtl_extra)


def spot_copy(tmp_path, mtl_extra: str = "", texture: bytes | None = None):
    """The scene of `spot_files`, loaded."""
    spot_files(tmp_path, mtl_extra, texture)
    scene = termphong.load_scene(tmp_path / "spot.toml")
    scene.objects[0].spin = 0.0
    return scene


def render_with(scene, w, h, model, texture_of=None):
    """A frame of `scene` with each textured item's texture replaced by texture_of(item)."""
    shader = get_shader(model)
    setup = pipeline.prepare(scene, w, h, shader)
    for item in setup.items:
        if item.texture is not None and texture_of is not None:
            item.texture = texture_of(item)
    return setup, pipeline.render_setup(setup, shader)


def flat_texture(rgb) -> textures.Texture:
    return textures.Texture("flat", textures.pyramid(np.array(rgb, np.float32).reshape(1, 1, 3)))


def test_the_pyramid_is_the_box_filter_down_to_one_texel():
    img = np.arange(4 * 4 * 3, dtype=np.float32).reshape(4, 4, 3)
    levels = textures.pyramid(img)
    assert [lv.shape[:2] for lv in levels] == [(4, 4), (2, 2), (1, 1)]
    np.testing.assert_allclose(levels[1][0, 0], img[:2, :2].reshape(-1, 3).mean(axis=0))
    np.testing.assert_allclose(levels[2][0, 0], img.reshape(-1, 3).mean(axis=0))
    odd = textures.pyramid(np.ones((5, 3, 3), np.float32))
    assert [lv.shape[:2] for lv in odd] == [(5, 3), (2, 1), (1, 1)]


def test_bilinear_wraps_and_centres_texels_as_gl():
    tex = textures.atlas([textures.Texture("t", (np.array(
        [[[0, 0, 0], [1, 1, 1]], [[2, 2, 2], [3, 3, 3]]], np.float32),))])
    at = lambda u, v: texturing.bilinear(tex.texels, tex.levels, 0, u, v)[0]  # noqa: E731
    assert at(0.25, 0.25) == pytest.approx(0.0)  # texel (0, 0)'s centre
    assert at(0.75, 0.75) == pytest.approx(3.0)
    assert at(0.5, 0.25) == pytest.approx(0.5)  # between columns 0 and 1
    assert at(0.0, 0.25) == pytest.approx(0.5)  # u = 0 blends column 0 with column 1 by wrap
    assert at(1.25, -0.75) == pytest.approx(at(0.25, 0.25))  # repeat


@pytest.mark.parametrize("model", BUILTIN)
def test_a_white_texture_draws_as_no_texture_and_a_grey_one_scales_ambient_and_diffuse(
        tmp_path, model):
    scene = spot_copy(tmp_path)
    _, white = render_with(scene, 160, 120, model, lambda item: flat_texture([1, 1, 1]))
    other = tmp_path / "plain"
    other.mkdir()
    spot_files(other)
    (other / "spot.mtl").write_text((other / "spot.mtl").read_text().replace(
        "map_Kd spot_texture.png", ""))
    plain = termphong.load_scene(other / "spot.toml")
    plain.objects[0].spin = 0.0
    untextured = termphong.render(plain, 160, 120, model)
    np.testing.assert_allclose(white, untextured, atol=1e-6)
    # a grey texture c: the same as the material with ka and kd times c, specular untouched
    setup, grey = render_with(scene, 160, 120, model, lambda item: flat_texture([0.5] * 3))
    for item in setup.items:
        item.texture, item.uvs = None, None
        item.material = item.material * np.r_[[0.5] * 6, [1.0] * 4]
    scaled = pipeline.render_setup(setup, get_shader(model))
    np.testing.assert_allclose(grey, scaled, atol=1e-6)


def test_an_untextured_frame_takes_the_plain_path(seed_scene):
    shader = get_shader("phong")
    setup = pipeline.prepare(seed_scene, 40, 30, shader)
    packed = pipeline.pack(setup.items)
    assert packed.surface is None  # the kernels of before: not a bit changes
    albedo = np.zeros((30, 40, 3), np.float32)
    _, tri, bary = pipeline.rasterize(setup, packed)
    pipeline.shade(setup, packed, tri, bary, shader, albedo)
    assert (albedo == 1.0).all()


def test_the_albedo_buffer_holds_the_texture_colour(tmp_path):
    scene = spot_copy(tmp_path)
    shader = get_shader("phong")
    setup = pipeline.prepare(scene, 80, 60, shader)
    for item in setup.items:
        item.texture = flat_texture([0.25, 0.5, 0.75])
    packed = pipeline.pack(setup.items)
    _, tri, bary = pipeline.rasterize(setup, packed)
    albedo = np.zeros((60, 80, 3), np.float32)
    pipeline.shade(setup, packed, tri, bary, shader, albedo)
    np.testing.assert_allclose(albedo[tri >= 0], [[0.25, 0.5, 0.75]] * int((tri >= 0).sum()))
    assert (albedo[tri < 0] == 1.0).all()


@pytest.mark.parametrize("bad", [b"not a png at all", None])
def test_a_broken_or_oversized_texture_warns_and_the_mesh_draws_untextured(
        tmp_path, caplog, monkeypatch, bad):
    if bad is None:
        monkeypatch.setenv("TERMPHONG_MAX_TEXTURE_PIXELS", "1000")
    textures._warned.clear()
    with caplog.at_level(logging.WARNING, logger="termphong"):
        scene = spot_copy(tmp_path, texture=bad)  # said when the scene loads, not mid-frame
    assert "texture spot_texture.png of spot: " in caplog.text
    assert "drawn without it" in caplog.text
    assert ("over the limit" if bad is None else "not an image") in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="termphong"):
        setup, frame = render_with(scene, 64, 48, "phong")
    assert caplog.text == ""
    assert all(item.texture is None for item in setup.items)
    assert (np.abs(frame - np.asarray(scene.background)).max(axis=2) > 1e-3).any()


def test_uvs_and_colours_survive_the_disk_copy(tmp_path, monkeypatch):
    monkeypatch.setattr(load, "DISK_CACHE_BYTES", 0)  # every file is "big"
    spot_copy(tmp_path)
    first = load_file(tmp_path / "spot.obj")
    again = from_the_store(tmp_path / "spot.obj")
    np.testing.assert_array_equal(again.uvs, first.uvs)
    assert again.materials[0].texture_path == str((tmp_path / "spot_texture.png").absolute())


def test_an_obj_vertex_with_two_uvs_is_split_at_the_seam(tmp_path):
    (tmp_path / "seam.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0\nvt 0.25 0.25\n"
        "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\nf 2/5 5/6 3/3\n")
    mesh = load_file(tmp_path / "seam.obj")
    assert len(mesh.positions) == 6 and mesh.uvs.shape == (6, 2)  # vertex 2 twice
    corners = {tuple(p) + tuple(uv) for p, uv in zip(mesh.positions, mesh.uvs, strict=True)}
    assert (1.0, 0.0, 0.0, 1.0, 0.0) in corners and (1.0, 0.0, 0.0, 0.5, 0.0) in corners


def test_a_texture_without_texture_coordinates_is_a_warning(tmp_path, caplog):
    shutil.copy(SCENES / "spot_texture.png", tmp_path / "spot_texture.png")
    (tmp_path / "flat.mtl").write_text("newmtl paint\nKd 1 1 1\nmap_Kd spot_texture.png\n")
    (tmp_path / "flat.obj").write_text(
        "mtllib flat.mtl\nusemtl paint\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with caplog.at_level(logging.WARNING, logger="termphong"):
        scene = termphong.load_scene(tmp_path / "flat.obj")
    assert "texture spot_texture.png of paint: the mesh has no texture coordinates" in caplog.text
    setup = pipeline.prepare(scene, 32, 24, get_shader("phong"))
    assert all(item.texture is None for item in setup.items)


def test_a_disk_copy_says_a_broken_texture_once(tmp_path, monkeypatch):
    monkeypatch.setattr(load, "DISK_CACHE_BYTES", 0)
    spot_copy(tmp_path, texture=b"broken")
    first = load_file(tmp_path / "spot.obj")
    again = from_the_store(tmp_path / "spot.obj")
    assert again.warnings == first.warnings and len(first.warnings) == 1
    assert again.materials[0].texture_path == ""


def test_faceted_and_split_meshes_keep_their_uvs(tmp_path):
    spot_copy(tmp_path)
    smooth = load_file(tmp_path / "spot.obj")
    faceted = load_file(tmp_path / "spot.obj", smooth=False)
    np.testing.assert_array_equal(faceted.uvs, smooth.uvs[smooth.faces].reshape(-1, 2))
    ((part, material),) = pipeline.by_material(smooth)
    assert material.texture == "spot_texture.png" and part.uvs is not None


@pytest.mark.parametrize("size", [(200, 120), (640, 480)])
def test_coarse_levels_carry_the_texture(tmp_path, size):
    """Each level of detail against the file's mesh, textured and with a white texture: the
    texture adds little to what the coarser geometry costs anyway (measured: 0.4-0.9/255 on
    the mean at every level; nearest-vertex UVs added 2.6/255 at the first level)."""
    spot_copy(tmp_path)
    chain = lod.load_or_build(tmp_path / "spot.obj", True)
    assert len(chain.levels) >= 4 and all(lv.mesh.uvs is not None for lv in chain.levels)
    fractions: list[float] = []
    again = lod.load_or_build(tmp_path / "spot.obj", True, fractions.append)
    assert fractions == [1.0]  # read back from the store
    np.testing.assert_array_equal(again.levels[-1].mesh.uvs, chain.levels[-1].mesh.uvs)
    scene = termphong.load_scene(tmp_path / "spot.toml")
    scene.objects[0].spin = 0.0
    w, h = size
    full, full_white = (render_level(scene, chain.levels[0].mesh, w, h, white)
                        for white in (False, True))
    for level in chain.levels[1:4]:
        textured, white = (render_level(scene, level.mesh, w, h, white)
                           for white in (False, True))
        both = ((np.abs(full_white - scene.background).max(axis=2) > 1e-6)
                & (np.abs(white - scene.background).max(axis=2) > 1e-6))
        cost = np.abs(textured - full)[both].mean() - np.abs(white - full_white)[both].mean()
        assert cost <= 1.5 / 255


def render_level(scene, mesh, w, h, white: bool):
    shader = get_shader("phong")
    keep = pipeline.object_mesh
    pipeline.object_mesh = lambda *a, **k: mesh
    try:
        setup = pipeline.prepare(scene, w, h, shader)
    finally:
        pipeline.object_mesh = keep
    for item in setup.items:
        if white:
            item.texture = flat_texture([1.0, 1.0, 1.0])
    return pipeline.render_setup(setup, shader)


def shimmer(scene, mipmaps: bool, w=200, h=120, frames=24, step=0.05):
    """Mean |f(t+1) - 2 f(t) + f(t-1)| over pixels covered in all three frames, the object
    turning `step` s (1 degree at 20 deg/s) per frame: smooth motion has a small second
    difference, texels popping in and out a large one."""
    scene.objects[0].spin = 20.0
    shader = get_shader("phong")
    out = []
    for i in range(frames):
        setup = pipeline.prepare(scene, w, h, shader, i * step)
        for item in setup.items:
            if item.texture is not None and not mipmaps:
                item.texture = without_mipmaps(item.texture)
        out.append(pipeline.render_setup(setup, shader))
    seconds = []
    for a, b, c in zip(out, out[1:], out[2:], strict=False):
        covered = ((np.abs(a - scene.background).max(axis=2) > 1e-6)
                   & (np.abs(c - scene.background).max(axis=2) > 1e-6))
        seconds.append(np.abs(a - 2 * b + c).max(axis=2)[covered].mean())
    return float(np.mean(seconds))


def test_mipmaps_cut_the_shimmer_of_a_minified_texture(tmp_path):
    scene = spot_copy(tmp_path)
    with_mips, without = shimmer(scene, True, frames=8), shimmer(scene, False, frames=8)
    assert with_mips < 0.75 * without  # benchmarks/bench_textures.py prints the figures


@pytest.mark.parametrize("model", BUILTIN)
def test_a_textured_frame_is_bit_identical_on_any_thread_count(tmp_path, monkeypatch, model):
    from termphong.util import threads

    monkeypatch.setattr(threads, "MIN_BAND_PIXELS", 64)  # many bands and vertex pieces
    monkeypatch.setattr(threads, "MIN_BAND_ROWS", 1)
    monkeypatch.setattr(threads, "MIN_FACES", 8)
    monkeypatch.setattr(threads, "MIN_SETUP", 8)
    scene = spot_copy(tmp_path)
    frames = []
    try:
        for n in (1, 2, 4):
            threads.use(n)
            frames.append(termphong.render(scene, 120, 90, model).tobytes())
    finally:
        threads.use(None)
    assert frames[0] == frames[1] == frames[2]


def test_ambient_occlusion_scales_the_textured_ambient_term():
    """With AO on, a grey texture c still equals the material with ka and kd times c: the
    ambient term AO takes away is the textured one (pipeline.ambient_term x albedo)."""
    scene = termphong.load_scene("ao")
    scene.ambient_occlusion.method = "raytraced"
    shader = get_shader("phong")
    method = termphong.occlusion.get_method("raytraced")

    def frame(setup):
        ao = termphong.occlusion.Occlusion(method, scene.ambient_occlusion)
        return pipeline.render_setup(setup, shader, ao), ao.term

    setup = pipeline.prepare(scene, 48, 32, shader)
    plain, term = frame(setup)
    assert term.min() < 0.9  # something is occluded
    surface = np.zeros((0, 2))
    for item in setup.items:
        if item.unlit is None:
            item.texture, item.uvs = flat_texture([0.5] * 3), np.zeros((len(item.positions), 2))
    grey, _ = frame(setup)
    for item in setup.items:
        item.texture, item.uvs = None, None
        if item.unlit is None:
            item.material = item.material * np.r_[[0.5] * 6, [1.0] * 4]
    scaled, _ = frame(setup)
    np.testing.assert_allclose(grey, scaled, atol=1e-5)
    assert not np.allclose(grey, plain, atol=1e-3) and surface.size == 0
