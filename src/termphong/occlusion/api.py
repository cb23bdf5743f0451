"""Ambient occlusion methods are plugins, found through the `termphong.occlusion` entry points.

A method turns one frame's visible surfaces (`OcclusionInput`) into how open each pixel is, and
the pipeline scales the ambient term by it, for every shading model alike. As with shading
plugins the core holds no list of methods (`METHODS`, a util.registry.Registry, loads them) and
a broken one is reported by name; plugins/README.md gives the `state` a method keeps per view.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from termphong.scene.model import AO_OFF, AmbientOcclusion, SceneError
from termphong.util import hang
from termphong.util.registry import Registry

GROUP = "termphong.occlusion"
# A call may take a hang bound's time again per this many triangles drawn: raytraced builds its
# BVH in the call, which legitimately takes longer on a bigger mesh.
HANG_TRIANGLES = 100_000


@dataclass(frozen=True)
class OcclusionInput:
    """One frame's visible surfaces in world space, and the scene's occluding triangles.

    Arrays are (height, width, ...); `covered` is True where a lit surface shows (not a lamp
    cube, not the background); `position` and `normal` are meaningful only there (zero
    elsewhere). `normal` is the unit normal as Stage.PIXEL shading interpolates it (the face
    normal where the vertex normals cancel). `depth` is the rasterizer's depth buffer (window
    depth in [0, 1] as OpenGL's, 1 where there is nothing). Lamp cubes are neither covered
    nor occluders.
    """

    width: int
    height: int
    covered: np.ndarray  # (h, w) bool
    position: np.ndarray  # (h, w, 3) float64, world
    normal: np.ndarray  # (h, w, 3) float64, world, unit
    depth: np.ndarray  # (h, w) float64
    view: np.ndarray  # (4, 4) world -> camera (camera looks down -z)
    proj: np.ndarray  # (4, 4) camera -> clip
    eye: np.ndarray  # (3,) the camera's world position
    drawn_vertices: np.ndarray  # (n, 3) float64 world: every vertex drawn, lamps' too
    drawn_faces: np.ndarray  # (m, 3) int32 into drawn_vertices: every triangle drawn
    face_occludes: np.ndarray  # (m,) bool: which triangles occlude (not lamp cubes)
    vertex_occludes: np.ndarray  # (n,) bool: which vertices belong to them

    @cached_property
    def vertices(self) -> np.ndarray:
        """(n', 3) float64: the occluders' world vertices (made on first use)."""
        return np.ascontiguousarray(self.drawn_vertices[self.vertex_occludes])

    @cached_property
    def faces(self) -> np.ndarray:
        """(k, 3) int32: the occluding triangles, indices into `vertices`."""
        index = np.cumsum(self.vertex_occludes, dtype=np.int64) - 1
        return np.ascontiguousarray(index[self.drawn_faces[self.face_occludes]],
                                    dtype=np.int32)

    @cached_property
    def geometry_key(self) -> str:
        """A digest of the occluders' world vertices and faces: equal while the geometry is
        unchanged (a spinning lamp cube does not change it), so a method keeps its
        acceleration structure; made on first use, so only methods that ask pay for it."""
        digest = hashlib.blake2b(digest_size=16)
        digest.update(self.vertices.tobytes())
        digest.update(self.faces.tobytes())
        return digest.hexdigest()

    @cached_property
    def camera_key(self) -> bytes:
        """Equal while the camera (view and projection) and frame size are unchanged."""
        return (np.ascontiguousarray(self.view).tobytes() + np.ascontiguousarray(self.proj)
                .tobytes() + bytes(f"{self.width}x{self.height}", "ascii"))


# occlusion(frame, settings, state) -> (height, width) float32 in [0, 1], 1 = fully open
Occlude = Callable[[OcclusionInput, AmbientOcclusion, dict], np.ndarray]


@dataclass(frozen=True)
class OcclusionMethod:
    """An ambient occlusion plugin: what `termphong.occlusion` entry points name."""

    name: str
    title: str
    occlusion: Occlude
    converges: bool = False  # repeated calls on an unchanged frame refine the answer
    order: int = 100  # sort key for listings (built-ins: 10, 20)
    description: str = ""
    distribution: str = ""  # filled in by discovery: which package provided it


@dataclass(frozen=True)
class OcclusionPluginError:
    """One broken occlusion plugin; `str()` is one line."""

    name: str
    distribution: str
    error: str

    def __str__(self) -> str:
        return f"occlusion plugin {self.name!r} ({self.distribution}) failed to load: {self.error}"


class UnknownOcclusion(SceneError, LookupError):
    """No working occlusion method of that name (a broken plugin's report says why)."""


class OcclusionFailed(RuntimeError):
    """A method that raised, or returned something other than its (h, w) term: one line
    naming the plugin (its traceback is the exception's __cause__)."""


def _check_method(value: str, method: object) -> None:
    if not isinstance(method, OcclusionMethod):
        raise TypeError(f"{value} is a {type(method).__name__}, not an OcclusionMethod")
    if not callable(method.occlusion):
        raise TypeError("occlusion must be a function")
    if method.name == AO_OFF:
        raise ValueError(f'"{AO_OFF}" is reserved: it means no occlusion')


METHODS: Registry[OcclusionMethod, OcclusionPluginError] = Registry(
    GROUP, _check_method, "method", OcclusionPluginError, UnknownOcclusion,
    "ambient occlusion method")


def discover(refresh: bool = False
             ) -> tuple[dict[str, OcclusionMethod], list[OcclusionPluginError]]:
    """Load every entry point once (util.registry, as shading plugins are); methods ordered by
    (order, name)."""
    return METHODS.discover(refresh)


def methods() -> list[OcclusionMethod]:
    """The discovered occlusion methods, in listing order ("off" is not one of them)."""
    return list(discover()[0].values())


def names() -> list[str]:
    """Every value `[ambient_occlusion] method` may take here: "off", then the plugins'."""
    return [AO_OFF, *discover()[0]]


def get_method(name: str) -> OcclusionMethod | None:
    """The one resolver of a method name, called at the edges (CLI, viewer, `render()`):
    None for "off", else the plugin; UnknownOcclusion (a SceneError) names the known ones."""
    if not isinstance(name, str):
        raise TypeError(f"an occlusion method name is a str, not {type(name).__name__}")
    if name == AO_OFF:
        return None
    return METHODS.get(name, also=(AO_OFF,))


@dataclass
class Occlusion:
    """A method with its settings and the per-view state it keeps across frames: what the
    pipeline is handed to occlude a frame. Keep one per view and reuse it frame after frame
    (a converging method accumulates in `state`); `term` is the last frame's AO, (h, w)."""

    method: OcclusionMethod
    settings: AmbientOcclusion
    state: dict = field(default_factory=dict)
    term: np.ndarray | None = None

    @property
    def samples_done(self) -> int | None:
        """Samples per pixel accumulated so far, for a converging method; else None."""
        return self.state.get("samples_done") if self.method.converges else None

    @property
    def samples_goal(self) -> int | None:
        """Samples per pixel at which a converging method's estimate meets its goal."""
        return self.state.get("samples_goal") if self.method.converges else None


_hung: dict[str, str] = {}  # method name -> the line saying it was given up on


def _who(method: OcclusionMethod) -> str:
    return f"occlusion plugin {method.name!r} ({method.distribution or '?'})"


def mark_hung(method: OcclusionMethod, seconds: float) -> str:
    """Give up on `method`: a call ran `seconds` without coming back. Later calls fail at once
    (OcclusionFailed with the returned line) instead of losing another thread."""
    return _hung.setdefault(method.name, f"{_who(method)} hung: no answer within "
                            f"{seconds:.3g} s (its thread spins on until termphong exits)")


def occlude(frame: OcclusionInput, ao: Occlusion) -> np.ndarray:
    """Call the method and check what it returns: (h, w) float32 in [0, 1], 1 where nothing
    is covered. A plugin that raises, returns anything else or was given up on as hung
    (`mark_hung`) fails in one line (OcclusionFailed) that names it."""
    who = _who(ao.method)
    if ao.method.name in _hung:
        raise OcclusionFailed(_hung[ao.method.name])
    # recorded for the viewer's hang watch: a call may never return, as a kernel may not
    allowance = 1.0 + len(frame.drawn_faces) / HANG_TRIANGLES
    try:
        with hang.inside(ao.method, functools.partial(mark_hung, ao.method), allowance):
            term = ao.method.occlusion(frame, ao.settings, ao.state)
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        raise OcclusionFailed(f"{who} failed: {type(exc).__name__}: {exc}") from exc
    shape = (frame.height, frame.width)
    if not isinstance(term, np.ndarray) or term.shape != shape:
        found = getattr(term, "shape", type(term).__name__)
        raise OcclusionFailed(f"{who} returned {found}, not an array of shape {shape}")
    term = np.nan_to_num(term.astype(np.float32, copy=False), nan=1.0)  # a copy: ours
    np.clip(term, 0.0, 1.0, out=term)  # in place: frame-sized temporaries cost page faults
    np.putmask(term, ~frame.covered, np.float32(1.0))
    ao.term = term
    return term
