"""Fake plugin distributions, for tests/test_plugins.py, test_hardening_plugins.py and
test_occlusion.py.

A module plus a `NAME-VERSION.dist-info/` folder (METADATA, entry_points.txt) in a folder on
sys.path is all `importlib.metadata` needs to see a distribution and its entry points: nothing
is installed.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

from termphong.shading.registry import GROUP


def make_distribution(root: Path, name: str, version: str, entry: dict[str, str],
                      modules: dict[str, str], group: str = GROUP) -> None:
    """A distribution as an installer would leave it: modules plus a dist-info folder whose
    entry points are in `group` (shading plugins by default)."""
    for module, source in modules.items():
        (root / f"{module}.py").write_text(textwrap.dedent(source), encoding="utf-8")
    info = root / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n", encoding="utf-8"
    )
    lines = [f"[{group}]"] + [f"{ep} = {target}" for ep, target in entry.items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")


def uncompilable_plugin(stage: str, order: int) -> str:
    """The source of a plugin `uncompilable` at `stage` ("FACE", "PIXEL", ...): it imports
    fine, but its kernel reads a dict global, which numba cannot type, so it cannot compile."""
    return f'''
from numba import njit

from termphong.shading import ShadingModel, Stage

_TABLE = {{"red": 1.0}}


@njit
def illuminate(position, normal, view, material, lights):
    return _TABLE["red"], 0.0, 0.0


model = ShadingModel(name="uncompilable", title="Uncompilable", stage=Stage.{stage},
                     illuminate=illuminate, order={order})
'''
