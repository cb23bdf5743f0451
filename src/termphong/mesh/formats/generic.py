"""STL, PLY and OFF (and any other type trimesh knows): trimesh's own loader, merged into one
mesh, with a PLY's vertex colours and a material if trimesh found one. Text that trimesh
would decode by guessing (all of an OFF, a PLY's header) is handed over as UTF-8.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import trimesh

from termphong.mesh.formats.common import decode, pbr_material, vertex_colors
from termphong.mesh.model import RawMesh

# Formats whose text (all of an OFF; a PLY's header, up to end_header) trimesh decodes as UTF-8,
# failing or guessing on anything else: given as UTF-8 always (see common.decode).
TEXT_HEADED = {".off": None, ".ply": b"end_header"}


def read(path: Path, data: bytes, max_bytes: int) -> RawMesh:
    """The `data` of the file at `path`, of the type its suffix names. Its normals are computed:
    trimesh 5's load(force="mesh") hands the mesh over through Scene.to_mesh, which drops the
    normals a PLY carries."""
    suffix = path.suffix.lower()
    if suffix in TEXT_HEADED:
        data = _utf8_text(data, TEXT_HEADED[suffix])
    tm = trimesh.load(io.BytesIO(data), file_type=suffix[1:], force="mesh",
                      resolver=trimesh.resolvers.FilePathResolver(path), process=False)
    positions, faces = np.asarray(tm.vertices), np.asarray(tm.faces)
    raw = RawMesh(positions, faces)
    pbr = pbr_material(tm)
    if pbr is not None:
        raw.materials, raw.face_material = [pbr], np.zeros(len(faces), np.int32)
    raw.colors = vertex_colors(tm)
    return raw


def _utf8_text(data: bytes, end: bytes | None) -> bytes:
    """`data` with its text part (up to `end`, or all of it) re-encoded from decode's guess."""
    cut = len(data) if end is None else data.find(end)
    if cut < 0:
        return data
    return decode(data[:cut]).encode("utf-8") + data[cut:]
