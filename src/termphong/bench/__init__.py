"""`termphong bench`: speed against accuracy for every shading model, against the true surface.

- `references`: the true-surface (and optional OpenGL) reference frames for a Scene.
- `gl_oracle`: Mesa's OpenGL on the same triangles (moderngl, optional), for the GL column
  and the pixel tests.
- `sweep`: the sweep over models x tessellations x resolutions, its files and its summary.
- `chart`: the PNG chart of the sweep.
"""
