"""A debug view: the unit surface normal as a colour, 0.5 * N + 0.5 (lights are ignored)."""

import numpy as np
from numba import njit

from termphong.shading import ShadingModel, Stage

Vec3 = tuple[float, float, float]


@njit(cache=True)
def illuminate(
    position: Vec3, normal: Vec3, view: Vec3, material: np.ndarray, lights: np.ndarray
) -> Vec3:
    return 0.5 * normal[0] + 0.5, 0.5 * normal[1] + 0.5, 0.5 * normal[2] + 0.5


model = ShadingModel(
    name="normals",
    title="Normals",
    stage=Stage.PIXEL,
    illuminate=illuminate,
    description="Debug view: colour = 0.5 * N + 0.5 (world-space unit normal)",
    order=60,
)
