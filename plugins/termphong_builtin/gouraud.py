"""Gouraud shading: Phong reflection at the vertices, colours interpolated across triangles."""

from termphong.shading import ShadingModel, Stage, phong_lighting

model = ShadingModel(
    name="gouraud",
    title="Gouraud",
    stage=Stage.VERTEX,
    illuminate=phong_lighting,
    description="Per-vertex Phong reflection, colours interpolated",
    order=20,
)
