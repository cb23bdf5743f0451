"""Three-band toon (cel) shading: Lambert quantised to three levels plus a hard specular spot."""

import numpy as np
from numba import njit

from termphong.shading import ShadingModel, Stage, blinn_specular, dot, light_sum, to_light

Vec3 = tuple[float, float, float]

# N.L below the first edge falls in the dark band, above the second in the bright one.
BAND_EDGES = (0.25, 0.75)
BAND_LEVELS = (0.2, 0.6, 1.0)
# Where the Blinn highlight max(N.H, 0)^e exceeds this, the spot is on (full specular).
SPOT_THRESHOLD = 0.5


@njit(cache=True)
def band(n_dot_l: float) -> float:
    """The diffuse factor for N.L: one of the three BAND_LEVELS."""
    if n_dot_l < BAND_EDGES[0]:
        return BAND_LEVELS[0]
    if n_dot_l < BAND_EDGES[1]:
        return BAND_LEVELS[1]
    return BAND_LEVELS[2]


@njit(cache=True)
def illuminate(
    position: Vec3, normal: Vec3, view: Vec3, material: np.ndarray, lights: np.ndarray
) -> Vec3:
    r = 0.0
    g = 0.0
    b = 0.0
    for i in range(lights.shape[0]):
        ldir = to_light(position, lights[i])
        n_dot_l = dot(normal, ldir)
        highlight = blinn_specular(normal, ldir, view, n_dot_l, material[9])
        spot = 1.0 if highlight > SPOT_THRESHOLD else 0.0
        c = light_sum(material, lights[i], band(n_dot_l), spot)
        r += c[0]
        g += c[1]
        b += c[2]
    return r, g, b


model = ShadingModel(
    name="toon",
    title="Toon",
    stage=Stage.PIXEL,
    illuminate=illuminate,
    description="Three-band cel shading with a hard specular spot",
    order=50,
)
