"""The shader list of the side panel: every shading model, ● marking the one in use. Picking
one posts ShaderPicked; the app owns the current shader (it may change it with a key, or go
back after a failure) and reports it back through `current`.
"""

from __future__ import annotations

from collections.abc import Sequence

from rich.console import Group
from rich.padding import Padding
from rich.text import Text
from textual import on
from textual.widgets import OptionList
from textual.widgets.option_list import Option

from termphong.shading import ShadingModel
from termphong.tui.panel.editor import ShaderPicked
from termphong.util.text import safe_text


def shader_prompt(model: ShadingModel, current: bool) -> Group:
    """Title, name and stage on one line, the description below; ● marks the one in use."""
    head = Text.assemble(("● " if current else "○ ", "bold green" if current else ""),
                         (safe_text(model.title), "bold"),
                         (safe_text(f"  {model.name} · {model.stage.value}"), "dim"))
    return Group(head, Padding(Text(safe_text(model.description), style="dim"), (0, 0, 0, 2)))


class ShaderList(OptionList):
    """The shading models, in `termphong shaders` order."""

    DEFAULT_CSS = """
    ShaderList { max-height: 100vh; }
    """

    def __init__(self, models: Sequence[ShadingModel], current: str, *,
                 id: str | None = "shader") -> None:
        self.models = list(models)
        self._current = current
        super().__init__(*(Option(shader_prompt(m, m.name == current), id=m.name)
                           for m in self.models), id=id, compact=True)

    @property
    def current(self) -> str:
        """The name of the shader in use."""
        return self._current

    @current.setter
    def current(self, name: str) -> None:
        """Mark `name` as the shader in use; posts nothing."""
        self._current = name
        if self.is_mounted:
            self._show_marks()

    def on_mount(self) -> None:
        self._show_marks()

    def _show_marks(self) -> None:
        with self.prevent(OptionList.OptionHighlighted):
            for index, model in enumerate(self.models):
                current = model.name == self._current
                self.replace_option_prompt_at_index(index, shader_prompt(model, current))
                if current:
                    self.highlighted = index

    @on(OptionList.OptionSelected)
    def _selected(self, event: OptionList.OptionSelected) -> None:
        event.stop()
        name = event.option.id
        if name is not None and name != self._current:
            self.current = name
            self.post_message(ShaderPicked(name))

    @on(OptionList.OptionHighlighted)
    def _highlighted(self, event: OptionList.OptionHighlighted) -> None:
        event.stop()
