"""Screen-space ambient occlusion: from the frame's depth and normals alone, live.

A thin wrapper: it moves the frame's surfaces into view space (the camera looks down -z) and
hands them to the kernel, `termphong.ssao.ssao`, imported only when a frame asks for it.
"""

import numpy as np

from termphong.occlusion import OcclusionMethod


def occlusion(frame, settings, state: dict) -> np.ndarray:
    from termphong.ssao import ssao

    rotation, shift = frame.view[:3, :3], frame.view[:3, 3]
    position = frame.position @ rotation.T + shift
    normal = frame.normal @ rotation.T  # the view matrix is a rotation and a shift
    return ssao(position, normal, frame.covered, frame.proj, float(settings.radius),
                int(settings.samples))


method = OcclusionMethod(
    name="ssao",
    title="Screen-space",
    occlusion=occlusion,
    order=10,
    description="Hemisphere samples against the depth buffer; live, misses what is off screen",
)
