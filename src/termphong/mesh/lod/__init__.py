"""Level of detail for mesh files: a chain of ever coarser versions of a file's mesh, each with
its error bound, built once per file content and kept in the content store, so a big scan in
a small view is drawn as coarse as the view allows (`tessellation.lod_level`). Each module
imports only those before it: distance (kernels), measure (errors), carry (UVs), levels (the
chain and its building), store (the chain's entry), jobs (chains in memory, background builds).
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
