"""The ambient occlusion trade-off of `termphong bench`: error against milliseconds.

The scene is the one case with a closed form, a sphere resting on a plane (`analytic_ao`):
raytraced is measured against the formula, ssao against raytraced converged at the same radius.
The errors and rings are defined in docs/ambient-occlusion.md.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np

from termphong.occlusion import Occlusion, OcclusionInput, get_method, occlude
from termphong.renderer import pipeline
from termphong.scene import Camera, Light, MaterialSpec, Scene, SceneObject
from termphong.scene.materials import Material
from termphong.scene.model import AmbientOcclusion
from termphong.shading.registry import get_shader

SPHERE = 1.0  # R, world units
ELEVATION = 55.0  # degrees above the plane the camera looks down from
DISTANCE = 9.0  # camera to contact point, in R
SEGMENTS = (64, 128)  # the sphere's tessellation: its AO is within ~1e-3 of the true sphere's
FLOOR = 40.0  # the plane's side, in R: far beyond any ray's reach
FORMULA_RADIUS = 4.0  # reaches the sphere from every ring point (the farthest hit is < 3.6 R)
RING_WIDTH = 0.1
RING_FIRST, RING_LAST = 1.05, 3.0  # the rings' span, in R
RINGS = np.arange(RING_FIRST, RING_LAST - 1e-9, RING_WIDTH)
"""Inner edges of the rings (in R) over which mean AO is compared with the formula."""
REFERENCE_SAMPLES = 32  # raytraced reference: this many rays a call, to the method's goal


def analytic_ao(r: np.ndarray, sphere: float = SPHERE) -> np.ndarray:
    """AO on the plane at distance r from the contact point of a sphere of radius `sphere`,
    for a radius that reaches the sphere: 1 - (R/D)^3, D = sqrt(r^2 + R^2)."""
    return 1.0 - (sphere / np.hypot(r, sphere)) ** 3


def sphere_on_plane(method: str = "off", radius: float = FORMULA_RADIUS, samples: int = 16,
                    sphere: float = SPHERE, elevation: float = ELEVATION,
                    distance: float = DISTANCE) -> Scene:
    """The analytic case as a scene: the sphere rests on y = 0 at the origin, seen from
    `elevation` degrees above the plane at `distance` R (no lamp cube)."""
    a = np.radians(elevation)
    eye = (0.0, sphere * distance * np.sin(a), sphere * distance * np.cos(a))
    grey = MaterialSpec("custom", custom=Material((0.5,) * 3, (0.5,) * 3, (0.0,) * 3, 0.1))
    return Scene(
        title="sphere on a plane",
        camera=Camera(position=eye, target=(0.0, 0.0, 0.0), far=100.0 * sphere),
        lights=[Light(position=(3.0 * sphere, 8.0 * sphere, 4.0 * sphere), lamp=0.0)],
        objects=[SceneObject(name="sphere", mesh="sphere", position=(0.0, sphere, 0.0),
                             scale=(2.0 * sphere,) * 3, segments=SEGMENTS, material=grey),
                 SceneObject(name="floor", mesh="plane", scale=(FLOOR * sphere, 1.0,
                                                                 FLOOR * sphere),
                             material=grey)],
        ambient_occlusion=AmbientOcclusion(method, radius, samples))


def surfaces(scene: Scene, width: int, height: int) -> OcclusionInput:
    """What an occlusion method sees of the scene's first frame."""
    setup = pipeline.prepare(scene, width, height, get_shader("phong"))
    packed = pipeline.pack(setup.items)
    depth, tri_id, bary = pipeline.rasterize(setup, packed)
    return pipeline.occlusion_input(setup, packed, depth, tri_id, bary)


def plane_distance(frame: OcclusionInput, sphere: float = SPHERE) -> np.ndarray:
    """(h, w): distance from the contact point in R on pixels showing the plane, else NaN."""
    p = frame.position
    on_plane = frame.covered & (np.abs(p[..., 1]) < 1e-6 * sphere) & (frame.normal[..., 1] > 0.99)
    return np.where(on_plane, np.hypot(p[..., 0], p[..., 2]) / sphere, np.nan)


def ring_masks(r: np.ndarray) -> list[np.ndarray]:
    """One mask per ring of `RINGS` (pixels whose plane distance falls in it)."""
    with np.errstate(invalid="ignore"):
        return [(r >= lo) & (r < lo + RING_WIDTH) for lo in RINGS]


def ring_errors(term: np.ndarray, r: np.ndarray, sphere: float = SPHERE) -> np.ndarray:
    """|mean AO - mean formula| over each ring (NaN for a ring no pixel shows)."""
    out = []
    for m in ring_masks(r):
        out.append(abs(float(term[m].mean() - analytic_ao(r[m]).mean())) if m.any()
                   else np.nan)
    return np.array(out)


def formula_error(term: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """(mean |error| per pixel, largest ring error) against the formula over the rings."""
    with np.errstate(invalid="ignore"):
        m = (r >= RING_FIRST) & (r < RING_LAST)
    per_pixel = float(np.abs(term[m] - analytic_ao(r[m])).mean())
    return per_pixel, float(np.nanmax(ring_errors(term, r)))


def method_occlusion(method: str, radius: float, samples: int) -> Occlusion:
    """A fresh `Occlusion` of the named method (state empty)."""
    found = get_method(method)
    if found is None:
        raise ValueError("method 'off' has no occlusion to measure")
    return Occlusion(found, AmbientOcclusion(method, radius, samples))


def one_frame(frame: OcclusionInput, ao: Occlusion) -> np.ndarray:
    """One call's AO term from scratch: a converging method's sums are reset (its "key",
    the documented state entry, is dropped) while what it keeps across frames (a BVH) stays."""
    ao.state.pop("key", None)
    return occlude(frame, ao)


def timed(frame: OcclusionInput, ao: Occlusion, repeats: int,
          warm_up: bool = True) -> tuple[float, np.ndarray]:
    """(median ms of `repeats` calls of `one_frame`, after a warm-up call if asked, the last
    term)."""
    if warm_up:
        one_frame(frame, ao)
    times, term = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        term = one_frame(frame, ao)
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), term


def converged(frame: OcclusionInput, radius: float,
              samples: int = REFERENCE_SAMPLES) -> tuple[float, np.ndarray, int]:
    """(ms, term, rays per pixel): raytraced accumulated to its goal (the reference)."""
    ao = method_occlusion("raytraced", radius, samples)
    one_frame(frame, ao)  # builds the tree outside the timing
    ao.state.pop("key", None)
    t0 = time.perf_counter()
    term = pipeline.converge(frame, ao)
    return (time.perf_counter() - t0) * 1e3, term, int(ao.samples_done)


@dataclass(frozen=True)
class AOPlan:
    """What the AO part of a bench run sweeps."""

    size: tuple[int, int]
    samples: tuple[int, ...]
    radii: tuple[float, ...]  # ssao against raytraced at each of these
    repeats: int  # timed calls per configuration (median)
    reference_samples: int = REFERENCE_SAMPLES  # rays per call of the converged reference


AO_QUICK = AOPlan(size=(120, 72), samples=(4, 16, 64), radii=(FORMULA_RADIUS,), repeats=1,
                  reference_samples=16)
AO_FULL = AOPlan(size=(200, 120), samples=(4, 8, 16, 32, 64), radii=(0.5, 1.0, 2.0, 4.0),
                 repeats=5)


@dataclass
class AORow:
    """One measured AO configuration (one line of ao_results.csv)."""

    method: str
    against: str  # "formula" or "raytraced" (converged, same radius)
    radius: float
    samples: int  # per pixel and call; for a converged row, the rays per pixel in all
    accumulated: bool  # raytraced summed to its goal (ms: the whole accumulation)
    width: int
    height: int
    ms: float
    err_mean: float
    ring_max: float


def run(plan: AOPlan, progress=None) -> list[AORow]:
    """Measure `plan`: raytraced against the formula, then ssao against converged raytraced
    per radius. `progress(label)` hears of each row."""
    w, h = plan.size
    rows: list[AORow] = []

    def add(row: AORow) -> None:
        rows.append(row)
        if progress is not None:
            progress(f"{row.method} r={row.radius:g} n={row.samples}")

    frame = surfaces(sphere_on_plane(), w, h)
    r = plane_distance(frame)
    tracer = method_occlusion("raytraced", FORMULA_RADIUS, plan.samples[0])
    for i, n in enumerate(plan.samples):
        tracer.settings = AmbientOcclusion("raytraced", FORMULA_RADIUS, n)
        ms, term = timed(frame, tracer, plan.repeats, warm_up=i == 0)
        add(AORow("raytraced", "formula", FORMULA_RADIUS, n, False, w, h, ms,
                  *formula_error(term, r)))
    references: dict[float, np.ndarray] = {}
    for radius in sorted({*plan.radii, FORMULA_RADIUS}):
        ms, term, rays = converged(frame, radius, plan.reference_samples)
        references[radius] = term
        if radius == FORMULA_RADIUS:
            add(AORow("raytraced", "formula", radius, rays, True, w, h, ms,
                      *formula_error(term, r)))
    ring_pixels = np.isfinite(r)
    with np.errstate(invalid="ignore"):
        ring_pixels &= (r >= RING_FIRST) & (r < RING_LAST)
    for radius in plan.radii:
        ref = references[radius]
        for n in plan.samples:
            ms, term = timed(frame, method_occlusion("ssao", radius, n), plan.repeats)
            ring = np.nanmax([abs(float(term[m].mean() - ref[m].mean()))
                              for m in ring_masks(r) if m.any()])
            add(AORow("ssao", "raytraced", radius, n, False, w, h, ms,
                      float(np.abs(term - ref)[ring_pixels].mean()), float(ring)))
        if radius == FORMULA_RADIUS:  # and ssao against the formula itself, for the goal
            ms, term = timed(frame, method_occlusion("ssao", radius, 16), plan.repeats)
            add(AORow("ssao", "formula", radius, 16, False, w, h, ms,
                      *formula_error(term, r)))
    return rows


def summary(rows: list[AORow]) -> str:
    """The printed table of the AO part."""
    head = (f"{'AO method':<10} {'against':>9} {'radius':>6} {'samples':>7} {'size':>8} "
            f"{'ms':>9} {'err mean':>9} {'ring max':>9}")
    lines = [head, "-" * len(head)]
    for r in rows:
        n = f"{r.samples}{'*' if r.accumulated else ''}"
        lines.append(f"{r.method:<10} {r.against:>9} {r.radius:>6g} {n:>7} "
                     f"{f'{r.width}x{r.height}':>8} {r.ms:>9.2f} {r.err_mean:>9.4f} "
                     f"{r.ring_max:>9.4f}")
    lines.append("(* raytraced accumulated to its goal: samples = rays per pixel in all, ms = "
                 "the whole accumulation; err mean per pixel, ring max = worst ring's mean, "
                 "rings 0.1 R wide from 1.05 R to 3 R)")
    return "\n".join(lines)
