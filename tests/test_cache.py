"""Where compiled kernels are cached: never beside the (possibly read-only) package."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import termphong

PROBE = "import os, termphong; print(os.environ['NUMBA_CACHE_DIR'])"


def cache_dir(env: dict[str, str]) -> Path:
    clean = {k: v for k, v in __import__("os").environ.items()
             if k not in ("NUMBA_CACHE_DIR", "TERMPHONG_CACHE_DIR", "XDG_CACHE_HOME")}
    out = subprocess.run([sys.executable, "-c", PROBE], env={**clean, **env},
                         capture_output=True, text=True, check=True)
    return Path(out.stdout.strip())


def test_cache_goes_to_the_user_cache_dir(tmp_path):
    folder = cache_dir({"XDG_CACHE_HOME": str(tmp_path)})
    assert folder.parent == tmp_path / "termphong" and folder.name.startswith("numba-")
    assert Path(termphong.__file__).parent not in folder.parents


def test_unwritable_cache_dir_falls_back_to_a_temporary_one(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    folder = cache_dir({"XDG_CACHE_HOME": str(blocker / "cache")})
    assert folder.is_dir() and blocker not in folder.parents


def test_a_users_numba_cache_dir_wins(tmp_path):
    assert cache_dir({"NUMBA_CACHE_DIR": str(tmp_path)}) == tmp_path


def test_the_cache_name_covers_the_kernels_of_every_layer():
    """The folder is named after every jitted module, wherever it lives in the package: numba
    checks only a function's own file, so a helper edited in another package must change it."""
    from termphong.util import cache

    names = {p.relative_to(cache.PACKAGE).as_posix() for p in cache.numba_sources()}
    assert {"renderer/raster.py", "renderer/shade_kernels.py", "shading/lighting.py",
            "occlusion/bvh.py", "util/threads.py"} <= names
    jitted = {p.relative_to(cache.PACKAGE).as_posix() for p in cache.PACKAGE.rglob("*.py")
              if "@njit" in p.read_text(encoding="utf-8")}
    assert jitted <= names
