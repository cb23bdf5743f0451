"""What is drawn over a shaded frame to show how it was made: the triangles, the vertex normals
and the vectors of the equation at a probed point (the report's Figures 2.4 and 2.5).

Drawn into the 8-bit frame after shading, so an export shows them as the view does, and
nothing here touches a frame without overlays. The wireframe is the edges of the triangles
actually drawn (the visibility buffer's own: hidden edges stay hidden, the level of detail and
`segments = "auto"` show); lines are one pixel wide, clipped to the frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from termphong.renderer import pipeline
from termphong.renderer.frame import FrameSetup
from termphong.renderer.inspection import explain
from termphong.shading import ShadingModel

WIRE = np.array([255, 255, 255], np.uint8)
WIRE_MIX = 0.5  # the wireframe is blended over the picture: the shading stays readable
NORMALS = np.array([80, 200, 255], np.uint8)
ARROWS = {"N": (255, 80, 200), "R": (255, 220, 0), "H": (255, 220, 0), "V": (0, 220, 220)}
ARROW = 0.1  # an arrow's length, as a share of the scene's size (its objects' extent)
NORMAL = 0.05  # a vertex normal's length, likewise


@dataclass(frozen=True)
class Overlays:
    """Which overlays a frame gets; all off draws nothing (the frame is untouched)."""

    wireframe: bool = False
    normals: bool = False
    probe: tuple[int, int] | None = None  # the vectors at this pixel (x, y)

    def __bool__(self) -> bool:
        return self.wireframe or self.normals or self.probe is not None


def _project(setup: FrameSetup, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (x right, y down, pixel centres at .5) of world points, and whether
    each is in front of the camera."""
    mvp = setup.proj @ setup.view
    clip = np.c_[points, np.ones(len(points))] @ mvp.T
    front = clip[:, 3] > 1e-9
    w = np.where(front, clip[:, 3], 1.0)
    x = (clip[:, 0] / w + 1.0) * 0.5 * setup.width
    y = (1.0 - clip[:, 1] / w) * 0.5 * setup.height
    return np.c_[x, y], front


def line(rgb8: np.ndarray, a, b, colour) -> None:
    """A one-pixel line from a to b (pixel coordinates), clipped to the frame."""
    h, w = rgb8.shape[:2]
    (x0, y0), (x1, y1) = np.floor(a), np.floor(b)
    steps = int(min(max(abs(x1 - x0), abs(y1 - y0)), 4 * (w + h))) + 1
    xs = np.rint(np.linspace(x0, x1, steps)).astype(np.int64)
    ys = np.rint(np.linspace(y0, y1, steps)).astype(np.int64)
    keep = (xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)
    rgb8[ys[keep], xs[keep]] = colour


def arrow(rgb8: np.ndarray, a, b, colour) -> None:
    """A line from a to b with a small head at b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    line(rgb8, a, b, colour)
    d = b - a
    length = float(np.hypot(*d))
    if length < 3.0:
        return
    d /= length
    side = np.array([-d[1], d[0]])
    size = min(3.0, 0.3 * length)
    for s in (1.0, -1.0):
        line(rgb8, b, b - size * d + s * 0.6 * size * side, colour)


def wireframe(rgb8: np.ndarray, tri_id: np.ndarray) -> None:
    """The edges between triangles of the visibility buffer (and the silhouettes), blended."""
    edge = np.zeros(tri_id.shape, bool)
    edge[:, :-1] |= tri_id[:, :-1] != tri_id[:, 1:]
    edge[:-1, :] |= tri_id[:-1, :] != tri_id[1:, :]
    edge &= tri_id >= 0  # drawn on the triangles' own pixels, not the background's
    mixed = rgb8[edge] * (1.0 - WIRE_MIX) + WIRE * WIRE_MIX
    rgb8[edge] = np.rint(mixed).astype(np.uint8)


def scene_size(setup: FrameSetup) -> float:
    """The extent of the lit objects: arrows are this long times ARROW."""
    lit = [i.positions for i in setup.items if i.unlit is None and len(i.positions)]
    if not lit:
        return 1.0
    points = np.concatenate(lit)
    return max(float(np.ptp(points, axis=0).max()), 1e-6)


def vertex_normals(rgb8: np.ndarray, setup: FrameSetup, tri_id: np.ndarray, packed) -> None:
    """Short lines along the vertex normals of the triangles that show."""
    shown = np.unique(tri_id[tri_id >= 0])
    lit = np.array([i.unlit is None for i in setup.items])
    shown = shown[lit[packed.face_obj[shown]]]
    corners = np.unique(packed.faces[shown].ravel())
    if not len(corners):
        return
    p = packed.positions[corners]
    tip = p + NORMAL * scene_size(setup) * packed.normals[corners]
    (a, fa), (b, fb) = _project(setup, p), _project(setup, tip)
    for i in np.nonzero(fa & fb)[0]:
        line(rgb8, a[i], b[i], NORMALS)


def vectors(rgb8: np.ndarray, setup: FrameSetup, report: dict,
            half: bool) -> list[tuple[str, tuple]]:
    """The probe's N, each L (in its light's colour), R (Phong's) or H (`half`: Blinn's) and V
    as arrows from P (`report`: inspection.explain's); returns the legend: (name, colour) of
    each arrow drawn."""
    if "position" not in report:
        return []
    p = np.array(report["position"])
    reach = ARROW * scene_size(setup)
    named = [("N", np.array(report["normal"]), ARROWS["N"])]
    for i, light in enumerate(report["lights"]):
        colour = tuple(int(round(255 * min(max(c, 0.0), 1.0)))
                       for c in setup.lights[i, 6:9])
        named.append((f"L{i + 1}", np.array(light["L"]), colour))
        key = "H" if half else "R"
        named.append((f"{key}{i + 1}", np.array(light[key]), ARROWS[key]))
    named.append(("V", np.array(report["view"]), ARROWS["V"]))
    start, _ = _project(setup, p[None, :])
    legend = []
    for name, direction, colour in named:
        tip, front = _project(setup, (p + reach * direction)[None, :])
        if front[0]:
            arrow(rgb8, start[0], tip[0], colour)
            legend.append((name, colour))
    return legend


def draw(rgb8: np.ndarray, setup: FrameSetup, overlays: Overlays, model: ShadingModel,
         probe: tuple[int, int] | None = None) -> list[tuple[str, tuple]]:
    """Every overlay asked for, into `rgb8` (the part's 8-bit frame of `setup`, which `model`
    drew), the vectors at `probe` (the part's own pixel) if given, from one visibility buffer;
    the legend of the probe's arrows."""
    if not (overlays.wireframe or overlays.normals) and probe is None:
        return []
    packed = pipeline.pack(setup.items)
    _, tri_id, bary = pipeline.rasterize(setup, packed)
    if overlays.wireframe:
        wireframe(rgb8, tri_id)
    if overlays.normals:
        vertex_normals(rgb8, setup, tri_id, packed)
    if probe is None:
        return []
    report = explain(setup, packed, tri_id, bary, model, *probe)
    return vectors(rgb8, setup, report, half=model.name == "blinn")
