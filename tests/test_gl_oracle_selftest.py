"""Self-tests of the OpenGL oracle (termphong.bench.gl_oracle) against float64 numpy ground truth.

Why: the oracle is what our rasterizer is judged by, so it must itself be shown to follow the
The docs/lighting.md contract and OpenGL's rasterization rules. None of this uses termphong's
renderer.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from termphong.bench import gl_oracle

try:  # pyglm >= 2.8 namespace; a plain `import glm` warns of deprecation there
    from pyglm import glm
except ImportError:  # pragma: no cover - older pyglm
    import glm


@pytest.fixture(scope="module", autouse=True)
def need_gl():
    ok, why = gl_oracle.available()
    if not ok:
        pytest.skip(f"no OpenGL oracle here: {why}")


W, H = 160, 120
BG = np.array([0.2, 0.3, 0.3])


# --------------------------------------------------------------------------- helpers


def from_glm(m) -> np.ndarray:
    """A glm matrix as math-convention M[row, col] float64.

    Built from glm's own indexing (m[c] is column c) because np.array(glm.mat4)'s layout is
    not what older notes say: with pyglm 2.8.3 it already comes out as M[row, col].
    """
    return np.array([[m[c][r] for c in range(4)] for r in range(4)], float)


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    return from_glm(glm.lookAt(glm.vec3(*eye), glm.vec3(*target), glm.vec3(*up)))


def perspective(fov_deg: float = 45.0, aspect: float = W / H, near=0.1, far=100.0) -> np.ndarray:
    return from_glm(glm.perspective(glm.radians(fov_deg), aspect, near, far))


def unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def light(pos, amb=(0.2, 0.2, 0.2), dif=(0.8, 0.8, 0.8), spe=(1.0, 1.0, 1.0)) -> np.ndarray:
    return np.array([*pos, *amb, *dif, *spe], float)


MATERIAL = np.array([0.1, 0.18725, 0.1745, 0.396, 0.74151, 0.69102, 0.297254, 0.30829, 0.306678,
                     32.0])


def shade_ref(P, N, eye, material, lights, blinn: bool) -> np.ndarray:
    """docs/lighting.md lighting in float64."""
    ka, kd, ks, e = material[0:3], material[3:6], material[6:9], material[9]
    V = unit(np.asarray(eye, float) - P)
    c = np.zeros(3)
    for li in np.asarray(lights, float).reshape(-1, 12):
        L = unit(li[:3] - P)
        ndl = float(N @ L)
        c += li[3:6] * ka + li[6:9] * kd * max(ndl, 0.0)
        if ndl > 0.0:
            if blinn:
                h = L + V
                hl = np.linalg.norm(h)
                s = max(float(N @ (h / hl)), 0.0) ** e if hl > 1e-6 else 0.0
            else:
                R = 2.0 * ndl * N - L
                s = max(float(R @ V), 0.0) ** e
            c += li[9:12] * ks * s
    return c


def pixel_ray(col: int, row: int, view, proj, w=W, h=H) -> tuple[np.ndarray, np.ndarray]:
    """World-space ray through a pixel centre (row 0 = top), from the near to the far plane."""
    x = 2.0 * (col + 0.5) / w - 1.0
    y = 1.0 - 2.0 * (row + 0.5) / h
    inv = np.linalg.inv(proj @ view)
    a = inv @ [x, y, -1.0, 1.0]
    b = inv @ [x, y, 1.0, 1.0]
    return a[:3] / a[3], b[:3] / b[3]


def world_point(col, row, view, proj, tri) -> np.ndarray:
    """Unproject a pixel centre onto the plane of triangle tri (3, 3)."""
    a, b = pixel_ray(col, row, view, proj)
    n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    t = n @ (tri[0] - a) / (n @ (b - a))
    return a + t * (b - a)


def barycentric(P, tri) -> np.ndarray:
    """Barycentric coordinates of a point in the triangle's plane (= perspective-correct ones)."""
    n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    area = n @ n
    l0 = np.cross(tri[2] - tri[1], P - tri[1]) @ n / area
    l1 = np.cross(tri[0] - tri[2], P - tri[2]) @ n / area
    return np.array([l0, l1, 1.0 - l0 - l1])


def to_image(points, view, proj, w=W, h=H) -> np.ndarray:
    """World points to continuous image coordinates (x right, y down, pixel centres at +0.5)."""
    p = np.hstack([np.asarray(points, float), np.ones((len(points), 1))]) @ (proj @ view).T
    ndc = p[:, :3] / p[:, 3:4]
    return np.stack([(ndc[:, 0] + 1.0) * w / 2.0, (1.0 - ndc[:, 1]) * h / 2.0], axis=1)


def analytic_coverage(tri2d, w=W, h=H) -> np.ndarray:
    """Pixel centres inside a screen triangle, ties broken by the top-left rule (y down)."""
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    inside = np.ones((h, w), bool)
    for i in range(3):
        a, b, c = tri2d[i], tri2d[(i + 1) % 3], tri2d[(i + 2) % 3]
        # E(p) = A x + B y + C, oriented positive towards the opposite vertex.
        A, B = -(b[1] - a[1]), b[0] - a[0]
        C = -(A * a[0] + B * a[1])
        if A * c[0] + B * c[1] + C < 0:
            A, B, C = -A, -B, -C
        e = A * xs + B * ys + C
        top_left = A > 0 or (A == 0 and B > 0)
        inside &= (e > 0) | ((e == 0) & top_left)
    return inside


def item(positions, normals, faces, material=MATERIAL, unlit=None) -> gl_oracle.DrawItem:
    return gl_oracle.DrawItem(np.asarray(positions, float), np.asarray(normals, float),
                              np.asarray(faces, np.int32), np.asarray(material, float), unlit)


EYE = np.array([0.4, 0.3, 3.0])
VIEW = look_at(EYE, (0.0, 0.0, 0.0))
PROJ = perspective()
# A tilted triangle with distinct unit normals (so interpolation matters).
TRI = np.array([[-1.2, -0.9, 0.1], [1.1, -0.7, -0.3], [0.1, 1.0, 0.2]])
TRI_N = unit([[-0.3, -0.2, 1.0], [0.4, -0.1, 0.9], [0.0, 0.5, 0.8]])
LIGHTS = np.array([light((1.0, 1.5, 2.0)), light((-2.0, 0.5, 1.5), (0.05, 0.0, 0.1),
                                                 (0.3, 0.5, 0.9), (0.6, 0.6, 0.2))])


def render(items, model, lights=LIGHTS, view=VIEW, proj=PROJ, eye=EYE, w=W, h=H):
    return gl_oracle.render_gl(items, view, proj, eye, lights, BG, w, h, model)


def sample_pixels(mask, n=25, seed=1) -> list[tuple[int, int]]:
    """`n` pixels well inside a mask (eroded twice), reproducibly; fewer fail the test, so a
    loop over them cannot pass by checking nothing."""
    rows, cols = np.nonzero(gl_oracle.interior(mask, 2))
    assert len(rows) >= n, f"{len(rows)} interior pixels, fewer than the {n} to sample"
    idx = np.random.default_rng(seed).choice(len(rows), size=n, replace=False)
    return [(int(rows[i]), int(cols[i])) for i in idx]


# --------------------------------------------------------------------------- (a) coverage


def test_sampling_too_small_a_mask_fails():
    """The loops over sample_pixels check something: an empty or thin mask is a failure."""
    with pytest.raises(AssertionError, match="0 interior pixels"):
        sample_pixels(np.zeros((H, W), bool))
    thin = np.zeros((H, W), bool)
    thin[10:16, 10:40] = True  # 2 rows x 26 columns left after two erosions
    with pytest.raises(AssertionError, match="52 interior pixels"):
        sample_pixels(thin, 100)
    assert len(set(sample_pixels(thin, 52))) == 52


def test_info_and_output_shapes():
    assert isinstance(gl_oracle.gl_info(), str) and gl_oracle.gl_info()
    rgb, cov = render([item(TRI, TRI_N, [[0, 1, 2]])], "phong")
    assert rgb.shape == (H, W, 3) and rgb.dtype == np.float32
    assert cov.shape == (H, W) and cov.dtype == bool
    assert 0 < cov.sum() < W * H
    bg = np.broadcast_to(BG.astype(np.float32), rgb[~cov].shape)
    np.testing.assert_array_equal(rgb[~cov], bg)


def test_coverage_matches_analytic_perspective():
    _, cov = render([item(TRI, TRI_N, [[0, 1, 2]])], "flat")
    want = analytic_coverage(to_image(TRI, VIEW, PROJ))
    assert want.sum() > 2000
    # Only centres within ~1/256 px of an edge may differ (GL snaps to 8 sub-pixel bits).
    assert int((cov ^ want).sum()) <= 3


def test_row_zero_is_top():
    # A triangle in the upper half of the view must land in the upper rows of the image.
    tri = np.array([[-0.5, 0.3, 0.0], [0.5, 0.3, 0.0], [0.0, 0.9, 0.0]])
    view = look_at((0, 0, 3), (0, 0, 0))
    _, cov = render([item(tri, [[0, 0, 1]] * 3, [[0, 1, 2]])], "flat", view=view,
                    eye=(0, 0, 3))
    rows = np.nonzero(cov.any(axis=1))[0]
    assert rows.max() < H // 2


def test_top_left_rule_exact_edges():
    """Edges through pixel centres: top and left edges own them, shared diagonals exactly once."""
    w = h = 64
    proj = from_glm(glm.ortho(0.0, w, h, 0.0, -1.0, 1.0))  # world (x, y) = image px
    view = np.eye(4)
    quad = np.array([[2.5, 2.5, 0], [20.5, 2.5, 0], [20.5, 20.5, 0], [2.5, 20.5, 0]], float)
    faces = np.array([[0, 1, 3], [1, 2, 3]])
    nrm = [[0.0, 0.0, 1.0]] * 4
    lights = light((10, 10, 5))[None]
    for f in faces:
        _, cov = gl_oracle.render_gl([item(quad, nrm, [f])], view, proj, (10, 10, 5), lights,
                                     BG, w, h, "flat")
        np.testing.assert_array_equal(cov, analytic_coverage(quad[f, :2], w, h))
    # Whole quad: rows 2..19 and columns 2..19, exactly, no pixel twice or missing.
    _, cov = gl_oracle.render_gl([item(quad, nrm, faces)], view, proj, (10, 10, 5), lights,
                                 BG, w, h, "flat")
    want = np.zeros((h, w), bool)
    want[2:20, 2:20] = True
    np.testing.assert_array_equal(cov, want)


def test_coverage_random_triangles():
    rng = np.random.default_rng(3)
    mismatched = covered = 0
    for _ in range(30):
        tri = rng.uniform(-1.5, 1.5, (3, 3))
        _, cov = render([item(tri, [[0.0, 0.0, 1.0]] * 3, [[0, 1, 2]])], "flat")
        mismatched += int((cov ^ analytic_coverage(to_image(tri, VIEW, PROJ))).sum())
        covered += int(cov.sum())
    assert covered > 20000
    assert mismatched <= 10  # measured: 5 in 72k over 50 such triangles (sub-pixel snapping)


def test_plain_gl_orientation_is_bottom_left_in_image_terms():
    """Documents llvmpipe's native tie rule in an FBO, which the default flips to top-left."""
    w = h = 64
    proj = from_glm(glm.ortho(0.0, w, h, 0.0, -1.0, 1.0))
    quad = np.array([[2.5, 2.5, 0], [20.5, 2.5, 0], [20.5, 20.5, 0], [2.5, 20.5, 0]], float)
    it = item(quad, [[0.0, 0.0, 1.0]] * 4, [[0, 1, 3], [1, 2, 3]])
    _, cov = gl_oracle.render_gl([it], np.eye(4), proj, (10, 10, 5), light((10, 10, 5))[None],
                                 BG, w, h, "flat", image_top_left=False)
    want = np.zeros((h, w), bool)
    want[3:21, 2:20] = True
    np.testing.assert_array_equal(cov, want)


def test_rejects_bad_arguments():
    it = item(TRI, TRI_N, [[0, 1, 2]])
    with pytest.raises(ValueError):
        render([it], "toon")
    with pytest.raises(ValueError):
        render([it], "phong", lights=np.zeros((gl_oracle.MAX_LIGHTS + 1, 12)))


# --------------------------------------------------------------------------- (b) colours


@pytest.mark.parametrize("model", ["phong", "blinn"])
def test_per_pixel_matches_formula(model):
    rgb, cov = render([item(TRI, TRI_N, [[0, 1, 2]])], model)
    pixels = [(H // 2, W // 2)] + sample_pixels(cov)
    for row, col in pixels:
        assert cov[row, col]
        P = world_point(col, row, VIEW, PROJ, TRI)
        lam = barycentric(P, TRI)
        assert lam.min() > 0
        N = unit(lam @ TRI_N)
        want = shade_ref(P, N, EYE, MATERIAL, LIGHTS, blinn=model == "blinn")
        np.testing.assert_allclose(rgb[row, col], want, atol=1e-4, rtol=0)


@pytest.mark.parametrize("model", ["phong", "blinn"])
def test_high_exponent_stays_accurate(model):
    mat = MATERIAL.copy()
    mat[9] = 512.0
    rgb, cov = render([item(TRI, TRI_N, [[0, 1, 2]], mat)], model)
    for row, col in sample_pixels(cov, 100):
        P = world_point(col, row, VIEW, PROJ, TRI)
        N = unit(barycentric(P, TRI) @ TRI_N)
        want = shade_ref(P, N, EYE, mat, LIGHTS, blinn=model == "blinn")
        np.testing.assert_allclose(rgb[row, col], want, atol=1e-4, rtol=0)


@pytest.mark.parametrize("model", ["phong", "blinn"])
def test_quad_facing_light_centre_pixel(model):
    """The brief's literal case: a quad facing a light, the centre pixel vs the formula."""
    quad = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    lights = light((0.2, 0.3, 1.5))[None]
    mat = MATERIAL.copy()
    mat[9] = 96.0
    rgb, cov = render([item(quad, [[0, 0, 1]] * 4, [[0, 1, 2], [0, 2, 3]], mat)], model,
                      lights=lights)
    row, col = H // 2, W // 2
    P = world_point(col, row, VIEW, PROJ, quad[:3])
    want = shade_ref(P, np.array([0, 0, 1.0]), EYE, mat, lights, blinn=model == "blinn")
    assert cov[row, col]
    np.testing.assert_allclose(rgb[row, col], want, atol=1e-4, rtol=0)


def test_flat_one_colour_per_triangle_at_centroid():
    rgb, cov = render([item(TRI, TRI_N, [[0, 1, 2]])], "flat")
    fn = unit(np.cross(TRI[1] - TRI[0], TRI[2] - TRI[0]))
    assert fn @ TRI_N.sum(axis=0) > 0
    want = shade_ref(TRI.mean(axis=0), fn, EYE, MATERIAL, LIGHTS, blinn=False)
    colours = np.unique(rgb[cov], axis=0)
    assert len(colours) == 1
    np.testing.assert_allclose(colours[0], want, atol=1e-5, rtol=0)

    # Winding does not matter (the face normal is oriented by the vertex normals) ...
    rgb2, cov2 = render([item(TRI, TRI_N, [[0, 2, 1]])], "flat")
    np.testing.assert_array_equal(cov2, cov)
    np.testing.assert_allclose(rgb2[cov2], rgb[cov], atol=1e-6, rtol=0)
    # ... but the vertex normals do.
    rgb3, _ = render([item(TRI, -TRI_N, [[0, 1, 2]])], "flat")
    want3 = shade_ref(TRI.mean(axis=0), -fn, EYE, MATERIAL, LIGHTS, blinn=False)
    np.testing.assert_allclose(rgb3[cov][0], want3, atol=1e-5, rtol=0)
    assert np.abs(want3 - want).max() > 0.05


def test_flat_two_triangles_two_colours():
    # A folded quad: two faces with different normals give two different flat colours.
    pos = np.array([[-1, -1, 0.0], [1, -1, 0.0], [1, 1, -0.6], [-1, 1, 0.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    fns = [unit(np.cross(pos[f[1]] - pos[f[0]], pos[f[2]] - pos[f[0]])) for f in faces]
    nrm = unit(np.array([fns[0], fns[0] + fns[1], fns[0] + fns[1], fns[1]]))
    rgb, cov = render([item(pos, nrm, faces)], "flat")
    colours = np.unique(rgb[gl_oracle.interior(cov)], axis=0)
    assert len(colours) == 2
    for f, fn in zip(faces, fns, strict=True):
        want = shade_ref(pos[f].mean(axis=0), fn, EYE, MATERIAL, LIGHTS, blinn=False)
        assert np.abs(colours - want).max(axis=1).min() < 1e-5


def test_gouraud_interpolates_vertex_colours():
    rgb, cov = render([item(TRI, TRI_N, [[0, 1, 2]])], "gouraud")
    vc = np.array([shade_ref(TRI[i], TRI_N[i], EYE, MATERIAL, LIGHTS, blinn=False)
                   for i in range(3)])
    for row, col in [(H // 2, W // 2)] + sample_pixels(cov):
        lam = barycentric(world_point(col, row, VIEW, PROJ, TRI), TRI)
        np.testing.assert_allclose(rgb[row, col], lam @ vc, atol=1e-5, rtol=0)
    # The covered pixel nearest vertex 0 is close to vertex 0's colour.
    v0 = to_image(TRI[:1], VIEW, PROJ)[0]
    rows, cols = np.nonzero(cov)
    k = np.argmin((cols + 0.5 - v0[0]) ** 2 + (rows + 0.5 - v0[1]) ** 2)
    np.testing.assert_allclose(rgb[rows[k], cols[k]], vc[0], atol=2e-2, rtol=0)


def test_zero_normal_falls_back_to_face_normal():
    nrm = TRI_N.copy()
    nrm[0] = 0.0
    fn = unit(np.cross(TRI[1] - TRI[0], TRI[2] - TRI[0]))
    rgb, cov = render([item(TRI, nrm, [[0, 1, 2]])], "phong")
    used = nrm.copy()
    used[0] = fn
    for row, col in sample_pixels(cov, 10):
        P = world_point(col, row, VIEW, PROJ, TRI)
        N = unit(barycentric(P, TRI) @ used)
        np.testing.assert_allclose(rgb[row, col], shade_ref(P, N, EYE, MATERIAL, LIGHTS, False),
                                   atol=1e-4, rtol=0)


def test_eight_lights_and_duck_typed_items():
    rng = np.random.default_rng(7)
    lights = np.array([light(rng.uniform(-3, 3, 3) + [0, 0, 2], rng.uniform(0, 0.1, 3),
                             rng.uniform(0, 0.4, 3), rng.uniform(0, 0.5, 3)) for _ in range(8)])
    duck = SimpleNamespace(positions=TRI, normals=TRI_N, faces=np.array([[0, 1, 2]]),
                           material=MATERIAL, unlit=None)
    rgb, cov = render([duck], "blinn", lights=lights)
    for row, col in sample_pixels(cov, 10):
        P = world_point(col, row, VIEW, PROJ, TRI)
        N = unit(barycentric(P, TRI) @ TRI_N)
        np.testing.assert_allclose(rgb[row, col], shade_ref(P, N, EYE, MATERIAL, lights, True),
                                   atol=1e-4, rtol=0)


# --------------------------------------------------------------------------- (c) no spec behind


@pytest.mark.parametrize("model", gl_oracle.MODELS)
def test_light_behind_gives_ambient_only(model):
    quad = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    eye = np.array([-3.0, 0.0, 1.0])
    view = look_at(eye, (0, 0, 0))
    lights = light((3.0, 0.0, -0.1), (0.3, 0.2, 0.1), (1, 1, 1), (1, 1, 1))[None]
    mat = MATERIAL.copy()
    mat[6:9] = 1.0
    mat[9] = 4.0
    # Control: without the N.L > 0 guard both speculars would be large here.
    P, N = np.zeros(3), np.array([0, 0, 1.0])
    L, V = unit(lights[0, :3] - P), unit(eye - P)
    assert N @ L < 0
    assert (2 * (N @ L) * N - L) @ V > 0.5 and N @ unit(L + V) > 0.1
    rgb, cov = render([item(quad, [[0, 0, 1]] * 4, [[0, 1, 2], [0, 2, 3]], mat)], model,
                      lights=lights, view=view, eye=eye)
    assert cov.sum() > 1000
    want = (lights[0, 3:6] * mat[0:3]).astype(np.float32)
    np.testing.assert_allclose(rgb[cov], np.broadcast_to(want, rgb[cov].shape), atol=1e-7, rtol=0)


# --------------------------------------------------------------------------- (d) unlit, depth


def test_unlit_item_is_exactly_its_colour():
    colour = (0.25, 0.5, 2.0)
    rgb, cov = render([item(TRI, TRI_N, [[0, 1, 2]], unlit=colour)], "phong")
    assert cov.sum() > 2000
    np.testing.assert_array_equal(rgb[cov], np.broadcast_to(np.float32(colour), rgb[cov].shape))
    np.testing.assert_array_equal(rgb[~cov], np.broadcast_to(BG.astype(np.float32),
                                                             rgb[~cov].shape))


def test_depth_less_nearer_wins_regardless_of_order():
    far_tri = TRI - [0, 0, 0.5]
    near = item(TRI, TRI_N, [[0, 1, 2]], unlit=(1.0, 0.0, 0.0))
    far = item(far_tri, TRI_N, [[0, 1, 2]], unlit=(0.0, 1.0, 0.0))
    a, _ = render([near, far], "flat")
    b, _ = render([far, near], "flat")
    np.testing.assert_array_equal(a, b)
    _, cov_near = render([near], "flat")
    assert (a[cov_near] == [1.0, 0.0, 0.0]).all()


def test_triangle_crossing_near_plane_is_clipped_not_dropped():
    eye = np.array([0.0, 0.0, 1.0])
    view = look_at(eye, (0, 0, 0))
    # From behind the eye to well in front of it, on the floor below the eye.
    tri = np.array([[-1.0, -0.3, 2.0], [1.0, -0.3, 2.0], [0.0, -0.3, -3.0]])
    nrm = [[0, 1.0, 0]] * 3
    lights = light((0, 1.0, -1.0))[None]
    rgb, cov = render([item(tri, nrm, [[0, 1, 2]])], "phong", lights=lights, view=view, eye=eye)
    assert cov[H // 2 + 5:].sum() > 1000  # the floor fills the lower part of the image
    assert not cov[: H // 2 - 2].any()
    for row, col in sample_pixels(cov, 10):
        P = world_point(col, row, view, PROJ, tri)
        np.testing.assert_allclose(rgb[row, col],
                                   shade_ref(P, np.array([0, 1.0, 0]), eye, MATERIAL, lights,
                                             False), atol=1e-4, rtol=0)


# --------------------------------------------------------------------------- (e) unclamped


@pytest.mark.parametrize("model", gl_oracle.MODELS)
def test_values_above_one_survive(model):
    lights = light((0.5, 0.5, 2.5), (1, 1, 1), (6, 6, 6), (4, 4, 4))[None]
    rgb, cov = render([item(TRI, TRI_N, [[0, 1, 2]])], model, lights=lights)
    assert rgb[cov].max() > 2.0
    if model in ("phong", "blinn"):
        row, col = H // 2, W // 2
        P = world_point(col, row, VIEW, PROJ, TRI)
        N = unit(barycentric(P, TRI) @ TRI_N)
        want = shade_ref(P, N, EYE, MATERIAL, lights, model == "blinn")
        assert want.max() > 1.0
        np.testing.assert_allclose(rgb[row, col], want, rtol=1e-4, atol=1e-4)


# --------------------------------------------------------------------------- helpers' tests


def test_interior_erodes_with_8_neighbourhood():
    m = np.zeros((7, 7), bool)
    m[1:6, 1:6] = True
    e = gl_oracle.interior(m)
    want = np.zeros_like(m)
    want[2:5, 2:5] = True
    np.testing.assert_array_equal(e, want)
    np.testing.assert_array_equal(gl_oracle.interior(m, 2), np.pad([[True]], 3))
    assert not gl_oracle.interior(np.ones((3, 3), bool))[0].any()  # image border erodes


def test_compare_clamps_and_counts():
    m = np.zeros((8, 8), bool)
    m[1:7, 1:7] = True
    a = np.full((8, 8, 3), 0.5, np.float32)
    b = a.copy()
    b[3, 3] = [0.6, 0.5, 0.5]
    b[4, 4] = [5.0, 0.5, 0.5]  # clamped to 1 -> difference 0.5
    m2 = m.copy()
    m2[0, 0] = True
    r = gl_oracle.compare(a, m, b, m2)
    assert r["interior_pixels"] == 16
    assert r["max_abs"] == pytest.approx(0.5)
    assert r["mean_abs"] == pytest.approx((0.1 + 0.5) / (16 * 3))
    assert r["max_abs_per_channel"][1] == 0.0
    assert r["coverage_mismatch"] == 1
    assert r["coverage_mismatch_fraction"] == pytest.approx(1 / 37)
    empty = gl_oracle.compare(a, np.zeros((8, 8), bool), b, np.zeros((8, 8), bool))
    assert np.isnan(empty["max_abs"]) and empty["coverage_mismatch_fraction"] == 0.0
