"""The Object section of the side panel: pick an object, and edit its material (preset, mix,
custom, or a mesh file's own), position, size and spin. Switching the material mode keeps the
object's look wherever possible, and what the other modes held is remembered, so trying a
mode and going back loses nothing.
"""

from __future__ import annotations

import dataclasses
from pathlib import PurePath

from rich.markup import escape
from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.containers import Vertical
from textual.widgets import ContentSwitcher, RadioButton, RadioSet, Select, Static

from termphong.mesh import FileMaterial, load_file
from termphong.scene import MaterialSpec, Scene, SceneObject
from termphong.scene.materials import PRESETS, Material
from termphong.scene.model import DEFAULT_PRESET, FileEdit
from termphong.tui.color_editor import ColorEditor, to_hex
from termphong.tui.panel.editor import LABEL_WIDTH, NO_ITEM, Choice, Editor, merge_colour
from termphong.tui.panel.scalars import OBJECT_SCALARS
from termphong.tui.slider import Slider
from termphong.util.text import safe_text

KINDS: tuple[str, ...] = ("preset", "mix", "custom", "file")
"""The material modes, as `MaterialSpec.kind` spells them ("file": mesh files only)."""

EXPONENT_SPAN = 1000.0  # the file exponent slider's range, widened to show a larger exponent

PARTS = ("ambient", "diffuse", "specular")
_PRESET_FIELDS = {"preset": "preset", "mix-a": "mix_a", "mix-b": "mix_b"}  # Select id: field


def nearest_preset(material: Material) -> str:
    """The preset closest to `material` (Euclidean over ka, kd, ks and shininess)."""
    target = material.as_array(1.0)
    return min(PRESETS, key=lambda name: float(((PRESETS[name].as_array(1.0) - target) ** 2)
                                               .sum()))


def _preset_options() -> list[tuple[Text, str]]:
    """Each preset's name after a swatch of its diffuse colour."""
    return [(Text.assemble(("██ ", to_hex(PRESETS[name].diffuse)), name), name)
            for name in PRESETS]


def file_materials(obj: SceneObject) -> list[FileMaterial]:
    """The materials of the object's mesh file, one per name, in the file's order."""
    if obj.mesh_path is None:
        return []
    first: dict[str, FileMaterial] = {}  # glTF materials may share a name
    for material in load_file(obj.mesh_path, obj.smooth).materials:  # cached
        if material is not None:
            first.setdefault(material.name, material)
    return list(first.values())


def converted(spec: MaterialSpec, kind: str, memo: dict[str, MaterialSpec]) -> MaterialSpec:
    """`spec` in mode `kind`, keeping its look where possible (module doc); `memo` holds the
    specs this object had in other modes, and gets `spec`."""
    if spec.kind != "custom":  # custom always starts afresh from the current look
        memo[spec.kind] = spec
    material = spec.resolve()
    if kind == "custom":
        return MaterialSpec("custom", custom=material)
    if kind in memo:
        return dataclasses.replace(memo[kind])
    if kind == "file":
        return MaterialSpec("file")
    if spec.kind == "preset":
        base = spec.preset
    elif spec.kind == "mix":
        base = spec.mix_a if spec.t >= 0.5 else spec.mix_b
    else:
        base = nearest_preset(material)
    if kind == "mix":
        return MaterialSpec("mix", mix_a=base, mix_b=base)
    return MaterialSpec("preset", preset=base)


class MaterialEditor(Editor):
    """The Object section of the side panel.

    Switching an object's material mode keeps its look wherever possible:

    - to custom: starts from the effective material (a preset's or a mix's values);
    - to mix: the mix last used for this object, else both parents = the current preset (or
      the preset nearest a custom material) at the default t, so the look is unchanged until
      you pick another parent;
    - to preset: the preset last used for this object, else the dominant parent of a mix
      (a if t >= 0.5), else the preset nearest a custom material.

    A mode switch replaces the object's MaterialSpec with a fresh one holding only the active
    mode's fields (so a saved scene loads back equal, and a render thread never reads a spec
    half converted); what the other modes held is remembered per object for as long as the
    editor shows that scene.

    A mesh file has a fourth mode, "file": its own materials, listed by name and each edited
    (ka, kd, ks and the Phong exponent itself, as the file gives it). The edits live in the
    spec (`MaterialSpec.file_edits`, saved as `[objects.file_materials.NAME]`); any other
    mode overrides all of the file's materials, and switching back to "file" brings the edits
    back.
    """

    def __init__(self, scene: Scene, *, id: str | None = "object-editors") -> None:
        super().__init__(scene, id=id)
        self.index = 0 if scene.objects else NO_ITEM
        self.file_name = ""  # the file material picked in "file" mode

    @property
    def subject(self) -> SceneObject | None:
        """The picked object, if the scene has any."""
        objects = self.scene.objects
        return objects[self.index] if 0 <= self.index < len(objects) else None

    def describe(self, what: str) -> str:
        obj = self.subject
        return f"{safe_text(obj.name)}: {what}" if obj is not None else what

    def sync_from_scene(self, scene: Scene) -> None:
        """Show `scene`; the picked object stays picked where it still exists."""
        self.index = min(max(self.index, 0), len(scene.objects) - 1)
        super().sync_from_scene(scene)

    def compose(self) -> ComposeResult:
        yield self.picker("object", self._options(), self.index)
        sliders = {row.id: self.scalar_slider(row) for row in OBJECT_SCALARS}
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
                    for id in ("mix-a", "mix-b"):
                        yield Select(_preset_options(), allow_blank=False, compact=True, id=id)
                    yield sliders["mix-t"]
                with Vertical(id="custom-editor"):
                    for part in PARTS:
                        yield ColorEditor(label=part, id=part)
                    yield sliders["shininess"]
                with Vertical(id="file-editor"):  # material = "file": a mesh file's own
                    yield Static("the mesh file's own materials: a mode above overrides them",
                                 classes="note")
                    yield Static(f"the file defines none: drawn {DEFAULT_PRESET}",
                                 classes="note", id="file-none")
                    yield Select([("", NO_ITEM)], allow_blank=False, compact=True,  # set when shown
                                 id="file-material")
                    with Vertical(id="file-fields"):
                        for part in PARTS:
                            yield ColorEditor(label=part, id=f"file-{part}")
                        yield Slider(label="exp", format="{:.1f}", label_width=LABEL_WIDTH,
                                     id="file-exponent")
            yield Static(id="exponent")
            yield Static("position", classes="field")
            for id in ("object-x", "object-y", "object-z", "size", "spin"):
                yield sliders[id]
        yield Static("The scene has no objects.", classes="note", id="no-objects")

    def _options(self) -> list[tuple[str, int]]:
        # escaped: a Select parses its prompts as markup, and "[" in a name must stay a "["
        options = [(escape(safe_text(f"{obj.name} ({PurePath(obj.mesh).name})")), i)
                   for i, obj in enumerate(self.scene.objects)]
        return options or [("no objects", NO_ITEM)]

    # -- showing (never posts) ------------------------------------------------------------------

    def show(self) -> None:
        self.set_options(self.query_one("#object", Select), self._options(), self.index)
        self._show_object()

    def _show_object(self) -> None:
        obj = self.subject
        self.query_one("#object-editor").display = obj is not None
        self.query_one("#no-objects").display = obj is None
        if obj is None:
            return
        self.set_select(self.query_one("#object", Select), self.index)
        self._show_material(obj)
        self.show_scalars()

    def _show_material(self, obj: SceneObject) -> None:
        spec = obj.material
        file_button = next(b for b in self.query_one("#kind", Choice).query(RadioButton)
                           if b.name == "file")
        file_button.display = obj.is_mesh_file
        file_button.disabled = not obj.is_mesh_file
        self.query_one("#kind", Choice).show(spec.kind)
        self.query_one("#material", ContentSwitcher).current = f"{spec.kind}-editor"
        if spec.kind == "preset":
            self.set_select(self.query_one("#preset", Select), spec.preset)
        elif spec.kind == "mix":
            self.set_select(self.query_one("#mix-a", Select), spec.mix_a)
            self.set_select(self.query_one("#mix-b", Select), spec.mix_b)
        elif spec.kind == "custom":
            material = spec.resolve()
            for part in PARTS:
                self.query_one(f"#{part}", ColorEditor).rgb = getattr(material, part)
        elif spec.kind == "file":
            self._show_file_materials(obj)
        self._show_exponent(obj)

    def _show_file_materials(self, obj: SceneObject) -> None:
        found = file_materials(obj)
        names = [m.name for m in found]
        if self.file_name not in names:
            self.file_name = names[0] if names else ""
        select = self.query_one("#file-material", Select)
        select.display = bool(names)
        self.query_one("#file-fields").display = bool(names)
        self.query_one("#file-none").display = not names
        if names:  # Text: a name is shown as it is, never read as markup
            options = [(Text(safe_text(name)), i) for i, name in enumerate(names)]
            self.set_options(select, options, names.index(self.file_name))  # type: ignore[arg-type]
            self._show_file_fields(obj)

    def _picked_file_material(self, obj: SceneObject) -> FileMaterial | None:
        """The picked file material as the scene draws it (with its edits)."""
        for material in file_materials(obj):
            if material.name == self.file_name:
                return obj.material.edited(material)
        return None

    def _show_file_fields(self, obj: SceneObject) -> None:
        material = self._picked_file_material(obj)
        if material is None:
            return
        for part in PARTS:
            self.query_one(f"#file-{part}", ColorEditor).rgb = getattr(material, part)
        slider = self.query_one("#file-exponent", Slider)
        slider.min, slider.max, slider.step = 0.0, max(EXPONENT_SPAN, material.exponent), 0.1
        slider.value = material.exponent
        slider.refresh()

    def _show_exponent(self, obj: SceneObject) -> None:
        if obj.material.kind == "file":
            material = self._picked_file_material(obj)
            self.query_one("#exponent", Static).update(
                f"exponent {material.exponent:.4g} (the file's own: unscaled)"
                if material is not None else "")
            return
        shininess = obj.material.resolve().shininess
        scale = self.scene.shininess_scale
        self.query_one("#exponent", Static).update(
            f"exponent {shininess * scale:.4g} = {shininess:.4g} × {scale:g}")

    # -- edits ------------------------------------------------------------------------------------

    def edited(self, what: str) -> None:
        obj = self.subject
        if obj is not None:  # a preset, a mix's t or the shininess may have changed
            self._show_exponent(obj)
        super().edited(what)

    @on(Select.Changed, "#object")
    def _object_picked(self, event: Select.Changed) -> None:
        event.stop()
        index = event.select.value
        if isinstance(index, int) and index != NO_ITEM and index != self.index:
            self.index = index
            with self.syncing():
                self._show_object()

    @on(Select.Changed, "#file-material")
    def _file_material_picked(self, event: Select.Changed) -> None:
        event.stop()
        obj, index = self.subject, event.select.value
        names = [m.name for m in file_materials(obj)] if obj is not None else []
        if obj is None or not isinstance(index, int) or not 0 <= index < len(names):
            return
        if names[index] != self.file_name:  # picking what to edit edits nothing
            self.file_name = names[index]
            with self.syncing():
                self._show_file_fields(obj)
                self._show_exponent(obj)

    def _edit_file_material(self, obj: SceneObject, field: str, value: object) -> None:
        """Set one field of the picked file material's edit: a new dict, never mutated."""
        edits = dict(obj.material.file_edits)
        edits[self.file_name] = dataclasses.replace(edits.get(self.file_name, FileEdit()),
                                                    **{field: value})
        obj.material.file_edits = edits
        self.edited(self.describe(f"{safe_text(self.file_name)} {field}"))

    @on(ColorEditor.Changed, "#file-ambient, #file-diffuse, #file-specular")
    def _file_colour_changed(self, event: ColorEditor.Changed) -> None:
        event.stop()
        obj, editor = self.subject, event.editor
        part = (editor.id or "").removeprefix("file-")
        material = self._picked_file_material(obj) if obj is not None else None
        if obj is None or obj.material.kind != "file" or material is None:
            return
        old = getattr(material, part)
        new = merge_colour(editor.rgb, old)
        if new != old:
            self._edit_file_material(obj, part, new)

    @on(Slider.Changed, "#file-exponent")
    def _file_exponent_changed(self, event: Slider.Changed) -> None:
        event.stop()
        obj = self.subject
        material = self._picked_file_material(obj) if obj is not None else None
        if obj is None or obj.material.kind != "file" or material is None:
            return
        if event.slider.value != event.slider.validate_value(material.exponent):
            self._edit_file_material(obj, "exponent", float(event.slider.value))
            self._show_exponent(obj)

    @on(RadioSet.Changed, "#kind")
    def _kind_picked(self, event: RadioSet.Changed) -> None:
        event.stop()
        obj, kind = self.subject, event.pressed.name
        if obj is None or kind not in KINDS or kind == obj.material.kind:
            return
        # One assignment, so a render thread never sees a half-converted spec.
        obj.material = converted(obj.material, kind, self.memo.of(obj))
        with self.syncing():
            self._show_material(obj)
            self.show_scalars()  # the mode's own slider (t or shininess)
        self.edited(self.describe(f"material {kind}"))

    @on(Select.Changed, "#preset, #mix-a, #mix-b")
    def _preset_picked(self, event: Select.Changed) -> None:
        event.stop()
        obj, name = self.subject, event.select.value
        field = _PRESET_FIELDS[event.select.id or ""]
        kind = "preset" if field == "preset" else "mix"
        if obj is None or obj.material.kind != kind or not isinstance(name, str):
            return
        if getattr(obj.material, field) != name:
            setattr(obj.material, field, name)
            self.edited(self.describe(f"{field.replace('_', ' ')} {name}"))

    @on(ColorEditor.Changed, "#ambient, #diffuse, #specular")
    def _colour_changed(self, event: ColorEditor.Changed) -> None:
        event.stop()
        obj, editor = self.subject, event.editor
        part = editor.id or ""
        if obj is None or obj.material.kind != "custom" or obj.material.custom is None:
            return
        old = getattr(obj.material.custom, part)
        new = merge_colour(editor.rgb, old)
        if new != old:
            obj.material.custom = dataclasses.replace(obj.material.custom, **{part: new})
            self.edited(self.describe(part))

