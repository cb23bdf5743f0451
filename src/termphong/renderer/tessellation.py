"""How finely to tessellate a procedural sphere, and which level of detail of a mesh file to
draw (`lod_level`): no finer than the view and the shader need. Called every frame, so it is
closed form: the coarsest UV sphere whose outline is within half a pixel and whose predicted
shading error (a fit to `termphong bench`) is under what the frame can show. The criteria and
the fit: docs/speed-accuracy.md, `segments = "auto"`.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from termphong.shading import ShadingModel, Stage, expect_model

MIN_AUTO_RINGS = 8  # the coarsest sphere auto picks
MAX_AUTO_RINGS = 256  # the finest (sectors up to 2 * MAX_AUTO_RINGS; a scene may ask for more)
SECTORS_PER_RING = 2
SILHOUETTE_PX = 0.5

# mean error = intensity * C / rings**P (see module docstring; bench scene intensity 0.95).
ERROR_FIT: dict[Stage, tuple[float, float]] = {
    Stage.FACE: (0.34, 1.0),
    Stage.VERTEX: (2.8, 2.0),
    Stage.PIXEL: (0.58, 2.0),
}
FIT_INTENSITY = 0.95  # max channel of kd * Ld + ks * Ls in the scene the fit was measured on
# Mean |colour step| between neighbouring pixels of the true image, times the projected radius
# in px (i.e. per radian of surface): measured 0.17-0.28 over exponents 8-2048; the low end.
TRUE_GRADIENT = 0.17
DISPLAY_STEP = 1.0 / 255.0

LADDER = tuple(sorted({int(round(8 * 2 ** (k / 4))) for k in range(21)}))  # 8, 10, ... 256


def projected_radius_px(scene, obj, height: int) -> float:
    """Radius of the object's bounding sphere on screen, in pixels (at its centre's depth)."""
    cam = scene.camera
    radius = 0.5 * float(max(obj.scale))
    dist = float(np.linalg.norm(np.asarray(obj.position) - np.asarray(cam.position)))
    if dist <= radius:
        return float(height)  # the camera is inside or touching it: treat as full screen
    focal = 0.5 * height / math.tan(math.radians(cam.fov) / 2.0)
    return focal * radius / math.sqrt(dist * dist - radius * radius)


def shading_threshold(radius_px: float) -> float:
    """The mean interior error allowed for a sphere `radius_px` pixels in radius."""
    return max(0.5 * DISPLAY_STEP, 0.5 * TRUE_GRADIENT / max(radius_px, 1.0))


def _intensity(scene, obj) -> float:
    """Max channel of sum over lights of kd * Ld + ks * Ls (what the tessellation can get wrong).
    In plain floats: numpy on three-element rows cost more than the sum, every frame."""
    try:
        m = obj.material.resolve()
        kd, ks = m.diffuse, m.specular
        varying = [sum(li.diffuse[c] * kd[c] + li.specular[c] * ks[c] for li in scene.lights)
                   for c in range(3)]
    except Exception:  # an incomplete material while the panel edits it: assume the fit's
        return FIT_INTENSITY
    return float(max(abs(v) for v in varying)) if scene.lights else 0.0


def silhouette_sectors(radius_px: float) -> int:
    """Fewest sides whose inscribed polygon stays within SILHOUETTE_PX of the circle."""
    if radius_px <= SILHOUETTE_PX:
        return 3
    return math.ceil(math.pi / math.acos(1.0 - SILHOUETTE_PX / radius_px))


def shading_rings(stage: Stage, intensity: float, threshold: float) -> int:
    """Fewest rings whose predicted mean error is under `threshold`."""
    c, p = ERROR_FIT[stage]
    if intensity <= 0.0:
        return 1
    return math.ceil((intensity / FIT_INTENSITY * c / threshold) ** (1.0 / p))


def _on_ladder(rings: int) -> int:
    i = bisect.bisect_left(LADDER, rings)
    return LADDER[min(i, len(LADDER) - 1)]


def auto_segments(scene, obj, width: int, height: int,
                  model: ShadingModel) -> tuple[int, int]:
    """Coarsest (rings, sectors) meeting the silhouette and shading criteria (module docstring)
    for the `model` that will draw the frame."""
    r = projected_radius_px(scene, obj, height)
    rings = max(math.ceil(silhouette_sectors(r) / SECTORS_PER_RING),
                shading_rings(expect_model(model).stage, _intensity(scene, obj),
                              shading_threshold(r)))
    rings = _on_ladder(min(max(rings, MIN_AUTO_RINGS), MAX_AUTO_RINGS))
    return rings, SECTORS_PER_RING * rings


# ------------------------------------------------------------------------------------------
# Mesh files: which level of their detail chain (termphong.mesh.lod) to draw.

LOD_PX = 0.5  # a level may move the surface by at most this many pixels on screen
# A spinning object may be drawn as coarse as about one front-facing triangle per pixel it
# covers: its triangles, seen face on, this many pixels in area (a front-facing triangle is
# foreshortened by 1/2 on average). Finer, most triangles hold no pixel centre at all.
SPINNING_TRIANGLE_PX = 2.0
# ... and its surface may move this far: the error is the 99% quantile over the whole
# surface, bumps included, a bound the outline does not reach (1.1M-triangle bunny at
# 200x120: the level at 2.6x the 0.5-px level's error changes 0.08% of the covered pixels'
# coverage, against the 1% allowed).
SPINNING_LOD_PX = 1.5
# Mean colour error on interior pixels per unit of a level's normal error (lod.Deviation),
# per unit of intensity (as _intensity): measured 0.21-0.27 on the bunny's levels with flat
# (facet error), Gouraud, Phong and Blinn (normal error), pearl, 200x120 and 640x480; the top.
NORMAL_GAIN = 0.3


def _nearest_and_focal(scene, obj, centre: np.ndarray, radius: float, height: int,
                       pixel_aspect: float) -> tuple[float, float, float]:
    """(world distance to the object's nearest point, its world radius, the focal length in
    pixels in the finer of the two pixel directions; `pixel_aspect` is width / height)."""
    cam = scene.camera
    size = float(max(obj.scale))
    reach = size * (math.hypot(*centre) + radius)  # the spin cannot carry it further
    dist = math.dist(obj.position, cam.position)
    focal = 0.5 * height / math.tan(math.radians(cam.fov) / 2.0) * max(1.0, 1.0 / pixel_aspect)
    return dist - reach, size * radius, focal


def lod_level(scene, obj, chain, width: int, height: int, model: ShadingModel,
              pixel_aspect: float = 1.0, playing: bool = False, motion: bool = False):
    """The level of `chain` to draw `obj` with: `lod = "full"` the file's own mesh; a triangle
    count the coarsest level with at least that many; "auto" the coarsest level that

    1. moves the surface by at most LOD_PX pixels (its geometric error projected at the
       object's nearest point), and
    2. changes the shading by less than the sphere's criterion allows (`shading_threshold`
       at the object's projected radius): predicted as NORMAL_GAIN * intensity * the level's
       normal error (its facet error for flat shading).

    While the object spins (`playing` and a spin) or the view is in `motion` (the camera, a
    light or the size changing from frame to frame), a level also passes with about one
    front-facing triangle per pixel the object covers (a mean triangle area on screen of at
    most SPINNING_TRIANGLE_PX) and its surface within SPINNING_LOD_PX, whatever its shading
    (so spinning never draws more than still).

    The shading criterion is what keeps a scan's bumps: their normals change the colour of
    pixels at any size, so a still bumpy mesh is simplified far less than its outline alone
    would allow; a 1.1M-triangle scan in a 200x120 view keeps all of it (~50 triangles per
    pixel: most hold no pixel centre, and the frame changes by 1.4/255 under a 0.05 degree
    turn). Spinning, such a frame changes far more from one frame to the next than the
    coarser level changes it (docs/scene-format.md gives the figures), so the view keeps
    its frame rate; paused or still, the next frame is drawn from the accurate level."""
    levels = chain.levels
    if obj.lod == "full" or len(levels) == 1:
        return levels[0].mesh
    if isinstance(obj.lod, int):
        return [lv for lv in levels if lv.mesh.triangles >= obj.lod or lv is levels[0]][-1].mesh
    nearest, world_radius, focal = _nearest_and_focal(scene, obj, chain.centre, chain.radius,
                                                      height, pixel_aspect)
    if nearest <= scene.camera.near:
        return levels[0].mesh  # the camera is at or inside it
    px_per_unit = focal * float(max(obj.scale)) / nearest
    radius_px = focal * world_radius / (nearest + world_radius)  # at the centre's depth
    allowed = shading_threshold(radius_px) / (NORMAL_GAIN * max(_intensity(scene, obj), 1e-9))
    face = expect_model(model).stage == Stage.FACE
    spinning = motion or (playing and obj.spin != 0.0)
    # the surface's area in square pixels, at the centre's depth
    area_px = chain.area * (radius_px / max(chain.radius, 1e-300)) ** 2
    chosen = levels[0]
    for level in levels[1:]:
        moved = level.error * px_per_unit
        still = moved <= LOD_PX and (level.facet_error if face else level.normal_error) <= allowed
        if not (still or (spinning and moved <= SPINNING_LOD_PX
                          and area_px / level.mesh.triangles <= SPINNING_TRIANGLE_PX)):
            break
        chosen = level
    return chosen.mesh
