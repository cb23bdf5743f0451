"""Back-face culling, as a toggle: triangles whose front (counter-clockwise winding, OpenGL's
default) faces away from the eye are dropped. Off by default: termphong draws both sides, as
the original demo did; on, a mesh with inconsistent winding or holes shows them."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from termphong.renderer.frame import DrawItem, FrameSetup


def _front_faces(item: DrawItem, eye: np.ndarray) -> DrawItem:
    a, b, c = (item.positions[item.faces[:, k]] for k in range(3))
    facing = np.einsum("ij,ij->i", np.cross(b - a, c - a), eye - a)
    return replace(item, faces=np.ascontiguousarray(item.faces[facing > 0.0]))


def cull_back_faces(setup: FrameSetup) -> FrameSetup:
    """`setup` without the triangles that face away from its eye."""
    return replace(setup, items=[_front_faces(i, setup.eye) for i in setup.items])
