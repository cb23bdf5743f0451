"""A detail chain in the content store: one entry per (file content, smooth) with the coarse
levels only (the file's own mesh is loaded anyway), so a second start reads the chain back in
a fraction of the time building it takes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from termphong.mesh.load import load_file
from termphong.mesh.lod.levels import Chain, Level, build
from termphong.mesh.model import Mesh, check, make
from termphong.mesh.store import Store, read, write

# bump the version when the chain or its error bound changes: old entries are then ignored
CHAIN_STORE = Store("lod", 8)


def to_arrays(chain: Chain) -> dict[str, np.ndarray]:
    """What the entry of `chain` holds: errors, bounding sphere, each coarse level's arrays."""
    arrays: dict[str, np.ndarray] = {
        "errors": np.array([(lv.error, lv.normal_error, lv.facet_error)
                            for lv in chain.levels[1:]]).reshape(-1, 3),
        "sphere": np.array([*chain.centre, chain.radius]),
    }
    for i, lv in enumerate(chain.levels[1:]):
        arrays[f"p{i}"], arrays[f"n{i}"], arrays[f"f{i}"] = (
            lv.mesh.positions, lv.mesh.normals, lv.mesh.faces)
        if lv.mesh.face_material is not None:
            arrays[f"m{i}"] = lv.mesh.face_material
        if lv.mesh.uvs is not None:
            arrays[f"u{i}"] = lv.mesh.uvs
        if lv.mesh.colors is not None:
            arrays[f"c{i}"] = lv.mesh.colors
    return arrays


def from_arrays(data: Mapping[str, np.ndarray], mesh: Mesh) -> Chain:
    """The chain `to_arrays` kept, above the file's own `mesh` (whose materials it shares);
    ValueError when an array is not what the kernels may index blindly (model.check)."""
    errors = np.asarray(data["errors"], dtype=np.float64)
    sphere = np.asarray(data["sphere"], dtype=np.float64)
    if errors.ndim != 2 or errors.shape[1] != 3 or sphere.shape != (4,) \
            or not (np.isfinite(errors).all() and np.isfinite(sphere).all()):
        raise ValueError("stored errors or bounding sphere: bad shape or not finite")
    levels = [Level(mesh)]
    for i, e in enumerate(errors):
        fm = data[f"m{i}"] if mesh.face_material is not None else None
        coarse = check(make(data[f"p{i}"], data[f"n{i}"], data[f"f{i}"], fm, mesh.materials,
                            uvs=data[f"u{i}"] if mesh.uvs is not None else None,
                            colors=data[f"c{i}"] if mesh.colors is not None else None))
        levels.append(Level(coarse, *map(float, e)))
    return Chain(tuple(levels), sphere[:3].copy(), float(sphere[3]))


def load_or_build(path: Path, smooth: bool,
                  progress: Callable[[float], None] | None = None) -> Chain:
    """The chain for the mesh file at `path`: read from the store (`progress` then hears 1.0
    alone), or built (hearing each fraction done) and stored."""
    mesh = load_file(path, smooth)
    entry = CHAIN_STORE.entry(path, smooth)
    chain = read(entry, lambda data: from_arrays(data, mesh))
    if chain is not None:
        if progress is not None:
            progress(1.0)
        return chain
    chain = build(mesh, smooth, progress)
    write(entry, to_arrays(chain))
    return chain
