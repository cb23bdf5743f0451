"""The one mesh file loader (termphong.mesh.load_file): its checks, its repairs and its cache."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from termphong.mesh import MeshError, load_file

QUAD = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_obj_keeps_its_own_normals(tmp_path: Path) -> None:
    """trimesh.load would recompute them; the file's (here tilted) normals are what is drawn."""
    tilt = np.array([0.0, 0.6, 0.8])
    text = QUAD + "vn 0 0.6 0.8\n" + "f 1//1 2//1 3//1\nf 1//1 3//1 4//1\n"
    mesh = load_file(write(tmp_path, "tilted.obj", text))
    assert mesh.triangles == 2
    assert np.allclose(mesh.normals, tilt)


def test_smooth_false_gives_one_normal_per_face(tmp_path: Path) -> None:
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\n"
    mesh = load_file(write(tmp_path, "corner.obj", text), smooth=False)
    assert mesh.positions.shape == (6, 3) and mesh.faces.tolist() == [[0, 1, 2], [3, 4, 5]]
    assert np.allclose(mesh.normals[:3], [0, 0, -1]) and np.allclose(mesh.normals[3:], [0, -1, 0])


def test_degenerate_triangles_are_dropped(tmp_path: Path) -> None:
    text = QUAD + "v 2 0 0\nf 1 2 3\nf 1 2 5\nf 1 1 3\n"  # a line and a repeated corner
    mesh = load_file(write(tmp_path, "sliver.obj", text))
    assert mesh.faces.tolist() == [[0, 1, 2]]
    assert np.isfinite(mesh.normals).all()
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0)


def test_zero_normals_are_repaired(tmp_path: Path) -> None:
    text = QUAD + "vn 0 0 0\nvn 0 0 1\nf 1//1 2//2 3//2\nf 1//1 3//2 4//2\n"
    mesh = load_file(write(tmp_path, "zero.obj", text))
    assert np.allclose(mesh.normals, [0, 0, 1])  # the zero one borrows its face's normal


@pytest.mark.parametrize("name, text, reason", [
    ("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 inf 0\nv 0 1 0\nf 1 2 5\nf 1 3 4\n",
     "2 vertices have NaN or infinite coordinates"),
    ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "the mesh has no faces"),
    ("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
     "every triangle is degenerate (zero area)"),
])
def test_unusable_meshes(tmp_path: Path, name: str, text: str, reason: str) -> None:
    path = write(tmp_path, name, text)
    with pytest.raises(MeshError) as info:
        load_file(path)
    assert info.value.reason == reason and str(info.value) == f"{path}: {reason}"


def test_unreadable_files_are_one_line(tmp_path: Path) -> None:
    with pytest.raises(MeshError, match="no such mesh file"):
        load_file(tmp_path / "nope.obj")
    with pytest.raises(MeshError, match="not a mesh file"):
        load_file(tmp_path)
    bad = tmp_path / "corrupt.ply"
    bad.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 99\nend_header\n\x01")
    with pytest.raises(MeshError) as info:
        load_file(bad)
    assert str(info.value).startswith(f"{bad}: ") and "\n" not in str(info.value)


def test_cached_until_the_file_changes(tmp_path: Path) -> None:
    path = write(tmp_path, "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    first = load_file(path)
    assert load_file(str(path)) is first  # the scene loader and the renderer share it
    path.write_text("v 0 0 0\nv 2 0 0\nv 0 2 0\nf 1 2 3\n")
    os.utime(path, ns=(0, os.stat(path).st_mtime_ns + 1_000_000))
    again = load_file(path)
    assert again is not first and again.positions.max() == 2.0
