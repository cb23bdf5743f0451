"""Which shading models the viewer offers, which it draws (left, right in compare mode), and
the way back when one fails (unless a mesh file broke: no shader's fault). Names from the
panel or a scene are resolved here, at the edge; from here down only `ShadingModel`s travel.
"""

from __future__ import annotations

import time

from textual.app import App

from termphong.mesh import MeshError, load_file
from termphong.scene import Scene, SceneError
from termphong.shading import ShadingModel, expect_model
from termphong.util.text import safe_text

NOTICE_SECONDS = 8.0  # how long a failure notice shows

# Compare mode opens on these, as the original demo's report compares them (docs/original-demo.md).
COMPARE_DEFAULT = ("phong", "blinn")


class ShaderChoice:
    """The offered models and the pair drawn; `compare` says whether both halves are shown."""

    def __init__(self, models: list[ShadingModel], shader: ShadingModel | None,
                 scene_shader: str) -> None:
        """`shader`: the one to open with (resolved by run.py), else the scene's by name."""
        if not models:
            raise SceneError("no shading plugins are installed (termphong shaders lists them)")
        self.models = models
        left = expect_model(shader) if shader is not None else self.named(scene_shader)
        self.drawing = [left, self.partner(left)]
        self.compare = False
        self._good = list(self.drawing)  # the last models that drew a frame
        self.told: tuple[str, float] = ("", 0.0)  # the mesh problem last told, and when
        self._failing: set[str] = set()  # shaders that failed since the last frame drawn

    @property
    def names(self) -> list[str]:
        """The names of the models drawn (left, right): for labels, the panel and saving."""
        return [m.name for m in self.drawing]

    @property
    def shown(self) -> tuple[ShadingModel, ...]:
        """What the view draws: the left model, or both in compare mode."""
        return tuple(self.drawing if self.compare else self.drawing[:1])

    def named(self, name: str) -> ShadingModel:
        """The offered model called `name` (a name picked in the panel or saved in the scene);
        the first offered one if this installation lacks it."""
        return next((m for m in self.models if m.name == name), self.models[0])

    def partner(self, left: ShadingModel) -> ShadingModel:
        """The right half's model to go with `left`."""
        names = [m.name for m in self.models]
        for name in (COMPARE_DEFAULT[1], COMPARE_DEFAULT[0], *names):
            if name in names and name != left.name:
                return self.named(name)
        return left

    def pick(self, model: ShadingModel, index: int = 0) -> None:
        """Draw `model` in half `index`; outside compare mode the right half follows the left."""
        self.drawing[index] = model
        if index == 0 and self.drawing[1].name == self.drawing[0].name and not self.compare:
            self.drawing[1] = self.partner(self.drawing[0])

    def step(self, index: int, step: int) -> ShadingModel:
        """The model `step` places after the one drawn in half `index`, in offered order."""
        names = [m.name for m in self.models]
        name = self.drawing[index].name
        i = names.index(name) if name in names else 0
        return self.models[(i + step) % len(names)]

    def toggle_compare(self) -> None:
        """Compare mode on or off; it opens on the default pair when the left is one of it."""
        self.compare = not self.compare
        if self.compare and set(self.names[:1]) <= set(COMPARE_DEFAULT) and all(
                n in [m.name for m in self.models] for n in COMPARE_DEFAULT):
            self.drawing = [self.named(n) for n in COMPARE_DEFAULT]

    def fall_back(self, index: int, shader: str) -> ShadingModel | None:
        """`shader` failed in half `index`: draw there the last model that drew, or another,
        never one that failed since the last frame drawn (no ping-pong), and return it; None
        (nothing changed) when every one has failed."""
        self._failing.add(shader)
        back = self._good[index]
        if back.name in self._failing:
            back = next((m for m in self.models if m.name not in self._failing), back)
        if back.name in self._failing:
            return None
        self.drawing[index] = back
        return back

    def drew(self, shaders: tuple[ShadingModel, ...]) -> None:
        """A frame of `shaders` reached the screen: they are the ones to go back to."""
        self._failing.clear()
        for i, model in enumerate(shaders):
            self._good[i] = model


def mesh_problem(scene: Scene) -> str | None:
    """Why a mesh file of `scene` cannot be drawn now ("path: reason"), or None.

    The loader checked each file, but a file can be edited or removed while the viewer runs:
    that is no shader's fault, and trying other shaders on it would never end.
    """
    for obj in scene.objects:
        if obj.mesh_path is not None:
            try:
                load_file(obj.mesh_path, obj.smooth)
            except MeshError as exc:
                return str(exc)
    return None


def shader_failed(app: App, choice: ShaderChoice, scene: Scene, index: int, shader: str,
                  error: str) -> bool:
    """Tell why `shader` (half `index`) drew no frame, and go back to another; True when the
    models drawn changed (the view needs the scene again)."""
    problem = mesh_problem(scene)
    if problem is not None:  # no shader draws a broken file: keep this one, say which file
        now = time.monotonic()
        if choice.told[0] != problem or now - choice.told[1] > NOTICE_SECONDS:
            app.notify(safe_text(problem), title="mesh failed", severity="error",
                       timeout=NOTICE_SECONDS, markup=False)  # once while it shows: a drag
            choice.told = (problem, now)  # or a glide draws many frames that fail alike
        return False
    back = choice.fall_back(index, shader)
    if back is None:
        app.notify(safe_text(f"{shader}: {error}. No shader draws this scene."),
                   title="shader failed", severity="error", timeout=8, markup=False)
        return False
    app.notify(safe_text(f"{shader}: {error}. Back to {back.name}."), title="shader failed",
               severity="error", timeout=8, markup=False)
    return True
