"""Shared fixtures. Compiled kernels are shared across the whole session (numba's first
compile is slow), so tests warm each shading model once through `shaders`."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import termphong
from termphong.mesh import Mesh, load_file, store
from termphong.mesh.load import MESH_STORE
from termphong.mesh.textures import Texture

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / "tests" / "meshes"  # shipped copies; tests/meshes/README.md says whose
DOCS = ROOT / "docs"
SCENES = termphong.scene.scenes_dir()
BUILTIN = ("flat", "gouraud", "phong", "blinn")


def mesh_file(name: str) -> Path:
    """A test mesh shipped in tests/meshes: a missing one is an error, never a skip."""
    path = MESHES / name
    if not path.is_file():
        raise FileNotFoundError(f"{path}: test mesh missing (tests/meshes/README.md lists them)")
    return path


def without_mipmaps(texture: Texture) -> Texture:
    """Level 0 alone: sampling is then bilinear at every size (for comparisons)."""
    return Texture(texture.name, texture.levels[:1])


def from_the_store(path: Path, smooth: bool = True) -> Mesh:
    """`load_file(path, smooth)` again, shown to come from the content store: the stored
    positions are moved by one first, and the file is touched (same bytes, so the same entry)
    so that the loader's memory misses. The mesh returned has the moved positions."""
    entry = MESH_STORE.entry(path, smooth)
    with np.load(entry) as data:
        arrays = dict(data)
    arrays["positions"] = arrays["positions"] + 1.0
    store.write(entry, arrays)
    info = path.stat()
    os.utime(path, ns=(info.st_atime_ns, info.st_mtime_ns + 1_000_000))
    mesh = load_file(path, smooth)
    np.testing.assert_array_equal(mesh.positions, arrays["positions"])  # not parsed again
    return mesh


@pytest.fixture(scope="session")
def seed_scene():
    return termphong.load_scene(SCENES / "seed.toml")


@pytest.fixture(scope="session")
def still_seed(tmp_path_factory):
    """(path, scene): the seed with nothing moving (test_ssh_viewer.still_scene), saved and
    loaded back, for the pixel tests in a pty (every frame is the same `render`)."""
    from test_ssh_viewer import require_viewer, still_scene, warm_kernels

    require_viewer()
    warm_kernels()
    path = still_scene(tmp_path_factory.mktemp("still"))
    return path, termphong.load_scene(path)


@pytest.fixture(scope="session")
def warm_shaders():
    """Render a tiny frame with every built-in model once, so later tests time nothing cold."""
    scene = termphong.load_scene(SCENES / "seed.toml")
    for name in BUILTIN:
        termphong.render(scene, 8, 6, shader=name)
    return BUILTIN


@pytest.fixture(autouse=True)
def plugin_discovery_kept():
    """What a test does to the discovered plugins (a model it broke on purpose moves to the
    broken list; fake distributions come and go) is undone after it: a later test's viewer
    would otherwise open with a warning about a plugin it never installed."""
    from termphong.shading.registry import SHADERS

    with SHADERS.kept():
        yield
