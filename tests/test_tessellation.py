"""segments = "auto": no finer than the view and the shading model need, and still accurate.

The error claim is measured: the auto-picked mesh is rendered and compared with the true
sphere (float64 ray cast) lit by the same model.
"""

from __future__ import annotations

import math

import pytest

import termphong
from termphong.bench import references, sweep
from termphong.renderer import pipeline, tessellation
from termphong.shading import Stage
from termphong.shading.registry import get_shader

W, H = 320, 240
MODELS = ("flat", "gouraud", "phong", "blinn")
NEAR, FAR = 3.2, 40.0  # camera distances: the sphere fills ~70% of the height, or ~12 px radius


def auto_pick(distance: float, model: str, width: int = W, height: int = H):
    scene = sweep.bench_scene(None, distance=distance)
    seg = tessellation.auto_segments(scene, scene.objects[0], width, height, get_shader(model))
    return scene, seg


@pytest.fixture(scope="module")
def measured() -> dict[tuple[str, float], tuple[int, float, float]]:
    """(triangles, mean error, threshold) of auto's pick per model and distance."""
    out = {}
    for distance in (NEAR, FAR):
        base = sweep.bench_scene(8, distance=distance)
        prims, gbuf = references.geometry(base, W, H)
        r = tessellation.projected_radius_px(base, base.objects[0], H)
        for m in MODELS:
            scene, _ = auto_pick(distance, m)
            model = get_shader(m)
            setup = pipeline.prepare(scene, W, H, model)
            frame, covered = references.render_with_coverage(setup, model)
            err = references.measure(frame, covered,
                                     references.shade_reference(base, prims, gbuf, model))
            assert err.interior_px > 100
            out[m, distance] = (setup.triangles, err.mean, tessellation.shading_threshold(r))
    return out


@pytest.mark.parametrize("model", MODELS)
def test_fewer_triangles_for_a_distant_sphere(measured, model):
    assert measured[model, FAR][0] < measured[model, NEAR][0]


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("distance", (NEAR, FAR))
def test_error_under_the_threshold(measured, model, distance):
    _, err, threshold = measured[model, distance]
    assert err < threshold


def test_silhouette_under_half_a_pixel():
    for r in (5.0, 50.0, 500.0):
        n = tessellation.silhouette_sectors(r)
        assert r * (1 - math.cos(math.pi / n)) < 0.5
        assert r * (1 - math.cos(math.pi / (n - 1))) >= 0.5


def test_model_aware_order():
    # flat converges linearly, so it needs the finest mesh; per-pixel shading the coarsest
    rings = {m: auto_pick(NEAR, m)[1][0] for m in MODELS}
    assert rings["flat"] > rings["gouraud"] > rings["phong"] == rings["blinn"]


def test_re_picks_on_resize_and_zoom():
    scene, small = auto_pick(NEAR, "gouraud", 80, 60)
    _, large = auto_pick(NEAR, "gouraud", 1280, 960)
    assert small[0] < large[0]
    scene.camera.fov = 10.0  # zoom in: the sphere covers more pixels
    gouraud = get_shader("gouraud")
    assert tessellation.auto_segments(scene, scene.objects[0], 80, 60, gouraud)[0] > small[0]


def test_the_drawing_model_decides_not_the_scene():
    """The model that draws the frame travels in; a name (or the scene's shader) is not
    looked up here."""
    scene = sweep.bench_scene(None)
    obj = scene.objects[0]
    blinn = tessellation.auto_segments(scene, obj, W, H, get_shader("blinn"))
    flat = next(m for m in termphong.shaders() if m.stage is Stage.FACE)
    scene.shader = "blinn"
    assert tessellation.auto_segments(scene, obj, W, H, flat)[0] > blinn[0]
    for name in ("blinn", "no-such-shader", None):
        with pytest.raises(TypeError, match="ShadingModel"):
            tessellation.auto_segments(scene, obj, W, H, name)
    # prepare hands the model down: the flat frame's sphere is the finer one
    assert (pipeline.prepare(scene, W, H, flat).triangles
            > pipeline.prepare(scene, W, H, get_shader("blinn")).triangles)


def test_picks_are_bounded_and_on_the_ladder():
    for distance in (0.5, 1.5, 3.2, 1e3, 1e5):
        for m in MODELS:
            rings, sectors = auto_pick(distance, m, 1920, 1080)[1]
            assert rings in tessellation.LADDER and sectors == 2 * rings


def test_no_light_no_shading_constraint():
    scene = sweep.bench_scene(None, distance=FAR)
    scene.lights = []
    rings, _ = tessellation.auto_segments(scene, scene.objects[0], W, H, get_shader("flat"))
    assert rings == tessellation.MIN_AUTO_RINGS
