"""The renderer: scene in, float32 linear frame out. Placement and the OpenGL-exact raster
(`raster`), the shading passes compiled per plugin (`kernels` from the `shade_kernels` template;
`warmup` checks one), texturing, per-pixel surfaces, `frame` (what the stages pass each other),
`pipeline` (the stages in order) and `image` (8-bit, PNG, animations). It may import util, mesh,
scene, shading and occlusion; never a face.
"""
