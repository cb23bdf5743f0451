"""Terminal output: colour-mode detection (and the start-up probe), quantisation and the
half-block encoder.

The quantiser function is ``termphong.terminal.quantize.quantize``; it is not re-exported here,
because the name would hide the ``quantize`` module itself.

Imports are lazy (PEP 562): ``termphong.terminal.colors`` and ``.link`` load without Textual
(only ``encode`` needs it), so a caller can detect the colour mode and set
``TEXTUAL_COLOR_SYSTEM`` before Textual is first imported (Textual reads it at import time).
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
