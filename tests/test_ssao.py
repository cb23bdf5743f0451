"""termphong.occlusion.ssao against analytic scenes: an open plane is exactly 1, the sphere on a
plane follows 1 - (R/D)^3, a corner follows the finite-radius formula, occluders beyond the radius
leave no halo, and the result is the same on any thread count."""

from __future__ import annotations

import numpy as np
import pytest

from ssao_scenes import GBuffer, render, ring_errors, sphere_on_plane
from termphong.occlusion import ssao
from termphong.occlusion.ssao import ssao as occlusion
from termphong.util import threads

FLOOR = [((0.0, 0.0, 0.0), (0.0, 1.0, 0.0))]


@pytest.fixture(params=["full", "half", "quarter"], autouse=True)
def grid(request, monkeypatch):
    """Every test on every path: the occlusion sampled at every pixel, and on every other (or
    every fourth) row and column and upsampled (what frames over ssao.HALF_ABOVE, or
    ssao.QUARTER_ABOVE, pixels do)."""
    monkeypatch.setattr(ssao, "HALF_ABOVE", 10**9 if request.param == "full" else 0)
    monkeypatch.setattr(ssao, "QUARTER_ABOVE", 0 if request.param == "quarter" else 10**9)
    return request.param


def ao(g: GBuffer, radius: float, samples: int = 16, **kw) -> np.ndarray:
    return occlusion(g.position, g.normal, g.covered, g.proj, radius, samples, **kw)


@pytest.fixture(scope="session")
def sphere_scene() -> GBuffer:
    return sphere_on_plane(200, 120)


@pytest.mark.parametrize("eye", [(0.0, 3.0, 5.0), (4.0, 0.6, 3.0), (0.3, 9.0, 0.2),
                                 (-2.0, 0.25, 6.0)])
@pytest.mark.parametrize("radius,samples", [(0.1, 16), (1.0, 4), (1.0, 64), (50.0, 16)])
def test_a_lone_plane_is_exactly_open_from_any_angle(eye, radius, samples):
    g = render(200, 120, eye, (0.0, 0.0, 0.0), planes=FLOOR)
    a = ao(g, radius, samples)
    assert g.covered.sum() > 5000
    assert (a[g.covered] == 1.0).all()


@pytest.mark.parametrize("radius", [0.05, 0.3, 1.0, 3.0])
@pytest.mark.parametrize("eye", [(0.0, 0.0, 5.0), (1.0, 2.0, 3.0)])
def test_a_lone_sphere_has_no_dark_rim(eye, radius):
    """A convex object occludes nothing of itself; its silhouette, seen edge-on, must not
    pass for an occluder (ssao.GRAZING)."""
    g = render(200, 120, eye, (0.0, 0.0, 0.0), spheres=[((0.0, 0.0, 0.0), 1.0)])
    a = ao(g, radius)[g.covered]
    assert a.min() >= 0.95 and (a < 1.0).mean() < 0.01


def test_sphere_on_plane_follows_the_formula_ring_by_ring(sphere_scene):
    """The issue's goal is within 0.12 per ring; it measures under 0.035 at 16 samples (and
    0.08 at 4), see benchmarks/bench_ssao.py."""
    for samples, bound in ((16, 0.05), (4, 0.1)):  # the half grid: 0.04 and 0.09
        errors = ring_errors(ao(sphere_scene, 4.0, samples), sphere_scene)
        assert not np.isnan(errors).any()
        assert errors.max() < bound, (samples, np.round(errors, 3))


def test_the_sphere_darkens_the_plane_towards_the_contact(sphere_scene):
    a = ao(sphere_scene, 4.0)
    on_plane = sphere_scene.hit == 1
    r = np.hypot(sphere_scene.world[..., 0], sphere_scene.world[..., 2])
    near = a[on_plane & (r > 1.05) & (r < 1.3)].mean()
    far = a[on_plane & (r > 2.7) & (r < 3.0)].mean()
    assert near < 0.8 < 0.93 < far


def test_a_corner_follows_the_finite_radius_formula(grid):
    """On a floor at distance d from a wall, with rays cut at `radius`: the cosine-weighted
    share of directions hitting the wall is the disk segment beyond a = d / radius. (The half
    and quarter grids blur over two and four times the pixels: they get two and four times
    the pixels, as they would in use.)"""
    scale = {"full": 1, "half": 2, "quarter": 4}[grid]
    g = render(200 * scale, 120 * scale, (5.0, 3.0, 4.0), (0.0, 0.5, 0.0),
               planes=[((0, 0, 0), (0, 1, 0)), ((0, 0, 0), (1, 0, 0))])
    radius = 2.0
    a = ao(g, radius, 32)
    d = g.world[..., 0]
    floor = (g.hit == 0) & (np.abs(g.world[..., 2]) < 2.0)
    for lo in np.arange(0.0, 1.0, 0.2) * radius:
        m = floor & (d >= lo) & (d < lo + 0.1 * radius)
        x = d[m] / radius
        exact = 1.0 - (np.arccos(x) - x * np.sqrt(1.0 - x * x)) / np.pi
        assert abs(a[m].mean() - exact.mean()) < 0.06, lo
    assert (a[floor & (d > 1.1 * radius)] == 1.0).all()  # beyond the radius the wall is out


@pytest.mark.parametrize("sphere,radius", [(((0.0, 0.0, 5.0), 1.0), 0.5),
                                           (((0.0, 0.0, 5.0), 1.0), 2.0),
                                           (((0.0, 0.0, 1.45), 0.4), 1.0)])
def test_an_occluder_out_of_reach_in_front_leaves_no_halo_on_the_wall(sphere, radius):
    """A sphere in front of a wall, out of the radius's reach of it (the last: 1.05 away, its
    visible side 1.85 in front, within the 2 radii the range check once reached): beyond
    ssao.RANGE radii in depth an occluder never counts."""
    g = render(200, 120, (0.0, 0.0, 10.0), (0.0, 0.0, 0.0),
               spheres=[sphere], planes=[((0, 0, 0), (0, 0, 1))])
    wall = g.hit == 1
    assert (g.hit == 0).sum() > 100 and wall.sum() > 500
    assert (ao(g, radius)[wall] == 1.0).all()


@pytest.mark.parametrize("size", [(200, 120), (64, 48)])
def test_world_space_input_with_its_view_matches_view_space_input(size):
    """`view` moves world-space buffers to view space in the first pass: the same occlusion
    as buffers moved beforehand, but for rounding in the last bits."""
    g = sphere_on_plane(*size)
    view = np.array(g.view, dtype=np.float64)
    world_normal = g.normal @ view[:3, :3]  # the inverse rotation: back to world space
    a = ao(g, 4.0)
    b = occlusion(g.world, world_normal, g.covered, g.proj, 4.0, 16, view=view)
    assert np.abs(a - b).mean() < 1e-4 and np.abs(a - b).max() <= 1.0 / 4.0


def test_uncovered_pixels_are_open_and_the_result_is_float32_in_range(sphere_scene):
    covered = sphere_scene.covered.copy()
    covered[:, :50] = False  # as a lamp or the background would be
    a = occlusion(sphere_scene.position, sphere_scene.normal, covered, sphere_scene.proj, 4.0, 16)
    assert a.dtype == np.float32 and a.shape == covered.shape
    assert (a[~covered] == 1.0).all()
    assert ((a >= 0.0) & (a <= 1.0)).all() and (a < 1.0).any()


def test_degenerate_pixels_do_not_raise(sphere_scene):
    """A zero normal, or a covered pixel at the eye, is bad input but no reason to stop."""
    normal = sphere_scene.normal.copy()
    position = sphere_scene.position.copy()
    normal[60, 100] = 0.0
    position[61, 100] = 0.0
    a = occlusion(position, normal, sphere_scene.covered, sphere_scene.proj, 4.0, 16)
    assert np.isfinite(a).all() and ((a >= 0.0) & (a <= 1.0)).all()


def test_out_is_filled_and_returned_and_calls_repeat_exactly(sphere_scene):
    out = np.full(sphere_scene.covered.shape, -1.0, np.float32)
    assert ao(sphere_scene, 4.0, out=out) is out
    assert out.tobytes() == ao(sphere_scene, 4.0).tobytes()


@pytest.mark.parametrize("size", [(200, 120), (37, 23), (641, 479)])
def test_the_same_on_any_thread_count(monkeypatch, size):
    monkeypatch.setattr(ssao, "BAND_PIXELS", 64)  # many bands: every band edge is crossed
    g = sphere_on_plane(*size)
    try:
        frames = []
        for n in (1, 2, 4):
            threads.use(n)
            frames.append(ao(g, 4.0).tobytes())
    finally:
        threads.use(None)
    assert frames[1] == frames[0] and frames[2] == frames[0]


@pytest.mark.parametrize("change,message", [
    (dict(samples=0), "samples must be a whole number 1..1024"),
    (dict(samples=1025), "samples must be"),
    (dict(samples=2.5), "samples must be"),
    (dict(radius=0.0), "radius must be a finite number > 0"),
    (dict(radius=-1.0), "radius must be"),
    (dict(radius=float("nan")), "radius must be"),
    (dict(normal=np.zeros((5, 7, 3))), "normal is (5, 7, 3), position is (6, 8, 3)"),
    (dict(covered=np.ones((8, 6), bool)), "covered must be (6, 8)"),
    (dict(position=np.zeros((6, 8))), "position must be (H, W, 3)"),
    (dict(proj=np.eye(3)), "proj must be 4x4"),
    (dict(out=np.zeros((6, 8))), "out must be a float32 array of shape (6, 8)"),
    (dict(view=np.eye(3)), "view must be 4x4"),
])
def test_bad_arguments_raise_a_clear_value_error(change, message):
    args = dict(position=np.zeros((6, 8, 3)), normal=np.zeros((6, 8, 3)),
                covered=np.zeros((6, 8), bool), proj=np.eye(4), radius=1.0, samples=16, out=None)
    args.update(change)
    with pytest.raises(ValueError, match="^ssao: ") as error:
        occlusion(**args)
    assert message in str(error.value) and "\n" not in str(error.value)
