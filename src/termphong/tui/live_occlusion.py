"""Ambient occlusion in the live view: which `Occlusion` each part of the view uses for a
frame. A method's state lives across frames (samples accumulate, a BVH is kept), and the
converging reference is too slow to start afresh while the view moves: a moving view shows
the screen-space stand-in, and a still one refines the method itself, step by step.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from termphong.occlusion import Occlusion, OcclusionFailed, get_method
from termphong.scene import SceneError
from termphong.scene.model import AmbientOcclusion

STAND_IN = "ssao"  # what a moving view shows for a converging method
# Rays a still view's refinement step may trace (the state's "ray_budget"): a short step, so
# a key or an edit never waits behind a batch. At 960x640 that is one ray per pixel a frame;
# at 80x48 the whole batch.
FRAME_RAYS = 1 << 19


@dataclass
class LiveOcclusion:
    """One view part's ambient occlusion, kept from frame to frame (render thread only): one
    per part of the view (one, or two in compare mode), its `Occlusion` rebuilt only when
    the scene's method, radius or samples change.

    Moving means playing while something spins (the geometry changes: a BVH would be rebuilt
    every frame), and the first frame after the camera or the view's size changed. A moving
    frame of a converging method (raytraced) gets `STAND_IN` with the same radius and samples
    and no state; once the view is still the method itself runs, its samples accumulating
    frame after frame until its goal (`Occlusion.samples_goal`), at most FRAME_RAYS rays a
    frame: the goal and the picture are export's, reached in more, shorter steps.

    A method that raises (or returns anything but the frame's AO) is a plugin's fault, not
    the shader's: the part is drawn without AO from then on, and `error` carries the line
    (OcclusionFailed's) for the app to tell once.
    """

    settings: AmbientOcclusion | None = None  # what `own` was made for
    own: Occlusion | None = None  # the scene's method; None when "off" (or unknown)
    stand_in: Occlusion | None = None  # made on first need
    last: Occlusion | None = None  # the one the last frame used
    error: str | None = None  # why the scene's method is not drawn (it failed)
    still: bool = False  # whether the last frame's view was still

    def pick(self, settings: AmbientOcclusion, still: bool, cheap: bool = False
             ) -> Occlusion | None:
        """The Occlusion for the next frame; the kept one while `settings` are unchanged.
        `still`: the view is not moving (samples may accumulate from this frame on);
        `cheap`: this one frame should cost little (the stand-in for a converging method)."""
        if settings != self.settings:
            self.settings = dataclasses.replace(settings)  # the scene copy may be edited later
            try:
                method = get_method(settings.method)
            except SceneError:  # an unknown method draws nothing (the app says so, once)
                method = None
            self.own = None if method is None else Occlusion(
                method, self.settings, state={"ray_budget": FRAME_RAYS})
            self.stand_in, self.error = None, None
        self.still, self.last = still, self.own
        if self.own is not None and self.own.method.converges and (cheap or not still):
            self.last = self._stand_in() or self.own
        return self.last

    def _stand_in(self) -> Occlusion | None:
        if self.stand_in is None and self.settings is not None:
            try:
                method = get_method(STAND_IN)
            except SceneError:  # no ssao plugin here: the method itself, a batch a frame
                return None
            if method is not None:
                self.stand_in = Occlusion(method, self.settings)
        return self.stand_in

    def failed(self, error: OcclusionFailed) -> None:
        """The last frame's method failed: draw without AO until the settings change."""
        self.own = self.stand_in = self.last = None
        self.error = str(error)

    @property
    def refining(self) -> bool:
        """Whether a still view's converging method has yet to meet its goal: the last
        frame showed the stand-in, or fewer samples than the goal."""
        own = self.own
        if own is None or not own.method.converges or not self.still:
            return False
        if self.last is not own:
            return True
        done, goal = self.progress or (0, 0)
        return self.progress is not None and done < goal

    @property
    def progress(self) -> tuple[int, int] | None:
        """(samples done, goal) per pixel of the last frame, for a converging method."""
        ao = self.last
        if ao is None or ao.samples_done is None or ao.samples_goal is None:
            return None
        return ao.samples_done, ao.samples_goal


def status(parts: list[LiveOcclusion]) -> str:
    """The status bar's AO entry for a frame: "" when off, else "AO ssao",
    "AO raytraced 128/256 spp" or "AO raytraced: ssao while moving"."""
    if parts and parts[0].error:
        return "AO failed (drawn without)"
    if not parts or parts[0].own is None:
        return ""
    name = parts[0].own.method.name
    if parts[0].last is not parts[0].own:
        return f"AO {name}: {parts[0].last.method.name if parts[0].last else '?'} while moving"
    shown = [p.progress for p in parts if p.progress is not None]
    if not shown:
        return f"AO {name}"
    done, goal = min(d for d, _ in shown), max(g for _, g in shown)
    return f"AO {name} {min(done, goal)}/{goal} spp"
