"""Reference frames for a Scene: the true surfaces (a float64 ray cast), and optionally OpenGL.

Two references tell two errors apart: the ray cast says how far a frame is from the surface the
mesh stands for (tessellation and shading model), OpenGL on the same triangles how far the
rasterizer is from a real GL. Any shading model's reference is its own `illuminate` evaluated
per pixel on the true surface, so a third-party plugin gets one too.
"""

from __future__ import annotations

import importlib
import types
from dataclasses import dataclass

import numpy as np

from termphong.bench import gl_oracle, reference
from termphong.renderer import pipeline
from termphong.scene import Scene
from termphong.shading import ShadingModel, expect_model

PROCEDURAL_KINDS = ("cube", "pyramid", "sphere")


class NotProcedural(ValueError):
    """The scene holds a mesh file: it has no analytic true surface."""


def primitives(scene: Scene, time: float = 0.0) -> list[reference.Primitive]:
    """The true surfaces of `scene` at `time`, placed exactly as pipeline.prepare places meshes.

    Lamp cubes (lights with lamp > 0) follow the objects, unlit, as the pipeline draws them.
    """
    prims = []
    for obj in scene.objects:
        if obj.mesh not in PROCEDURAL_KINDS:
            raise NotProcedural(f"object {obj.name!r} is a mesh file ({obj.mesh}); the reference "
                                f"knows only {', '.join(PROCEDURAL_KINDS)}")
        prims.append(reference.Primitive(obj.mesh, pipeline.object_model(obj, time),
                                         scene.material_array(obj)))
    for model, colour in pipeline.lamps(scene, time):
        prims.append(reference.Primitive("cube", model, np.zeros(10), colour))
    return prims


@dataclass
class ReferenceFrame:
    """The true-surface image of a scene for one shading model."""

    rgb: np.ndarray  # (h, w, 3) float64, linear, unclamped
    covered: np.ndarray  # (h, w) bool
    gbuf: reference.GBuffer


def geometry(scene: Scene, width: int, height: int,
             time: float = 0.0) -> tuple[list[reference.Primitive], reference.GBuffer]:
    """Ray-cast once; `shade_reference` then lights it for any number of models."""
    prims = primitives(scene, time)
    view, proj = pipeline.camera_matrices(scene, width, height)
    return prims, reference.raycast(prims, view, proj, width, height)


def shade_reference(scene: Scene, prims: list[reference.Primitive], gbuf: reference.GBuffer,
                    model: ShadingModel) -> ReferenceFrame:
    """Light a ray-cast G-buffer with `model`'s own illuminate, per pixel, in float64."""
    rgb = reference.shade(gbuf, prims, np.asarray(scene.camera.position, np.float64),
                          scene.lights_array(), np.asarray(scene.background, np.float64),
                          expect_model(model).illuminate)
    return ReferenceFrame(rgb, gbuf.object_id >= 0, gbuf)


def reference_frame(scene: Scene, width: int, height: int, model: ShadingModel,
                    time: float = 0.0) -> ReferenceFrame:
    """The true-surface frame of `scene` lit by `model` (one call: ray cast + shade)."""
    prims, gbuf = geometry(scene, width, height, time)
    return shade_reference(scene, prims, gbuf, model)


def interior(mask: np.ndarray) -> np.ndarray:
    """Erode by one pixel (8-neighbourhood): silhouette pixels are measured separately."""
    p = np.pad(np.asarray(mask, bool), 1, constant_values=False)
    h, w = mask.shape
    out = np.ones((h, w), bool)
    for dy in range(3):
        for dx in range(3):
            out &= p[dy:dy + h, dx:dx + w]
    return out


@dataclass
class Error:
    """A frame against its reference: colour error inside, coverage error at the silhouette."""

    mean: float  # mean |diff| over channels of interior pixels (linear, unclamped)
    max: float  # max |diff| over the same pixels
    silhouette_px: int  # pixels covered by exactly one of frame and reference
    silhouette_fraction: float  # that count / pixels covered by either
    interior_px: int


def measure(frame: np.ndarray, covered: np.ndarray, ref: ReferenceFrame) -> Error:
    """Compare where both are covered, away from edges (eroded by 1 px on both masks)."""
    inner = interior(covered) & interior(ref.covered)
    diff = np.abs(np.asarray(frame, np.float64) - ref.rgb)[inner]
    xor = int((covered ^ ref.covered).sum())
    union = int((covered | ref.covered).sum())
    n = int(inner.sum())
    return Error(float(diff.mean()) if n else float("nan"),
                 float(diff.max()) if n else float("nan"),
                 xor, xor / union if union else 0.0, n)


def render_with_coverage(setup: pipeline.FrameSetup,
                         model: ShadingModel) -> tuple[np.ndarray, np.ndarray]:
    """Our frame and its coverage mask (which pixels a triangle drew)."""
    packed = pipeline.pack(setup.items)
    _, tri_id, bary = pipeline.rasterize(setup, packed)
    return pipeline.shade(setup, packed, tri_id, bary, model), tri_id >= 0


# --- OpenGL, optional ------------------------------------------------------------------------


def gl_oracle_module() -> types.ModuleType | None:
    """The OpenGL oracle (bench.gl_oracle) when moderngl is installed (the `bench` extra) and
    an OpenGL 4.5 context can be made here, else None: the sweep then has no GL column."""
    try:
        importlib.import_module("moderngl")
    except Exception:
        return None
    ok, _ = gl_oracle.available()
    return gl_oracle if ok else None


def gl_difference(oracle, setup: pipeline.FrameSetup, model: ShadingModel,
                  frame: np.ndarray, covered: np.ndarray) -> dict | None:
    """Our frame against OpenGL on the same triangles (None for models GL does not know)."""
    if model.name not in oracle.MODELS:
        return None
    rgb, mask = oracle.render_gl(setup.items, setup.view, setup.proj, setup.eye, setup.lights,
                                 setup.background, setup.width, setup.height, model.name)
    return oracle.compare(frame, covered, rgb, mask)
