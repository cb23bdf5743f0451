"""`termphong bench`: speed against accuracy for every shading model, against the true surface.
A face: it may import every layer below, and the CLI's grammar (`termphong.cli.args`).

- `reference`: the float64 ray caster of the true surfaces; `references`: a Scene's reference
  frames (true surface, optional OpenGL).
- `gl_oracle`: Mesa's OpenGL on the same triangles (moderngl, optional), for the GL column
  and the pixel tests.
- `sweep`: the sweep over models x tessellations x resolutions, its files and its summary.
- `occlusion`: ambient occlusion's trade-off; `chart`: the PNG charts.
"""
