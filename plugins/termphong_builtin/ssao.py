"""Screen-space ambient occlusion: from the frame's depth and normals alone, live.

A thin wrapper: it hands the frame's world-space surfaces and view matrix (the camera looks
down -z) to the kernel, `termphong.occlusion.ssao.ssao`, which moves them into view space in
its first pass; the kernel is imported only when a frame asks for it.
"""

import numpy as np

from termphong.occlusion import OcclusionMethod


def occlusion(frame, settings, state: dict) -> np.ndarray:
    from termphong.occlusion.ssao import ssao

    buffer = state.get("ssao_out")  # reused frame after frame: no page faults per frame
    if buffer is None or buffer.shape != (frame.height, frame.width):
        buffer = state["ssao_out"] = np.empty((frame.height, frame.width), np.float32)
    return ssao(frame.position, frame.normal, frame.covered, frame.proj,
                float(settings.radius), int(settings.samples), out=buffer, view=frame.view)


method = OcclusionMethod(
    name="ssao",
    title="Screen-space",
    occlusion=occlusion,
    order=10,
    description="Hemisphere samples against the depth buffer; live, misses what is off screen",
)
