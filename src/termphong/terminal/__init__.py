"""Terminal output: colour-mode detection, quantisation and the half-block encoder.

The quantiser function is ``termphong.terminal.quantize.quantize``; it is not re-exported here,
because the name would hide the ``quantize`` module itself.
"""

from . import quantize
from .colors import DUMB, VIEW_MODES, detect_color_mode
from .encode import (
    HalfBlockEncoder,
    bytes_written,
    cell_colors,
    color_rgb,
    read_screen_cell,
    strip_cells,
)
from .quantize import MODES, PALETTE_16, PALETTE_256, decode

__all__ = [
    "DUMB",
    "MODES",
    "PALETTE_16",
    "PALETTE_256",
    "VIEW_MODES",
    "HalfBlockEncoder",
    "bytes_written",
    "cell_colors",
    "color_rgb",
    "decode",
    "detect_color_mode",
    "quantize",
    "read_screen_cell",
    "strip_cells",
]
