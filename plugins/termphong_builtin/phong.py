"""Phong shading: normals interpolated, the Phong reflection model evaluated per pixel."""

from termphong.shading import ShadingModel, Stage, phong_lighting

model = ShadingModel(
    name="phong",
    title="Phong",
    stage=Stage.PIXEL,
    illuminate=phong_lighting,
    description="Per-pixel Phong reflection, specular max(R.V, 0)^e",
    order=30,
)
