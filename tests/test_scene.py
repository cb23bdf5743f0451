"""Scene model, TOML loader/validator and saver (the scene package) and the bundled scenes."""

from __future__ import annotations

import contextlib
import copy
import math
import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pyglm import glm

from conftest import mesh_file
from termphong.scene import (
    Camera,
    Light,
    MaterialSpec,
    Scene,
    SceneError,
    SceneObject,
    bundled_scene_path,
    bundled_scenes,
    default_scene,
    load_scene,
    save_scene,
    scene_from_mesh,
    scenes_dir,
)
from termphong.scene.materials import PRESETS, Material, mix
from termphong.scene.validate import normalise

BUNDLED = ["seed", "mix", "materials", "spot", "lights", "ao"]
SPOT = bundled_scene_path("spot").parent / "spot.obj"


def error_of(tmp_path: Path, text: str, name: str = "bad.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    return str(info.value)


# ---------------------------------------------------------------------------- framing helpers


def _sphere_points(n: int = 300) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / n)
    theta = math.pi * (1.0 + 5.0**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)


def max_ndc(camera: Camera, spheres: list[tuple[np.ndarray, float]], aspect: float) -> float:
    """Largest |x| or |y| in NDC over points of the spheres (> 1 means partly off screen)."""
    proj = glm.perspective(math.radians(camera.fov), aspect, camera.near, camera.far)
    view = glm.lookAt(glm.vec3(*camera.position), glm.vec3(*camera.target), glm.vec3(*camera.up))
    m = proj * view
    worst = 0.0
    for centre, radius in spheres:
        for p in np.asarray(centre) + radius * _sphere_points():
            q = m * glm.vec4(*map(float, p), 1.0)
            assert q.w > camera.near, "part of the object is behind the near plane"
            worst = max(worst, abs(q.x / q.w), abs(q.y / q.w))
    return worst


def bounding_spheres(scene: Scene) -> list[tuple[np.ndarray, float]]:
    """A sphere around each object at every spin angle (not planes), and around each lamp."""
    out = []
    for obj in scene.objects:
        s = max(obj.scale)
        if obj.mesh == "plane":  # a floor or a wall: a backdrop meant to run past the frame
            continue
        if obj.mesh == "sphere":
            r = s / 2
        elif obj.mesh in ("cube", "pyramid"):
            r = s * math.sqrt(3) / 2
        else:
            import trimesh

            v = trimesh.load(obj.mesh_path, force="mesh").vertices
            r = s * float(np.linalg.norm(v, axis=1).max())  # rotation is about the local origin
        out.append((np.array(obj.position), r))
    for light in scene.lights:
        if light.lamp > 0:
            out.append((np.array(light.position), light.lamp * math.sqrt(3) / 2))
    return out


ASPECTS = [200 / 120, 4 / 3, 16 / 9]


# ---------------------------------------------------------------------------- bundled scenes


def test_bundled_list() -> None:
    listed = bundled_scenes()
    assert [name for name, _ in listed] == sorted(BUNDLED)
    for name, title in listed:
        assert title == load_scene(bundled_scene_path(name)).title and title


def test_bundled_scenes_live_at_the_top_level() -> None:
    """One copy: the checkout's scenes/ (a wheel carries it as termphong/scenes)."""
    root = Path(__file__).resolve().parents[1]
    assert scenes_dir().resolve() == root / "scenes"
    assert not (root / "src" / "termphong" / "scenes").exists()


def test_bundled_name_loads_the_bundled_scene(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    for name in ("mix", "mix.toml"):
        scene = load_scene(name)
        assert scene.path == (scenes_dir() / "mix.toml").resolve()
        assert scene == load_scene(scenes_dir() / "mix.toml")


def test_existing_path_wins_over_a_bundled_name(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mix.toml").write_text('title = "my own mix"\n')
    (tmp_path / "seed").write_text('title = "my own seed"\n')
    assert load_scene("mix.toml").title == "my own mix"
    assert load_scene("seed").title == "my own seed"
    assert load_scene("seed").path == (tmp_path / "seed").resolve()
    assert load_scene("mix").title == "mix(emerald, jade)"  # "mix" itself is not a file here


def test_a_folder_is_never_taken_for_a_scene_of_that_name(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ao").mkdir()  # a folder named like a bundled scene: the bundled scene loads
    assert load_scene("ao").path == (scenes_dir() / "ao.toml").resolve()
    (tmp_path / "mine").mkdir()
    with pytest.raises(SceneError, match="is a directory"):
        load_scene("mine")


@pytest.mark.parametrize("name, message", [
    ("mxi", 'no such file or bundled scene "mxi"; did you mean "mix"?'),
    ("spt.toml", 'no such file or bundled scene "spt.toml"; did you mean "spot"?'),
    ("zzzz", 'no such file or bundled scene "zzzz" (bundled: ao, lights, materials, mix, '
             'seed, spot)'),
])
def test_unknown_name_suggests_the_closest(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                           name: str, message: str) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SceneError) as info:
        load_scene(name)
    assert str(info.value) == message


def test_a_path_is_never_taken_for_a_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    for path in ("sub/mix", "./mix", "mix.obj"):
        with pytest.raises(SceneError) as info:
            load_scene(path)
        assert str(info.value) == f"{path}: no such file"


def test_a_bundled_scene_saves_a_new_file_in_the_export_folder(tmp_path: Path) -> None:
    from termphong.tui.export import save_target

    assert save_target(load_scene("seed"), tmp_path) == tmp_path / "seed.toml"
    (tmp_path / "seed.toml").write_text("")
    assert save_target(load_scene("seed"), tmp_path) == tmp_path / "seed-2.toml"
    own = load_scene(tmp_path / "seed.toml")  # a file of one's own saves in place
    assert save_target(own, tmp_path / "elsewhere") == (tmp_path / "seed.toml").resolve()


def test_no_scene_points_at_design_md(tmp_path: Path) -> None:
    """A user has termphong's docs, not the project's DESIGN.md."""
    save_scene(default_scene(), tmp_path / "x.toml")
    text = (tmp_path / "x.toml").read_text()
    assert "DESIGN.md" not in text
    assert "termphong's docs/scene-format.md" in text.splitlines()[0]
    for name in BUNDLED:
        assert "DESIGN.md" not in bundled_scene_path(name).read_text()


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_scene_loads(name: str) -> None:
    scene = load_scene(bundled_scene_path(name))
    assert scene.path == bundled_scene_path(name).resolve()
    assert scene.objects
    for obj in scene.objects:
        assert scene.material_array(obj).shape == (10,)
    assert scene.lights_array().shape == (len(scene.lights), 12)


@pytest.mark.parametrize("name", BUNDLED)
@pytest.mark.parametrize("aspect", ASPECTS)
def test_bundled_scene_frames_everything(name: str, aspect: float) -> None:
    scene = load_scene(bundled_scene_path(name))
    assert max_ndc(scene.camera, bounding_spheres(scene), aspect) < 0.97


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_round_trip(tmp_path: Path, name: str) -> None:
    scene = load_scene(bundled_scene_path(name))
    out = tmp_path / "sub" / f"{name}.toml"
    out.parent.mkdir()
    save_scene(scene, out)
    again = load_scene(out)
    assert again == scene
    assert again.path == out.resolve()
    # ... and the saved file is smaller than the commented original (only non-defaults).
    assert len(out.read_text()) <= len(bundled_scene_path(name).read_text())


def test_seed_is_the_report_demo() -> None:
    s = default_scene()
    assert (s.background, s.shininess_scale, s.gamma, s.shader) == (
        (0.2, 0.3, 0.3), 512.0, "linear", "blinn")
    cube, pyramid, sphere = s.objects
    assert (cube.mesh, cube.material.preset, cube.position, cube.scale, cube.spin) == (
        "cube", "cyan_plastic", (1.66, -2.28, 0.0), (0.75,) * 3, 55.0)
    assert (pyramid.mesh, pyramid.material.preset, pyramid.position, pyramid.scale) == (
        "pyramid", "gold", (-1.9, -1.2, 0.0), (1.5,) * 3)
    assert pyramid.spin == 60.0 and pyramid.axis == (0.0, 0.0, 1.0)
    assert (sphere.material.preset, sphere.scale, sphere.spin, sphere.segments) == (
        "obsidian", (2.217,) * 3, -30.0, (30, 30))
    assert np.allclose(sphere.axis, np.ones(3) / math.sqrt(3))
    assert s.lights == [Light(position=(0.0, 0.0, 0.0), lamp=0.25)]


def test_materials_scene_shows_every_preset_once() -> None:
    s = load_scene(bundled_scene_path("materials"))
    assert [o.name for o in s.objects] == list(PRESETS)
    assert all(o.material == MaterialSpec("preset", preset=o.name) for o in s.objects)


def test_mix_scene() -> None:
    s = load_scene(bundled_scene_path("mix"))
    mixed = [o for o in s.objects if o.material.kind == "mix"]
    assert len(mixed) == 1
    assert mixed[0].material.resolve() == mix(PRESETS["emerald"], PRESETS["jade"], 0.5)
    assert {o.material.preset for o in s.objects} >= {"emerald", "jade"}


def test_spot_scene_mesh_is_bundled() -> None:
    s = load_scene(bundled_scene_path("spot"))
    assert s.objects[0].mesh_path == SPOT.resolve() and SPOT.is_file()
    assert "Keenan Crane" in bundled_scene_path("spot").read_text()


def test_unknown_bundled_scene() -> None:
    with pytest.raises(SceneError, match='did you mean "seed"'):
        bundled_scene_path("sed")


# ---------------------------------------------------------------------------- defaults, model


def test_empty_file_is_the_default_scene(tmp_path: Path) -> None:
    (tmp_path / "empty.toml").write_text("")
    s = load_scene(tmp_path / "empty.toml")
    assert s == Scene() and s.objects == [] and len(s.lights) == 1


def test_object_defaults_and_name(tmp_path: Path) -> None:
    (tmp_path / "a.toml").write_text('[[objects]]\nmesh = "sphere"\nscale = [1, 2, 3]\n')
    (obj,) = load_scene(tmp_path / "a.toml").objects
    assert obj.name == "sphere" and obj.scale == (1.0, 2.0, 3.0)
    assert obj.material == MaterialSpec("preset", preset="pearl") and obj.segments == "auto"


def test_custom_material_and_arrays(tmp_path: Path) -> None:
    (tmp_path / "c.toml").write_text(
        "shininess_scale = 100\n[[objects]]\nmaterial = { ambient = [0.1, 0.2, 0.3], "
        "diffuse = [0.4, 0.5, 0.6], specular = [0.7, 0.8, 0.9], shininess = 0.5 }\n")
    s = load_scene(tmp_path / "c.toml")
    assert s.objects[0].material.kind == "custom"
    assert np.allclose(s.material_array(s.objects[0]), [.1, .2, .3, .4, .5, .6, .7, .8, .9, 50])
    assert s.lights_array().dtype == np.float64


def test_deepcopy_and_in_place_edit() -> None:
    s = default_scene()
    c = copy.deepcopy(s)
    assert c == s
    c.objects[0].material = MaterialSpec("mix", mix_a="ruby", mix_b="gold", t=0.25)
    c.lights.append(Light(position=(1.0, 2.0, 3.0)))
    assert c != s and s.objects[0].material.preset == "cyan_plastic"


def test_no_lights(tmp_path: Path) -> None:
    s = Scene(lights=[])
    save_scene(s, tmp_path / "dark.toml")
    assert "lights = []" in (tmp_path / "dark.toml").read_text()
    loaded = load_scene(tmp_path / "dark.toml")
    assert loaded.lights == [] and loaded.lights_array().shape == (0, 12)


# ---------------------------------------------------------------------------- bad input


def test_malformed_toml_gives_line_and_column(tmp_path: Path) -> None:
    msg = error_of(tmp_path, 'title = "x"\nbackground = [0.2, 0.3\nshader = "phong"\n')
    assert msg.startswith(str(tmp_path / "bad.toml") + ": line 3, column 1: invalid TOML")
    msg = error_of(tmp_path, 'title = "unterminated\n')
    assert "line 1, column" in msg and "invalid TOML" in msg


def test_unknown_keys_suggest(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "backgroud = [0, 0, 0]\n")
    assert 'unknown key "backgroud"; did you mean "background"?' in msg
    msg = error_of(tmp_path, '[[objects]]\nmesh = "cube"\npostion = [0, 0, 0]\n')
    assert 'objects[0]: unknown key "postion"; did you mean "position"?' in msg
    msg = error_of(tmp_path, "[camera]\nfvo = 30\n")
    assert 'camera: unknown key "fvo"; did you mean "fov"?' in msg
    msg = error_of(tmp_path, '[[object]]\nmesh = "cube"\n')
    assert 'did you mean "objects"?' in msg
    msg = error_of(tmp_path, '[[objects]]\nmaterial = { mix = ["gold", "ruby"], tt = 1 }\n')
    assert 'objects[0].material: unknown key "tt"; did you mean "t"?' in msg


def test_unknown_preset_suggests(tmp_path: Path) -> None:
    msg = error_of(tmp_path, '[[objects]]\nmesh = "cube"\nmaterial = "golld"\n', "seed.toml")
    assert msg == (f'{tmp_path / "seed.toml"}: objects[0].material: unknown preset "golld"; '
                   'did you mean "gold"? (termphong materials lists all 24)')


def test_unknown_mesh_and_gamma_suggest(tmp_path: Path) -> None:
    assert 'did you mean "sphere"?' in error_of(tmp_path, '[[objects]]\nmesh = "spere"\n')
    assert 'did you mean "srgb"?' in error_of(tmp_path, 'gamma = "sRGB"\n')


@pytest.mark.parametrize("text, where, found", [
    ('shininess_scale = "big"\n', "shininess_scale", '"big" (a string)'),
    ("background = [0.2, 0.3]\n", "background", "[0.2, 0.3] (2 values)"),
    ('background = [0.2, "x", 0.3]\n', "background", '[0.2, "x", 0.3]'),
    ("background = [0.2, 0.3, -0.1]\n", "background", "-0.1"),
    ("[[objects]]\nscale = -1\n", "objects[0].scale", "-1"),
    ("[[objects]]\nscale = 1e7\n", "objects[0].scale", "10000000.0"),
    ("[[objects]]\nscale = [1, 0, 1]\n", "objects[0].scale", "[1, 0, 1]"),
    ("[camera]\nfov = 0\n", "camera.fov", "0"),
    ("[camera]\nfov = 180\n", "camera.fov", "180"),
    ("[camera]\nnear = 0\n", "camera.near", "0"),
    ('[[objects]]\nmesh = "sphere"\nsegments = [1, 1]\n', "objects[0].segments", "[1, 1]"),
    ('[[objects]]\nmesh = "sphere"\nsegments = [30.5, 30]\n', "objects[0].segments", "30.5"),
    ('[[objects]]\nmesh = "sphere"\nsegments = "fine"\n', "objects[0].segments", '"fine"'),
    ("background = [nan, 0.3, 0.3]\n", "background", "nan"),
    ("[[objects]]\nspin = inf\n", "objects[0].spin", "inf"),
    ("[[lights]]\nposition = [0, 0, nan]\n", "lights[0].position", "nan"),
    ("[[lights]]\nlamp = -1\n", "lights[0].lamp", "-1"),
    ("[[objects]]\nsmooth = 1\n", "objects[0].smooth", "1"),
    ("[[objects]]\nangle = true\n", "objects[0].angle", "true (a boolean)"),
    ("[[objects]]\naxis = [0, 0, 0]\n", "objects[0].axis", "[0, 0, 0]"),
    ("[[objects]]\nmaterial = 3\n", "objects[0].material", "3"),
    ('shader = ""\n', "shader", '""'),
    ("[lights]\nposition = [0, 0, 0]\n", "lights", "a table"),
    ('objects = ["cube"]\n', "objects[0]", '"cube"'),
])
def test_bad_values(tmp_path: Path, text: str, where: str, found: str) -> None:
    msg = error_of(tmp_path, text)
    assert msg.startswith(f"{tmp_path / 'bad.toml'}: {where}: expected "), msg
    assert found in msg.split("found", 1)[1], msg


def test_near_must_be_less_than_far(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "[camera]\nnear = 10\nfar = 5\n")
    assert "camera: near (10) must be less than far (5)" in msg


def test_degenerate_camera(tmp_path: Path) -> None:
    assert "camera.target" in error_of(tmp_path, "[camera]\nposition = [0, 0, 0]\n")
    assert "camera.up" in error_of(tmp_path, "[camera]\nup = [0, 0, 1]\n")


def test_segments_and_smooth_only_where_they_apply(tmp_path: Path) -> None:
    msg = error_of(tmp_path, '[[objects]]\nmesh = "cube"\nsegments = [8, 8]\n')
    assert 'objects[0].segments: only spheres have segments (this mesh is "cube")' in msg
    msg = error_of(tmp_path, '[[objects]]\nmesh = "sphere"\nsmooth = false\n')
    assert "objects[0].smooth: only mesh files" in msg


def test_exponent_cap(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "shininess_scale = 1e5\n[[objects]]\nmaterial = { ambient = [0, 0, 0],"
                             " diffuse = [0, 0, 0], specular = [0, 0, 0], shininess = 2 }\n")
    assert "objects[0].material: exponent shininess * shininess_scale = 200000 exceeds 1e5" in msg


def test_mix_errors(tmp_path: Path) -> None:
    msg = error_of(tmp_path, '[[objects]]\nmaterial = { mix = ["emerald", "jadee"] }\n')
    assert 'objects[0].material.mix[1]: unknown preset "jadee"; did you mean "jade"?' in msg
    msg = error_of(tmp_path, '[[objects]]\nmaterial = { mix = ["emerald", "jade"], t = 1.5 }\n')
    assert "objects[0].material.t: expected a number in [0, 1], found 1.5" in msg
    msg = error_of(tmp_path, '[[objects]]\nmaterial = { mix = "emerald" }\n')
    assert "objects[0].material.mix: expected two preset names" in msg


def test_custom_material_errors(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "[[objects]]\nmaterial = { ambient = [0, 0, 0], shininess = 1 }\n")
    assert "missing diffuse, specular" in msg
    msg = error_of(tmp_path, "[[objects]]\nmaterial = { ambient = [0, 0, 2], diffuse = [0, 0, 0],"
                             " specular = [0, 0, 0], shininess = 1 }\n")
    assert "objects[0].material.ambient: expected a colour: 3 numbers in [0, 1]" in msg


def test_missing_mesh_file_names_resolved_path(tmp_path: Path) -> None:
    msg = error_of(tmp_path, '[[objects]]\nmesh = "meshes/nothere.obj"\n')
    missing = tmp_path.resolve() / "meshes/nothere.obj"
    assert msg == f"{tmp_path / 'bad.toml'}: objects[0].mesh: {missing}: no such mesh file"


def test_broken_mesh_in_a_scene_names_scene_key_and_mesh(tmp_path: Path) -> None:
    """The one mesh loader's MeshError becomes a SceneError at the object's key path."""
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 1 0\nf 1 2 4\nf 1 3 4\n")
    msg = error_of(tmp_path, '[[objects]]\nmesh = "cube"\n[[objects]]\nmesh = "nan.obj"\n')
    assert msg == (f"{tmp_path / 'bad.toml'}: objects[1].mesh: {tmp_path.resolve() / 'nan.obj'}: "
                   "1 vertex has NaN or infinite coordinates")
    with pytest.raises(SceneError) as info:
        load_scene(tmp_path / "nan.obj")
    assert str(info.value) == f"{tmp_path / 'nan.obj'}: 1 vertex has NaN or infinite coordinates"


@pytest.mark.parametrize("name, data", [
    ("garbage.obj", b"this is not an obj file\n\x00\x01\x02 f f f\n"),
    ("garbage.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 99\nend_header\n\x01"),
    ("garbage.stl", b"\x00" * 3),
    ("empty.off", b""),
])
def test_corrupt_mesh_file(tmp_path: Path, name: str, data: bytes) -> None:
    (tmp_path / name).write_bytes(data)
    with pytest.raises(SceneError) as info:
        load_scene(tmp_path / name)
    msg = str(info.value)
    assert str(tmp_path / name) in msg and "\n" not in msg


def test_paths_that_are_not_files(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="no such file"):
        load_scene(tmp_path / "nope.toml")
    with pytest.raises(SceneError, match="no such file"):
        load_scene(tmp_path / "nope.obj")
    with pytest.raises(SceneError, match="is a directory"):
        load_scene(tmp_path)


def test_binary_file_as_scene(tmp_path: Path) -> None:
    (tmp_path / "x.toml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SceneError, match="not UTF-8"):
        load_scene(tmp_path / "x.toml")


# ---------------------------------------------------------------------------- mesh files


def _far_part(folder: Path) -> Path:
    """A creased part far from the origin, with no normals in the file (what fandisk tested)."""
    import trimesh

    part = trimesh.creation.annulus(r_min=3.0, r_max=7.0, height=2.0, sections=24)
    part.apply_translation((480.0, -260.0, 150.0))
    path = folder / "far-part.obj"
    path.write_text(trimesh.exchange.obj.export_obj(part, include_normals=False))
    return path


@pytest.mark.parametrize("mesh", ["spot.obj", "stanford-bunny.obj", "far-part.obj",
                                  "suzanne.obj"])
@pytest.mark.parametrize("aspect", ASPECTS)
def test_mesh_file_default_scene_frames_it(mesh: str, aspect: float, tmp_path: Path) -> None:
    import trimesh

    if mesh == "far-part.obj":
        path = _far_part(tmp_path)
    else:
        path = SPOT if mesh == "spot.obj" else mesh_file(mesh)
    scene = load_scene(path)
    (obj,) = scene.objects
    assert obj.mesh_path == path.resolve() and obj.mesh == mesh
    assert obj.material == MaterialSpec("file")  # the file's own materials, pearl where none
    assert obj.material.resolve() == MaterialSpec("preset", preset="pearl").resolve()
    assert scene.background == (0.2, 0.3, 0.3) and scene.shader == "blinn"
    v = trimesh.load(path, force="mesh").vertices
    centre = (v.min(0) + v.max(0)) / 2
    radius = float(np.linalg.norm(v - centre, axis=1).max())
    assert max_ndc(scene.camera, [(centre, radius)], aspect) < 1.0
    # the light is above the mesh and further from it than the camera
    light = np.array(scene.lights[0].position)
    eye = np.array(scene.camera.position)
    assert light[1] > eye[1] and np.linalg.norm(light - centre) > np.linalg.norm(eye - centre)


def test_mesh_scene_round_trip_relative_path(tmp_path: Path) -> None:
    scene = scene_from_mesh(SPOT)
    save_scene(scene, tmp_path / "cow.toml")
    text = (tmp_path / "cow.toml").read_text()
    assert f'mesh = "{os.path.relpath(SPOT.resolve(), tmp_path.resolve())}"' in text
    assert load_scene(tmp_path / "cow.toml") == scene


def test_mesh_with_no_faces(tmp_path: Path) -> None:
    (tmp_path / "points.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(SceneError, match="no faces"):
        load_scene(tmp_path / "points.obj")


# ---------------------------------------------------------------------------- saving


def test_save_into_missing_directory(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="no such directory"):
        save_scene(default_scene(), tmp_path / "missing" / "x.toml")
    assert list(tmp_path.iterdir()) == []


@contextlib.contextmanager
def unwritable(directory: Path) -> Iterator[None]:
    """`directory` closed to new files: by its mode, or as root (whom modes do not stop) by the
    immutable attribute, `chattr +i`, which binds root too; opened again afterwards."""
    if os.geteuid() != 0:
        directory.chmod(0o555)
        try:
            yield
        finally:
            directory.chmod(0o755)
        return
    if shutil.which("chattr") is None:
        pytest.skip("running as root without chattr (e2fsprogs): no way to refuse root a write")
    done = subprocess.run(["chattr", "+i", str(directory)], capture_output=True, text=True)
    if done.returncode != 0:  # tmpfs, or no CAP_LINUX_IMMUTABLE
        pytest.skip(f"chattr +i fails here: {done.stderr.strip()}")
    try:
        yield
    finally:
        subprocess.run(["chattr", "-i", str(directory)], check=True)


def test_save_into_read_only_directory(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    with unwritable(ro):
        with pytest.raises(OSError):
            (ro / "probe").write_text("")  # the directory does refuse a new file
        with pytest.raises(SceneError, match=f"^{ro / 'x.toml'}: cannot save: "):
            save_scene(default_scene(), ro / "x.toml")
        assert list(ro.iterdir()) == []
    save_scene(default_scene(), ro / "x.toml")  # open again: the same call saves
    assert [p.name for p in ro.iterdir()] == ["x.toml"]


def test_unwritable_directory_message(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The whole message for EACCES, the error a read-only directory gives a user (the test
    above, as root, gets EPERM from the immutable attribute)."""
    import tempfile

    def denied(*args: object, **kwargs: object) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(SceneError) as info:
        save_scene(default_scene(), tmp_path / "x.toml")
    assert str(info.value) == f"{tmp_path / 'x.toml'}: cannot save: Permission denied"
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_no_temp_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "x.toml").write_text('title = "old"')

    def broken_replace(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(SceneError, match="cannot save: No space left on device"):
        save_scene(default_scene(), tmp_path / "x.toml")
    assert [p.name for p in tmp_path.iterdir()] == ["x.toml"]
    assert (tmp_path / "x.toml").read_text() == 'title = "old"'


def test_save_over_a_longer_scene_leaves_nothing_of_what_went(tmp_path: Path) -> None:
    out = tmp_path / "x.toml"
    out.write_text("# a long old file\n" + '[[objects]]\nmesh = "cube"  # one more\n' * 500)
    save_scene(Scene(title="new"), out)
    assert out.read_text() == '# a long old file\ntitle = "new"\n'
    assert load_scene(out) == Scene(title="new")
    assert [p.name for p in tmp_path.iterdir()] == ["x.toml"]


def test_save_refuses_invalid_scene(tmp_path: Path) -> None:
    bad = Scene(objects=[SceneObject(mesh="cube", segments=(8, 8))])
    with pytest.raises(SceneError, match="only spheres have segments"):
        save_scene(bad, tmp_path / "x.toml")
    assert list(tmp_path.iterdir()) == []


def test_save_writes_material_as_given(tmp_path: Path) -> None:
    custom = Material((0.1, 0.2, 0.3), (0.4, 0.5, 0.6), (0.7, 0.8, 0.9), 0.3)
    s = Scene(objects=[
        SceneObject(name="a", mesh="cube", material=MaterialSpec("preset", preset="ruby")),
        SceneObject(name="b", mesh="cube",
                    material=MaterialSpec("mix", mix_a="emerald", mix_b="jade", t=0.25)),
        SceneObject(name="c", mesh="cube", material=MaterialSpec("custom", custom=custom)),
    ])
    save_scene(s, tmp_path / "m.toml")
    text = (tmp_path / "m.toml").read_text()
    assert 'material = "ruby"' in text
    assert 'material = { mix = ["emerald", "jade"], t = 0.25 }' in text
    assert "material = { ambient = [0.1, 0.2, 0.3], diffuse = [0.4, 0.5, 0.6]" in text
    assert load_scene(tmp_path / "m.toml") == s


def test_save_strings_are_escaped(tmp_path: Path) -> None:
    s = Scene(title='quote " backslash \\ tab \t newline \n del \x7f ü',
              objects=[SceneObject(name="[[weird]] = \"name\"")])
    save_scene(s, tmp_path / "s.toml")
    assert load_scene(tmp_path / "s.toml") == s


# ---------------------------------------------------------------------------- round-trip property

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
unit = st.floats(0.0, 1.0)
vec = st.tuples(finite, finite, finite)
colour = st.tuples(unit, unit, unit)
positive = st.floats(1e-3, 1e3)
preset = st.sampled_from(sorted(PRESETS))
material = st.one_of(
    preset.map(lambda p: MaterialSpec("preset", preset=p)),
    st.builds(lambda a, b, t: MaterialSpec("mix", mix_a=a, mix_b=b, t=t), preset, preset, unit),
    st.builds(lambda a, d, s, sh: MaterialSpec("custom", custom=Material(a, d, s, sh)),
              colour, colour, colour, unit),
)
axis = vec.filter(lambda v: math.sqrt(sum(c * c for c in v)) > 1e-3).map(normalise)
scale = st.one_of(positive.map(lambda s: (s, s, s)), st.tuples(positive, positive, positive))


@st.composite
def scene_objects(draw: st.DrawFn) -> SceneObject:
    mesh = draw(st.sampled_from(["cube", "pyramid", "sphere", "spot"]))
    obj = SceneObject(
        name=draw(st.text(min_size=1, max_size=12).filter(str.strip)),
        mesh="cube", material=draw(material), position=draw(vec), scale=draw(scale),
        axis=draw(axis), angle=draw(finite), spin=draw(finite))
    if mesh == "spot":
        obj.mesh, obj.mesh_path, obj.smooth = "spot.obj", SPOT.resolve(), draw(st.booleans())
    else:
        obj.mesh = mesh
    if mesh == "sphere":
        # up to four objects, each under a quarter of MAX_FACES (2M): a valid scene's spheres
        fine = st.tuples(st.integers(2, 1024), st.integers(3, 1024)).filter(
            lambda rs: 2 * rs[0] * rs[1] <= 400_000)
        obj.segments = draw(st.one_of(st.just("auto"), fine))
    return obj


@st.composite
def cameras(draw: st.DrawFn) -> Camera:
    near = draw(st.floats(1e-3, 10.0))
    return Camera(position=draw(vec), target=draw(vec),
                  up=draw(st.sampled_from([(0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)])),
                  fov=draw(st.floats(1.0, 170.0)), near=near,
                  far=near + draw(st.floats(1e-3, 1e4)))


def _valid_camera(c: Camera) -> bool:
    view = np.subtract(c.target, c.position)
    n = np.linalg.norm(view)
    return n > 1e-6 and np.linalg.norm(np.cross(view / n, c.up)) > 1e-3


scenes = st.builds(
    Scene,
    title=st.text(max_size=20),
    background=colour,
    shininess_scale=st.floats(1.0, 1e3),
    gamma=st.sampled_from(["linear", "srgb"]),
    shader=st.text(min_size=1, max_size=10).filter(str.strip),
    camera=cameras().filter(_valid_camera),
    lights=st.lists(st.builds(Light, position=vec, ambient=colour, diffuse=colour,
                              specular=colour, lamp=st.floats(0.0, 10.0)), max_size=3),
    objects=st.lists(scene_objects(), max_size=4),
)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(scene=scenes)
def test_round_trip_property(tmp_path: Path, scene: Scene) -> None:
    out = tmp_path / "deep" / "p.toml"
    out.parent.mkdir(exist_ok=True)
    save_scene(scene, out)
    assert load_scene(out) == scene


def test_save_next_to_a_copied_mesh(tmp_path: Path) -> None:
    shutil.copy(SPOT, tmp_path / "cow.obj")
    s = scene_from_mesh(tmp_path / "cow.obj")
    save_scene(s, tmp_path / "cow.toml")
    assert 'mesh = "cow.obj"' in (tmp_path / "cow.toml").read_text()


@pytest.mark.parametrize("mesh, segments", [
    ("cube", ""), ("pyramid", ""), ("plane", ""), ("sphere", "segments = [5, 7]\n"),
])
def test_the_triangle_budget_counts_what_is_drawn(tmp_path, monkeypatch, mesh, segments):
    """The loader's budget and the renderer read one table of shapes (termphong.mesh.SHAPES)."""
    from termphong.renderer import pipeline
    from termphong.shading.registry import get_shader

    path = tmp_path / "s.toml"
    path.write_text(f'[[objects]]\nmesh = "{mesh}"\n{segments}')
    scene = load_scene(path)
    drawn = pipeline.object_mesh(scene, scene.objects[0], 64, 48, get_shader("phong")).triangles
    monkeypatch.setenv("TERMPHONG_MAX_FACES", str(drawn))
    load_scene(path)  # exactly the limit
    monkeypatch.setenv("TERMPHONG_MAX_FACES", str(drawn - 1))
    with pytest.raises(SceneError, match=f"{drawn} triangles in all, over the limit of "
                                         f"{drawn - 1}"):
        load_scene(path)
