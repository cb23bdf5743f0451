"""The numbers behind one pixel: the surface point, its vectors and each light's terms.

`linear` is the frame's own pixel, drawn exactly as `render()` draws it, never a second
computation; the rest explains it. Each light's terms come from the model's own `illuminate`,
called with the rest of the equation zeroed (as renderer/terms.py draws a term), at the point
where the model evaluates lighting: the face's centroid for flat, the three vertices for
Gouraud (blended by the pixel's perspective-correct weights), the pixel's surface point for
Phong and Blinn, where the pixel centre's ray meets the triangle (exactly, in float64). So the
ambient (times AO and the albedo), diffuse (times the albedo) and specular sums add up to
`linear` for a model linear in its coefficients: to float32 rounding for flat and Gouraud, and
for the pixel stage to within what the rasterizer's 1/256-pixel snapping moves the point.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from termphong.renderer import pipeline
from termphong.renderer.image import to_rgb8
from termphong.renderer.surfaces import surface_point
from termphong.renderer.terms import TERMS, term_material
from termphong.scene import Scene
from termphong.shading import ShadingModel, Stage
from termphong.shading.lighting import EPS


def _unit(v: np.ndarray) -> np.ndarray:
    length = float(np.linalg.norm(v))
    return v / length if length >= EPS else np.zeros(3)


def _vec(v: Any) -> list[float]:
    return [float(c) for c in v]


def _terms(model: ShadingModel, p, n, eye: np.ndarray, material: np.ndarray,
           light: np.ndarray) -> dict[str, np.ndarray]:
    """One light's three terms at (p, n), each from the model's illuminate alone."""
    p, n = tuple(map(float, p)), tuple(map(float, n))
    v = tuple(_unit(eye - np.array(p)))
    out = {}
    for term in TERMS:
        out[term] = np.array(model.illuminate(p, n, v, term_material(material, term),
                                              light[None, :].copy()))
    return out


def _vectors(p: np.ndarray, n: np.ndarray, eye: np.ndarray, light: np.ndarray) -> dict:
    v = _unit(eye - p)
    ldir = _unit(light[:3] - p)
    n_dot_l = float(n @ ldir)
    r = 2.0 * n_dot_l * n - ldir
    h = _unit(ldir + v)
    return {"L": _vec(ldir), "R": _vec(r), "H": _vec(h), "n_dot_l": n_dot_l,
            "r_dot_v": float(r @ v), "n_dot_h": float(n @ h)}


def inspect_pixel(scene: Scene, width: int, height: int, x: int, y: int,
                  model: ShadingModel, time: float = 0.0, converged: bool = False,
                  pixel_aspect: float = 1.0) -> dict:
    """The report of pixel (x, y) (from the top left) of `render(scene, width, height,
    model, time)` as a JSON-ready dict (docs/cli.md's `inspect`); ValueError outside it.
    `pixel_aspect`: a pixel's width / height on screen (the viewer's half-blocks)."""
    if not (0 <= x < width and 0 <= y < height):
        raise ValueError(f"pixel {x},{y} is outside the {width}x{height} frame "
                         f"(0..{width - 1}, 0..{height - 1})")
    ao = pipeline.scene_occlusion(scene)
    setup = pipeline.prepare(scene, width, height, model, time, pixel_aspect)
    packed = pipeline.pack(setup.items)
    textured = packed.surface is not None  # the frame's own pass records its albedo too
    albedo = np.ones((height, width, 3), np.float32) if textured else None
    frame = pipeline.render_setup(setup, model, ao, converged, albedo=albedo)
    _, tri_id, bary = pipeline.rasterize(setup, packed)
    report: dict[str, Any] = {
        "pixel": [x, y], "size": [width, height], "shader": model.name,
        "stage": model.stage.value, "object": None, "face": None, "linear": _vec(frame[y, x]),
        "display": [int(c) for c in to_rgb8(frame, scene.gamma)[y, x]],
    }
    occlusion = 1.0 if ao is None or ao.term is None else float(ao.term[y, x])
    report.update(explain(setup, packed, tri_id, bary, model, x, y, occlusion,
                          None if albedo is None else albedo[y, x].astype(np.float64)))
    return report


def explain(setup, packed, tri_id: np.ndarray, bary: np.ndarray, model: ShadingModel,
            x: int, y: int, occlusion: float = 1.0,
            albedo: np.ndarray | None = None) -> dict[str, Any]:
    """What the visibility buffer shows at pixel (x, y): `object` and `face`, and on a lit
    surface P, N, V and each light's vectors and terms (the module says where), their sums,
    flat's centroid or Gouraud's vertices and weights. `occlusion` is the AO term there,
    `albedo` the texture x vertex colour (None: 1)."""
    t = int(tri_id[y, x])
    if t < 0:
        return {"object": None, "face": None}
    o = int(packed.face_obj[t])
    item = setup.items[o]
    out: dict[str, Any] = {"object": item.name,
                           "face": t - int(np.searchsorted(packed.face_obj, o))}
    if item.unlit is not None:  # a lamp: its colour, no lighting
        return out
    b1, b2 = float(bary[y, x, 0]), float(bary[y, x, 1])
    weights = np.array([1.0 - b1 - b2, b1, b2])
    corners = packed.faces[t]
    if model.stage == Stage.PIXEL:  # the point on the pixel centre's ray itself
        b1, b2 = _exact(setup, x, y, packed.positions[corners], (b1, b2))
    p, n = surface_point(t, b1, b2, packed.positions, packed.normals, packed.faces,
                         packed.face_normals)
    p, n = np.array(p), np.array(n)
    eye, material = setup.eye, packed.materials[o]
    lights = setup.lights
    if model.stage == Stage.FACE:
        p = packed.positions[corners].sum(axis=0) / 3.0
        n = np.array(packed.face_normals[t])
        out["centroid"] = _vec(p)
    shade = np.ones(3) if albedo is None else albedo
    per_light = []
    for i in range(len(lights)):
        if model.stage == Stage.VERTEX:
            at = [_terms(model, packed.positions[c], packed.normals[c], eye, material,
                         lights[i]) for c in corners]
            terms = {k: sum(w * a[k] for w, a in zip(weights, at, strict=True)) for k in TERMS}
        else:
            terms = _terms(model, p, n, eye, material, lights[i])
        terms["ambient"] = terms["ambient"] * occlusion * shade
        terms["diffuse"] = terms["diffuse"] * shade
        per_light.append({**_vectors(p, n, eye, lights[i]),
                          **{k: _vec(terms[k]) for k in TERMS}})
    out.update(position=_vec(p), normal=_vec(n), view=_vec(_unit(eye - p)),
               lights=per_light, occlusion=occlusion, albedo=_vec(shade))
    for k in TERMS:
        out[k] = _vec(sum((np.array(li[k]) for li in per_light), np.zeros(3)))
    if model.stage == Stage.VERTEX:
        out["weights"] = _vec(weights)
        out["vertices"] = [
            {"index": int(c), "position": _vec(packed.positions[c]),
             "normal": _vec(packed.normals[c]),
             "colour": _vec(model.illuminate(tuple(map(float, packed.positions[c])),
                                             tuple(map(float, packed.normals[c])),
                                             tuple(_unit(eye - packed.positions[c])),
                                             material, lights))}
            for c in corners]
    return out


def _exact(setup, x: int, y: int, corners: np.ndarray,
           snapped: tuple[float, float]) -> tuple[float, float]:
    """The barycentrics where the pixel centre's ray meets the triangle, in float64. The
    rasterizer's come from positions snapped to 1/256 of a pixel, so the frame was lit up to
    that far from here: a difference far below what 8 bits show."""
    inverse = np.linalg.inv(setup.proj @ setup.view)
    ndc = (2.0 * (x + 0.5) / setup.width - 1.0, 1.0 - 2.0 * (y + 0.5) / setup.height)
    near, far = (inverse @ np.array([*ndc, z, 1.0]) for z in (-1.0, 1.0))
    origin = near[:3] / near[3]
    direction = far[:3] / far[3] - origin
    a, b, c = corners
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)
    det = float(e1 @ p)
    if abs(det) < 1e-300:  # seen edge on: the rasterizer's point
        return snapped
    s = origin - a
    return float(s @ p) / det, float(direction @ np.cross(s, e1)) / det


def person(value: float) -> str:
    """A number for the panel: 4 significant digits, no exponent in the usual range."""
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    return f"{value:.4g}" if 1e-3 <= abs(value) < 1e5 else f"{value:.3e}"
