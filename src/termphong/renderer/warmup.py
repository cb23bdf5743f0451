"""The compile check a shading pass gets before its first real frame, on a 2x2 frame.

The frame is built and rasterized by the pipeline itself, so the check compiles (or loads)
exactly what a real frame uses, the raster kernels included. It lives above both the pipeline
and the passes (`kernels`), so that neither has to import the other.
"""

from __future__ import annotations

import numpy as np

from termphong.renderer import pipeline
from termphong.renderer.kernels import Probe, ShadingPass


def probe() -> Probe:
    """A 2x2 frame that one triangle covers, built the way the pipeline builds frames."""
    item = pipeline.DrawItem(
        positions=np.array([[-1.0, -1.0, 0.0], [3.0, -1.0, 0.0], [-1.0, 3.0, 0.0]]),
        normals=np.array([[0.0, 0.0, 1.0]] * 3), faces=np.array([[0, 1, 2]], np.int32),
        material=np.full(10, 0.5))
    setup = pipeline.FrameSetup([item], np.eye(4), np.eye(4), np.array([0.0, 0.0, 5.0]),
                                np.array([[0.0, 0.0, 5.0] + [1.0] * 9]), np.zeros(3), 2, 2)
    packed = pipeline.pack(setup.items)
    _, tri_id, bary = pipeline.rasterize(setup, packed)
    return setup, packed, tri_id, bary


def compile_check(shading: ShadingPass) -> None:
    """Check `shading` on the probe frame (ShadingPass.check): a plugin numba cannot compile
    raises ShaderCompileError naming it; a pass checked before returns at once."""
    shading.check(probe)
