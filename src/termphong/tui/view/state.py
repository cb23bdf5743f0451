"""What the render thread is handed and what it hands back: an immutable `ViewState` in, one
`Frame` out. The app gives the thread a private copy of the scene after every edit, so the
thread never sees a half-edited one, and the frame says which state it was drawn from.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

from textual.strip import Strip

from termphong.renderer.compose import Composition
from termphong.renderer.overlay import Overlays
from termphong.scene import Scene
from termphong.shading import ShadingModel
from termphong.terminal.presenters import HALFBLOCKS


@dataclass(frozen=True)
class Clock:
    """Scene time: `base` at monotonic `wall`, advancing only while playing."""

    base: float = 0.0
    wall: float = 0.0
    playing: bool = True

    def now(self) -> float:
        return self.base + (time.monotonic() - self.wall if self.playing else 0.0)

    def set_playing(self, playing: bool) -> Clock:
        return Clock(self.now(), time.monotonic(), playing)


@dataclass(frozen=True)
class ViewState:
    """One immutable request: never mutate `scene` after submitting it."""

    scene: Scene
    shaders: tuple[ShadingModel, ...]  # one, or two in compare mode (left, right)
    clock: Clock
    cells: tuple[int, int]  # (columns, rows)
    pixel_aspect: float = 1.0  # on-screen width / height of one half-block pixel
    version: int = 0
    resolution: tuple[int, int] | None = None  # pixel presenters: the render size
    presenter: str = HALFBLOCKS
    ao_only: bool = False  # show the ambient occlusion term alone, as grey
    motion: bool = False  # set by the render thread: drawn by the motion rule (coarser)
    term: str | None = None  # one term of the equation alone (renderer/terms.py)
    light: int | None = None  # only this light's share (an index into scene.lights)
    overlays: Overlays = Overlays()  # wireframe, normals, the probe's vectors
    cull: bool = False  # back-face culling

    @property
    def pixels(self) -> tuple[int, int]:
        return self.resolution or (self.cells[0], 2 * self.cells[1])

    @cached_property
    def composition(self) -> Composition:
        """The frame this state asks for, as the renderer's compose draws it."""
        return Composition(self.scene, self.shaders, self.pixels, self.pixel_aspect,
                           self.clock.playing, self.ao_only, self.motion, self.term,
                           self.light, self.overlays, self.cull)

    @property
    def moving(self) -> bool:
        """Whether scene time changes the picture; a still scene is rendered once per edit."""
        return self.composition.moving

    @property
    def still(self) -> bool:
        """Nothing changes with time: a converging AO method may accumulate samples."""
        return self.composition.still


@dataclass
class Frame:
    """A finished frame (or the failure of one), as the UI takes it from the slot."""

    state: ViewState
    time: float
    strips: list[Strip] = field(default_factory=list)
    changed: set[int] = field(default_factory=set)
    render_ms: float = 0.0
    encode_ms: float = 0.0
    triangles: int = 0
    file_triangles: int = 0  # in the scene's mesh files at full detail (pipeline.file_triangles)
    failure: tuple[int, str] | None = None  # (index of the failing shader, message)
    graphics: str | None = None  # pixel presenters: the escapes to write (None: unchanged)
    ao_status: str = ""  # the status bar's AO entry: "AO raytraced 128/256 spp"
    ao_progress: tuple[int, int] | None = None  # (samples done, goal) of a converging method
    ao_error: str | None = None  # the AO plugin failed: why (the app tells it once)
    unsettled: bool = False  # a still view drawn while edits came: its settled frame is owed
