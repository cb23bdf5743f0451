"""Example third-party shading plugins for termphong (a separate distribution).

`termphong_toon.toon:model` and `termphong_toon.normals:model` are registered in the
`termphong.shading` entry point group by this distribution's pyproject.toml.
"""
