"""A mesh file's own materials: OBJ+MTL (by hand and written by trimesh) and glTF, kept per
face, through the level-of-detail chain and the disk cache; a scene's material overrides all;
a missing MTL or texture is a warning and the mesh still draws."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import trimesh

import termphong
from conftest import from_the_store
from termphong.mesh import load, load_file, lod
from termphong.renderer import pipeline
from termphong.scene import SceneError
from termphong.shading.registry import get_shader

TWO = """mtllib two.mtl
v -1 -0.5 0
v 0 -0.5 0
v 0 0.5 0
v -1 0.5 0
v 1 -0.5 0
v 1 0.5 0
usemtl red
f 1 2 3
f 1 3 4
usemtl blue
f 2 5 6
f 2 6 3
"""
MTL = """newmtl red
Ka 0.1 0 0
Kd 0.8 0.1 0.1
Ks 0.5 0.5 0.5
Ns 64
d 1
newmtl blue
Ka 0 0 0.1
Kd 0.1 0.1 0.8
Ks 0.2 0.2 0.2
Ns 8
d 0.5
"""


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))


def two(tmp_path: Path, mtl: str | None = MTL, obj: str = TWO) -> Path:
    (tmp_path / "two.obj").write_text(obj)
    if mtl is not None:
        (tmp_path / "two.mtl").write_text(mtl)
    return tmp_path / "two.obj"


def test_mtl_by_hand_gives_each_face_its_material(tmp_path):
    mesh = load_file(two(tmp_path))
    by_name = {m.name: m for m in mesh.materials}
    red, blue = by_name["red"], by_name["blue"]
    assert (red.ambient, red.diffuse, red.specular, red.exponent) == (
        (0.1, 0.0, 0.0), (0.8, 0.1, 0.1), (0.5, 0.5, 0.5), 64.0)  # Ns is the exponent itself
    assert blue.exponent == 8.0 and blue.opacity == 0.5
    names = [mesh.materials[i].name for i in mesh.face_material]
    centre_x = mesh.positions[mesh.faces].mean(axis=1)[:, 0]
    assert sorted(zip(centre_x < 0, names, strict=True)) == [
        (False, "blue"), (False, "blue"), (True, "red"), (True, "red")]


def test_a_frame_draws_each_material_where_its_faces_are(tmp_path):
    scene = termphong.load_scene(two(tmp_path))
    assert scene.objects[0].material.kind == "file"
    frame = termphong.render(scene, 80, 60, shader="phong")
    bg = np.asarray(scene.background)
    row = frame[30]
    covered = np.flatnonzero(np.abs(row - bg).max(axis=1) > 1e-6)
    left, right = row[covered[:3]].mean(axis=0), row[covered[-3:]].mean(axis=0)
    assert left[0] > 2 * left[2] and right[2] > 2 * right[0]  # red on the left, blue right
    setup = pipeline.prepare(scene, 80, 60, get_shader("phong"))
    assert sorted(i.name for i in setup.items) == ["two: blue", "two: red"]
    assert setup.triangles == 4


def test_a_scene_material_overrides_the_file(tmp_path):
    path = two(tmp_path)
    scene_file = tmp_path / "s.toml"
    scene_file.write_text('[[objects]]\nmesh = "two.obj"\nmaterial = "gold"\n')
    scene = termphong.load_scene(scene_file)
    setup = pipeline.prepare(scene, 40, 30, get_shader("blinn"))
    assert [i.name for i in setup.items] == ["two", "lamp 0"]  # the default light's lamp
    np.testing.assert_array_equal(setup.items[0].material, scene.material_array(scene.objects[0]))
    assert path.exists()


def test_material_file_round_trips_and_is_only_for_mesh_files(tmp_path):
    two(tmp_path)
    scene_file = tmp_path / "s.toml"
    scene_file.write_text('[[objects]]\nmesh = "two.obj"\n')
    scene = termphong.load_scene(scene_file)
    out = tmp_path / "out.toml"
    termphong.save_scene(scene, out)
    assert 'material = "file"' in out.read_text()
    assert termphong.load_scene(out) == scene
    scene_file.write_text('[[objects]]\nmesh = "cube"\nmaterial = "file"\n')
    with pytest.raises(SceneError, match=r"objects\[0\]\.material: only mesh files have their"):
        termphong.load_scene(scene_file)


def test_a_missing_mtl_is_a_warning_and_the_mesh_draws(tmp_path, caplog):
    path = two(tmp_path, mtl=None)
    with caplog.at_level(logging.WARNING, logger="termphong"):
        scene = termphong.load_scene(path)
    assert "material library two.mtl not found" in caplog.text and "two.obj" in caplog.text
    assert load_file(path).materials == ()
    frame = termphong.render(scene, 40, 30)
    assert (np.abs(frame - np.asarray(scene.background)).max(axis=2) > 1e-6).any()


def test_transparency_is_a_warning_and_draws_opaque(tmp_path, caplog):
    """MTL's `d` below 1 is kept (FileMaterial.opacity) but not drawn: the user is told."""
    path = two(tmp_path)
    with caplog.at_level(logging.WARNING, logger="termphong"):
        termphong.load_scene(path)
    assert "material blue: d 0.5 (transparency) is not drawn: opaque" in caplog.text
    assert "material red" not in caplog.text  # d 1: opaque, as drawn
    opacity = {m.name: m.opacity for m in load_file(path).materials}
    assert opacity == {"red": 1.0, "blue": 0.5}


def test_a_missing_texture_is_a_warning(tmp_path, caplog):
    path = two(tmp_path, mtl=MTL + "map_Kd wood.png\n")
    with caplog.at_level(logging.WARNING, logger="termphong"):
        termphong.load_scene(path)
    assert "texture wood.png (map_Kd of blue) not found" in caplog.text


def test_mtl_written_by_trimesh(tmp_path):
    clay = trimesh.visual.material.SimpleMaterial(
        name="clay", diffuse=[200, 100, 50, 255], ambient=[20, 10, 5, 255],
        specular=[100, 100, 100, 255], glossiness=30.0)
    box = trimesh.creation.box()
    box.visual = trimesh.visual.TextureVisuals(material=clay)
    box.export(tmp_path / "clay.obj")
    (material,) = load_file(tmp_path / "clay.obj").materials
    assert material.name == "clay" and material.exponent == 30.0
    assert np.allclose(material.diffuse, (200 / 255, 100 / 255, 50 / 255), atol=1e-6)
    assert np.allclose(material.ambient, (20 / 255, 10 / 255, 5 / 255), atol=1e-6)


def test_gltf_metallic_roughness_becomes_phong(tmp_path):
    brass = trimesh.visual.material.PBRMaterial(
        name="brass", baseColorFactor=[0.8, 0.6, 0.2, 1.0], metallicFactor=0.5,
        roughnessFactor=0.5)
    box = trimesh.creation.box()
    box.visual = trimesh.visual.TextureVisuals(material=brass)
    box.export(tmp_path / "brass.glb")
    (material,) = load_file(tmp_path / "brass.glb").materials
    base, metal = np.array([0.8, 0.6, 0.2]), 0.5
    assert np.allclose(material.diffuse, base * (1 - metal))
    assert np.allclose(material.specular, 0.04 * (1 - metal) + base * metal)
    assert np.allclose(material.ambient, 0.2 * base * (1 - metal))
    assert material.exponent == pytest.approx(2 / 0.25 ** 2 - 2)  # alpha = roughness^2


def _two_tone_ball(tmp_path: Path, subdivisions: int = 5) -> Path:
    """An icosphere, red where z < 0 and blue where z >= 0, as OBJ + MTL."""
    ball = trimesh.creation.icosphere(subdivisions=subdivisions)
    upper = ball.triangles_center[:, 2] >= 0
    lines = ["mtllib ball.mtl"] + [f"v {x} {y} {z}" for x, y, z in ball.vertices]
    for name, keep in (("red", ~upper), ("blue", upper)):
        lines.append(f"usemtl {name}")
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in ball.faces[keep]]
    (tmp_path / "ball.obj").write_text("\n".join(lines) + "\n")
    (tmp_path / "ball.mtl").write_text(MTL.replace("Ns 8\nd 0.5", "Ns 8"))
    return tmp_path / "ball.obj"


def test_levels_of_detail_keep_the_materials(tmp_path):
    path = _two_tone_ball(tmp_path)
    chain = lod.chain(path)
    assert len(chain.levels) > 3
    for level in chain.levels[1:]:
        m = level.mesh
        assert m.face_material is not None and len(m.face_material) == m.triangles
        centre_z = m.positions[m.faces].mean(axis=1)[:, 2]
        names = np.array([m.materials[i].name for i in m.face_material])
        far = np.abs(centre_z) > 0.2  # away from the seam, every face has its side's material
        assert (names[far & (centre_z > 0)] == "blue").all()
        assert (names[far & (centre_z < 0)] == "red").all()
    # and the cached chain reads them back
    fractions: list[float] = []
    again = lod.load_or_build(path, True, fractions.append)
    assert fractions == [1.0]  # read back, not built
    np.testing.assert_array_equal(again.levels[-1].mesh.face_material,
                                  chain.levels[-1].mesh.face_material)


def test_a_big_file_keeps_its_materials_in_the_disk_copy(tmp_path, monkeypatch):
    monkeypatch.setattr(load, "DISK_CACHE_BYTES", 0)  # every file is "big"
    path = two(tmp_path)
    first = load_file(path)
    again = from_the_store(path)
    assert again.materials == first.materials
    np.testing.assert_array_equal(again.face_material, first.face_material)


def test_a_gltf_scene_keeps_each_mesh_its_material(tmp_path):
    def pbr(name, rgb, metal, rough):
        return trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
            name=name, baseColorFactor=[*rgb, 1.0], metallicFactor=metal,
            roughnessFactor=rough))

    box = trimesh.creation.box()
    box.visual = pbr("red", (1.0, 0.0, 0.0), 0.0, 1.0)
    ball = trimesh.creation.icosphere(2)
    ball.visual = pbr("blue", (0.0, 0.0, 1.0), 1.0, 0.2)
    scene = trimesh.Scene()
    scene.add_geometry(box, node_name="box")
    scene.add_geometry(ball, node_name="ball",
                       transform=trimesh.transformations.translation_matrix([2.0, 0.0, 0.0]))
    scene.export(tmp_path / "two.glb")
    mesh = load_file(tmp_path / "two.glb")
    assert mesh.triangles == 12 + 320
    centre_x = mesh.positions[mesh.faces].mean(axis=1)[:, 0]
    names = np.array([mesh.materials[i].name for i in mesh.face_material])
    assert (names[centre_x > 1.0] == "blue").all() and (names[centre_x < 1.0] == "red").all()
    blue = next(m for m in mesh.materials if m.name == "blue")
    assert blue.diffuse == (0.0, 0.0, 0.0) and blue.specular == (0.0, 0.0, 1.0)  # a metal


EDITED = """[[objects]]
mesh = "two.obj"

[objects.file_materials.red]
diffuse = [0.0, 1.0, 0.0]
exponent = 20.0

[objects.file_materials.blue]
specular = [0.0, 0.0, 0.0]
"""


def test_file_material_edits_draw_and_round_trip(tmp_path):
    """[objects.file_materials.NAME] overrides fields of that file material only; saved back
    as written (an inline table), and a scene's preset still overrides all."""
    two(tmp_path)
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(EDITED)
    scene = termphong.load_scene(scene_file)
    setup = pipeline.prepare(scene, 40, 30, get_shader("blinn"))
    arrays = {i.name: i.material.tolist() for i in setup.items}
    assert arrays["two: red"] == [0.1, 0, 0, 0, 1, 0, 0.5, 0.5, 0.5, 20]
    assert arrays["two: blue"] == [0, 0, 0.1, 0.1, 0.1, 0.8, 0, 0, 0, 8]
    out = tmp_path / "out.toml"
    termphong.save_scene(scene, out)
    assert ('file_materials = { red = { diffuse = [0.0, 1.0, 0.0], exponent = 20.0 }, '
            'blue = { specular = [0.0, 0.0, 0.0] } }') in out.read_text()
    assert termphong.load_scene(out) == scene
    scene.objects[0].material = termphong.scene.MaterialSpec("preset", preset="gold")
    termphong.save_scene(scene, out)  # the edits belong to "file": not written beside gold
    assert "file_materials" not in out.read_text()


@pytest.mark.parametrize("text, message", [
    ('[objects.file_materials.rde]\ndiffuse = [0, 1, 0]',
     'file_materials.rde: the mesh file defines no material "rde"; did you mean "red"? '
     '(it defines: "blue", "red")'),
    ('material = "gold"\n[objects.file_materials.red]\ndiffuse = [0, 1, 0]',
     'file_materials: only with material = "file"'),
    ('[objects.file_materials.red]\ndifuse = [0, 1, 0]',
     'file_materials.red: unknown key "difuse"; did you mean "diffuse"?'),
    ('[objects.file_materials.red]\nexponent = -1', "file_materials.red.exponent: expected a "
     "number in [0, 1e5], found -1"),
    ('[objects.file_materials."a b"]\nambient = [2, 0, 0]', 'file_materials."a b".ambient: '
     "expected a colour"),
    ("file_materials = 3", "file_materials: expected a table of the file's materials"),
])
def test_bad_file_material_edits(tmp_path, text, message):
    two(tmp_path)
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(f'[[objects]]\nmesh = "two.obj"\n{text}\n')
    with pytest.raises(SceneError) as info:
        termphong.load_scene(scene_file)
    assert f"objects[0].{message}" in str(info.value)
