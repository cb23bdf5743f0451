"""Shared fixtures. Compiled kernels are shared across the whole session (numba's first
compile is slow), so tests warm each shading model once through `shaders`."""

from __future__ import annotations

from pathlib import Path

import pytest

import termphong

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
MESHES = SHARED / "meshes"
SCENES = termphong.scene.scenes_dir()
BUILTIN = ("flat", "gouraud", "phong", "blinn")


def shared_mesh(name: str) -> Path:
    path = MESHES / name
    if not path.exists():
        pytest.skip(f"{path} is not here (../shared/meshes ships beside the checkout)")
    return path


@pytest.fixture(scope="session")
def seed_scene():
    return termphong.load_scene(SCENES / "seed.toml")


@pytest.fixture(scope="session")
def warm_shaders():
    """Render a tiny frame with every built-in model once, so later tests time nothing cold."""
    scene = termphong.load_scene(SCENES / "seed.toml")
    for name in BUILTIN:
        termphong.render(scene, 8, 6, shader=name)
    return BUILTIN
