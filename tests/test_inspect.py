"""`termphong inspect`: the numbers behind a pixel, held against an independent float64
evaluation (an exact ray-triangle intersection and docs/lighting.md's equations), not against
the code that made them; and `linear` is render()'s own pixel."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import termphong
from conftest import BUILTIN
from termphong.renderer import pipeline
from termphong.renderer.inspection import inspect_pixel
from termphong.shading.registry import get_shader

W, H, T = 96, 72, 1.3


def _ray(scene, x: int, y: int) -> tuple[np.ndarray, np.ndarray]:
    """The pixel centre's ray in world space, unprojected through the camera's matrices."""
    view, proj = pipeline.camera_matrices(scene, W, H)
    inverse = np.linalg.inv(proj @ view)
    ndc = (2.0 * (x + 0.5) / W - 1.0, 1.0 - 2.0 * (y + 0.5) / H)
    near, far = (inverse @ np.array([*ndc, z, 1.0]) for z in (-1.0, 1.0))
    near, far = near[:3] / near[3], far[:3] / far[3]
    return near, (far - near) / np.linalg.norm(far - near)


def _hit(origin, direction, a, b, c) -> tuple[np.ndarray, float, float]:
    """Möller-Trumbore in float64: the point and its barycentrics (b1 on b, b2 on c)."""
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)
    det = e1 @ p
    s = origin - a
    u = (s @ p) / det
    q = np.cross(s, e1)
    v = (direction @ q) / det
    t = (e2 @ q) / det
    return origin + t * direction, u, v


def _lit(p, n, eye, material, light, half: bool) -> dict[str, np.ndarray]:
    """docs/lighting.md, one light, in float64."""
    v = (eye - p) / np.linalg.norm(eye - p)
    l_dir = (light[:3] - p) / np.linalg.norm(light[:3] - p)
    n_dot_l = n @ l_dir
    spec = 0.0
    if n_dot_l > 0:
        if half:
            h = (l_dir + v) / np.linalg.norm(l_dir + v)
            spec = max(n @ h, 0.0) ** material[9]
        else:
            spec = max((2 * n_dot_l * n - l_dir) @ v, 0.0) ** material[9]
    return {"ambient": light[3:6] * material[0:3],
            "diffuse": light[6:9] * material[3:6] * max(n_dot_l, 0.0),
            "specular": light[9:12] * material[6:9] * spec}


def _object_pixels(scene, model, count: int = 12) -> list[tuple[int, int]]:
    setup = pipeline.prepare(scene, W, H, model, T)
    packed = pipeline.pack(setup.items)
    _, tri_id, _ = pipeline.rasterize(setup, packed)
    lamp = np.array([i.unlit is not None for i in setup.items])
    ys, xs = np.nonzero(tri_id >= 0)
    keep = ~lamp[packed.face_obj[tri_id[ys, xs]]]
    ys, xs = ys[keep], xs[keep]
    pick = np.linspace(0, len(ys) - 1, count).astype(int)
    return [(int(xs[i]), int(ys[i])) for i in pick]


@pytest.mark.parametrize("shader", [*BUILTIN, "toon"])
def test_linear_is_the_frames_own_pixel_and_the_terms_add_up(shader):
    scene = termphong.load_scene("seed")
    model = get_shader(shader)
    frame = termphong.render(scene, W, H, shader=shader, time=T)
    for x, y in [*_object_pixels(scene, model), (0, 0)]:
        report = inspect_pixel(scene, W, H, x, y, model, T)
        assert np.array_equal(np.float32(report["linear"]), frame[y, x])  # exactly
        assert report["display"] == list(termphong.to_rgb8(frame, scene.gamma)[y, x])
        if report["object"] is None:
            assert report["face"] is None and "lights" not in report
            continue
        total = sum(np.array(report[k]) for k in ("ambient", "diffuse", "specular"))
        if shader != "toon":  # toon is not linear in its coefficients
            # the pixel stage is explained at the exact ray hit, the frame lit at the
            # rasterizer's point (snapped to 1/256 px): far below 1/255 apart
            tolerance = 1e-3 if report["stage"] == "pixel" else 2e-6
            np.testing.assert_allclose(total, report["linear"], atol=tolerance)


@pytest.mark.parametrize("shader", ["phong", "blinn"])
def test_the_pixel_stage_against_a_float64_ray_and_the_equations(shader):
    scene = termphong.load_scene("lights")
    model = get_shader(shader)
    setup = pipeline.prepare(scene, W, H, model, T)
    packed = pipeline.pack(setup.items)
    radius = max(float(np.ptp(packed.positions, axis=0).max()), 1.0)
    for x, y in _object_pixels(scene, model):
        report = inspect_pixel(scene, W, H, x, y, model, T)
        o = [i.name for i in setup.items].index(report["object"])
        t = int(np.searchsorted(packed.face_obj, o)) + report["face"]
        corners = packed.faces[t]
        origin, direction = _ray(scene, x, y)
        point, b1, b2 = _hit(origin, direction, *packed.positions[corners])
        assert np.linalg.norm(np.array(report["position"]) - point) <= 1e-5 * radius
        n = np.array([1 - b1 - b2, b1, b2]) @ packed.normals[corners]
        n /= np.linalg.norm(n)
        np.testing.assert_allclose(report["normal"], n, atol=1e-5)
        material = packed.materials[o]
        for light, got in zip(setup.lights, report["lights"], strict=True):
            want = _lit(point, n, setup.eye, material, light, shader == "blinn")
            for k in want:
                np.testing.assert_allclose(got[k], want[k], atol=1e-5)
            l_dir = (light[:3] - point) / np.linalg.norm(light[:3] - point)
            np.testing.assert_allclose(got["L"], l_dir, atol=1e-5)
            np.testing.assert_allclose(got["n_dot_l"], n @ l_dir, atol=1e-5)
            np.testing.assert_allclose(got["R"], 2 * (n @ l_dir) * n - l_dir, atol=1e-5)


def test_gouraud_reports_its_vertices_and_weights_and_flat_its_centroid():
    scene = termphong.load_scene("seed")
    x, y = _object_pixels(scene, get_shader("gouraud"))[5]
    g = inspect_pixel(scene, W, H, x, y, get_shader("gouraud"), T)
    assert len(g["vertices"]) == 3 and sum(g["weights"]) == pytest.approx(1.0)
    pairs = zip(g["weights"], g["vertices"], strict=True)
    blended = sum(w * np.array(v["colour"]) for w, v in pairs)
    np.testing.assert_allclose(blended, g["linear"], atol=2e-6)
    f = inspect_pixel(scene, W, H, x, y, get_shader("flat"), T)
    assert f["position"] == f["centroid"] and "vertices" not in f


def test_the_command_prints_one_json_object_and_refuses_a_pixel_outside(tmp_path):
    run = [sys.executable, "-m", "termphong", "inspect", "seed", "--size", f"{W}x{H}",
           "--time", str(T), "--shader", "blinn"]
    x, y = _object_pixels(termphong.load_scene("seed"), get_shader("blinn"))[3]
    done = subprocess.run([*run, "--pixel", f"{x},{y}"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    keys = {"pixel", "size", "shader", "stage", "object", "face", "position", "normal", "view",
            "lights", "ambient", "diffuse", "specular", "occlusion", "linear", "display"}
    assert keys <= set(report) and report["pixel"] == [x, y] and report["stage"] == "pixel"
    frame = termphong.render(termphong.load_scene("seed"), W, H, shader="blinn", time=T)
    assert np.array_equal(np.float32(report["linear"]), frame[y, x])
    off = subprocess.run([*run, "--pixel", f"{W},0"], capture_output=True, text=True)
    assert off.returncode == 2 and "outside the 96x72 frame" in off.stderr
    assert off.stderr.count("\n") == 1


@pytest.mark.parametrize("name", ["spot", "ao"])
def test_a_textured_or_occluded_pixel_is_the_frames_own_and_its_terms_add_up(name):
    """The albedo comes from the frame's own pass (spot's texture), the AO factor from its
    occlusion (the ao scene): the numbers still add up to `linear`, which is render()'s."""
    scene = termphong.load_scene(name)
    for shader in ("gouraud", "blinn"):
        model = get_shader(shader)
        frame = termphong.render(scene, W, H, shader=shader, time=T)
        for x, y in _object_pixels(scene, model, 8):
            report = inspect_pixel(scene, W, H, x, y, model, T)
            assert np.array_equal(np.float32(report["linear"]), frame[y, x])
            total = sum(np.array(report[k]) for k in ("ambient", "diffuse", "specular"))
            tolerance = 1e-3 if report["stage"] == "pixel" else 2e-6
            np.testing.assert_allclose(total, report["linear"], atol=tolerance)
    if name == "spot":
        assert report["albedo"] != [1.0, 1.0, 1.0]
