"""Where the shading methods fail, each failure measured (issue 4), and inputs that must not
break the renderer (every pixel finite, the same inputs give the same frame)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import termphong
from termphong.bench import references, sweep
from termphong.renderer import pipeline
from termphong.renderer.pipeline import DrawItem, FrameSetup
from termphong.scene import Camera, Light, MaterialSpec, Scene, SceneObject
from termphong.scene.materials import Material
from termphong.shading import blinn_lighting, phong_lighting
from termphong.shading.registry import get_shader

W, H = 320, 240
MAT = np.array([0.05, 0.05, 0.05, 0.5, 0.3, 0.2, 0.45, 0.45, 0.45, 32.0])
ALL = [m.name for m in termphong.shaders()]


def custom(kd=(0.5, 0.3, 0.2), ks=(0.45, 0.45, 0.45), shininess=0.25, ka=(0.05,) * 3):
    return MaterialSpec("custom", custom=Material(ka, kd, ks, shininess))


# --- Gouraud misses a highlight inside a large triangle --------------------------------------


def big_face_scene() -> Scene:
    """A cube's +z face fills the view; the highlight falls in the middle of its 2 triangles."""
    return Scene(camera=Camera(position=(0.0, 0.0, 4.0)),
                 lights=[Light(position=(0.0, 0.0, 4.0), lamp=0.0)],
                 objects=[SceneObject(name="c", mesh="cube", scale=(3.0, 3.0, 3.0),
                                      material=custom(kd=(0.0,) * 3, ka=(0.0,) * 3))])


@pytest.mark.parametrize("model", ["gouraud", "phong"])
def test_gouraud_misses_a_highlight_inside_a_large_triangle(model):
    scene = big_face_scene()
    ref = references.reference_frame(scene, W, H, get_shader(model))
    frame = termphong.render(scene, W, H, shader=model)
    true_peak = ref.rgb[ref.covered].max()
    ratio = frame.max() / true_peak
    if model == "gouraud":
        assert ratio < 0.01  # the corners see almost none of it (measured ~1e-5)
    else:
        assert abs(ratio - 1.0) < 0.02


# --- Gouraud pops as a coarse sphere turns through one slice ---------------------------------


@pytest.fixture(scope="module")
def peaks() -> dict[str, np.ndarray]:
    hl = sweep.bench_scene(8, material=sweep.HIGHLIGHT_MATERIAL)
    prims, gbuf = references.geometry(hl, W, H)
    out = {}
    for m in ("flat", "gouraud", "phong", "blinn"):
        ref = references.shade_reference(hl, prims, gbuf, get_shader(m))
        true_peak = float(ref.rgb.mean(axis=2)[ref.covered].max())
        out[m] = sweep.highlight_peaks(16, 32, W, H, get_shader(m), 8,
                                       true_peak)
    return out


def test_gouraud_highlight_pops(peaks):
    # measured at 16x32: the peak swings between ~35% and ~80% of the true value
    assert peaks["gouraud"].max() - peaks["gouraud"].min() > 0.25
    assert peaks["gouraud"].max() < 0.9


@pytest.mark.parametrize("model", ["phong", "blinn"])
def test_per_pixel_highlight_stays_put(peaks, model):
    assert np.ptp(peaks[model]) < 0.01
    assert abs(peaks[model].mean() - 1.0) < 0.02


# --- flat shading: facets, Mach bands, first-order error ---------------------------------------


def test_flat_facets_are_visible_steps():
    scene = sweep.bench_scene(16)
    ref = references.reference_frame(scene, W, H, get_shader("flat"))
    inner = references.interior(ref.covered)
    both = inner[:, 1:] & inner[:, :-1]

    def max_step(img):
        return np.abs(np.diff(img.mean(axis=2), axis=1))[both].max()

    flat = termphong.render(scene, W, H, shader="flat")
    phong = termphong.render(scene, W, H, shader="phong")
    # a step between facets is many times the true image's largest pixel-to-pixel change
    assert max_step(flat) > 5 * max_step(ref.rgb)
    assert max_step(phong) < 2 * max_step(ref.rgb)
    # one colour per facet: few distinct colours inside the sphere
    colours = np.unique(flat[inner].round(6), axis=0)
    assert len(colours) <= pipeline.prepare(scene, W, H, get_shader("flat")).triangles


def test_flat_error_falls_only_linearly():
    base = sweep.bench_scene(8)
    ref = references.reference_frame(base, W, H, get_shader("flat"))
    errs = []
    for rings in (16, 32):
        setup = pipeline.prepare(sweep.bench_scene(rings), W, H, get_shader("flat"))
        frame, covered = references.render_with_coverage(setup, get_shader("flat"))
        errs.append(references.measure(frame, covered, ref).mean)
    assert 1.6 < errs[0] / errs[1] < 2.5  # 4x the triangles, only half the error


# --- Phong's cut-off against Blinn's fall-off -------------------------------------------------


def spec_vs_view_angle(lighting, exponent: float, degrees: np.ndarray) -> np.ndarray:
    """Specular only, on a plane z = 0 (N = +z), light 30 degrees off the normal, view swept."""
    mat = np.array([0, 0, 0, 0, 0, 0, 1.0, 1.0, 1.0, exponent])
    a = math.radians(30.0)
    lights = np.array([[math.sin(a) * 10, 0.0, math.cos(a) * 10, 0, 0, 0, 0, 0, 0, 1, 1, 1.0]])
    out = []
    for d in np.radians(degrees):
        view = (math.sin(d), 0.0, math.cos(d))
        out.append(lighting((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), view, mat, lights)[0])
    return np.array(out)


def test_phong_cuts_off_where_r_dot_v_crosses_zero_blinn_falls_smoothly():
    # The mirror direction is at -30 degrees; R.V = 0 at +60 (90 degrees away).
    deg = np.linspace(60.5, 89.0, 40)
    phong = spec_vs_view_angle(phong_lighting, 1.0, deg)
    blinn = spec_vs_view_angle(blinn_lighting, 1.0, deg)
    assert np.all(phong == 0.0)  # beyond the cut-off: exactly nothing, a visible edge
    assert np.all(blinn > 0.1)  # N.H is still large: Blinn fades smoothly
    just_before = spec_vs_view_angle(phong_lighting, 1.0, np.array([59.0]))[0]
    slope = just_before / math.radians(1.0)
    assert slope > 0.9  # Phong arrives at the cut with a non-zero slope: a kink


def test_blinn_highlight_is_wider_at_equal_exponent():
    deg = np.linspace(-30.0, 60.0, 9001)  # from the mirror direction outwards

    def half_width(lighting):
        s = spec_vs_view_angle(lighting, 32.0, deg)
        return deg[np.argmax(s < 0.5 * s[0])] - deg[0]

    ratio = half_width(blinn_lighting) / half_width(phong_lighting)
    assert 1.7 < ratio < 2.3  # N.H's angle is about half of R.V's


# --- no specular on the unlit side -------------------------------------------------------------


@pytest.mark.parametrize("lighting", [phong_lighting, blinn_lighting])
def test_no_specular_when_n_dot_l_is_not_positive(lighting):
    mat = np.array([0.1, 0.1, 0.1, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0])
    # light grazing from below the surface: R.V and N.H can be positive, N.L is not
    for lz in (-0.3, -1e-9, 0.0):
        lights = np.array([[10.0, 0.0, 10.0 * lz, 1, 1, 1, 1, 1, 1, 1, 1, 1.0]])
        c = lighting((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (-0.8, 0.0, 0.6), mat, lights)
        assert c == pytest.approx((0.1, 0.1, 0.1), abs=1e-12)  # ambient only


@pytest.mark.parametrize("model", ["gouraud", "phong", "blinn"])
def test_unlit_hemisphere_is_ambient_only(model):
    scene = Scene(camera=Camera(position=(0.0, 0.0, 4.0)),
                  lights=[Light(position=(0.0, 0.0, -20.0), lamp=0.0)],  # behind the sphere
                  objects=[SceneObject(name="s", mesh="sphere", scale=(2.0,) * 3,
                                       segments=(32, 64), material=custom(shininess=0.01))])
    frame = termphong.render(scene, W, H, shader=model)
    covered = references.reference_frame(scene, W, H, get_shader(model)).covered
    inner = references.interior(covered)
    # the rim near the terminator may be lit; the disc's centre must be exactly ambient
    y, x = np.mgrid[0:H, 0:W]
    centre = inner & ((x - W / 2) ** 2 + (y - H / 2) ** 2 < (0.5 * H * 0.3) ** 2)
    assert centre.sum() > 100
    assert np.allclose(frame[centre], 0.05, atol=1e-6)


# --- degenerate inputs never give NaN or inf ---------------------------------------------------


def raw_setup(positions, normals, faces, lights, eye=(0.0, 0.0, 3.0), material=MAT,
              near=0.1, far=100.0, fov=45.0, target=(0.0, 0.0, 0.0)) -> FrameSetup:
    scene = Scene(camera=Camera(position=eye, target=target, fov=fov, near=near, far=far))
    view, proj = pipeline.camera_matrices(scene, 64, 48)
    item = DrawItem(np.asarray(positions, float), np.asarray(normals, float),
                    np.asarray(faces, np.int32), np.asarray(material, float))
    return FrameSetup([item], view, proj, np.asarray(eye, float),
                      np.asarray(lights, float).reshape(-1, 12), np.array([0.2, 0.3, 0.3]),
                      64, 48)


def light(pos):
    return [*pos, 0.1, 0.1, 0.1, 1, 1, 1, 1, 1, 1]


QUAD_P = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]
QUAD_F = [[0, 1, 2], [0, 2, 3]]
UP = [[0, 0, 1]] * 4


def degenerate_cases() -> dict[str, FrameSetup]:
    cases = {
        # eye on +z, light exactly opposite through the surface point: L = -V for Blinn
        "L = -V": raw_setup(QUAD_P, UP, QUAD_F, [light((0, 0, -3))]),
        "light on the surface": raw_setup(QUAD_P, UP, QUAD_F, [light((0, 0, 0))]),
        "light at a vertex": raw_setup(QUAD_P, UP, QUAD_F, [light((1, 1, 0))]),
        "zero-length interpolated normals": raw_setup(
            QUAD_P, [[0, 0, 1], [0, 0, -1], [0, 0, 1], [0, 0, -1]], QUAD_F, [light((0, 1, 3))]),
        "zero normals": raw_setup(QUAD_P, [[0, 0, 0]] * 4, QUAD_F, [light((0, 1, 3))]),
        "degenerate triangles": raw_setup(
            [[0, 0, 0], [0, 0, 0], [0, 0, 0], [1, 1, 0], [2, 2, 0], [-1, 0, 0]], UP + UP[:2],
            [[0, 1, 2], [0, 3, 4], [3, 3, 5]], [light((0, 1, 3))]),
        "sliver triangles": raw_setup(
            [[-1, 0, 0], [1, 0, 0], [0, 1e-7, 0], [-1, -0.5, 0], [1, -0.5, 1e-9], [0, 0.5, 0]],
            UP + UP[:2], [[0, 1, 2], [3, 4, 5]], [light((0, 1, 3))]),
        "crossing the near plane": raw_setup(
            [[-1, -1, 5], [1, -1, 5], [0, 1, -5]], UP[:3], [[0, 1, 2]], [light((0, 1, 3))],
            near=1.0),
        "behind the camera": raw_setup(
            [[-1, -1, 10], [1, -1, 10], [0, 1, 10]], UP[:3], [[0, 1, 2]], [light((0, 1, 3))]),
        "near 1e6": raw_setup(np.array(QUAD_P) * 1e6 + [0, 0, -1e6], UP, QUAD_F,
                              [light((1e6, 1e6, 1e6))], eye=(0.0, 0.0, 1e6), far=1e7, near=1.0),
        "near 1e-6": raw_setup(np.array(QUAD_P) * 1e-6, UP, QUAD_F, [light((0, 1e-6, 3e-6))],
                               eye=(0.0, 0.0, 3e-6), near=1e-7, far=1e-5),
        "exponent 0": raw_setup(QUAD_P, UP, QUAD_F, [light((0, 1, 3))],
                                material=[*MAT[:9], 0.0]),
        "exponent 10000": raw_setup(QUAD_P, UP, QUAD_F, [light((0, 0, 3))],
                                    material=[*MAT[:9], 1e4]),
        "no lights": raw_setup(QUAD_P, UP, QUAD_F, np.zeros((0, 12))),
    }
    return cases


@pytest.mark.parametrize("case", list(degenerate_cases()))
@pytest.mark.parametrize("model", ALL)
def test_degenerate_input_gives_finite_pixels(case, model):
    frame = pipeline.render_setup(degenerate_cases()[case], get_shader(model))
    assert frame.shape == (48, 64, 3) and np.isfinite(frame).all()


@pytest.mark.parametrize("model", ALL)
def test_camera_inside_an_object(model):
    scene = sweep.bench_scene(16, distance=0.3)  # inside the sphere of radius 1
    scene.objects.append(SceneObject(name="c", mesh="cube", scale=(5.0,) * 3))
    frame = termphong.render(scene, 64, 48, shader=model)
    assert np.isfinite(frame).all()
    assert not np.allclose(frame, scene.background)  # it sees the inside


# --- property: random scenes -------------------------------------------------------------------

vec = st.tuples(*[st.floats(-5, 5, allow_nan=False)] * 3)
objects = st.builds(
    lambda mesh, pos, scale, angle, segs, shin: SceneObject(
        name=mesh, mesh=mesh, position=pos, scale=(scale,) * 3, angle=angle,
        axis=(0.0, 1.0, 0.0), segments=segs if mesh == "sphere" else "auto",
        material=custom(shininess=shin)),
    st.sampled_from(["cube", "pyramid", "sphere"]), vec, st.floats(1e-3, 4.0),
    st.floats(-360, 360), st.tuples(st.integers(2, 12), st.integers(3, 12)) | st.just("auto"),
    st.floats(0.0, 1.0))
scenes = st.builds(
    lambda objs, lights, eye, fov: Scene(
        objects=objs, lights=[Light(position=p, lamp=lamp) for p, lamp in lights],
        camera=Camera(position=(eye[0], eye[1], eye[2] + 6.0), fov=fov)),
    st.lists(objects, min_size=1, max_size=4),
    st.lists(st.tuples(vec, st.sampled_from([0.0, 0.3])), min_size=0, max_size=3),
    vec, st.floats(5.0, 150.0))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=scenes, model=st.sampled_from(ALL), time=st.floats(0.0, 10.0))
def test_random_scenes_finite_and_deterministic(scene, model, time):
    a = termphong.render(scene, 40, 30, shader=model, time=time)
    b = termphong.render(scene, 40, 30, shader=model, time=time)
    assert np.isfinite(a).all()
    assert np.array_equal(a, b)
