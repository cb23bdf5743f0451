"""The float64 reference ray caster: geometry is exact, clipping and lighting follow the contract.

Matrices are built in float64 numpy (OpenGL conventions, M[row, col], column vectors) so the
1e-9 checks test the ray caster, not float32 rounding in a matrix.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from termphong.bench.reference import GBuffer, Primitive, raycast, shade
from termphong.shading import blinn_lighting, phong_lighting

MATERIAL = np.array([0.1, 0.05, 0.02, 0.6, 0.4, 0.2, 0.9, 0.8, 0.7, 32.0])
BACKGROUND = np.array([0.2, 0.3, 0.3])


def look_at(eye, target, up) -> np.ndarray:
    """gluLookAt as a float64 matrix."""
    eye, target, up = (np.asarray(v, np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fovy_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """gluPerspective as a float64 matrix."""
    f = 1.0 / math.tan(math.radians(fovy_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def ortho(half_w: float, half_h: float, near: float, far: float) -> np.ndarray:
    """glOrtho, symmetric, as a float64 matrix."""
    m = np.eye(4)
    m[0, 0] = 1.0 / half_w
    m[1, 1] = 1.0 / half_h
    m[2, 2] = -2.0 / (far - near)
    m[2, 3] = -(far + near) / (far - near)
    return m


def rotation(axis, angle_deg: float) -> np.ndarray:
    """4x4 rotation about ``axis`` (Rodrigues)."""
    a = np.asarray(axis, np.float64)
    a /= np.linalg.norm(a)
    th = math.radians(angle_deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * (k @ k)
    return m


def trs(position=(0, 0, 0), scale=1.0, rot: np.ndarray | None = None) -> np.ndarray:
    """Model matrix T @ R @ S, the scene file's placement."""
    s = np.eye(4)
    s[:3, :3] = np.diag(np.broadcast_to(np.asarray(scale, np.float64), (3,)))
    t = np.eye(4)
    t[:3, 3] = position
    return t @ (np.eye(4) if rot is None else rot) @ s


def prim(kind: str, model: np.ndarray, unlit=None) -> Primitive:
    return Primitive(kind=kind, model=model, material=MATERIAL.copy(), unlit=unlit)


def hits(g: GBuffer, i: int = 0) -> tuple[np.ndarray, np.ndarray]:
    mask = g.object_id == i
    return g.position[mask], g.normal[mask]


def test_matrix_helpers_match_pyglm():
    """The helpers are the GL matrices; pyglm 2.8's np.array(mat4) is already M[row, col]."""
    try:
        from pyglm import glm
    except ImportError:  # older PyGLM
        glm = pytest.importorskip("glm")
    view = np.array(glm.lookAt(glm.vec3(1, 2, 8), glm.vec3(0, 0.5, 0), glm.vec3(0, 1, 0)))
    proj = np.array(glm.perspective(glm.radians(45.0), 1.5, 0.1, 100.0))
    if abs(view[3, 2]) > 1e-6:  # a layout that is column-major after all
        view, proj = view.T, proj.T
    np.testing.assert_allclose(view, look_at((1, 2, 8), (0, 0.5, 0), (0, 1, 0)), atol=1e-6)
    np.testing.assert_allclose(proj, perspective(45.0, 1.5, 0.1, 100.0), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("radius", [0.5, 1.1085])
def test_sphere_head_on_is_the_analytic_disc(radius: float):
    w, h, fovy, dist = 320, 240, 45.0, 6.0
    g = raycast(
        [prim("sphere", trs(scale=2 * radius))],
        look_at((0, 0, dist), (0, 0, 0), (0, 1, 0)),
        perspective(fovy, w / h, 0.1, 100.0),
        w,
        h,
    )
    count = int((g.object_id == 0).sum())
    # The silhouette is the cone of half-angle asin(r / d) about the view axis.
    tan_a = radius / math.sqrt(dist * dist - radius * radius)
    tan_f = math.tan(math.radians(fovy) / 2)
    r_px = tan_a / tan_f * h / 2
    # Lattice points in a circle: the error is a fraction of the perimeter.
    assert abs(count - math.pi * r_px * r_px) < 0.25 * 2 * math.pi * r_px
    # Exactly the pixel centres inside that cone are covered.
    u = (2 * (np.arange(w) + 0.5) / w - 1) * tan_f * w / h
    v = (1 - 2 * (np.arange(h) + 0.5) / h) * tan_f
    inside = u[None, :] ** 2 + v[:, None] ** 2 < tan_a * tan_a
    np.testing.assert_array_equal(g.object_id == 0, inside)


def test_orthographic_disc_is_exact():
    w, h = 64, 48
    g = raycast(
        [prim("sphere", trs(scale=2.0))],
        look_at((0, 0, 5), (0, 0, 0), (0, 1, 0)),
        ortho(2.0 * w / h, 2.0, 0.1, 20.0),
        w,
        h,
    )
    x = (2 * (np.arange(w) + 0.5) / w - 1) * 2.0 * w / h
    y = (1 - 2 * (np.arange(h) + 0.5) / h) * 2.0
    np.testing.assert_array_equal(g.object_id == 0, x[None, :] ** 2 + y[:, None] ** 2 < 1.0)
    p, n = hits(g)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 1.0, atol=1e-9)


def test_row_zero_is_the_top_and_columns_run_left_to_right():
    g = raycast(
        [prim("sphere", trs((1.0, 1.0, 0.0), 0.5))],
        look_at((0, 0, 6), (0, 0, 0), (0, 1, 0)),
        perspective(45.0, 1.0, 0.1, 100.0),
        40,
        40,
    )
    rows, cols = np.nonzero(g.object_id == 0)
    assert rows.max() < 20 and cols.min() >= 20


def test_sphere_hits_lie_on_the_surface_with_radial_normals():
    centre, radius = np.array([0.7, -0.4, 0.3]), 1.3
    g = raycast(
        [prim("sphere", trs(centre, 2 * radius))],
        look_at((2, 1.5, 7), (0, 0, 0), (0, 1, 0)),
        perspective(50.0, 4 / 3, 0.1, 100.0),
        200,
        150,
    )
    p, n = hits(g)
    assert len(p) > 1000
    np.testing.assert_allclose(np.linalg.norm(p - centre, axis=1), radius, atol=1e-9)
    np.testing.assert_allclose(n, (p - centre) / radius, atol=1e-9)


def test_cube_normals_are_axis_aligned_face_normals():
    centre, edge = np.array([0.3, -0.2, 0.1]), 1.4
    g = raycast(
        [prim("cube", trs(centre, edge))],
        look_at((3, 2.5, 4), centre, (0, 1, 0)),
        perspective(45.0, 1.0, 0.1, 100.0),
        120,
        120,
    )
    p, n = hits(g)
    axis = np.argmax(np.abs(n), axis=1)
    expected = np.zeros_like(n)
    expected[np.arange(len(n)), axis] = np.sign(n[np.arange(len(n)), axis])
    np.testing.assert_array_equal(n, expected)
    assert {tuple(v) for v in expected} == {(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)}
    # Each hit lies on the face its normal names, inside the face's square.
    local = (p - centre) / edge
    np.testing.assert_allclose((local * n).sum(axis=1), 0.5, atol=1e-9)
    assert np.all(np.abs(local) <= 0.5 + 1e-9)


def test_rotated_cube_normals_are_the_rotated_axes():
    rot = rotation((1, 2, 0.5), 37.0)
    g = raycast(
        [prim("cube", trs((0.0, 0.0, 0.0), 1.5, rot))],
        look_at((1, 2, 5), (0, 0, 0), (0, 1, 0)),
        perspective(45.0, 1.0, 0.1, 100.0),
        120,
        120,
    )
    _, n = hits(g)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    axes = np.concatenate([rot[:3, :3].T, -rot[:3, :3].T])  # rows: +-R e_i
    nearest = np.max(n @ axes.T, axis=1)
    np.testing.assert_allclose(nearest, 1.0, atol=1e-12)


PYRAMID_FACE_NORMALS = np.array(
    [[2, 0, 1], [-2, 0, 1], [0, 2, 1], [0, -2, 1], [0, 0, -math.sqrt(5)]]
) / math.sqrt(5)


def test_pyramid_slanted_face_has_the_analytic_normal():
    eye = np.array([0.0, -4.0, 0.6])
    w = h = 81
    g = raycast(
        [prim("pyramid", trs())],
        look_at(eye, (0, 0, 0), (0, 0, 1)),
        perspective(30.0, 1.0, 0.1, 100.0),
        w,
        h,
    )
    # The centre ray runs along the view axis and meets the front face (0, -2, 1)/sqrt(5).
    np.testing.assert_allclose(g.normal[h // 2, w // 2], [0, -2 / math.sqrt(5), 1 / math.sqrt(5)],
                               atol=1e-12)
    p, n = hits(g)
    # Every normal is one of the five faces, and each hit lies on its face's plane.
    match = np.argmax(n @ PYRAMID_FACE_NORMALS.T, axis=1)
    np.testing.assert_allclose(n, PYRAMID_FACE_NORMALS[match], atol=1e-12)
    plane = PYRAMID_FACE_NORMALS[match] * np.where(match == 4, 1.0, math.sqrt(5))[:, None]
    np.testing.assert_allclose((p * plane).sum(axis=1), 0.5, atol=1e-9)
    assert np.all(p[:, 2] >= -0.5 - 1e-9) and np.all(p[:, 2] <= 0.5 + 1e-9)


def test_scaled_rotated_pyramid_normals_match_the_world_face_planes():
    rot = rotation((0.3, 1, 0.2), 50.0)
    model = trs((0.2, 0.1, -0.3), (1.5, 0.8, 1.2), rot)
    g = raycast(
        [prim("pyramid", model)],
        look_at((1.5, 3, 4), (0, 0, 0), (0, 1, 0)),
        perspective(40.0, 1.0, 0.1, 100.0),
        100,
        100,
    )
    apex = np.array([0, 0, 0.5])
    base = np.array([[0.5, 0.5, -0.5], [-0.5, 0.5, -0.5], [-0.5, -0.5, -0.5], [0.5, -0.5, -0.5]])

    def world(v):
        return model[:3, :3] @ v + model[:3, 3]

    world_normals = []
    for a, b in zip(base, np.roll(base, -1, axis=0), strict=True):  # counter-clockwise seen from +z
        n = np.cross(world(b) - world(a), world(apex) - world(a))
        world_normals.append(n / np.linalg.norm(n))
    n = np.cross(world(base[2]) - world(base[0]), world(base[1]) - world(base[0]))
    world_normals.append(n / np.linalg.norm(n))
    world_normals = np.array(world_normals)
    _, normals = hits(g)
    assert len(normals) > 500
    best = np.max(normals @ world_normals.T, axis=1)
    np.testing.assert_allclose(best, 1.0, atol=1e-12)
    # The normals point outwards: away from the pyramid's centroid.
    centroid = world(np.array([0, 0, -0.25]))
    p, _ = hits(g)
    assert np.all(((p - centroid) * normals).sum(axis=1) > 0)


def test_nearest_hit_wins_between_overlapping_spheres():
    a = prim("sphere", trs((0.0, 0.0, 0.0), 1.0))
    b = prim("sphere", trs((0.3, 0.1, 0.4), 0.8))
    view = look_at((0.5, 0.3, 5), (0, 0, 0), (0, 1, 0))
    proj = perspective(30.0, 1.0, 0.1, 100.0)
    both = raycast([a, b], view, proj, 96, 96)
    alone = [raycast([p], view, proj, 96, 96) for p in (a, b)]
    depths = np.stack([g.depth for g in alone])
    expected_id = np.where(np.isinf(depths).all(axis=0), -1, np.argmin(depths, axis=0))
    np.testing.assert_array_equal(both.object_id, expected_id)
    np.testing.assert_array_equal(both.depth, depths.min(axis=0))
    assert {0, 1} <= set(np.unique(both.object_id))
    # The order of the list does not change the picture.
    swapped = raycast([b, a], view, proj, 96, 96)
    np.testing.assert_array_equal(swapped.depth, both.depth)


def test_near_plane_cuts_like_opengl_and_shows_the_inside():
    """Hits nearer than `near` are discarded: the cut sphere shows its far (inside) surface."""
    eye = np.array([0.0, 0.0, 8.0])
    view = look_at(eye, (0, 0, 0), (0, 1, 0))
    sphere = [prim("sphere", trs())]  # front pole at view depth 7.5, back pole at 8.5
    w = h = 101
    whole = raycast(sphere, view, perspective(10.0, 1.0, 0.1, 100.0), w, h)
    near = 7.6
    cut = raycast(sphere, view, perspective(10.0, 1.0, near, 100.0), w, h)
    np.testing.assert_array_equal(cut.object_id, whole.object_id)  # rays still meet the back
    covered = cut.object_id == 0
    assert np.all(cut.depth[covered] >= near - 1e-9)
    kept = whole.depth >= near
    np.testing.assert_allclose(cut.position[kept], whole.position[kept], atol=1e-12)
    opened = covered & ~kept
    assert opened.sum() > 50
    p, n = cut.position[opened], cut.normal[opened]
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 0.5, atol=1e-9)
    assert np.all(((eye - p) * n).sum(axis=1) < 0)  # inside: outward normals face away
    np.testing.assert_allclose(cut.position[h // 2, w // 2], [0, 0, -0.5], atol=1e-9)
    np.testing.assert_allclose(cut.normal[h // 2, w // 2], [0, 0, -1], atol=1e-9)


def test_near_plane_cuts_a_cube_and_far_plane_drops_what_lies_beyond():
    view = look_at((0, 0, 5), (0, 0, 0), (0, 1, 0))
    cube = [prim("cube", trs(scale=2.0))]  # front face at depth 4, back face at depth 6
    cut = raycast(cube, view, perspective(20.0, 1.0, 4.5, 100.0), 51, 51)
    assert np.all(cut.depth[cut.object_id == 0] >= 4.5 - 1e-9)
    np.testing.assert_allclose(cut.normal[25, 25], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(cut.depth[25, 25], 6.0, atol=1e-9)
    beyond = raycast(cube, view, perspective(20.0, 1.0, 0.1, 3.9), 51, 51)
    assert np.all(beyond.object_id == -1)


def test_camera_inside_a_sphere_sees_its_inside():
    """Documented choice: the far root, with the outward normal (as a mesh drawn unculled)."""
    g = raycast(
        [prim("sphere", trs(scale=4.0))],
        look_at((0, 0, 0), (0, 0, -1), (0, 1, 0)),
        perspective(60.0, 1.5, 0.1, 100.0),
        60,
        40,
    )
    assert np.all(g.object_id == 0)
    p = g.position.reshape(-1, 3)
    n = g.normal.reshape(-1, 3)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 2.0, atol=1e-9)
    np.testing.assert_allclose(n, p / 2.0, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_ellipsoid_normals_are_the_implicit_gradient(seed: int):
    rng = np.random.default_rng(seed)
    rot = rotation(rng.normal(size=3), rng.uniform(0, 360))
    model = trs(rng.uniform(-0.5, 0.5, 3), rng.uniform(0.4, 2.5, 3), rot)
    g = raycast(
        [prim("sphere", model)],
        look_at((0.5, 1, 7), (0, 0, 0), (0, 1, 0)),
        perspective(45.0, 1.0, 0.1, 100.0),
        90,
        90,
    )
    p, n = hits(g)
    assert len(p) > 50
    a_inv = np.linalg.inv(model[:3, :3])
    q = (p - model[:3, 3]) @ a_inv.T  # object-space points
    np.testing.assert_allclose((q * q).sum(axis=1), 0.25, atol=1e-9)
    grad = 2.0 * q @ a_inv  # rows: 2 A^-T A^-1 (P - c)
    np.testing.assert_allclose(n, grad / np.linalg.norm(grad, axis=1, keepdims=True), atol=1e-9)


def phong_by_hand(p, n, eye, material, lights, blinn=False) -> np.ndarray:
    """docs/lighting.md lighting, written out once more in plain numpy."""
    v = (eye - p) / np.linalg.norm(eye - p)
    ka, kd, ks, e = material[0:3], material[3:6], material[6:9], material[9]
    colour = np.zeros(3)
    for light in lights:
        ll = (light[:3] - p) / np.linalg.norm(light[:3] - p)
        ndl = n @ ll
        spec = 0.0
        if ndl > 0 and blinn:
            hv = (ll + v) / np.linalg.norm(ll + v)
            spec = max(n @ hv, 0.0) ** e
        elif ndl > 0:
            r = 2 * ndl * n - ll
            spec = max(r @ v, 0.0) ** e
        colour += light[3:6] * ka + light[6:9] * kd * max(ndl, 0.0) + light[9:12] * ks * spec
    return colour


LIGHTS = np.array(
    [
        [2.0, 3.0, 4.0, 0.2, 0.2, 0.2, 1.0, 0.9, 0.8, 1.0, 1.0, 1.0],
        [-3.0, -1.0, 2.0, 0.05, 0.1, 0.05, 0.3, 0.3, 0.6, 0.5, 0.5, 0.9],
        # Straight behind the centre point: L + V = 0 there, and only its ambient term counts.
        [0.0, 0.0, -6.0, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
    ]
)


@pytest.mark.parametrize(
    ("illuminate", "blinn"),
    [(phong_lighting, False), (blinn_lighting, True)],
)
def test_shade_centre_pixel_matches_the_formula(illuminate, blinn: bool):
    eye = np.array([0.0, 0.0, 5.0])
    w, h = 41, 31  # odd: the centre pixel's ray is the view axis, hitting (0, 0, 1)
    prims = [prim("sphere", trs(scale=2.0))]
    g = raycast(prims, look_at(eye, (0, 0, 0), (0, 1, 0)), perspective(45, w / h, 0.1, 100), w, h)
    image = shade(g, prims, eye, LIGHTS, BACKGROUND, illuminate)
    p = np.array([0.0, 0.0, 1.0])
    expected = phong_by_hand(p, p, eye, MATERIAL, LIGHTS, blinn)
    np.testing.assert_allclose(image[h // 2, w // 2], expected, rtol=1e-12, atol=1e-14)
    # And every other covered pixel, from its own hit point.
    for y, x in [(3, 20), (15, 5), (20, 30), (27, 20)]:
        if g.object_id[y, x] == 0:
            want = phong_by_hand(g.position[y, x], g.normal[y, x], eye, MATERIAL, LIGHTS, blinn)
            np.testing.assert_allclose(image[y, x], want, rtol=1e-12, atol=1e-14)


def test_shade_has_no_nan_and_background_where_nothing_is_hit():
    eye = np.array([1.0, 2.0, 8.0])
    prims = [
        prim("sphere", trs((0, 0, 0), 2.2)),
        prim("cube", trs((1.6, -2, 0), 0.75, rotation((0, 0, 1), 30))),
        prim("pyramid", trs((-1.6, -2, 0), 0.75)),
        prim("cube", trs((0, 2.5, 1), 0.25), unlit=(1.0, 0.9, 0.8)),
    ]
    w, h = 160, 100
    g = raycast(prims, look_at(eye, (0, 0, 0), (0, 1, 0)), perspective(45, w / h, 0.1, 100), w, h)
    image = shade(g, prims, eye, LIGHTS, BACKGROUND, phong_lighting)
    assert image.shape == (h, w, 3) and image.dtype == np.float64
    assert np.isfinite(image).all()
    assert set(np.unique(g.object_id)) == {-1, 0, 1, 2, 3}
    bg = g.object_id == -1
    np.testing.assert_array_equal(image[bg], np.broadcast_to(BACKGROUND, (bg.sum(), 3)))
    np.testing.assert_array_equal(image[g.object_id == 3][0], [1.0, 0.9, 0.8])
    assert np.isnan(g.position[bg]).all() and np.isfinite(g.position[~bg]).all()
    assert np.isfinite(g.normal[~bg]).all() and np.isinf(g.depth[bg]).all()
    assert g.object_id.dtype == np.int32


def test_plain_python_illuminate_gives_the_same_image():
    eye = np.array([0.0, 1.0, 5.0])
    prims = [prim("sphere", trs(scale=2.0)), prim("pyramid", trs((1.2, 0, 0), 0.8))]
    g = raycast(prims, look_at(eye, (0, 0, 0), (0, 1, 0)), perspective(45, 1.0, 0.1, 100), 40, 40)
    fast = shade(g, prims, eye, LIGHTS, BACKGROUND, blinn_lighting)
    slow = shade(g, prims, eye, LIGHTS, BACKGROUND, blinn_lighting.py_func)
    np.testing.assert_allclose(slow, fast, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize(
    "prims",
    [
        [  # each cut by the image border
            prim("sphere", trs((2.9, 0.3, 0.0), (1.5, 0.7, 1.0), rotation((1, 1, 0), 20))),
            prim("cube", trs((-2.6, -1.9, 1.0), 1.2, rotation((0, 1, 1), 40))),
            prim("pyramid", trs((0.0, 2.2, 0.5), (2.0, 1.0, 1.0), rotation((1, 0, 0), -70))),
        ],
        [prim("cube", trs((0.0, 0.6, 5.5), (6.0, 0.3, 3.0)))],  # reaches behind the eye
    ],
)
def test_screen_rectangle_culling_drops_no_pixel(monkeypatch, prims):
    """Objects cut by the image border, or reaching behind the eye, match the unculled cast."""
    import termphong.bench.reference as reference

    view = look_at((0, 0, 6), (0, 0, 0), (0, 1, 0))
    proj = perspective(45.0, 1.4, 0.1, 100.0)
    culled = raycast(prims, view, proj, 140, 100)
    monkeypatch.setattr(reference, "_screen_rect", lambda *args: None)
    full = raycast(prims, view, proj, 140, 100)
    np.testing.assert_array_equal(culled.object_id, full.object_id)
    np.testing.assert_array_equal(culled.depth, full.depth)
    assert set(np.unique(full.object_id)) == {-1, *range(len(prims))}
