"""Ambient occlusion: the scene key, the plane, the plugin registry, the pipeline's ambient
term, and the ray-traced method against the sphere-on-plane case solved exactly.

Sphere of radius R resting on a plane: at distance r from the contact point the sphere covers
a cap of the sky of projected solid angle pi (R/D)^3, D = sqrt(r^2 + R^2), so AO = 1 - (R/D)^3
(while `radius` reaches the sphere). The converged frames are made once per session.
"""

from __future__ import annotations

import importlib
import math
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import termphong
from plugin_files import make_distribution
from termphong import occlusion
from termphong.mesh import PROCEDURAL, plane, sphere
from termphong.occlusion import Occlusion, UnknownOcclusion, bvh, get_method, raytrace
from termphong.renderer import pipeline
from termphong.scene import SceneError, load_scene, save_scene
from termphong.scene.model import (
    AmbientOcclusion,
    Camera,
    Light,
    MaterialSpec,
    Scene,
    SceneObject,
)
from termphong.scene.save import scene_to_toml
from termphong.shading.registry import get_shader
from termphong.util import threads

R = 1.0
BUILTIN = ("flat", "gouraud", "phong", "blinn")


def sphere_on_plane(camera: Camera, radius: float = 100.0, method: str = "raytraced",
                    lamp: float = 0.0) -> Scene:
    return Scene(
        camera=camera, lights=[Light(lamp=lamp)],
        objects=[SceneObject(name="floor", mesh="plane", scale=(40.0, 1.0, 40.0)),
                 SceneObject(name="ball", mesh="sphere", position=(0.0, R, 0.0),
                             scale=(2 * R,) * 3, segments=(64, 128))],
        ambient_occlusion=AmbientOcclusion(method, radius, 16))


ABOVE = Camera(position=(0.0, 30.0, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0),
               fov=16.0, near=1.0, far=100.0)
OBLIQUE = Camera(position=(4.0, 9.0, 7.0), target=(0.0, 0.0, 0.0), fov=30.0, near=1.0,
                 far=100.0)


def frame_input(scene: Scene, width: int, height: int) -> occlusion.OcclusionInput:
    setup = pipeline.prepare(scene, width, height, get_shader("phong"))
    packed = pipeline.pack(setup.items)
    return pipeline.occlusion_input(setup, packed, *pipeline.rasterize(setup, packed))


def converged(scene: Scene, frame: occlusion.OcclusionInput) -> tuple[np.ndarray, dict]:
    ao = Occlusion(get_method("raytraced"), scene.ambient_occlusion)
    term = pipeline.converge(frame, ao)
    return term, ao.state


@pytest.fixture(scope="session")
def above() -> tuple[occlusion.OcclusionInput, np.ndarray, dict]:
    scene = sphere_on_plane(ABOVE)
    frame = frame_input(scene, 120, 120)
    return (frame, *converged(scene, frame))


@pytest.fixture(scope="session")
def oblique() -> tuple[occlusion.OcclusionInput, np.ndarray, dict]:
    scene = sphere_on_plane(OBLIQUE)
    frame = frame_input(scene, 120, 90)
    return (frame, *converged(scene, frame))


def exact(r: np.ndarray) -> np.ndarray:
    return 1.0 - (R / np.sqrt(r * r + R * R)) ** 3


def ring_errors(frame: occlusion.OcclusionInput, term: np.ndarray) -> list[tuple[float, int]]:
    """(mean AO - mean exact AO, pixels) per ring 0.1 R wide from 1.05 R to 3 R."""
    on_plane = frame.covered & (np.abs(frame.position[..., 1]) < 1e-9)
    r = np.hypot(frame.position[..., 0], frame.position[..., 2])
    out = []
    for lo in np.arange(1.05, 2.951, 0.1) * R:
        ring = on_plane & (r >= lo) & (r < lo + 0.1 * R)
        out.append((float(term[ring].mean() - exact(r[ring]).mean()), int(ring.sum())))
    return out


# --- the ray-traced method against the exact answer ----------------------------------------


def test_raytraced_rings_are_within_the_goal_of_the_formula(above) -> None:
    frame, term, state = above
    assert state["samples_done"] >= state["samples_goal"] == raytrace.samples_goal(16)
    errors = ring_errors(frame, term)
    assert all(count >= 30 for _, count in errors)
    assert max(abs(e) for e, _ in errors) <= 0.02


def test_raytraced_pixels_converge_near_the_formula(above) -> None:
    frame, term, _ = above
    r = np.hypot(frame.position[..., 0], frame.position[..., 2])
    ring = frame.covered & (np.abs(frame.position[..., 1]) < 1e-9) & (r >= 1.05) & (r < 3.0)
    error = np.abs(term[ring] - exact(r[ring]))
    assert np.quantile(error, 0.99) <= 0.03


def test_raytraced_does_not_depend_on_the_view(above, oblique) -> None:
    """Where both views see the same floor point, the converged AO agrees within noise."""
    frame_a, term_a, _ = above
    frame_b, term_b, _ = oblique
    assert max(abs(e) for e, _ in ring_errors(frame_b, term_b)) <= 0.02
    # every floor pixel of the oblique view, looked up in the view from above
    floor = frame_b.covered & (np.abs(frame_b.position[..., 1]) < 1e-9)
    p = frame_b.position[floor]
    clip = np.c_[p, np.ones(len(p))] @ (frame_a.proj @ frame_a.view).T
    ndc = clip[:, :2] / clip[:, 3:4]
    x = np.floor((ndc[:, 0] + 1) / 2 * frame_a.width).astype(int)
    y = np.floor((1 - ndc[:, 1]) / 2 * frame_a.height).astype(int)
    inside = (x >= 0) & (x < frame_a.width) & (y >= 0) & (y < frame_a.height)
    both = inside.copy()
    both[inside] = frame_a.covered[y[inside], x[inside]] & (
        np.abs(frame_a.position[y[inside], x[inside], 1]) < 1e-9)
    near = np.hypot(p[:, 0], p[:, 2]) < 3.0 * R
    pick = both & near
    assert pick.sum() > 500
    difference = term_b[floor][pick] - term_a[y[pick], x[pick]]
    assert abs(difference.mean()) <= 0.01
    assert np.abs(difference).mean() <= 0.03  # a pixel apart on a slope, plus noise


def test_a_lone_plane_is_exactly_open() -> None:
    scene = Scene(camera=OBLIQUE, lights=[Light(lamp=0.0)],
                  objects=[SceneObject(name="floor", mesh="plane", scale=(20.0, 1.0, 20.0))],
                  ambient_occlusion=AmbientOcclusion("raytraced", 5.0, 32))
    term = termphong.occlusion_term(scene, 80, 60)
    assert frame_input(scene, 80, 60).covered.sum() > 2000
    assert np.all(term == 1.0)


def test_raytraced_is_deterministic_on_any_number_of_threads() -> None:
    scene = sphere_on_plane(OBLIQUE, radius=2.0)
    frame = frame_input(scene, 60, 40)
    runs = []
    for n in (1, 2, 3):
        threads.use(n)
        try:
            state: dict = {}
            raytrace.occlusion(frame, scene.ambient_occlusion, state)
            runs.append(raytrace.occlusion(frame, scene.ambient_occlusion, state))
        finally:
            threads.use(None)
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])


def test_raytraced_accumulates_and_resets_on_a_new_key() -> None:
    scene = sphere_on_plane(OBLIQUE, radius=2.0)
    frame = frame_input(scene, 40, 30)
    state: dict = {}
    raytrace.occlusion(frame, scene.ambient_occlusion, state)
    tree = state["tree"]
    raytrace.occlusion(frame, scene.ambient_occlusion, state)
    assert state["samples_done"] == 32 and state["tree"] is tree
    moved = frame_input(sphere_on_plane(ABOVE, radius=2.0), 40, 30)
    raytrace.occlusion(moved, scene.ambient_occlusion, state)
    assert state["samples_done"] == 16 and state["tree"] is tree  # same geometry: same tree
    wider = AmbientOcclusion("raytraced", 3.0, 16)
    raytrace.occlusion(moved, wider, state)
    assert state["samples_done"] == 16


def test_a_ray_budget_takes_shorter_steps_to_the_same_converged_picture() -> None:
    """The viewer's "ray_budget" bounds each call's rays (pixels x rays per pixel); the steps
    end exactly on the goal, and the sums there are bit-identical to export's big batches on
    1, 2 and 4 threads."""
    scene = sphere_on_plane(OBLIQUE, radius=2.0)
    frame = frame_input(scene, 40, 30)
    pixels = int(frame.covered.sum())
    settings = AmbientOcclusion("raytraced", 2.0, 48)  # goal 288: steps of 7 end on 288
    export: dict = {}
    while export.get("samples_done", 0) < raytrace.samples_goal(48):
        want = raytrace.occlusion(frame, settings, export)
    for n in (1, 2, 4):
        threads.use(n)
        try:
            state: dict = {"ray_budget": 7 * pixels + 3}
            steps = []
            while state.get("samples_done", 0) < state.get("samples_goal", 1):
                term = raytrace.occlusion(frame, settings, state)
                steps.append(state["samples_done"])
        finally:
            threads.use(None)
        assert steps == [*range(7, 288, 7), 288]
        assert np.array_equal(state["rays"], export["rays"])
        assert np.array_equal(state["open_rays"], export["open_rays"])
        assert np.array_equal(term, want)
    assert raytrace.call_samples(16, 0, 256, 10**9, 1 << 19) == 1  # at least one ray


def test_a_pixel_hidden_for_a_while_keeps_an_unbiased_count() -> None:
    """A spinning lamp cube hides some pixels in some frames: those get fewer rays, never a
    darker average (each pixel's sum is divided by its own count)."""
    import dataclasses

    scene = sphere_on_plane(OBLIQUE, radius=2.0)
    frame = frame_input(scene, 40, 30)
    hidden = frame.covered.copy()
    hidden[:, :20] = False
    blocked = dataclasses.replace(frame, covered=hidden)
    state: dict = {}
    for f in (frame, blocked, frame):
        term = raytrace.occlusion(f, scene.ambient_occlusion, state)
    assert state["samples_done"] == 48
    assert np.array_equal(term[:, :20], _after(frame, scene, 2)[:, :20])  # 32 rays each
    assert np.array_equal(term[:, 20:], _after(frame, scene, 3)[:, 20:])  # 48 rays each


def _after(frame, scene: Scene, calls: int) -> np.ndarray:
    state: dict = {}
    for _ in range(calls):
        term = raytrace.occlusion(frame, scene.ambient_occlusion, state)
    return term


def test_lamp_cubes_neither_occlude_nor_change_the_geometry_key() -> None:
    lamp_low = sphere_on_plane(OBLIQUE, radius=100.0, lamp=0.0)
    lamp_low.lights = [Light(position=(0.0, 0.3, 1.5), lamp=0.5)]  # a lamp just over the floor
    at_0 = frame_input(lamp_low, 60, 40)
    at_1 = pipeline.occlusion_input(*_packed_at(lamp_low, 60, 40, 1.0))
    assert at_0.geometry_key == at_1.geometry_key  # the lamp spins: occluders do not
    assert len(at_0.faces) == 2 + len(sphere(64, 128).faces)
    bare = sphere_on_plane(OBLIQUE, radius=100.0)
    assert at_0.geometry_key == frame_input(bare, 60, 40).geometry_key


def _packed_at(scene: Scene, width: int, height: int, time: float):
    setup = pipeline.prepare(scene, width, height, get_shader("phong"), time)
    packed = pipeline.pack(setup.items)
    return (setup, packed, *pipeline.rasterize(setup, packed))


def test_bvh_any_hit_agrees_with_every_triangle() -> None:
    mesh = sphere(8, 12)
    vertices = mesh.positions * 2.0 + (0.3, -0.2, 0.1)
    tree = bvh.build(vertices, mesh.faces)
    rng = np.random.default_rng(7)
    stack = np.empty(bvh.STACK, np.int32)
    tri = vertices[mesh.faces]
    for _ in range(300):
        o = rng.uniform(-2.0, 2.0, 3)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        t_max = rng.uniform(0.1, 3.0)
        brute = any(_hit(o, d, *t, t_max) for t in tri)
        assert bvh.any_hit(tree.lo, tree.hi, tree.first, tree.count, tree.v0, tree.e1,
                           tree.e2, *o, *d, 1e-9, t_max, stack) == brute


def _hit(o, d, a, b, c, t_max) -> bool:
    e1, e2 = b - a, c - a
    m = np.column_stack([-d, e1, e2])
    if abs(np.linalg.det(m)) < 1e-14:
        return False
    t, u, v = np.linalg.solve(m, o - a)
    return u >= 0 and v >= 0 and u + v <= 1 and 1e-9 < t <= t_max


def test_bvh_of_no_triangles_meets_nothing() -> None:
    tree = bvh.build(np.zeros((0, 3)), np.zeros((0, 3), np.int32))
    assert not bvh.any_hit(tree.lo, tree.hi, tree.first, tree.count, tree.v0, tree.e1,
                           tree.e2, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1e-9, 10.0,
                           np.empty(bvh.STACK, np.int32))


# --- the pipeline: the ambient term only, for every shading model --------------------------


CONSTANT_PLUGIN = '''
import numpy as np

from termphong.occlusion import OcclusionMethod


def half(frame, settings, state):
    state["calls"] = state.get("calls", 0) + 1
    return np.full((frame.height, frame.width), 0.5, np.float32)


def ones(frame, settings, state):
    return np.ones((frame.height, frame.width), np.float32)


def wrong(frame, settings, state):
    return np.ones(3)


def raises(frame, settings, state):
    raise ValueError("no luck")


half_method = OcclusionMethod(name="half", title="Half", occlusion=half, order=50)
ones_method = OcclusionMethod(name="ones", title="Ones", occlusion=ones, order=51)
wrong_method = OcclusionMethod(name="wrong", title="Wrong", occlusion=wrong, order=52)
raises_method = OcclusionMethod(name="raises", title="Raises", occlusion=raises, order=53)
not_a_method = "just a string"
'''

BROKEN_PLUGIN = '''
raise RuntimeError("tp_ao_broken exploded on import")
'''

MODULES = ("tp_ao_constant", "tp_ao_broken")


def _distribution(root: Path, name: str, entry: dict[str, str], module: str,
                  source: str) -> None:
    make_distribution(root, name, "0.1", entry, {module: source}, group=occlusion.GROUP)


@pytest.fixture
def fake_methods(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    _distribution(tmp_path, "tp-ao-constant", {
        "half": "tp_ao_constant:half_method", "ones": "tp_ao_constant:ones_method",
        "wrong": "tp_ao_constant:wrong_method", "raises": "tp_ao_constant:raises_method",
        "notamethod": "tp_ao_constant:not_a_method"}, "tp_ao_constant", CONSTANT_PLUGIN)
    _distribution(tmp_path, "tp-ao-broken", {"shattered": "tp_ao_broken:method"},
                  "tp_ao_broken", BROKEN_PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    occlusion.discover(refresh=True)
    yield tmp_path
    sys.path[:] = [p for p in sys.path if p != str(tmp_path)]
    for module in MODULES:
        sys.modules.pop(module, None)
    importlib.invalidate_caches()
    occlusion.discover(refresh=True)


def lit_scene(method: str, lamp: float = 0.25) -> Scene:
    """Objects in front of the default camera and a lamp cube in view."""
    gold, emerald = MaterialSpec("preset", preset="gold"), MaterialSpec("preset", preset="emerald")
    return Scene(lights=[Light(position=(1.5, 1.0, 3.0), ambient=(0.4, 0.5, 0.6), lamp=lamp),
                         Light(position=(-4.0, 2.0, 5.0), ambient=(0.2, 0.1, 0.3), lamp=0.0)],
                 objects=[SceneObject(name="ball", mesh="sphere", material=gold,
                                      position=(-0.8, 0.0, 0.0), segments=(12, 16)),
                          SceneObject(name="box", mesh="cube", material=emerald,
                                      position=(0.9, 0.0, 0.0), axis=(1.0, 1.0, 0.0),
                                      angle=30.0)],
                 ambient_occlusion=AmbientOcclusion(method))


def test_discovery_reports_broken_methods_by_name_and_loads_the_others(fake_methods) -> None:
    found, errors = occlusion.discover()
    by_name = {e.name: e for e in errors}
    assert "exploded on import" in by_name["shattered"].error
    assert by_name["shattered"].distribution == "tp-ao-broken"
    assert "not an OcclusionMethod" in by_name["notamethod"].error
    assert {"half", "ones", "ssao", "raytraced"} <= set(found)
    assert found["half"].distribution == "tp-ao-constant"
    with pytest.raises(UnknownOcclusion, match="tp-ao-broken.*exploded on import"):
        get_method("shattered")
    with pytest.raises(SceneError, match='did you mean "raytraced"'):
        get_method("raytrace")


def test_builtins_are_registered_and_off_is_none() -> None:
    assert get_method("off") is None
    assert get_method("raytraced").converges and not get_method("ssao").converges
    assert occlusion.names()[:3] == ["off", "ssao", "raytraced"]
    with pytest.raises(UnknownOcclusion, match=r"available: off, ssao, raytraced"):
        get_method("nope")


@pytest.mark.parametrize("shader", BUILTIN)
def test_occlusion_scales_the_ambient_term_only(fake_methods, shader: str) -> None:
    """AO of 0.5 everywhere takes exactly half of sum(La * ka) off every lit pixel, for
    every shading model; the background and the lamp cube keep their colours."""
    off = termphong.render(lit_scene("off"), 64, 48, shader=shader)
    half = termphong.render(lit_scene("half"), 64, 48, shader=shader)
    setup, packed, _, tri_id, _ = _packed_at(lit_scene("off"), 64, 48, 0.0)
    ambient_light = np.array([0.6, 0.6, 0.9])
    lit = tri_id >= 0
    lit[lit] = packed.unlit[packed.face_obj[tri_id[lit]], 0] == 0.0
    expected = np.zeros_like(off)
    expected[lit] = packed.materials[packed.face_obj[tri_id[lit]], 0:3] * ambient_light
    np.testing.assert_allclose(off - half, 0.5 * expected, atol=2e-6)
    lamp = (tri_id >= 0) & ~lit
    assert lamp.sum() > 4 and np.array_equal(off[~lit], half[~lit])


def test_an_open_term_and_off_leave_the_frame_bit_identical(fake_methods) -> None:
    for shader in BUILTIN:
        plain = pipeline.render_setup(
            pipeline.prepare(lit_scene("off"), 50, 40, get_shader(shader)), get_shader(shader))
        assert np.array_equal(termphong.render(lit_scene("off"), 50, 40, shader=shader), plain)
        assert np.array_equal(termphong.render(lit_scene("ones"), 50, 40, shader=shader), plain)
    assert np.array_equal(termphong.occlusion_term(lit_scene("off"), 20, 10),
                          np.ones((10, 20), np.float32))


def test_the_state_is_kept_by_whoever_draws_the_view(fake_methods) -> None:
    scene = lit_scene("half")
    ao = pipeline.scene_occlusion(scene)
    for _ in range(3):
        termphong.render(scene, 16, 12, occlusion=ao)
    assert ao.state["calls"] == 3 and ao.term.shape == (12, 16)
    assert ao.samples_done is None  # not a converging method
    term = termphong.occlusion_term(scene, 16, 12)
    covered = frame_input(scene, 16, 12).covered
    assert np.all(term[covered] == 0.5) and np.all(term[~covered] == 1.0)


def test_a_failing_method_is_named_in_one_line(fake_methods) -> None:
    with pytest.raises(occlusion.OcclusionFailed, match=r"'raises' \(tp-ao-constant\) failed: "
                                                        "ValueError: no luck"):
        termphong.render(lit_scene("raises"), 16, 12)
    with pytest.raises(occlusion.OcclusionFailed, match=r"'wrong'.*not an array of shape"):
        termphong.render(lit_scene("wrong"), 16, 12)


def test_render_applies_the_scene_raytraced_occlusion() -> None:
    scene = sphere_on_plane(OBLIQUE, radius=2.0)
    ao = pipeline.scene_occlusion(scene)
    shaded = termphong.render(scene, 40, 30, occlusion=ao, converged=True)
    assert ao.samples_done == ao.samples_goal == 256
    scene.ambient_occlusion.method = "off"
    plain = termphong.render(scene, 40, 30)
    assert np.all(shaded <= plain + 1e-6) and (plain - shaded).max() > 0.05


# --- the scene key and the plane ------------------------------------------------------------


def _load(tmp_path: Path, text: str) -> Scene:
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return load_scene(path)


def test_ambient_occlusion_key_round_trips(tmp_path: Path) -> None:
    scene = _load(tmp_path, """
        [ambient_occlusion]
        method = "raytraced"
        radius = 0.5
        """)
    assert scene.ambient_occlusion == AmbientOcclusion("raytraced", 0.5, 16)
    text = scene_to_toml(scene, tmp_path)
    assert "[ambient_occlusion]" in text and "samples" not in text
    save_scene(scene, tmp_path / "again.toml")
    assert load_scene(tmp_path / "again.toml") == scene
    assert "ambient_occlusion" not in scene_to_toml(Scene(), tmp_path)
    assert Scene().ambient_occlusion == AmbientOcclusion("off", 1.0, 16)


@pytest.mark.parametrize(("text", "message"), [
    ("radius = 0", "ambient_occlusion.radius: expected a number > 0 and <= 1e6"),
    ("radius = 2e6", "ambient_occlusion.radius: expected a number > 0"),
    ("samples = 0", r"ambient_occlusion.samples: expected a whole number in \[1, 1024\]"),
    ("samples = 1025", "ambient_occlusion.samples: expected a whole number"),
    ("samples = 4.0", "ambient_occlusion.samples: expected a whole number"),
    ("method = 3", "ambient_occlusion.method: expected a non-empty string"),
    ("radios = 1", 'unknown key "radios"; did you mean "radius"?'),
    ("fov = 1", 'unknown key "fov"; it belongs in \\[camera\\]'),
])
def test_bad_ambient_occlusion_values_are_one_line(tmp_path: Path, text: str,
                                                   message: str) -> None:
    with pytest.raises(SceneError, match=message):
        _load(tmp_path, f"[ambient_occlusion]\n{text}\n")


def test_an_unknown_method_loads_and_is_refused_where_methods_are_resolved(
        tmp_path: Path) -> None:
    scene = _load(tmp_path, '[ambient_occlusion]\nmethod = "ssoa"\n')
    with pytest.raises(SceneError, match='unknown ambient occlusion method "ssoa"; did you mean '
                                         '"ssao"'):
        termphong.render(scene, 8, 6)


def test_the_plane_is_a_unit_square_facing_up() -> None:
    square = plane()
    assert square.triangles == 2 and "plane" in PROCEDURAL
    assert np.array_equal(np.unique(square.positions[:, [0, 2]]), [-0.5, 0.5])
    assert np.all(square.positions[:, 1] == 0.0) and np.all(square.normals == (0.0, 1.0, 0.0))
    a, b, c = square.positions[square.faces].transpose(1, 0, 2)
    assert np.all(np.cross(b - a, c - a)[:, 1] > 0)  # counter-clockwise seen from above
    assert np.isclose(np.abs(np.cross(b - a, c - a)[:, 1]).sum() / 2, 1.0)


def test_a_scaled_plane_covers_its_square_in_the_scene(tmp_path: Path) -> None:
    scene = _load(tmp_path, """
        [camera]
        position = [0.0, 10.0, 0.0]
        target = [0.0, 0.0, 0.0]
        up = [0.0, 0.0, -1.0]
        fov = 90.0
        [[lights]]
        position = [0.0, 5.0, 0.0]
        lamp = 0
        [[objects]]
        mesh = "plane"
        scale = [10.0, 1.0, 5.0]
        """)
    assert scene.objects[0].name == "plane"
    setup = pipeline.prepare(scene, 80, 80, get_shader("flat"))
    _, tri_id, _ = pipeline.rasterize(setup, pipeline.pack(setup.items))
    # at height 10 with a 90 degree view the frame spans 20 x 20 units: the plane 10 x 5
    assert abs((tri_id >= 0).sum() - 80 * 80 * (10 * 5) / (20 * 20)) <= 80
    lit = termphong.render(scene, 80, 80, shader="flat")
    assert lit[40, 40].sum() > lit[2, 2].sum()  # lit from above, the background dull
    assert math.isclose(float((tri_id[:, 40] >= 0).sum()), 20.0, abs_tol=1)


# --- export ---------------------------------------------------------------------------------


SCENE_TEXT = """
[camera]
position = [4.0, 9.0, 7.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
near = 1.0
[[lights]]
position = [4.0, 6.0, 10.0]
lamp = 0
[[objects]]
mesh = "plane"
scale = [40.0, 1.0, 40.0]
[[objects]]
mesh = "sphere"
position = [0.0, 1.0, 0.0]
scale = 2.0
segments = [16, 24]
[ambient_occlusion]
method = "{method}"
radius = 2.0
samples = 64
"""


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "termphong", *args], capture_output=True,
                          text=True, timeout=300)


def test_export_traces_raytraced_to_its_goal(tmp_path: Path) -> None:
    path = tmp_path / "ao.toml"
    path.write_text(SCENE_TEXT.format(method="raytraced"), encoding="utf-8")
    proc = _cli("render", str(path), "-o", str(tmp_path / "ao.npy"), "--size", "48x36")
    assert proc.returncode == 0, proc.stderr
    scene = load_scene(path)
    ao = pipeline.scene_occlusion(scene)
    expect = termphong.render(scene, 48, 36, occlusion=ao, converged=True)
    assert ao.samples_done == 256  # four calls of 64
    assert np.array_equal(np.load(tmp_path / "ao.npy"), expect)


def test_export_names_an_unknown_method_with_its_file_and_key(tmp_path: Path) -> None:
    path = tmp_path / "ao.toml"
    path.write_text(SCENE_TEXT.format(method="ssoa"), encoding="utf-8")
    proc = _cli("render", str(path), "-o", str(tmp_path / "ao.png"), "--size", "8x6")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert f"{path}: ambient_occlusion.method: unknown ambient occlusion method" in proc.stderr
    assert 'did you mean "ssao"?' in proc.stderr and not (tmp_path / "ao.png").exists()


def test_the_ssao_wrapper_hands_the_kernel_the_frame_and_its_view(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The ssao plugin hands the kernel the frame's world-space surfaces with the view matrix
    (the kernel moves them to view space: tests/test_ssao.py) and a buffer kept in the view's
    state; the kernel is termphong.occlusion.ssao's (stood in for here, so this tests the
    wrapper alone)."""
    import types

    seen: list[dict] = []

    def kernel(position, normal, covered, proj, radius, samples, out=None, view=None):
        seen.append(dict(position=position, normal=normal, covered=covered, proj=proj,
                         radius=radius, samples=samples, out=out, view=view))
        out[:] = 0.25
        return out

    monkeypatch.setitem(sys.modules, "termphong.occlusion.ssao", types.SimpleNamespace(ssao=kernel))
    scene = sphere_on_plane(OBLIQUE, radius=0.7, method="ssao")
    frame = frame_input(scene, 40, 30)
    ao = pipeline.scene_occlusion(scene)
    term = termphong.occlusion_term(scene, 40, 30, occlusion=ao)
    again = termphong.occlusion_term(scene, 40, 30, occlusion=ao)
    covered = frame.covered
    assert np.all(term[covered] == 0.25) and np.array_equal(term, again)
    first, second = seen
    assert first["radius"] == 0.7 and first["samples"] == 16
    np.testing.assert_array_equal(first["position"], frame.position)
    np.testing.assert_array_equal(first["normal"], frame.normal)
    np.testing.assert_array_equal(first["view"], frame.view)
    np.testing.assert_array_equal(first["proj"], frame.proj)
    assert first["out"].dtype == np.float32 and first["out"].shape == (30, 40)
    assert second["out"] is first["out"]  # kept in the view's state, not allocated per frame
    assert not np.shares_memory(term, first["out"])  # what the pipeline keeps is its own copy


def test_shaders_lists_the_methods_and_a_broken_one_by_name(fake_methods: Path) -> None:
    import os

    path = os.pathsep.join([str(fake_methods), os.environ.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, "-m", "termphong", "shaders"], capture_output=True,
                          text=True, timeout=120, env={**os.environ, "PYTHONPATH": path})
    assert proc.returncode == 0, proc.stderr
    rows = {line.split()[0]: line.split()[1] for line in proc.stdout.splitlines()}
    assert rows["ssao"] == rows["raytraced"] == rows["half"] == "ao" and rows["phong"] == "pixel"
    assert ("termphong: occlusion plugin 'shattered' (tp-ao-broken) failed to load: "
            "RuntimeError: tp_ao_broken exploded on import") in proc.stderr
