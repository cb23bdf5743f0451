"""Overlays drawn over the shaded frame: the wireframe on the edges of the triangles drawn, the
probe's arrows where the camera projects them, back-face culling; all off, nothing changes."""

from __future__ import annotations

import numpy as np
import pytest

import termphong
from termphong.renderer import pipeline
from termphong.renderer.compose import Composition, render_composition
from termphong.renderer.inspection import inspect_pixel
from termphong.renderer.overlay import ARROW, ARROWS, Overlays, scene_size
from termphong.shading.registry import get_shader
from termphong.tui.live_occlusion import LiveOcclusion

W, H, T = 320, 240, 1.3


def _frame(scene, model, **kw) -> np.ndarray:
    rgb8, _ = render_composition(Composition(scene, (model,), (W, H), **kw), T, [LiveOcclusion()])
    return rgb8


def _project(setup, point) -> np.ndarray:
    clip = setup.proj @ setup.view @ np.array([*point, 1.0])
    return np.array([(clip[0] / clip[3] + 1) * 0.5 * W, (1 - clip[1] / clip[3]) * 0.5 * H])


def test_no_overlay_draws_the_frame_of_render():
    scene = termphong.load_scene("seed")
    model = get_shader("phong")
    plain = termphong.to_rgb8(termphong.render(scene, W, H, shader=model, time=T), scene.gamma)
    assert np.array_equal(_frame(scene, model), plain)
    assert np.array_equal(_frame(scene, model, overlays=Overlays()), plain)


@pytest.mark.parametrize("shader", ["flat", "phong"])
def test_the_wireframe_lies_on_the_edges_of_the_triangles_drawn(shader):
    scene = termphong.load_scene("seed")
    model = get_shader(shader)
    plain, wired = _frame(scene, model), _frame(scene, model, overlays=Overlays(wireframe=True))
    changed = np.argwhere((plain != wired).any(axis=2))  # (row, column)
    assert len(changed) > 200
    setup = pipeline.prepare(scene, W, H, model, T)
    packed = pipeline.pack(setup.items)
    _, tri_id, _ = pipeline.rasterize(setup, packed)
    shown = np.unique(tri_id[tri_id >= 0])
    segments = []
    for t in shown:
        corners = [_project(setup, packed.positions[i]) for i in packed.faces[t]]
        segments += [(corners[k], corners[(k + 1) % 3]) for k in range(3)]
    a = np.array([s[0] for s in segments])
    b = np.array([s[1] for s in segments])
    centres = changed[:, ::-1] + 0.5  # (x, y) pixel centres
    d = b - a
    far = np.zeros(len(centres), bool)
    for start in range(0, len(centres), 2048):
        p = centres[start:start + 2048, None, :]
        s = np.clip(((p - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-12), 0, 1)
        nearest = np.sqrt((((a + s[..., None] * d) - p) ** 2).sum(-1)).min(axis=1)
        far[start:start + 2048] = nearest > 1.5
    assert not far.any(), f"{far.sum()} wireframe pixels off every edge"


def test_the_probes_arrows_point_where_the_camera_projects_them():
    scene = termphong.load_scene("seed")
    model = get_shader("phong")
    x, y = 100, 150  # on the gold octahedron
    report = inspect_pixel(scene, W, H, x, y, model, T)
    assert report["object"] == "pyramid"
    drawn = _frame(scene, model, overlays=Overlays(probe=(x, y)))
    plain = _frame(scene, model)
    setup = pipeline.prepare(scene, W, H, model, T)
    reach = ARROW * scene_size(setup)
    p = np.array(report["position"])
    checked = 0
    for key, colour in (("normal", ARROWS["N"]), ("view", ARROWS["V"])):
        tip = _project(setup, p + reach * np.array(report[key]))
        cx, cy = np.floor(tip).astype(int)
        if np.hypot(*(tip - _project(setup, p))) < 3:
            continue  # seen end on: nothing to show
        near = drawn[max(cy - 1, 0):cy + 2, max(cx - 1, 0):cx + 2].reshape(-1, 3)
        assert (near == colour).all(axis=1).any(), f"no {key} arrow tip near {tip}"
        checked += 1
    assert checked >= 1
    assert (drawn != plain).any(axis=2).sum() > 20


def test_culling_leaves_closed_meshes_as_they_are_and_drops_a_plane_seen_from_behind():
    scene = termphong.load_scene("seed")
    model = get_shader("blinn")
    assert np.array_equal(_frame(scene, model, cull=True), _frame(scene, model))
    floor = termphong.load_scene("ao")
    floor.camera.position = (0.0, -6.0, 0.5)  # under the floor, looking up through it
    floor.camera.target = (0.0, 0.0, 0.0)
    culled = _frame(floor, model, cull=True)
    assert not np.array_equal(culled, _frame(floor, model))


def test_render_draws_the_overlays_it_is_asked_for(tmp_path):
    import subprocess
    import sys

    from PIL import Image

    out = tmp_path / "wire.png"
    done = subprocess.run([sys.executable, "-m", "termphong", "render", "seed", "--size",
                           f"{W}x{H}", "--time", str(T), "--shader", "phong", "--overlay",
                           "wireframe", "--probe", "100,150", "-o", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    scene = termphong.load_scene("seed")
    want = _frame(scene, get_shader("phong"),
                  overlays=Overlays(wireframe=True, probe=(100, 150)))
    assert np.array_equal(np.asarray(Image.open(out).convert("RGB")), want)
    bad = subprocess.run([sys.executable, "-m", "termphong", "render", "seed", "--overlay",
                          "normals", "-o", str(tmp_path / "x.npy")], capture_output=True,
                         text=True)
    assert bad.returncode == 2 and "not .npy" in bad.stderr
