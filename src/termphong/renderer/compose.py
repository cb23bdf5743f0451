"""A view's frame: one shader, or two side by side with a divider column (compare mode), each
part an ordinary render of the scene at its own width. The viewer's live frames and its
exports are both made here, below the viewer, so what the view shows and what an export
writes are one computation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, partial
from typing import Protocol

import numpy as np

from termphong.occlusion import Occlusion, OcclusionFailed
from termphong.renderer import overlay, pipeline, terms
from termphong.renderer.culling import cull_back_faces
from termphong.renderer.frame import FrameSetup
from termphong.renderer.image import to_rgb8
from termphong.renderer.overlay import Overlays
from termphong.scene import Scene
from termphong.scene.model import AmbientOcclusion
from termphong.shading import ShadingModel

DIVIDER = np.array([24, 24, 24], dtype=np.uint8)  # the column between compare halves


@dataclass(frozen=True)
class Composition:
    """What one frame of a view is made of; never mutate `scene` once it is in one."""

    scene: Scene
    shaders: tuple[ShadingModel, ...]  # one, or two in compare mode (left, right)
    pixels: tuple[int, int]  # (width, height) of the whole frame
    pixel_aspect: float = 1.0  # on-screen width / height of one pixel
    playing: bool = False  # scene time runs: a spinning mesh may be drawn at a coarser level
    ao_only: bool = False  # the ambient occlusion term alone, as grey
    motion: bool = False  # the view changes from frame to frame: mesh files drawn coarser
    term: str | None = None  # one term of the equation alone (renderer/terms.py); None: all
    light: int | None = None  # only this light's share; None: every light
    overlays: Overlays = Overlays()  # wireframe, normals, the probe's vectors (overlay.py)
    cull: bool = False  # back-face culling (culling.py)

    @cached_property
    def moving(self) -> bool:
        """Whether scene time changes the picture; a still scene is rendered once per edit."""
        return pipeline.animated(self.scene)

    @property
    def still(self) -> bool:
        """Nothing changes with time: a converging AO method may accumulate samples."""
        return not (self.playing and self.moving)

    def coarser_in_motion(self) -> bool:
        """Whether `motion` draws some part coarser than a still view would."""
        _, height = self.pixels
        return any(pipeline.coarser_in_motion(self.scene, max(width, 1), height, model,
                                              self.pixel_aspect)
                   for model, width in self.halves())

    def part_at(self, x: int) -> tuple[int, ShadingModel, int, int]:
        """The part under column `x` of the frame: (index, shader, its width, `x` within it);
        the divider column counts as the right part's first."""
        (left, lw), *right = self.halves()
        if not right or x < lw:
            return 0, left, lw, x
        model, width = right[0]
        return 1, model, width, max(x - lw - 1, 0)

    def halves(self) -> list[tuple[ShadingModel, int]]:
        """(shader, pixel width) of each part, left to right; compare leaves a divider column."""
        width = self.pixels[0]
        if len(self.shaders) == 1:
            return [(self.shaders[0], width)]
        left = (width - 1) // 2
        return [(self.shaders[0], left), (self.shaders[1], width - 1 - left)]


def export_size(composition: Composition) -> tuple[int, int]:
    """The view's own size in square pixels: what the view shows, as a PNG."""
    width, height = composition.pixels
    return width, max(1, round(height / composition.pixel_aspect))


def shown_gamma(composition: Composition) -> str:
    """How the frame is encoded: the scene's gamma, or linear for the AO term (a grey level
    of round(255 * AO), the number itself)."""
    return "linear" if composition.ao_only else composition.scene.gamma


def render_part(scene: Scene, width: int, height: int, model: ShadingModel, t: float,
                pixel_aspect: float = 1.0, lod_wait: bool = True,
                playing: bool = False, *, motion: bool = False,
                term: str | None = None, light: int | None = None, cull: bool = False,
                ao: Occlusion | None = None, ao_only: bool = False,
                converged: bool = False, progress: pipeline.Progress | None = None
                ) -> tuple[np.ndarray, int]:
    """The float frame of one part and its triangle count; = termphong.render when square
    (and, with `lod_wait=False`, once the mesh files' detail chains are built) and still
    (`playing`: scene time runs, a spinning mesh may be drawn at a coarser level; `motion`:
    the view moves, any mesh may). With `ao`
    the ambient term is occluded (refined to the method's goal when `converged`); `ao_only`
    gives the AO term itself as a grey frame (all white without `ao`), to be shown linear;
    `term` and `light` one term of the equation, of one light (renderer/terms.py)."""
    frame, setup = _part(scene, width, height, model, t, pixel_aspect, lod_wait, playing,
                         motion=motion, term=term, light=light, cull=cull, ao=ao,
                         ao_only=ao_only, converged=converged, progress=progress)
    return frame, setup.triangles


def _part(scene: Scene, width: int, height: int, model: ShadingModel, t: float,
          pixel_aspect: float, lod_wait: bool, playing: bool, *, motion: bool,
          term: str | None, light: int | None, cull: bool, ao: Occlusion | None,
          ao_only: bool, converged: bool = False, progress: pipeline.Progress | None = None
          ) -> tuple[np.ndarray, FrameSetup]:
    """render_part's frame, and the part's setup before any term was taken out of it (what
    the overlays draw on)."""
    setup = part_setup(scene, width, height, model, t, pixel_aspect, lod_wait, playing,
                       motion=motion, cull=cull)
    if not ao_only:
        drawn = terms.only(setup, term, light) if term is not None or light is not None \
            else setup
        return pipeline.render_setup(drawn, model, ao, converged, progress), setup
    if ao is None:
        occluded = np.ones((height, width), np.float32)
    else:
        occluded = pipeline.occlusion_setup(setup, ao, converged, progress)
    return np.repeat(occluded[..., None], 3, axis=2), setup


def part_setup(scene: Scene, width: int, height: int, model: ShadingModel, t: float,
               pixel_aspect: float = 1.0, lod_wait: bool = True, playing: bool = False, *,
               motion: bool = False, cull: bool = False) -> FrameSetup:
    """What one part draws (pipeline.prepare), its back faces culled when asked."""
    setup = pipeline.prepare(scene, width, height, model, t, pixel_aspect, lod_wait, playing,
                             motion)
    return cull_back_faces(setup) if cull else setup


def overlaid(composition: Composition, rgb8: np.ndarray, t: float) -> np.ndarray:
    """A one-shader composition's 8-bit frame (render()'s, to_rgb8'd) with its overlays."""
    c = composition
    setup = part_setup(c.scene, c.pixels[0], c.pixels[1], c.shaders[0], t, c.pixel_aspect,
                       False, c.playing, motion=c.motion, cull=c.cull)
    return _overlaid(c, rgb8, 0, c.shaders[0], setup)


def _overlaid(c: Composition, rgb8: np.ndarray, index: int, model: ShadingModel,
              setup: FrameSetup) -> np.ndarray:
    """Part `index`'s 8-bit frame of `setup` with the composition's overlays drawn in (a
    copy); the probe's vectors only in the part it is pinned on."""
    probe = None
    if c.overlays.probe is not None:
        x, y = c.overlays.probe
        part, _, width, local = c.part_at(x)
        if part == index and 0 <= local < width and 0 <= y < setup.height:
            probe = (local, y)
    rgb8 = rgb8.copy()
    overlay.draw(rgb8, setup, c.overlays, model, probe)
    return rgb8


class ShaderFailed(Exception):
    """A part's shader raised, or returned colours that are not finite; `index` says which."""

    def __init__(self, index: int, message: str) -> None:
        super().__init__(message)
        self.index = index


class PartOcclusion(Protocol):
    """What a live view keeps for one part's ambient occlusion across frames (the viewer's
    `LiveOcclusion`): the Occlusion for the next frame, and word that it failed."""

    def pick(self, settings: AmbientOcclusion, still: bool, cheap: bool = False
             ) -> Occlusion | None: ...

    def failed(self, error: OcclusionFailed) -> None: ...


def render_composition(composition: Composition, t: float,
                       occlusions: Sequence[PartOcclusion], cheap: bool = False
                       ) -> tuple[np.ndarray, int]:
    """The whole frame as 8-bit RGB, and its triangles; raises ShaderFailed naming the part
    that broke. `occlusions` holds one per part, kept by the caller across frames; `cheap`: a
    converging AO method shows its stand-in in this frame."""
    c = composition
    halves = c.halves()
    if len(occlusions) < len(halves):
        raise ValueError(f"{len(halves)} parts need as many occlusions, got {len(occlusions)}")
    _, height = c.pixels
    parts: list[np.ndarray] = []
    triangles = 0
    for index, (model, width) in enumerate(halves):
        part = partial(_part, c.scene, max(width, 1), height, model, t, c.pixel_aspect,
                       False, c.playing, motion=c.motion, term=c.term, light=c.light,
                       cull=c.cull, ao_only=c.ao_only)
        try:
            try:
                frame, setup = part(ao=occlusions[index].pick(c.scene.ambient_occlusion,
                                                              c.still, cheap))
            except OcclusionFailed as exc:  # the AO plugin's fault: drawn without it
                occlusions[index].failed(exc)
                frame, setup = part(ao=None)
        except Exception as exc:  # a plugin may raise anything, even while compiling
            raise ShaderFailed(index, f"{type(exc).__name__}: {exc}") from exc
        if not np.isfinite(frame).all():
            raise ShaderFailed(index, "it returned NaN or infinite colours")
        if index:
            parts.append(np.broadcast_to(DIVIDER, (height, 1, 3)))
        rgb8 = to_rgb8(frame, shown_gamma(c))[:, :width]
        parts.append(_overlaid(c, rgb8, index, model, setup) if c.overlays else rgb8)
        triangles = max(triangles, setup.triangles)
    return np.ascontiguousarray(np.concatenate(parts, axis=1)), triangles
