"""Ray-traced ambient occlusion: rays against the scene's triangles (a BVH), the reference."""

from termphong.occlusion import OcclusionMethod
from termphong.occlusion.raytrace import occlusion

method = OcclusionMethod(
    name="raytraced",
    title="Ray-traced",
    occlusion=occlusion,
    converges=True,
    order=20,
    description="Cosine-weighted rays against the real triangles; accumulates while still",
)
