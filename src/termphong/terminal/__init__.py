"""Terminal output: what the terminal can show (colour mode, probe, environment), quantisation,
the half-block, kitty and sixel encoders, and the link's pacing. It may import util only; none
of it knows 3D. Names load lazily (PEP 562), so a caller can detect the colour mode and set
``TEXTUAL_COLOR_SYSTEM`` before Textual is first imported (only ``encode`` needs Textual).
``quantize`` here is the module; its function is ``termphong.terminal.quantize.quantize``.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

# Public name -> the submodule that defines it.
_EXPORTS = {
    "ColorMode": "colors",
    "DUMB": "colors",
    "VIEW_MODES": "colors",
    "detect_color_mode": "colors",
    "HalfBlockEncoder": "encode",
    "MODES": "quantize",
    "PALETTE_16": "quantize",
    "PALETTE_256": "quantize",
    "decode": "quantize",
    "TerminalReport": "probe",
    "probe_terminal": "probe",
}

__all__ = [
    "DUMB",
    "ColorMode",
    "MODES",
    "PALETTE_16",
    "PALETTE_256",
    "VIEW_MODES",
    "TerminalReport",
    "HalfBlockEncoder",
    "decode",
    "detect_color_mode",
    "probe_terminal",
    "quantize",  # the module
]


def __getattr__(name: str) -> Any:
    if name == "quantize":
        return import_module(".quantize", __name__)
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


if TYPE_CHECKING:
    from . import quantize
    from .colors import DUMB, VIEW_MODES, ColorMode, detect_color_mode
    from .encode import HalfBlockEncoder
    from .probe import TerminalReport, probe_terminal
    from .quantize import MODES, PALETTE_16, PALETTE_256, decode
