"""Blinn-Phong shading: per pixel, with the half vector H = normalize(L + V)."""

from termphong.shading import ShadingModel, Stage, blinn_lighting

model = ShadingModel(
    name="blinn",
    title="Blinn-Phong",
    stage=Stage.PIXEL,
    illuminate=blinn_lighting,
    description="Per-pixel Blinn-Phong, specular max(N.H, 0)^e (the original demo's default)",
    order=40,
)
