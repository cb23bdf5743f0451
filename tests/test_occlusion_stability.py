"""Where the ambient occlusion methods fail, each failure measured (issue 10): ssao's halos at
depth discontinuities, a lone plane (no acne), noise against samples, occluders off screen,
view dependence, thin objects. Every bound is a measured value with margin (in the comments).

Frames are small (120x72) and the scenes' surfaces and raytraced references are computed once
per session, so the file adds seconds, not minutes; the numba kernels are cached on disk.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from termphong.bench import occlusion as ao
from termphong.scene import Camera, Light, Scene, SceneObject
from termphong.scene.model import AmbientOcclusion

W, H = 120, 72


def _scene(camera: Camera, objects: list[SceneObject]) -> Scene:
    return Scene(camera=camera, lights=[Light(position=(3.0, 8.0, 4.0), lamp=0.0)],
                 objects=objects, ambient_occlusion=AmbientOcclusion("off"))


def floor(side: float = 40.0) -> SceneObject:
    return SceneObject(name="floor", mesh="plane", scale=(side, 1.0, side))


def term(frame, method: str, radius: float = 1.0, samples: int = 16) -> np.ndarray:
    """One frame of `method` from scratch."""
    return ao.one_frame(frame, ao.method_occlusion(method, radius, samples))


def converged(frame, radius: float = 1.0) -> np.ndarray:
    return ao.converged(frame, radius, 16)[1]


# --- ssao halos at depth discontinuities ------------------------------------------------------


@pytest.fixture(scope="session", params=[6.0, 0.9])
def halo(request):
    """A ball (radius 0.5) in front of a wall, its back `gap` from it, radius 1, seen from 4.5
    in front of the ball: the wall pixels around the silhouette are more than 1 from the
    ball, so their true AO is 1. A gap of 6 is far beyond ssao's range check; at 0.9 the ball's
    hidden back is within one radius of the wall, its visible side (what ssao sees) 1.9 in
    front: out of ssao's range check (ssao.RANGE, 1.5 radii), within the 2 it once had."""
    gap = request.param
    wall = SceneObject(name="wall", mesh="plane", position=(0.0, 0.0, -0.5 - gap),
                       scale=(40.0, 40.0, 1.0), axis=(1.0, 0.0, 0.0), angle=90.0)
    ball = SceneObject(name="ball", mesh="sphere", scale=(1.0, 1.0, 1.0), segments=(24, 48))
    frame = ao.surfaces(_scene(Camera(position=(0.0, 0.0, 4.0)), [wall, ball]), W, H)
    on_wall = frame.covered & (frame.position[..., 2] < -0.5 - gap + 1e-3)
    near = _dilate(frame.covered & ~on_wall, 6) & on_wall  # wall pixels within 6 px of the ball
    return gap, frame, on_wall, near


def _dilate(mask: np.ndarray, px: int) -> np.ndarray:
    out = mask.copy()
    for dy in range(-px, px + 1):
        for dx in range(-px, px + 1):
            if dy * dy + dx * dx <= px * px:
                out |= np.roll(np.roll(mask, dy, axis=0), dx, axis=1)
    return out


def test_raytraced_has_no_halo(halo):
    gap, frame, on_wall, near = halo
    assert near.sum() > 100
    traced = converged(frame)
    assert (traced[on_wall & ~near] == 1.0).all()
    assert (1.0 - traced[near]).mean() < 2e-3  # measured 0 (6) and < 5e-5 (0.9)


def test_ssao_halo(halo):
    """Where the true AO is 1: ssao leaves the wall around the ball untouched. Its range check
    fades an occluder out between 1 and 1.5 radii nearer the camera (ssao.RANGE), and the
    ball's visible side is 1 + gap in front of the wall. (Fading out to 2 radii, as it once did,
    it darkened the wall at a gap of 0.9 by 0.081 on average, 0.18 at most, out to 14 px.)"""
    gap, frame, on_wall, near = halo
    dark = 1.0 - term(frame, "ssao")
    ball = frame.covered & ~on_wall
    reach = next((px for px in range(1, 40)
                  if dark[on_wall & ~_dilate(ball, px)].max(initial=0.0) < 0.01), 40)
    print(f"ssao halo gap {gap}: mean {dark[near].mean():.4f} max {dark[near].max():.4f} "
          f"reach {reach} px")
    assert dark[on_wall].max() == 0.0  # measured 0 at both gaps


# --- a lone plane: exactly 1, no acne ---------------------------------------------------------


@pytest.mark.parametrize("method", ["ssao", "raytraced"])
@pytest.mark.parametrize("tilt", [0.0, 33.0])
def test_a_lone_plane_is_open_everywhere(method, tilt):
    plane = SceneObject(name="p", mesh="plane", scale=(30.0, 1.0, 30.0), axis=(1.0, 0.0, 0.3),
                        angle=tilt)
    frame = ao.surfaces(_scene(Camera(position=(1.0, 3.0, 6.0)), [plane]), W, H)
    assert frame.covered.sum() > W * H // 3
    for radius in (0.1, 1.0, 10.0):
        assert (term(frame, method, radius)[frame.covered] == 1.0).all(), radius


# --- the sphere on a plane: noise, off-screen occluders, view dependence ----------------------


@pytest.fixture(scope="session")
def sphere_on_plane():
    frame = ao.surfaces(ao.sphere_on_plane(), W, H)
    return frame, ao.plane_distance(frame)


def test_raytraced_noise_falls_as_one_over_samples(sphere_on_plane):
    """Per-pixel squared error against the formula, one frame of n rays: at least ~1/n, and
    better since the rays are stratified (Halton). Measured from 4 to 16 to 64 rays: the
    squared error falls 6.8x then 8.2x per 4x rays (1/n would be 4x)."""
    frame, r = sphere_on_plane
    with np.errstate(invalid="ignore"):
        m = (r >= ao.RING_FIRST) & (r < ao.RING_LAST)
    mse = []
    for n in (4, 16, 64):
        t = term(frame, "raytraced", ao.FORMULA_RADIUS, n)
        mse.append(float(((t[m] - ao.analytic_ao(r[m])) ** 2).mean()))
    ratios = [a / b for a, b in zip(mse, mse[1:], strict=False)]
    print("raytraced mse", mse, "ratios", ratios)
    for q in ratios:
        assert 3.5 < q < 14.0


def test_ssao_is_the_same_every_frame(sphere_on_plane):
    """ssao's samples are a fixed pattern: the same frame gives the same term (no noise in
    time, where raytraced's frames differ until they are summed)."""
    frame, r = sphere_on_plane
    a, b = term(frame, "ssao", 1.0, 16), term(frame, "ssao", 1.0, 16)
    assert np.array_equal(a, b)


@pytest.fixture(scope="session")
def off_screen():
    """Looking straight down at the plane beside the sphere: the sphere is out of the frame,
    but it still shuts out part of the sky of the plane points seen (AO ~0.8-0.97)."""
    scene = ao.sphere_on_plane()
    scene = dataclasses.replace(scene, camera=Camera(position=(3.0, 6.0, 0.0),
                                                     target=(3.0, 0.0, 0.0),
                                                     up=(0.0, 0.0, -1.0), fov=20.0))
    frame = ao.surfaces(scene, W, H)
    return frame, ao.plane_distance(frame)


def test_off_screen_occluders(off_screen):
    frame, r = off_screen
    assert np.isfinite(r).all() and r.min() > 1.2  # only the plane is seen
    truth = ao.analytic_ao(r)
    traced = converged(frame, ao.FORMULA_RADIUS)
    ssao = term(frame, "ssao", ao.FORMULA_RADIUS)
    missing = float((truth - 1.0).mean())
    print(f"off screen: true darkening {-missing:.4f}, raytraced err "
          f"{np.abs(traced - truth).mean():.4f}, ssao darkening {(1 - ssao).mean():.4f}")
    assert -missing > 0.04  # the sphere matters here (measured: mean darkening 0.051)
    assert np.abs(traced - truth).mean() < 0.01  # raytraced sees it (measured 0.004)
    assert (ssao == 1.0).all()  # ssao misses all of it


def _cells(frame, t: np.ndarray, r: np.ndarray, size: float = 0.25) -> dict:
    """Mean AO per world cell of the plane (size x size) within the rings."""
    with np.errstate(invalid="ignore"):
        m = (r >= ao.RING_FIRST) & (r < ao.RING_LAST)
    ix = np.floor(frame.position[..., 0] / size).astype(int)
    iz = np.floor(frame.position[..., 2] / size).astype(int)
    out: dict = {}
    for x, z, v in zip(ix[m], iz[m], t[m], strict=True):
        out.setdefault((x, z), []).append(v)
    return {k: (np.mean(v), len(v)) for k, v in out.items()}


def _view_change(method: str, samples: int) -> float:
    """Largest change of a plane cell's mean AO (raytraced: converged) between two views, over
    cells seen by 4+ pixels in both: the camera turned 60 degrees about the sphere and
    lowered from 55 to 35 degrees above the plane."""
    views = [ao.sphere_on_plane(), ao.sphere_on_plane(elevation=35.0)]
    a = np.radians(60.0)
    cam = views[1].camera
    x, y, z = cam.position
    views[1] = dataclasses.replace(views[1], camera=dataclasses.replace(
        cam, position=(x * np.cos(a) + z * np.sin(a), y, -x * np.sin(a) + z * np.cos(a))))
    cells = []
    for scene in views:
        frame = ao.surfaces(scene, W, H)
        r = ao.plane_distance(frame)
        t = (converged(frame, ao.FORMULA_RADIUS) if method == "raytraced"
             else term(frame, method, ao.FORMULA_RADIUS, samples))
        cells.append(_cells(frame, t, r))
    both = [k for k in cells[0] if k in cells[1] and cells[0][k][1] >= 4
            and cells[1][k][1] >= 4]
    assert len(both) > 20
    return max(abs(cells[0][k][0] - cells[1][k][0]) for k in both)


def test_view_dependence():
    traced = _view_change("raytraced", 0)
    ssao = _view_change("ssao", 16)
    print(f"view change: raytraced {traced:.4f} ssao {ssao:.4f}")
    assert traced < 0.03  # noise only (measured 0.017: cells of 4+ pixels, 256 rays)
    assert 0.04 < ssao < 0.15  # another depth buffer, other misses (measured 0.092)


# --- thin objects -----------------------------------------------------------------------------


@pytest.fixture(scope="session")
def slab_error() -> dict[float, float]:
    """Mean |ssao - converged raytraced| on the floor within 1 of a 2 x 2 slab floating 0.3
    above it, per slab thickness, seen from low (0.7 above the floor) where the floor shows
    under the slab's edge."""
    out = {}
    for thickness in (0.04, 0.3):
        slab = SceneObject(name="slab", mesh="cube", position=(0.0, 0.3 + thickness / 2, 0.0),
                           scale=(2.0, thickness, 2.0))
        frame = ao.surfaces(_scene(Camera(position=(0.0, 0.7, 5.0), target=(0.0, 0.4, 0.0)),
                                   [floor(), slab]), W, H)
        x, y, z = np.moveaxis(frame.position, -1, 0)
        near = frame.covered & (np.abs(y) < 1e-6) & (np.maximum(np.abs(x), np.abs(z)) < 2.0)
        assert near.sum() > 500
        out[thickness] = float(np.abs(term(frame, "ssao") - converged(frame))[near].mean())
    return out


def test_thin_slab(slab_error):
    """ssao takes what the depth buffer shows for solid behind it: a thin slab is wrong
    about three times as much as a thick one. Measured: 0.177 (0.04 thick) and 0.055 (0.3
    thick; 0.071 with a range check cut at one radius, 0.057 fading out to two)."""
    print("thin slab: ssao error", slab_error)
    assert slab_error[0.04] > 1.5 * slab_error[0.3]
    assert slab_error[0.04] < 0.22
    assert slab_error[0.3] < 0.09
