"""The side panel: pick the shader and edit materials, lights and the view, live.

The panel edits the `Scene` it was given IN PLACE (data flows one way: panel -> scene -> next
frame) and posts `Panel.SceneEdited` after every edit, so the app can render again. Picking a
shader posts `Panel.ShaderPicked`; the app owns the current shader and reports changes made
elsewhere back with `show_shader`.

Messages of the child widgets (Slider, Select, ColorEditor, ...) are consumed here: outside the
panel only `SceneEdited` and `ShaderPicked` appear. They are posted only for real user edits,
never on mount and never while the panel shows the scene (`sync_from_scene`, picking another
object or light). Every handler reads its control's *current* value and compares it with the
scene, so a message left over from before a sync cannot write stale values back.

Switching an object's material mode keeps its look wherever possible:

- to custom: starts from the effective material (a preset's or a mix's values);
- to mix: the mix last used for this object, else both parents = the current preset (or the
  preset nearest a custom material) at the default t, so the look is unchanged until you pick
  another parent;
- to preset: the preset last used for this object, else the dominant parent of a mix
  (a if t >= 0.5), else the preset nearest a custom material.

A mode switch replaces the object's MaterialSpec with a fresh one holding only the active
mode's fields (so a saved scene loads back equal, and a render thread never reads a spec half
converted); what the other modes held is remembered by the panel, per object, for as long as
it shows that scene. Every other edit assigns one field of a scene dataclass.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import PurePath
from typing import Any

from rich.console import Group
from rich.padding import Padding
from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.message import Message
from textual.widgets import (
    Button,
    Checkbox,
    Collapsible,
    ContentSwitcher,
    OptionList,
    RadioButton,
    RadioSet,
    Select,
    Static,
)
from textual.widgets.option_list import Option

from termphong.materials import PRESETS, Material
from termphong.scene import GAMMAS, MAX_EXPONENT, RGB, Light, MaterialSpec, Scene, SceneObject
from termphong.shading import ShadingModel
from termphong.tui.color_editor import ColorEditor, to_hex
from termphong.tui.slider import Slider

__all__ = ["FOV_RANGE", "Panel", "nearest_preset", "position_limit"]

FOV_RANGE: tuple[float, float] = (5.0, 120.0)
"""The field-of-view slider's range in degrees (widened to show a scene's own fov)."""

KINDS: tuple[str, ...] = ("preset", "mix", "custom")
"""The material modes, as `MaterialSpec.kind` spells them."""

GAMMA_LABELS: dict[str, str] = {"srgb": "sRGB"}
"""How gammas are shown where the scene's spelling is not the usual one."""

AXES = "xyz"
SPIN_LIMIT = 360.0  # degrees per second, either way
SIZE_RANGE = (0.01, 5.0)  # the object size slider (widened to show a bigger object)
LABEL_WIDTH = 5  # cells for the panel's slider labels, so their bars line up
NO_ITEM = -1  # the picker value when a scene has no objects or no lights


# --------------------------------------------------------------------------------------------
# Helpers (pure functions, tested on their own).


def scene_radius(scene: Scene) -> float:
    """Radius around the origin holding every object (roughly) and every light."""
    radius = 0.0
    for obj in scene.objects:
        # Procedural meshes fill [-0.5, 0.5]^3: half a diagonal per unit of scale.
        radius = max(radius, math.dist(obj.position, (0, 0, 0)) + 0.5 * math.sqrt(3)
                     * max(abs(s) for s in obj.scale))
    for light in scene.lights:
        radius = max(radius, math.dist(light.position, (0, 0, 0)))
    return radius


def position_limit(scene: Scene) -> float:
    """Position sliders span +-this: max(10, twice the scene's radius), a whole number."""
    return float(math.ceil(max(10.0, 2.0 * scene_radius(scene))))


def _position_step(limit: float) -> float:
    """A round step giving 1000-10000 steps across +-limit (0.01 for +-10), so the value shown
    is the scene's; shift+arrow moves ten steps."""
    return 10.0 ** math.floor(math.log10(limit / 500.0))


def nearest_preset(material: Material) -> str:
    """The preset closest to `material` (Euclidean over ka, kd, ks and shininess)."""
    target = material.as_array(1.0)
    return min(PRESETS, key=lambda name: float(((PRESETS[name].as_array(1.0) - target) ** 2)
                                               .sum()))


def merge_colour(edited: RGB, model: RGB) -> RGB:
    """The edited colour, keeping the model's exact value in channels the edit left alone.

    A ColorEditor shows channels clamped to [0, 1] (light colours may be brighter): an edit of
    one channel must not clamp the others.
    """
    merged = [m if e == min(max(m, 0.0), 1.0) else e for e, m in zip(edited, model, strict=True)]
    return (merged[0], merged[1], merged[2])


def _with(vector: tuple[float, float, float], axis: int, value: float) -> tuple[float, ...]:
    out = list(vector)
    out[axis] = value
    return tuple(out)


def _gamma_label(gamma: str) -> str:
    return GAMMA_LABELS.get(gamma, gamma)


def _preset_prompt(name: str) -> Text:
    """A preset's name after a swatch of its diffuse colour."""
    return Text.assemble(("██ ", to_hex(PRESETS[name].diffuse)), name)


def _preset_options() -> list[tuple[Text, str]]:
    return [(_preset_prompt(name), name) for name in PRESETS]


class Choice(RadioSet):
    """A RadioSet of named buttons whose choice can also be set from code, silently."""

    def show(self, name: str) -> None:
        """Press the button called `name` and put the keyboard cursor on it; posts nothing."""
        for index, button in enumerate(self.query(RadioButton)):
            if button.name == name:
                if not button.value:
                    # The set un-presses the other button when it gets this RadioButton.Changed;
                    # the message carries the prevention, so the set posts no Changed for it.
                    with self.prevent(RadioSet.Changed):
                        button.value = True
                self._selected = index  # RadioSet's cursor; it has no public setter

    @property
    def choice(self) -> str | None:
        """The name of the pressed button."""
        pressed = self.pressed_button
        return pressed.name if pressed is not None else None


class _Memo:
    """Per-item memory keyed by identity (the scene's dataclasses are mutable, unhashable)."""

    def __init__(self) -> None:
        self._items: dict[int, tuple[object, dict[str, Any]]] = {}

    def of(self, owner: object) -> dict[str, Any]:
        entry = self._items.get(id(owner))
        if entry is None or entry[0] is not owner:
            entry = (owner, {})  # holding `owner` keeps its id from being reused
            self._items[id(owner)] = entry
        return entry[1]

    def clear(self) -> None:
        self._items.clear()


# --------------------------------------------------------------------------------------------


class Panel(VerticalScroll, can_focus=False):
    """A vertically scrolling column of editors for a Scene: shader, object, lights, scene."""

    DEFAULT_CSS = """
    Panel {
        width: 40;
        height: 1fr;
        background: $surface;
        scrollbar-size-vertical: 1;
        scrollbar-gutter: stable;

        & > Collapsible {
            padding: 0;
            & > Contents { padding: 0 1 1 1; }
        }
        & .field {
            width: 1fr;
            margin-top: 1;
            color: $foreground-muted;
        }
        & .note { width: 1fr; color: $text-warning; }
        & Vertical { height: auto; }
        & .row { height: auto; width: 1fr; }
        & Select { width: 1fr; }
        & .row > Button { width: auto; min-width: 3; margin-left: 1; }
        & RadioSet.inline {
            layout: horizontal;
            & > RadioButton { width: auto; margin-right: 1; }
        }
        & ColorEditor { margin-top: 1; }
        & ContentSwitcher { height: auto; }
        & #shader { max-height: 100vh; }
        & #lamp { width: auto; }
        & #shininess { margin-top: 1; }
        & .hidden { display: none; }
    }
    """

    class SceneEdited(Message):
        """Posted (bubbling) after any in-place edit of the scene."""

        def __init__(self, what: str) -> None:
            super().__init__()
            self.what: str = what
            """A short description of the edit, such as "cube: diffuse" or "light 2 added"."""

    class ShaderPicked(Message):
        """Posted when the user picks a shader in the panel."""

        def __init__(self, name: str) -> None:
            super().__init__()
            self.name: str = name
            """The picked shader's `ShadingModel.name`."""

    def __init__(
        self,
        scene: Scene,
        models: Sequence[ShadingModel],
        *,
        shader: str,
        id: str | None = "panel",
        classes: str | None = None,
    ) -> None:
        """Initialise the panel.

        Args:
            scene: The scene to edit in place.
            models: The shading models to offer, in `termphong shaders` order.
            shader: The name of the shader in use.
            id: The ID of the widget in the DOM.
            classes: The CSS classes of the widget.
        """
        super().__init__(id=id, classes=classes)
        self.scene = scene
        self.models = list(models)
        self.shader = shader
        self.object_index = 0 if scene.objects else NO_ITEM
        self.light_index = 0 if scene.lights else NO_ITEM
        self._memo = _Memo()  # per object: other material modes; per light: the lamp size
        self._limit = position_limit(scene)
        self._shown_options: dict[str, list[tuple[str, int]]] = {}

    # -- public API ---------------------------------------------------------------------------

    @property
    def current_object(self) -> SceneObject | None:
        """The object the Object section edits, if the scene has any."""
        i = self.object_index
        return self.scene.objects[i] if 0 <= i < len(self.scene.objects) else None

    @property
    def current_light(self) -> Light | None:
        """The light the Lights section edits, if the scene has any."""
        i = self.light_index
        return self.scene.lights[i] if 0 <= i < len(self.scene.lights) else None

    def sync_from_scene(self, scene: Scene) -> None:
        """Show `scene` (a new one, or the same one edited elsewhere) without posting anything.

        The picked object and light stay picked where they still exist.
        """
        if scene is not self.scene:
            self.scene = scene
            self._memo.clear()
            self._limit = position_limit(scene)
        else:
            self._limit = max(self._limit, position_limit(scene))
        self.object_index = min(max(self.object_index, 0), len(scene.objects) - 1)
        self.light_index = min(max(self.light_index, 0), len(scene.lights) - 1)
        if self.is_mounted:
            with self._syncing():
                self._show_all()

    def show_shader(self, name: str) -> None:
        """Mark `name` as the shader in use (picked elsewhere) without posting ShaderPicked."""
        self.shader = name
        if self.is_mounted:
            self._show_shader_marks()

    # -- layout -------------------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        with Collapsible(title="Shader", collapsed=False, id="shader-section"):
            yield OptionList(*self._shader_options(), id="shader", compact=True)
        with Collapsible(title="Object", collapsed=False, id="object-section"):
            yield from self._compose_object()
        with Collapsible(title=self._lights_title(), collapsed=False, id="lights-section"):
            yield from self._compose_lights()
        with Collapsible(title="Scene", collapsed=False, id="scene-section"):
            yield from self._compose_scene()

    def _compose_object(self) -> ComposeResult:
        options = self._shown_options["object"] = self._object_options()
        yield Select(options, value=self.object_index, allow_blank=False, compact=True,
                     id="object")
        with Vertical(id="object-editor"):
            yield Static("material", classes="field")
            with Choice(compact=True, classes="inline", id="kind"):
                for kind in KINDS:
                    yield RadioButton(kind, name=kind)
            with ContentSwitcher(initial="preset-editor", id="material"):
                with Vertical(id="preset-editor"):
                    yield Select(_preset_options(), allow_blank=False, compact=True,
                                 id="preset")
                with Vertical(id="mix-editor"):
                    yield Select(_preset_options(), allow_blank=False, compact=True,
                                 id="mix-a")
                    yield Select(_preset_options(), allow_blank=False, compact=True,
                                 id="mix-b")
                    yield Slider(0.5, label="t", label_width=LABEL_WIDTH, id="mix-t")
                with Vertical(id="custom-editor"):
                    for part in ("ambient", "diffuse", "specular"):
                        yield ColorEditor(label=part, id=part)
                    yield Slider(0.0, 0.0, 1.0, 0.001, label="shine", format="{:.3f}",
                                 label_width=LABEL_WIDTH, id="shininess")
            yield Static(id="exponent")
            yield Static("position", classes="field")
            for axis in AXES:
                yield self._position_slider(f"object-{axis}", axis)
            yield Slider(1.0, *SIZE_RANGE, 0.01, label="size", label_width=LABEL_WIDTH,
                         id="size")
            yield Slider(0.0, -SPIN_LIMIT, SPIN_LIMIT, 1.0, label="spin", format="{:+.0f}°/s",
                         label_width=LABEL_WIDTH, id="spin")
        yield Static("The scene has no objects.", classes="note", id="no-objects")

    def _compose_lights(self) -> ComposeResult:
        with Horizontal(classes="row"):
            options = self._shown_options["light"] = self._light_options()
            yield Select(options, value=self.light_index, allow_blank=False, compact=True,
                         id="light")
            yield Button("+ add", compact=True, id="add-light")
            yield Button("− remove", compact=True, id="remove-light")
        with Vertical(id="light-editor"):
            yield Static("position", classes="field")
            for axis in AXES:
                yield self._position_slider(f"light-{axis}", axis)
            for part in ("ambient", "diffuse", "specular"):
                yield ColorEditor(label=part, id=f"light-{part}")
            yield Checkbox("show the lamp", compact=True, id="lamp")
        yield Static("No lights: only the background shows.", classes="note", id="no-lights")

    def _compose_scene(self) -> ComposeResult:
        yield ColorEditor(label="background", id="background")
        yield Static("gamma", classes="field")
        with Choice(compact=True, classes="inline", id="gamma"):
            for gamma in GAMMAS:
                yield RadioButton(_gamma_label(gamma), name=gamma)
        yield Static("camera", classes="field")
        yield Slider(FOV_RANGE[0], *FOV_RANGE, 0.5, label="fov", format="{:.1f}°",
                     label_width=LABEL_WIDTH, id="fov")

    def _position_slider(self, id: str, axis: str) -> Slider:
        limit = self._limit
        return Slider(0.0, -limit, limit, _position_step(limit), label=axis, format="{:+.2f}",
                      label_width=LABEL_WIDTH, id=id)

    def on_mount(self) -> None:
        with self._syncing():
            self._show_all()

    # -- showing the scene (never posts) ------------------------------------------------------

    @contextmanager
    def _syncing(self) -> Iterator[None]:
        """Set controls from code: the child widgets' messages are not posted."""
        with self.prevent(Slider.Changed, Select.Changed, RadioSet.Changed, Checkbox.Changed,
                          ColorEditor.Changed, OptionList.OptionSelected,
                          OptionList.OptionHighlighted):
            yield

    def _show_all(self) -> None:
        self._show_shader_marks()
        self._set_options(self.query_one("#object", Select), self._object_options(),
                          self.object_index)
        self._show_object()
        self._show_lights()
        self._show_view()

    def _show_shader_marks(self) -> None:
        shader_list = self.query_one("#shader", OptionList)
        for index, model in enumerate(self.models):
            current = model.name == self.shader
            shader_list.replace_option_prompt_at_index(index, self._shader_prompt(model, current))
            if current:
                shader_list.highlighted = index

    def _show_object(self) -> None:
        obj = self.current_object
        self.query_one("#object-editor").set_class(obj is None, "hidden")
        self.query_one("#no-objects").set_class(obj is not None, "hidden")
        if obj is None:
            return
        self._set_select(self.query_one("#object", Select), self.object_index)
        self._show_material()
        self._set_position("object", obj.position)
        size = max(obj.scale)
        self._set_slider("#size", size, SIZE_RANGE[0], max(SIZE_RANGE[1], size))
        self._set_slider("#spin", obj.spin, min(-SPIN_LIMIT, obj.spin), max(SPIN_LIMIT, obj.spin))

    def _show_material(self) -> None:
        obj = self.current_object
        assert obj is not None
        spec = obj.material
        self.query_one("#kind", Choice).show(spec.kind)
        self.query_one("#material", ContentSwitcher).current = f"{spec.kind}-editor"
        if spec.kind == "preset":
            self._set_select(self.query_one("#preset", Select), spec.preset)
        elif spec.kind == "mix":
            self._set_select(self.query_one("#mix-a", Select), spec.mix_a)
            self._set_select(self.query_one("#mix-b", Select), spec.mix_b)
            self._set_slider("#mix-t", spec.t)
        else:
            material = spec.resolve()
            for part in ("ambient", "diffuse", "specular"):
                self.query_one(f"#{part}", ColorEditor).rgb = getattr(material, part)
            top = min(1.0, MAX_EXPONENT / self.scene.shininess_scale)
            self._set_slider("#shininess", material.shininess, 0.0,
                             max(material.shininess, top))
        self._show_exponent()

    def _show_exponent(self) -> None:
        obj = self.current_object
        assert obj is not None
        shininess = obj.material.resolve().shininess
        scale = self.scene.shininess_scale
        self.query_one("#exponent", Static).update(
            f"exponent {shininess * scale:.4g} = {shininess:.4g} × {scale:g}")

    def _show_lights(self) -> None:
        self.query_one("#lights-section", Collapsible).title = self._lights_title()
        self._set_options(self.query_one("#light", Select), self._light_options(),
                          self.light_index)
        light = self.current_light
        self.query_one("#light-editor").set_class(light is None, "hidden")
        self.query_one("#no-lights").set_class(light is not None, "hidden")
        self.query_one("#remove-light", Button).disabled = light is None
        if light is None:
            return
        self._set_position("light", light.position)
        for part in ("ambient", "diffuse", "specular"):
            self.query_one(f"#light-{part}", ColorEditor).rgb = getattr(light, part)
        self.query_one("#lamp", Checkbox).value = light.lamp > 0

    def _show_view(self) -> None:
        self.query_one("#background", ColorEditor).rgb = self.scene.background
        self.query_one("#gamma", Choice).show(self.scene.gamma)
        fov = self.scene.camera.fov
        self._set_slider("#fov", fov, min(FOV_RANGE[0], fov), max(FOV_RANGE[1], fov))

    def _set_slider(self, selector: str, value: float, lo: float | None = None,
                    hi: float | None = None, step: float | None = None) -> None:
        """Show `value` on a slider, first giving it a new range or step where one is given."""
        slider = self.query_one(selector, Slider)
        if lo is not None:
            slider.min = lo
        if hi is not None:
            slider.max = hi
        if step is not None:
            slider.step = step
        slider.value = value
        slider.refresh()  # the range may have changed and the value not

    def _set_position(self, prefix: str, position: tuple[float, float, float]) -> None:
        limit = self._limit
        for axis, value in zip(AXES, position, strict=True):
            self._set_slider(f"#{prefix}-{axis}", value, -limit, limit, _position_step(limit))

    @staticmethod
    def _set_select(select: Select[Any], value: Any) -> None:
        if select.value != value:
            select.value = value

    def _set_options(self, select: Select[Any], options: list[tuple[str, int]],
                     value: int) -> None:
        """Give a picker new options (only if they changed) and pick `value`."""
        key = select.id or ""
        if self._shown_options.get(key) != options:
            select.set_options(options)
            self._shown_options[key] = options
        self._set_select(select, value)

    @staticmethod
    def _shader_prompt(model: ShadingModel, current: bool) -> Group:
        """Title, name and stage on one line, the description below; ● marks the one in use."""
        head = Text.assemble(("● " if current else "○ ", "bold green" if current else ""),
                             (model.title, "bold"),
                             (f"  {model.name} · {model.stage.value}", "dim"))
        return Group(head, Padding(Text(model.description, style="dim"), (0, 0, 0, 2)))

    def _shader_options(self) -> list[Option]:
        return [Option(self._shader_prompt(m, m.name == self.shader), id=m.name)
                for m in self.models]

    def _object_options(self) -> list[tuple[str, int]]:
        options = [(f"{obj.name} ({PurePath(obj.mesh).name})", i)
                   for i, obj in enumerate(self.scene.objects)]
        return options or [("no objects", NO_ITEM)]

    def _light_options(self) -> list[tuple[str, int]]:
        return [(f"light {i + 1}", i) for i in range(len(self.scene.lights))] or [
            ("no lights", NO_ITEM)]

    def _lights_title(self) -> str:
        return f"Lights ({len(self.scene.lights)})"

    # -- edits (each posts SceneEdited once, and only if the scene changed) --------------------

    def _edited(self, what: str) -> None:
        self.post_message(self.SceneEdited(what))

    def _object_edited(self, what: str) -> None:
        obj = self.current_object
        assert obj is not None
        self._edited(f"{obj.name}: {what}")

    def _light_edited(self, what: str) -> None:
        self._edited(f"light {self.light_index + 1}: {what}")

    @on(OptionList.OptionSelected, "#shader")
    def _shader_selected(self, event: OptionList.OptionSelected) -> None:
        event.stop()
        name = event.option.id
        if name is not None and name != self.shader:
            self.show_shader(name)
            self.post_message(self.ShaderPicked(name))

    @on(OptionList.OptionHighlighted)
    def _shader_highlighted(self, event: OptionList.OptionHighlighted) -> None:
        event.stop()

    @on(Select.Changed, "#object")
    def _object_picked(self, event: Select.Changed) -> None:
        event.stop()
        index = event.select.value
        if isinstance(index, int) and index != NO_ITEM and index != self.object_index:
            self.object_index = index
            with self._syncing():
                self._show_object()

    @on(RadioSet.Changed, "#kind")
    def _kind_picked(self, event: RadioSet.Changed) -> None:
        event.stop()
        obj, kind = self.current_object, event.pressed.name
        if obj is None or kind not in KINDS or kind == obj.material.kind:
            return
        # One assignment, so a render thread never sees a half-converted spec.
        obj.material = self._converted(obj, kind)
        with self._syncing():
            self._show_material()
        self._object_edited(f"material {kind}")

    def _converted(self, obj: SceneObject, kind: str) -> MaterialSpec:
        """`obj`'s material in mode `kind`, keeping its look where possible (module doc)."""
        spec = obj.material
        memo = self._memo.of(obj)
        if spec.kind != "custom":  # custom always starts afresh from the current look
            memo[spec.kind] = spec
        material = spec.resolve()
        if kind == "custom":
            return MaterialSpec("custom", custom=material)
        if kind in memo:
            return dataclasses.replace(memo[kind])
        if spec.kind == "preset":
            base = spec.preset
        elif spec.kind == "mix":
            base = spec.mix_a if spec.t >= 0.5 else spec.mix_b
        else:
            base = nearest_preset(material)
        if kind == "mix":
            return MaterialSpec("mix", mix_a=base, mix_b=base)
        return MaterialSpec("preset", preset=base)

    @on(Select.Changed, "#preset, #mix-a, #mix-b")
    def _preset_picked(self, event: Select.Changed) -> None:
        event.stop()
        obj, name = self.current_object, event.select.value
        field = {"preset": "preset", "mix-a": "mix_a", "mix-b": "mix_b"}[event.select.id or ""]
        kind = "preset" if field == "preset" else "mix"
        if obj is None or obj.material.kind != kind or not isinstance(name, str):
            return
        if getattr(obj.material, field) != name:
            setattr(obj.material, field, name)
            self._show_exponent()
            self._object_edited(f"{field.replace('_', ' ')} {name}")

    @on(Slider.Changed, "#mix-t")
    def _mix_t_changed(self, event: Slider.Changed) -> None:
        event.stop()
        obj, slider = self.current_object, event.slider
        if obj is None or obj.material.kind != "mix":
            return
        if slider.value != slider.validate_value(obj.material.t):
            obj.material.t = slider.value
            self._show_exponent()
            self._object_edited("mix t")

    @on(ColorEditor.Changed, "#ambient, #diffuse, #specular")
    def _material_colour_changed(self, event: ColorEditor.Changed) -> None:
        event.stop()
        obj, editor = self.current_object, event.editor
        part = editor.id or ""
        if obj is None or obj.material.kind != "custom" or obj.material.custom is None:
            return
        old = getattr(obj.material.custom, part)
        new = merge_colour(editor.rgb, old)
        if new != old:
            obj.material.custom = dataclasses.replace(obj.material.custom, **{part: new})
            self._object_edited(part)

    @on(Slider.Changed, "#shininess")
    def _shininess_changed(self, event: Slider.Changed) -> None:
        event.stop()
        obj, slider = self.current_object, event.slider
        if obj is None or obj.material.kind != "custom" or obj.material.custom is None:
            return
        if slider.value != slider.validate_value(obj.material.custom.shininess):
            obj.material.custom = dataclasses.replace(obj.material.custom,
                                                      shininess=slider.value)
            self._show_exponent()
            self._object_edited("shininess")

    @on(Slider.Changed, "#object-x, #object-y, #object-z")
    def _object_moved(self, event: Slider.Changed) -> None:
        event.stop()
        obj, slider = self.current_object, event.slider
        axis = AXES.index((slider.id or "")[-1])
        if obj is not None and slider.value != slider.validate_value(obj.position[axis]):
            obj.position = _with(obj.position, axis, slider.value)  # type: ignore[assignment]
            self._object_edited("position")

    @on(Slider.Changed, "#size")
    def _size_changed(self, event: Slider.Changed) -> None:
        event.stop()
        obj, slider = self.current_object, event.slider
        if obj is not None and slider.value != slider.validate_value(max(obj.scale)):
            # The largest component becomes the value; the others keep their proportions.
            old, new = max(obj.scale), slider.value
            obj.scale = tuple(new if c == old else c * new / old
                              for c in obj.scale)  # type: ignore[assignment]
            self._object_edited("size")

    @on(Slider.Changed, "#spin")
    def _spin_changed(self, event: Slider.Changed) -> None:
        event.stop()
        obj, slider = self.current_object, event.slider
        if obj is not None and slider.value != slider.validate_value(obj.spin):
            obj.spin = slider.value
            self._object_edited("spin")

    @on(Select.Changed, "#light")
    def _light_picked(self, event: Select.Changed) -> None:
        event.stop()
        index = event.select.value
        if isinstance(index, int) and index != NO_ITEM and index != self.light_index:
            self.light_index = index
            with self._syncing():
                self._show_lights()

    @on(Button.Pressed, "#add-light")
    def _add_light(self, event: Button.Pressed) -> None:
        event.stop()
        self.scene.lights.append(Light())
        self.light_index = len(self.scene.lights) - 1
        self._limit = max(self._limit, position_limit(self.scene))
        with self._syncing():
            self._show_lights()
        self._edited(f"light {self.light_index + 1} added")

    @on(Button.Pressed, "#remove-light")
    def _remove_light(self, event: Button.Pressed) -> None:
        event.stop()
        if self.current_light is None:
            return
        removed = self.light_index
        del self.scene.lights[removed]
        self.light_index = min(removed, len(self.scene.lights) - 1)
        with self._syncing():
            self._show_lights()
        self._edited(f"light {removed + 1} removed")

    @on(Slider.Changed, "#light-x, #light-y, #light-z")
    def _light_moved(self, event: Slider.Changed) -> None:
        event.stop()
        light, slider = self.current_light, event.slider
        axis = AXES.index((slider.id or "")[-1])
        if light is not None and slider.value != slider.validate_value(light.position[axis]):
            light.position = _with(light.position, axis, slider.value)  # type: ignore[assignment]
            self._light_edited("position")

    @on(ColorEditor.Changed, "#light-ambient, #light-diffuse, #light-specular")
    def _light_colour_changed(self, event: ColorEditor.Changed) -> None:
        event.stop()
        light, editor = self.current_light, event.editor
        part = (editor.id or "").removeprefix("light-")
        if light is None:
            return
        old = getattr(light, part)
        new = merge_colour(editor.rgb, old)
        if new != old:
            setattr(light, part, new)
            self._light_edited(part)

    @on(Checkbox.Changed, "#lamp")
    def _lamp_toggled(self, event: Checkbox.Changed) -> None:
        event.stop()
        light, shown = self.current_light, event.checkbox.value
        if light is None or shown == (light.lamp > 0):
            return
        memo = self._memo.of(light)
        if shown:
            light.lamp = memo.get("lamp", Light().lamp)  # the size it had, or the default
        else:
            memo["lamp"] = light.lamp
            light.lamp = 0.0
        self._light_edited("lamp on" if shown else "lamp off")

    @on(ColorEditor.Changed, "#background")
    def _background_changed(self, event: ColorEditor.Changed) -> None:
        event.stop()
        new = merge_colour(event.editor.rgb, self.scene.background)
        if new != self.scene.background:
            self.scene.background = new
            self._edited("background")

    @on(RadioSet.Changed, "#gamma")
    def _gamma_picked(self, event: RadioSet.Changed) -> None:
        event.stop()
        gamma = event.pressed.name
        if gamma in GAMMAS and gamma != self.scene.gamma:
            self.scene.gamma = gamma
            self._edited(f"gamma {_gamma_label(gamma)}")

    @on(Slider.Changed, "#fov")
    def _fov_changed(self, event: Slider.Changed) -> None:
        event.stop()
        slider = event.slider
        if slider.value != slider.validate_value(self.scene.camera.fov):
            self.scene.camera.fov = slider.value
            self._edited("fov")

    # Messages of child widgets not handled above stay inside the panel too.
    @on(Collapsible.Toggled)
    def _section_toggled(self, event: Collapsible.Toggled) -> None:
        event.stop()
