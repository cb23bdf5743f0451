"""Shading plugins are found through the `termphong.shading` entry point group, built-ins too.

The core holds no list of shading models. A plugin that fails to import (or is not a
ShadingModel) is reported by name with its error, and the others still load: even one that
calls `sys.exit` or raises another BaseException at import (only Ctrl-C goes through).
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

from termphong.shading import ShadingModel, Stage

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
    models, errors = discover()
    models.pop(model.name, None)
    broken = PluginError(model.name, model.distribution or "?", error, stage, detail)
    if broken not in errors:
        errors.append(broken)
    return broken


_cache: tuple[dict[str, ShadingModel], list[PluginError]] | None = None


def load_group(group: str, check: Callable[[str, Any], None], what: str
               ) -> tuple[list[Any], list[tuple[str, str, str]]]:
    """Every entry point of `group`, loaded and checked: the plugins ordered by (order, name),
    `distribution` filled in, and (entry name, distribution, error) of each broken one. A
    plugin that raises anything at import, even SystemExit, is broken (only Ctrl-C goes
    through); `check(value, plugin)` raises for one that is not what the group holds; a second
    plugin of a name (`what`: "shader", "method") already taken is broken too."""
    found: list[Any] = []
    errors: list[tuple[str, str, str]] = []
    for ep in entry_points(group=group):
        dist = ep.dist.name if ep.dist is not None else "?"
        try:
            plugin = ep.load()
            check(ep.value, plugin)
        except KeyboardInterrupt:  # the user's Ctrl-C, not the plugin's doing
            raise
        except BaseException as exc:  # sys.exit(3) at import must not take the others down
            errors.append((ep.name, dist, f"{type(exc).__name__}: {exc}"))
            continue
        if any(f.name == plugin.name for f in found):
            errors.append((ep.name, dist, f"duplicate {what} name {plugin.name!r}"))
            continue
        found.append(dataclasses.replace(plugin, distribution=dist))
    found.sort(key=lambda f: (f.order, f.name))
    return found, errors


def _check_model(value: str, model: Any) -> None:
    if not isinstance(model, ShadingModel):
        raise TypeError(f"{value} is a {type(model).__name__}, not a ShadingModel")
    if not isinstance(model.stage, Stage) or not callable(model.illuminate):
        raise TypeError("stage must be a Stage and illuminate a function")


def discover(refresh: bool = False) -> tuple[dict[str, ShadingModel], list[PluginError]]:
    """Load every entry point once; models ordered by (order, name)."""
    global _cache
    if _cache is not None and not refresh:
        return _cache
    found, broken = load_group(GROUP, _check_model, "shader")
    _cache = ({m.name: m for m in found}, [PluginError(*b) for b in broken])
    return _cache


def shaders() -> list[ShadingModel]:
    """The discovered shading models, in `termphong shaders` order."""
    return list(discover()[0].values())


def get_shader(name: str) -> ShadingModel:
    """The one resolver of a shader name, called at the edges (CLI, viewer, `render()`);
    below them only the ShadingModel travels."""
    if not isinstance(name, str):
        raise TypeError(f"a shader name is a str, not {type(name).__name__}")
    models, errors = discover()
    if name in models:
        return models[name]
    broken = [e for e in errors if e.name == name]
    if broken:
        raise UnknownShader(str(broken[0]))
    close = difflib.get_close_matches(name, list(models), n=1)
    hint = f'; did you mean "{close[0]}"?' if close else ""
    raise UnknownShader(
        f'unknown shader "{name}"{hint} (available: {", ".join(models) or "none"})'
    )
