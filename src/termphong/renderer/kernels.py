"""Shading passes: one per (illuminate, stage), compiled by numba and cached across runs.

numba never caches a kernel that takes a plugin's function as an argument, so the template
`shade_kernels.py` is copied per plugin `illuminate`, its marked import pointing at the plugin,
and numba caches the copy like any module; the copy's name hashes the template, the plugin's
source and numba's version, so an edited plugin gets fresh machine code, not stale code.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import inspect
import os
import re
import sys
import threading
import types
from collections.abc import Callable, Iterator
from pathlib import Path

import numba
import numpy as np
from numba.core.errors import NumbaError

try:  # numba's key of an argument's type, computed in C; not a public name, hence the fallback
    from numba._dispatcher import compute_fingerprint as _numba_fingerprint
except ImportError:  # pragma: no cover - a numba without it: `_layout` does the same, slower
    _numba_fingerprint = None

from termphong.renderer import raster, surfaces, texturing
from termphong.renderer.frame import (
    FrameSetup,
    Packed,
    ShadingFrame,
    albedo_inputs,
    shading_frame,
)
from termphong.shading import ShadingModel, Stage, expect_model, lighting
from termphong.shading.registry import (
    PluginError,
    ShaderCompileError,
    ShaderError,
    ShaderHung,
    report_broken,
)
from termphong.util import borrow, hang, threads
from termphong.util.files import atomic_write

TEMPLATE = Path(__file__).with_name("shade_kernels.py")
# What the template calls besides the plugin: part of the generated module's hash, since numba's
# cache checks only the module's own file (a changed helper would leave stale machine code).
HELPERS = tuple(Path(module.__file__) for module in (texturing, borrow, surfaces, lighting))
# A frame to check a pass on: (setup, packed, triangle ids, barycentrics), as `shade` takes.
Probe = tuple[FrameSetup, Packed, np.ndarray, np.ndarray]
LIT_PIXEL = 64  # a lit pixel costs about this many background ones (Phong, three lights)
# The template's plugin import, exactly; generation replaces this line and nothing else.
MARKER = "from termphong.shading import phong_lighting as illuminate  # @plugin-import"


class TemplateError(RuntimeError):
    """The template lost its plugin-import marker: a fault of termphong's own."""


def kernel_source(template: str, plugin_import: str) -> str:
    """`template` with its marked plugin import replaced by `plugin_import`.

    Fails loudly when the marker is not there exactly once: a silent no-op would compile
    every plugin as the template's own Phong lighting."""
    found = template.count(MARKER)
    if found != 1:
        raise TemplateError(f"{TEMPLATE.name} must hold the plugin-import line {MARKER!r} "
                            f"exactly once, found it {found} times")
    return template.replace(MARKER, plugin_import)


class Shading:
    """One frame's shading after `ShadingPass.begin`: `rows(y0, y1, tri_id, bary)` colours
    frame rows y0..y1-1 of `out` from the visibility buffer's same rows; bands on different
    threads write different rows. Run the bands inside `timed()`: a plugin's kernel may hang."""

    def __init__(self, out: np.ndarray, rows: Callable[..., None], owner: ShadingPass) -> None:
        self.out = out
        self.rows = rows
        self.timed = owner._timed


class ShadingPass:
    """One `illuminate` at one stage: the generated kernels, checked once, called per frame.

    A plugin's kernel may never return, and a numba loop can be neither interrupted nor killed:
    so every call of a plugin kernel is recorded for its thread (`util.hang`), compiling apart,
    and whoever waits on a thread that runs one can give up on it (`mark_hung`) and let it spin.
    """

    def __init__(self, model: ShadingModel) -> None:
        self.model = model  # the first model seen with this (illuminate, stage): named in reports
        self.illuminate = model.illuminate
        self.stage = model.stage
        self.checked = False
        self._broken: PluginError | None = None
        self._lock = threading.Lock()  # this pass's state only: no other shader waits on it
        self._checking = False
        self._settled = threading.Event()  # set once a check has ended, or the pass is broken

    @property
    def module(self) -> types.ModuleType:
        """The generated module (shared by every stage of the same `illuminate`)."""
        return generated_module(self.illuminate, self.model.name)

    @property
    def broken(self) -> PluginError | None:
        return self._broken

    def shade(self, setup: FrameSetup, packed: Packed, tri_id: np.ndarray, bary: np.ndarray,
              albedo: np.ndarray | None = None) -> np.ndarray:
        """Colour a visibility buffer (pipeline.rasterize's triangle ids and barycentrics):
        float32 (height, width, 3). `albedo`, float32 (height, width, 3) if given,
        is filled with each pixel's albedo (ones where nothing is textured or coloured).
        Rows are shared out in bands of about equal lighting work."""
        shading = self.begin(setup, packed, albedo)
        h = setup.height
        n = threads.count()
        bands = threads.bands(setup.width, h, n)
        if bands > 1 and self.stage is Stage.PIXEL:  # the lit pixels cost, the background hardly
            cuts = threads.balanced(raster.coverage(tri_id, 8, 16) * LIT_PIXEL + setup.width,
                                    bands)
        else:
            cuts = np.array([threads.bounds(h, bands, b)[0] for b in range(bands)] + [h])
        with shading.timed():
            threads.run(lambda b: shading.rows(cuts[b], cuts[b + 1], tri_id, bary),
                        len(cuts) - 1, n)
        return shading.out

    def begin(self, setup: FrameSetup, packed: Packed,
              albedo: np.ndarray | None = None) -> Shading:
        """One frame's shading, up to its pixels: the kernels compiled (or found so), the
        per-vertex or per-face colours lit (on the thread pool), the output allocated. What
        is left, `Shading.rows`, reads the visibility buffer one band of rows at a time, so
        the pipeline can shade each band right after filling it, while it is in cache."""
        self._raise_if_broken()
        module = self.module
        try:
            if packed.surface is None:
                shading = self._begin(module, setup, packed)
                if albedo is not None:
                    albedo.fill(1.0)
            else:
                shading = self._begin_textured(module, setup, packed, albedo)
        except NumbaError as exc:
            text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc)).strip()
            self._broken = report_broken(self.model, f"{type(exc).__name__}: {first_line(text)}",
                                         detail=text)
            self._settled.set()
            raise ShaderCompileError(self._broken) from None
        self.checked = True  # it compiled: a warm-up need not check it again
        return shading

    def mark_hung(self, seconds: float) -> PluginError:
        """Give up on this pass: a frame of it ran `seconds` without coming back. Later frames
        fail at once (ShaderHung) instead of losing another thread."""
        with self._lock:
            if self._broken is None:
                self._broken = report_broken(
                    self.model, f"no frame came back within {seconds:.3g} s (its thread "
                    "spins on until termphong exits)", stage="hang")
            self._settled.set()
            return self._broken

    def _raise_if_broken(self) -> None:
        broken = self._broken
        if broken is None:
            return
        report_broken(self.model, broken.error, broken.stage, broken.detail)  # listed again
        raise (ShaderHung if broken.stage == "hang" else ShaderCompileError)(broken)

    def check(self, probe: Callable[[], Probe]) -> None:
        """Compile (or load from numba's cache) this pass by shading the frame `probe` makes
        through `shade` (warmup.compile_check), so a plugin numba cannot compile fails here
        (`ShaderCompileError`), by name, instead of deep in a frame. A second caller waits for
        the first one's check, and is let go (ShaderHung) when the pass is given up on."""
        if self.checked:
            return
        self._raise_if_broken()
        with self._lock:
            mine, self._checking = not self._checking, True
        if not mine:  # another thread checks it: wait for its verdict, not its lock
            while not self._settled.wait(0.1) and self._checking:
                pass
            self._raise_if_broken()
            return
        try:
            frame = probe()
            _ = self.module  # a lost template marker or an unwritable cache is ours: raise it
            try:
                self.shade(*frame)
            except ShaderError:
                raise
            except Exception:  # it compiled, then raised: the real frame reports that, not this
                pass
            self.checked = True
        finally:
            with self._lock:
                self._checking = False
            if self.checked or self._broken is not None:
                self._settled.set()

    def _begin(self, k: types.ModuleType, setup: FrameSetup, packed: Packed) -> Shading:
        """`begin` for a plain frame. Kernels are compiled for the arguments' types (the
        visibility buffer's stand-ins, `_VISIBILITY_TYPES`): the bands are slices of those
        types, so they find them compiled."""
        h, w = setup.height, setup.width
        out = np.empty((h, w, 3), dtype=np.float32)
        frame = shading_frame(setup, packed)
        if self.stage is Stage.PIXEL:
            self._compile(k.shade_pixels, frame, *_VISIBILITY_TYPES, out)

            def pixels(y0: int, y1: int, tri_id, bary) -> None:
                k.shade_pixels(frame, tri_id[y0:y1], bary[y0:y1], out[y0:y1])

            return Shading(out, pixels, self)
        (colours,) = self._colour(k, frame)
        if self.stage is Stage.VERTEX:
            def resolve(y0: int, y1: int, tri_id, bary) -> None:
                raster.resolve_vertices(tri_id[y0:y1], bary[y0:y1], packed.faces, colours,
                                        setup.background, out[y0:y1])
        else:
            def resolve(y0: int, y1: int, tri_id, bary) -> None:
                raster.resolve_faces(tri_id[y0:y1], colours, setup.background, out[y0:y1])
        return Shading(out, resolve, self)

    def _begin_textured(self, k: types.ModuleType, setup: FrameSetup, packed: Packed,
                        albedo: np.ndarray | None) -> Shading:
        """`begin` for a frame with textures or vertex colours (frame.Surface): the albedo
        multiplies ambient + diffuse and the specular is added after, at every stage."""
        h, w = setup.height, setup.width
        out = np.empty((h, w, 3), dtype=np.float32)
        if albedo is None:
            albedo = np.empty((h, w, 3), dtype=np.float32)
        sf = packed.surface
        lit = shading_frame(setup, packed, sf.lit_materials)
        tex = albedo_inputs(setup, packed)
        if self.stage is Stage.PIXEL:
            def args(y0: int, y1: int, tri_id, bary) -> tuple:
                return (lit, sf.spec_materials, tex, tri_id[y0:y1], bary[y0:y1], y0, out[y0:y1],
                        albedo[y0:y1])

            self._compile(k.shade_pixels_textured, *args(0, h, *_VISIBILITY_TYPES))
            return Shading(out, lambda *band: k.shade_pixels_textured(*args(*band)), self)
        per_vertex = self.stage is Stage.VERTEX
        diffuse, specular = self._colour(
            k, lit, lit._replace(materials=sf.spec_materials, unlit=sf.spec_unlit))

        def resolve(y0: int, y1: int, tri_id, bary) -> None:
            texturing.resolve(tri_id[y0:y1], bary[y0:y1], y0, packed.faces, packed.face_obj,
                              diffuse, specular, per_vertex, *tex, setup.background,
                              out[y0:y1], albedo[y0:y1])

        return Shading(out, resolve, self)

    def _colour(self, k: types.ModuleType, *frames: ShadingFrame) -> list[np.ndarray]:
        """Stage.VERTEX or FACE: each frame lit per vertex or per face, (count, 3) colours,
        in pieces on the thread pool (the frames differ in their materials only)."""
        per_vertex = self.stage is Stage.VERTEX
        kernel = k.shade_vertices if per_vertex else k.shade_faces
        count = len(frames[0].positions if per_vertex else frames[0].faces)
        colours = [np.empty((count, 3)) for _ in frames]
        self._compile(kernel, frames[0], 0, count, colours[0])  # the others' types are its own
        n = threads.count()
        parts = threads.pieces(count, threads.MIN_FACES, n)

        def piece(i: int) -> None:
            a, b = threads.bounds(count, parts, i)
            for frame, into in zip(frames, colours, strict=True):
                kernel(frame, a, b, into)

        with self._timed():
            threads.run(piece, parts, n)
        return colours

    @staticmethod
    def _compile(kernel, *args) -> None:
        """Compile `kernel` for these arguments, or find it compiled: a compile may take a
        minute, a run that long is a hung plugin, so compiling is never timed. (Only a missing
        specialisation is compiled: `compile` takes numba's global compiler lock, which a
        frame must not wait on while another plugin compiles.) The bands the threads run are
        slices of these arrays, of the same types, so they find it compiled. Arguments seen
        before are known by their fingerprint alone (`_fingerprint`): numba's own typing of
        a frame's arrays took longer than a small frame's shading, on the one thread."""
        key = (kernel, _fingerprint(args))
        if key in _compiled:
            return
        signature = tuple(kernel.typeof_pyval(a) for a in args)
        if signature not in kernel.overloads:
            kernel.compile(signature)
        _compiled.add(key)

    def _timed(self) -> contextlib.AbstractContextManager:
        """Record the plugin's kernels as running on the calling thread (`util.hang`), however
        many threads share the work: a band stuck on a helper thread holds the caller too."""
        return hang.inside(self, self.mark_hung)


def _fingerprint(args: tuple) -> object:
    """What numba's types of `args` depend on, cheaply: numba's own fingerprint of them (in C:
    what its dispatcher keys types on), else each one's layout."""
    if _numba_fingerprint is not None:
        with contextlib.suppress(NotImplementedError, TypeError, ValueError):
            return _numba_fingerprint(args)
    return tuple(map(_layout, args))


def _layout(a) -> tuple:
    """An argument's dtype, dimensions, contiguity, alignment and writability if it is an
    array; a tuple's fields' layouts; anything else's type."""
    if isinstance(a, np.ndarray):
        f = a.flags
        return (a.dtype, a.ndim, f.c_contiguous, f.f_contiguous, f.aligned, f.writeable)
    if isinstance(a, tuple):
        return (type(a), *map(_layout, a))
    return (type(a),)


_compiled: set[tuple] = set()  # (kernel, argument fingerprint) found compiled
# Stand-ins of the visibility buffer's types (triangle ids, barycentrics) for compiling a pass
# before the frame is rasterized: what numba compiles for depends on types, not sizes.
_VISIBILITY_TYPES = (np.full((1, 1), -1, np.int32), np.zeros((1, 1, 2)))


def first_line(text: str) -> str:
    """The line of a numba error that says what is wrong: not its "Failed in ... pipeline"
    heading (the rest goes in PluginError.detail)."""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    useful = [line for line in lines if not re.match(r"Failed in .* pipeline", line)]
    line = (useful or lines or [""])[0]
    return line if len(line) <= 200 else line[:199] + "…"


# The registry lock guards the dicts only; it is never held while generating or compiling.
_registry_lock = threading.Lock()
_passes: dict[tuple[Callable, Stage], ShadingPass] = {}
_modules: dict[Callable, _Generated] = {}


class _Generated:
    """One `illuminate`'s generated module, made once under its own lock."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.module: types.ModuleType | None = None


def pass_for(model: ShadingModel) -> ShadingPass:
    """The shading pass of `model`: one per (illuminate, stage), for this process."""
    key = (expect_model(model).illuminate, model.stage)
    with _registry_lock:
        found = _passes.get(key)
        if found is None:
            found = _passes[key] = ShadingPass(model)
        return found


def passes() -> list[ShadingPass]:
    """Every shading pass made so far (`.checked` says which were compile-checked)."""
    with _registry_lock:
        return list(_passes.values())


@contextlib.contextmanager
def fresh_passes() -> Iterator[None]:
    """Inside, no pass or generated module made before is found: each is made (from the
    TEMPLATE of the moment) and checked again; after, those made inside are forgotten. For
    tests: numba's cache stays, so a check costs a load, not a compile."""
    global _passes, _modules
    with _registry_lock:
        saved, _passes, _modules = (_passes, _modules), {}, {}
    try:
        yield
    finally:
        with _registry_lock:
            _passes, _modules = saved


def kernel_dir() -> Path:
    return Path(os.environ["NUMBA_CACHE_DIR"]) / "kernels"


def generated_module(illuminate: Callable, label: str) -> types.ModuleType:
    """The shade_kernels module compiled against `illuminate` (lazily, once per process)."""
    with _registry_lock:
        slot = _modules.setdefault(illuminate, _Generated())
    with slot.lock:
        if slot.module is None:
            slot.module = _generate(illuminate, label)
        return slot.module


def _import_path(func) -> tuple[str, str] | None:
    """(module, name) by which `func` can be imported again, or None."""
    py = getattr(func, "py_func", func)
    module, name = getattr(py, "__module__", None), getattr(py, "__name__", None)
    if not module or not name or module == "__main__":
        return None
    try:
        mod = sys.modules.get(module) or importlib.import_module(module)
    except Exception:
        return None
    return (module, name) if getattr(mod, name, None) is func else None


def _plugin_source(func) -> str:
    py = getattr(func, "py_func", func)
    try:
        return inspect.getsource(inspect.getmodule(py))
    except (OSError, TypeError):
        return repr(py)


def _generate(illuminate: Callable, label: str) -> types.ModuleType:
    template = TEMPLATE.read_text(encoding="utf-8")
    where = _import_path(illuminate)
    if where is None:  # defined somewhere we cannot import again: compile uncached
        source = kernel_source(template, "").replace("cache=True", "cache=False")
        mod = types.ModuleType(f"termphong_shade_{_safe(label)}")
        mod.__dict__["illuminate"] = illuminate
        exec(compile(source, f"<termphong shade kernels for {label}>", "exec"), mod.__dict__)
        return mod
    source = kernel_source(template, f"from {where[0]} import {where[1]} as illuminate")
    digest = hashlib.sha256(
        "\0".join([source, _plugin_source(illuminate), numba.__version__,
                   *(p.read_text(encoding="utf-8") for p in HELPERS)]).encode()
    ).hexdigest()[:16]
    name = f"termphong_shade_{_safe(where[0] + '_' + where[1])}_{digest}"
    path = _write_once(name, source)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)[-60:]


def _write_once(name: str, source: str) -> Path:
    """Write the generated module atomically; concurrent starts write identical bytes."""
    folder = kernel_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.py"
    if path.exists() and path.read_text(encoding="utf-8") == source:
        return path
    return atomic_write(path, lambda f: f.write(source.encode("utf-8")))
