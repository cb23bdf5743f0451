"""Level of detail for mesh files: a chain of ever coarser versions of a file's mesh, each with
its error bound, built once per file content and kept in the content store. A big scan in a
small view is dozens of triangles per pixel; the renderer draws the coarsest level whose error
the view cannot show (`tessellation.lod_level`).

distance (point-to-triangle kernels) < measure (a level's errors) < carry (UVs and colours)
< levels (the chain and its building) < store (the chain in the content store) < jobs (chains
in memory and background builds).
"""

from termphong.mesh.lod.jobs import CHAINS, Chains, build_chain, chain, progress
from termphong.mesh.lod.levels import MIN_TRIANGLES, Chain, Level, build
from termphong.mesh.lod.measure import Deviation
from termphong.mesh.lod.store import CHAIN_STORE, load_or_build

__all__ = [
    "CHAINS",
    "CHAIN_STORE",
    "MIN_TRIANGLES",
    "Chain",
    "Chains",
    "Deviation",
    "Level",
    "build",
    "build_chain",
    "chain",
    "load_or_build",
    "progress",
]
