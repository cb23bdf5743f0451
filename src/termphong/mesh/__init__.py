"""Meshes: the triangle model with its file materials, procedural shapes, normals, the file
readers, textures and levels of detail. It may import `termphong.util` only: a mesh knows no
scene, no shading model and no renderer.
"""
