"""Meshes: the triangle model (model), the procedural shapes (shapes), normals (facets), the
file readers (formats/, one per format) and THE loader (load), the content store of what is
slow to make from a file (store), textures, and levels of detail (lod/). It may import
`termphong.util` only: a mesh knows no scene, no shading model and no renderer.
"""

from termphong.mesh.formats import MESH_SUFFIXES
from termphong.mesh.load import load_file, warn
from termphong.mesh.model import FileMaterial, Mesh, MeshError, RawMesh, build, make
from termphong.mesh.shapes import PROCEDURAL, SHAPES, Shape, cube, plane, pyramid, sphere

__all__ = [
    "MESH_SUFFIXES",
    "PROCEDURAL",
    "SHAPES",
    "FileMaterial",
    "Mesh",
    "MeshError",
    "RawMesh",
    "Shape",
    "build",
    "cube",
    "load_file",
    "make",
    "plane",
    "pyramid",
    "sphere",
    "warn",
]
