"""Flat shading: one Phong evaluation per triangle, at its centroid, with the face normal."""

from termphong.shading import ShadingModel, Stage, phong_lighting

model = ShadingModel(
    name="flat",
    title="Flat",
    stage=Stage.FACE,
    illuminate=phong_lighting,
    description="One colour per triangle (Phong reflection at the centroid)",
    order=10,
)
