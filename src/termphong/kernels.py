"""Compiled shading passes per plugin, cached by numba across runs.

`shade_kernels.py` is copied once per plugin into the cache directory with its import line
pointing at the plugin's `illuminate`; numba then caches that copy like any module. The copy's
name carries a hash of the template, the plugin's source and numba's version, so an edited
plugin gets a fresh copy instead of stale machine code.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import re
import sys
import threading
import types
from pathlib import Path

import numba
import numpy as np

from termphong.image import atomic_write
from termphong.shading import ShadingModel, Stage

TEMPLATE = Path(__file__).with_name("shade_kernels.py")
MARKER = "from termphong.shading import phong_lighting as illuminate  # @plugin-import"

_loaded: dict[int, types.ModuleType] = {}
_checked: set[int] = set()
_lock = threading.RLock()  # the viewer warms kernels in one thread while another renders


def kernel_dir() -> Path:
    return Path(os.environ["NUMBA_CACHE_DIR"]) / "kernels"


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


def _source_digest(func) -> str:
    py = getattr(func, "py_func", func)
    try:
        src = inspect.getsource(inspect.getmodule(py))
    except (OSError, TypeError):
        src = repr(py)
    return src


def module_for(model: ShadingModel) -> types.ModuleType:
    """The shading-pass module compiled against `model.illuminate` (lazily, once per process)."""
    with _lock:
        return _module_for(model)


def _module_for(model: ShadingModel) -> types.ModuleType:
    key = id(model.illuminate)
    if key in _loaded:
        return _loaded[key]
    template = TEMPLATE.read_text(encoding="utf-8")
    where = _import_path(model.illuminate)
    if where is None:  # defined somewhere we cannot import again: compile uncached
        source = template.replace(MARKER, "").replace("cache=True", "cache=False")
        mod = types.ModuleType(f"termphong_shade_{model.name}")
        mod.__dict__["illuminate"] = model.illuminate
        exec(compile(source, f"<termphong shade kernels for {model.name}>", "exec"), mod.__dict__)
    else:
        source = template.replace(MARKER, f"from {where[0]} import {where[1]} as illuminate")
        digest = hashlib.sha256(
            "\0".join([source, _source_digest(model.illuminate), numba.__version__]).encode()
        ).hexdigest()[:16]
        name = f"termphong_shade_{_safe(where[0] + '_' + where[1])}_{digest}"
        path = _write_once(name, source)
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    _loaded[key] = mod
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


def compile_check(model: ShadingModel) -> None:
    """Compile `model`'s shading pass on a one-pixel input, with exactly the argument types
    the pipeline passes (so the real frame reuses it); a plugin numba cannot compile is
    reported by name as broken (`ShaderCompileError`) instead of failing deep in a frame."""
    with _lock:
        _compile_check(model)


def _compile_check(model: ShadingModel) -> None:
    key = id(model.illuminate)
    if key in _checked:
        return
    from numba.core.errors import NumbaError

    from termphong.plugins import ShaderCompileError, report_broken

    f64, i32 = np.float64, np.int32
    tri = np.zeros((1, 1), i32)
    bary = np.full((1, 1, 2), 1.0 / 3.0)
    p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    n = np.array([[0.0, 0.0, 1.0]] * 3)
    faces = np.array([[0, 1, 2]], i32)
    one = np.zeros(1, i32)
    vobj = np.zeros(3, i32)
    eye = np.array([0.0, 0.0, 5.0])
    materials = np.full((1, 10), 0.5, f64)
    unlit = np.zeros((1, 4))
    lights = np.array([[0.0, 0.0, 5.0] + [1.0] * 9])
    try:
        mod = module_for(model)
        if model.stage is Stage.PIXEL:
            mod.shade_pixels(tri, bary, p, n, faces, one, n[:1].copy(), eye, materials, unlit,
                             lights, np.zeros(3), np.empty((1, 1, 3), np.float32))
        elif model.stage is Stage.VERTEX:
            mod.shade_vertices(p, n, vobj, eye, materials, unlit, lights, np.empty((3, 3)))
        else:
            mod.shade_faces(p, faces, one, n[:1].copy(), eye, materials, unlit, lights,
                            np.empty((1, 3)))
    except NumbaError as exc:
        text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc)).strip()
        raise ShaderCompileError(report_broken(model, f"{type(exc).__name__}: {text}")) from None
    except Exception:  # it compiled, then raised: the real frame reports that, not this check
        pass
    _checked.add(key)
