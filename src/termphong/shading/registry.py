"""Shading plugins, found through the `termphong.shading` entry point group, built-ins too.

The core holds no list of shading models: `SHADERS`, a util.registry.Registry (the mechanism
occlusion methods share), loads them, and reports a broken one by name while the others load.
One that loads but numba cannot compile, or whose frame hangs, is moved among the broken later.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from termphong.shading import ShadingModel, Stage
from termphong.util.registry import Registry

GROUP = "termphong.shading"


_FAILED = {"load": "failed to load", "compile": "failed to compile", "hang": "hung"}


@dataclass(frozen=True)
class PluginError:
    """One broken plugin: `str()` is one line; `detail` is the rest (numba's full report),
    shown only on request (TERMPHONG_DEBUG)."""

    name: str
    distribution: str
    error: str
    stage: str = "load"  # what failed: "load" (import), "compile" (numba) or "hang" (a frame)
    detail: str = ""

    def __str__(self) -> str:
        return (f"shading plugin {self.name!r} ({self.distribution}) "
                f"{_FAILED.get(self.stage, self.stage)}: {self.error}")


class ShaderError(Exception):
    """A shader that cannot be used: unknown, failed to load, or failed to compile."""


class UnknownShader(ShaderError, LookupError):
    """No working shader of that name (a broken plugin's report says why)."""


class ShaderCompileError(ShaderError):
    """A plugin that imported but that numba cannot compile; it is now listed as broken."""

    def __init__(self, error: PluginError) -> None:
        super().__init__(str(error))
        self.error = error


class ShaderHung(ShaderError):
    """A plugin whose frame did not come back in time: its thread is lost (a numba loop cannot
    be interrupted), and the shader is listed as broken for the rest of the process."""

    def __init__(self, error: PluginError) -> None:
        super().__init__(str(error))
        self.error = error


def report_broken(model: ShadingModel, error: str, stage: str = "compile",
                  detail: str = "") -> PluginError:
    """Move `model` from the working plugins to the broken ones (for this process); reporting
    the same failure again lists it once."""
    return SHADERS.mark_broken(PluginError(model.name, model.distribution or "?", error, stage,
                                           detail))


def _check_model(value: str, model: Any) -> None:
    if not isinstance(model, ShadingModel):
        raise TypeError(f"{value} is a {type(model).__name__}, not a ShadingModel")
    if not isinstance(model.stage, Stage) or not callable(model.illuminate):
        raise TypeError("stage must be a Stage and illuminate a function")


SHADERS: Registry[ShadingModel, PluginError] = Registry(
    GROUP, _check_model, "shader", PluginError, UnknownShader, "shader")


def discover(refresh: bool = False) -> tuple[dict[str, ShadingModel], list[PluginError]]:
    """Load every entry point once; models ordered by (order, name)."""
    return SHADERS.discover(refresh)


def shaders() -> list[ShadingModel]:
    """The discovered shading models, in `termphong shaders` order."""
    return list(discover()[0].values())


def get_shader(name: str) -> ShadingModel:
    """The one resolver of a shader name, called at the edges (CLI, viewer, `render()`);
    below them only the ShadingModel travels."""
    if not isinstance(name, str):
        raise TypeError(f"a shader name is a str, not {type(name).__name__}")
    return SHADERS.get(name)
