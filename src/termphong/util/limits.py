"""Size limits on input files: a scene or mesh beyond them is refused in one line, not read.

Without them `termphong render /dev/zero` reads until memory runs out and a 50 MB scene of
objects runs for minutes. Each limit can be raised (or lowered) for one run by its environment
variable, e.g. `TERMPHONG_MAX_FACES=10000000 termphong render big.ply -o big.png`.
"""

from __future__ import annotations

import os

# name -> (default, what it bounds). The README and docs/hardening.md list the same values.
DEFAULTS: dict[str, tuple[int, str]] = {
    "MAX_SCENE_BYTES": (1 << 20, "bytes of a scene file"),
    "MAX_MESH_BYTES": (128 << 20, "bytes of a mesh file"),
    "MAX_FACES": (2_000_000, "triangles of a mesh file, and of a scene's fixed-size objects"),
    "MAX_OBJECTS": (1000, "objects in a scene"),
    "MAX_LIGHTS": (64, "lights in a scene"),
    "MAX_TEXTURE_PIXELS": (16 << 20, "pixels of a texture image (4096 x 4096)"),
}


# Pixels a frame's side may have: the rasterizer's fixed-point x and y of the guard band
# (2.5 widths at 1/256 pixel) fit 32-bit integers.
MAX_FRAME_SIDE = 1 << 20


class LimitError(ValueError):
    """An environment override that is not a positive whole number."""


def limit(name: str) -> int:
    """The limit `name` (a key of DEFAULTS), or TERMPHONG_<name> from the environment."""
    default, _ = DEFAULTS[name]
    text = os.environ.get(f"TERMPHONG_{name}", "").strip()
    if not text:
        return default
    try:
        value = int(text.replace("_", ""))
    except ValueError:
        value = 0
    if value < 1:
        raise LimitError(f"TERMPHONG_{name}={text!r}: expected a positive whole number")
    return value


def override_hint(name: str) -> str:
    """The clause a refusal ends with, telling how to raise the limit."""
    return f"(raise it with TERMPHONG_{name})"
