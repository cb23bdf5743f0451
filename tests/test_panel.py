"""The side panel: every user edit changes the Scene in place and posts SceneEdited once;
nothing is posted on mount, on sync_from_scene or on show_shader."""

from __future__ import annotations

import asyncio
import copy
import functools
from collections.abc import Callable, Coroutine
from typing import Any

import pytest
from textual import events
from textual.app import App, ComposeResult
from textual.message import Message
from textual.pilot import Pilot
from textual.widget import Widget
from textual.widgets import Button, Checkbox, Input, OptionList, RadioButton, Select

import termphong
from termphong.scene import Light, MaterialSpec, Scene, SceneObject
from termphong.scene.camera import FOV_RANGE
from termphong.scene.materials import PRESETS, Material, mix
from termphong.tui.color_editor import ColorEditor
from termphong.tui.panel import (
    SCALARS,
    Choice,
    Panel,
    merge_colour,
    nearest_preset,
    position_limit,
)
from termphong.tui.slider import Slider

SCENES = termphong.scene.scenes_dir()
PANEL_WIDTH = 40


def run_async(test: Callable[..., Coroutine[Any, Any, None]]) -> Callable[..., None]:
    """Run an async test with asyncio.run (no pytest-asyncio plugin is installed)."""

    @functools.wraps(test)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        asyncio.run(test(*args, **kwargs))

    return wrapper


def seed() -> Scene:
    return termphong.load_scene(SCENES / "seed.toml")


class PanelApp(App[None]):
    """The panel on its own, recording what reaches the app."""

    CSS = "Screen { layout: horizontal; }"

    def __init__(self, scene: Scene | None = None, shader: str = "blinn") -> None:
        super().__init__()
        self.scene = scene if scene is not None else seed()
        self.shader = shader
        self.edits: list[str] = []
        self.picks: list[str] = []
        self.leaked: list[Message] = []  # child widgets' messages that escaped the panel

    def compose(self) -> ComposeResult:
        yield Panel(self.scene, termphong.shaders(), shader=self.shader)

    def on_mount(self) -> None:
        self.message_signal.subscribe(self, self._seen, immediate=True)

    def _seen(self, message: Message) -> None:
        module = type(message).__module__
        if not isinstance(message, events.Event) and module.startswith(
            ("textual.widgets", "termphong.tui.slider", "termphong.tui.color_editor")
        ):
            self.leaked.append(message)

    def on_panel_scene_edited(self, event: Panel.SceneEdited) -> None:
        self.edits.append(event.what)

    def on_panel_shader_picked(self, event: Panel.ShaderPicked) -> None:
        self.picks.append(event.name)

    @property
    def panel(self) -> Panel:
        return self.query_one(Panel)

    def get(self, selector: str, kind: type[Any] = Widget) -> Any:
        return self.panel.query_one(selector, kind)

    @property
    def cube(self) -> SceneObject:
        return self.scene.objects[0]


async def settle(pilot: Pilot[None]) -> None:
    await pilot.pause()
    await pilot.pause()


async def press_on(pilot: Pilot[None], widget: Widget, *keys: str) -> None:
    """Focus `widget` (which scrolls it into view) and type `keys`."""
    widget.focus()
    await pilot.pause()
    await pilot.press(*keys)
    await settle(pilot)


async def click(pilot: Pilot[None], widget: Widget) -> None:
    widget.scroll_visible(animate=False, immediate=True)
    await pilot.pause()
    while widget.has_class("-active"):  # a Button ignores clicks while it shows the last one
        await pilot.pause(0.02)
    assert await pilot.click(widget)
    await settle(pilot)


async def pick_kind(pilot: Pilot[None], app: PanelApp, kind: str) -> None:
    """Choose a material mode with the keyboard, as a user would."""
    choice = app.get("#kind", Choice)
    names = [b.name for b in choice.query(RadioButton)]
    cursor = names.index(choice.choice)  # the cursor sits on the pressed button
    steps = names.index(kind) - cursor
    keys = ["right"] * steps if steps > 0 else ["left"] * -steps
    await press_on(pilot, choice, *keys, "enter")


def screen_lines(app: App[None]) -> list[str]:
    strips = app.screen._compositor.render_strips()  # noqa: SLF001
    return ["".join(segment.text for segment in strip).rstrip() for strip in strips]


# --------------------------------------------------------------------------------------------
# Pure helpers.


def test_nearest_preset_of_a_preset_is_itself() -> None:
    for name, material in PRESETS.items():
        assert nearest_preset(material) == name


def test_merge_colour_keeps_untouched_bright_channels() -> None:
    # The editor shows (2, 0.5, 3) as (1, 0.5, 1); only green was edited.
    assert merge_colour((1.0, 0.2, 1.0), (2.0, 0.5, 3.0)) == (2.0, 0.2, 3.0)
    assert merge_colour((0.3, 0.5, 1.0), (2.0, 0.5, 3.0)) == (0.3, 0.5, 3.0)


def test_position_limit_follows_the_scene_extent() -> None:
    assert position_limit(seed()) == 10.0  # everything within ~4 of the origin
    far = Scene(lights=[Light(position=(0.0, 0.0, 30.0))])
    assert position_limit(far) == 60.0


# --------------------------------------------------------------------------------------------
# Mounting and showing.


@run_async
async def test_mount_posts_nothing_and_shows_the_scene() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        assert app.edits == [] and app.picks == [] and app.leaked == []
        scene, cube = app.scene, app.cube
        assert app.get("#object", Select).value == 0
        assert app.get("#kind", Choice).choice == "preset"
        assert app.get("#preset", Select).value == cube.material.preset == "cyan_plastic"
        assert app.get("#object-x", Slider).value == cube.position[0]
        assert app.get("#spin", Slider).value == cube.spin
        assert app.get("#light-x", Slider).value == scene.lights[0].position[0]
        assert app.get("#light-diffuse", ColorEditor).rgb == scene.lights[0].diffuse
        assert app.get("#lamp", Checkbox).value is True
        assert app.get("#background", ColorEditor).rgb == scene.background
        assert app.get("#gamma", Choice).choice == scene.gamma
        assert app.get("#fov", Slider).value == scene.camera.fov
        shaders = app.get("#shader", OptionList)
        names = [m.name for m in termphong.shaders()]
        assert shaders.highlighted == names.index("blinn")
        assert "exponent 128 = 0.25 × 512" in str(app.get("#exponent").render())


@run_async
async def test_the_panel_fits_in_40_columns() -> None:
    app = PanelApp()
    async with app.run_test(size=(100, 50)) as pilot:
        await settle(pilot)
        panel = app.panel
        assert panel.outer_size.width == PANEL_WIDTH
        assert panel.max_scroll_x == 0  # nothing wider than the panel
        inner = panel.scrollable_content_region.width
        for widget in panel.query("*"):
            if widget.display and widget.is_mounted:
                assert widget.outer_size.width <= inner, widget
        # the last column is the scrollbar, whose thumb depends on how long the panel is
        lines = [line[:PANEL_WIDTH - 1].rstrip() for line in screen_lines(app)]
        assert lines[1] == " ▼ Shader"
        assert lines[2] == " ○ Flat  flat · face"
        assert lines[3] == "   One colour per triangle (Phong"
        assert lines[11] == " ● Blinn-Phong  blinn · pixel"
        assert " ▼ Object" in lines
        start = lines.index(" ▼ Object")
        assert lines[start + 1 : start + 6] == [
            " cube (cube)                        ▼",
            "",
            " material",
            " ▐●▌ preset  ▐●▌ mix  ▐●▌ custom",
            " ██ cyan_plastic                    ▼",
        ]


@run_async
async def test_a_scene_without_objects_or_lights() -> None:
    app = PanelApp(Scene(lights=[]))
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        assert not app.get("#object-editor").display
        assert app.get("#no-objects").display
        assert not app.get("#light-editor").display
        assert app.get("#remove-light", Button).disabled
        assert app.edits == [] and app.leaked == []


# --------------------------------------------------------------------------------------------
# Material edits.


@run_async
async def test_preset_change_with_the_keyboard() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        names = list(PRESETS)
        await press_on(pilot, app.get("#preset", Select), "enter", "down", "enter")
        after = names[names.index("cyan_plastic") + 1]
        assert app.cube.material == MaterialSpec("preset", preset=after)
        assert app.edits == [f"cube: preset {after}"]
        assert app.leaked == []


@run_async
async def test_custom_starts_from_the_preset_and_edits_colours_and_shininess() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        await pick_kind(pilot, app, "custom")
        assert app.cube.material == MaterialSpec("custom", custom=PRESETS["cyan_plastic"])
        assert app.edits == ["cube: material custom"]
        assert app.get("#diffuse", ColorEditor).rgb == PRESETS["cyan_plastic"].diffuse

        red = app.get("#diffuse", ColorEditor).query_one("#red", Slider)
        await press_on(pilot, red, "end")
        _, g, b = PRESETS["cyan_plastic"].diffuse
        assert app.cube.material.custom.diffuse == (1.0, g, b)  # other channels exact
        assert app.edits[1:] == ["cube: diffuse"]

        await press_on(pilot, app.get("#shininess", Slider), "right")
        assert app.cube.material.custom.shininess == pytest.approx(0.251)
        assert app.edits[2:] == ["cube: shininess"]
        assert "exponent 128.5 = 0.251 × 512" in str(app.get("#exponent").render())
        expected = Material(PRESETS["cyan_plastic"].ambient, (1.0, g, b),
                            PRESETS["cyan_plastic"].specular, app.get("#shininess").value)
        assert app.scene.material_array(app.cube).tolist() == expected.as_array(512).tolist()

        await pick_kind(pilot, app, "preset")  # back to the preset it had
        assert app.cube.material == MaterialSpec("preset", preset="cyan_plastic")
        assert app.edits[3:] == ["cube: material preset"]
        assert app.leaked == []


@run_async
async def test_mix_t_resolves_exactly_as_materials_mix() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        await pick_kind(pilot, app, "mix")
        # Both parents are the preset, at the default t: the look is unchanged.
        default_t = MaterialSpec("mix").t
        assert app.cube.material == MaterialSpec("mix", mix_a="cyan_plastic",
                                                 mix_b="cyan_plastic", t=default_t)
        app.get("#mix-b", Select).value = "gold"  # what the Select does for a user's pick
        await settle(pilot)
        assert app.cube.material.mix_b == "gold"
        await press_on(pilot, app.get("#mix-t", Slider), "right")
        t = app.cube.material.t
        assert t == pytest.approx(default_t + 0.01)
        assert app.cube.material.resolve() == mix(PRESETS["cyan_plastic"], PRESETS["gold"], t)
        assert app.edits == ["cube: material mix", "cube: mix b gold", "cube: mix t"]


@run_async
async def test_picking_an_object_edits_nothing_and_shows_it() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        app.get("#object", Select).value = 1
        await settle(pilot)
        pyramid = app.scene.objects[1]
        assert app.get("#preset", Select).value == pyramid.material.preset == "gold"
        assert app.get("#object-x", Slider).value == pyramid.position[0]
        assert app.edits == []
        await press_on(pilot, app.get("#spin", Slider), "left")
        assert pyramid.spin == 59.0 and app.cube.spin == 55.0
        assert app.edits == ["pyramid: spin"]
        await press_on(pilot, app.get("#size", Slider), "right")
        assert pyramid.scale == (1.51, 1.51, 1.51)
        assert app.edits[1:] == ["pyramid: size"]


@run_async
async def test_a_mixed_material_shows_its_parents_and_t() -> None:
    app = PanelApp(termphong.load_scene(SCENES / "mix.toml"))
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        mixed = next(i for i, o in enumerate(app.scene.objects) if o.material.kind == "mix")
        app.get("#object", Select).value = mixed
        await settle(pilot)
        spec = app.scene.objects[mixed].material
        assert app.get("#kind", Choice).choice == "mix"
        assert app.get("#material").current == "mix-editor"
        assert app.get("#mix-a", Select).value == spec.mix_a
        assert app.get("#mix-b", Select).value == spec.mix_b
        assert app.get("#mix-t", Slider).value == spec.t
        assert app.edits == [] and app.leaked == []
        await pick_kind(pilot, app, "preset")  # a mix's dominant parent (a at t = 0.5)
        assert app.scene.objects[mixed].material == MaterialSpec("preset", preset=spec.mix_a)


# --------------------------------------------------------------------------------------------
# Lights.


@run_async
async def test_light_position_edit() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        light = app.scene.lights[0]
        await press_on(pilot, app.get("#light-x", Slider), "shift+right")
        assert light.position == (pytest.approx(0.1), 0.0, 0.0)
        assert app.edits == ["light 1: position"]


@run_async
async def test_light_colour_edit_keeps_bright_channels() -> None:
    scene = seed()
    scene.lights[0].diffuse = (2.0, 0.5, 3.0)
    app = PanelApp(scene)
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        green = app.get("#light-diffuse", ColorEditor).query_one("#green", Slider)
        await press_on(pilot, green, "home")
        assert scene.lights[0].diffuse == (2.0, 0.0, 3.0)
        assert app.edits == ["light 1: diffuse"]


@run_async
async def test_add_and_remove_lights() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        lights = app.scene.lights
        await click(pilot, app.get("#add-light", Button))
        assert len(lights) == 2 and lights[1] == Light()
        assert app.edits == ["light 2 added"]
        assert app.get("#light", Select).value == 1
        assert app.get("#light-z", Slider).value == Light().position[2]
        assert app.get("#lights-section").title == "Lights (2)"

        await click(pilot, app.get("#remove-light", Button))
        assert len(lights) == 1 and app.edits[1:] == ["light 2 removed"]
        await click(pilot, app.get("#remove-light", Button))
        assert lights == [] and app.edits[2:] == ["light 1 removed"]
        assert not app.get("#light-editor").display
        assert app.get("#remove-light", Button).disabled

        await click(pilot, app.get("#add-light", Button))
        assert lights == [Light()] and app.edits[3:] == ["light 1 added"]
        assert app.get("#light-editor").display
        assert app.leaked == []


@run_async
async def test_lamp_toggle_restores_the_size() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        light, lamp = app.scene.lights[0], app.get("#lamp", Checkbox)
        size = light.lamp
        await press_on(pilot, lamp, "space")
        assert light.lamp == 0.0 and app.edits == ["light 1: lamp off"]
        await press_on(pilot, lamp, "space")
        assert light.lamp == size and app.edits[1:] == ["light 1: lamp on"]


@run_async
async def test_lamp_of_a_lampless_light_turns_on_at_the_default_size() -> None:
    scene = seed()
    scene.lights[0].lamp = 0.0
    app = PanelApp(scene)
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        assert app.get("#lamp", Checkbox).value is False
        await press_on(pilot, app.get("#lamp", Checkbox), "space")
        assert scene.lights[0].lamp == Light().lamp


# --------------------------------------------------------------------------------------------
# Scene settings.


@run_async
async def test_background_gamma_and_fov() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        scene = app.scene
        hex_input = app.get("#background", ColorEditor).query_one(Input)
        await press_on(pilot, hex_input, "end", *["backspace"] * 7, *"#102030")
        assert scene.background == (16 / 255, 32 / 255, 48 / 255)
        assert app.edits == ["background"]

        await press_on(pilot, app.get("#gamma", Choice), "right", "enter")
        assert scene.gamma == "srgb" and app.edits[1:] == ["gamma sRGB"]

        fov = app.get("#fov", Slider)
        assert (fov.min, fov.max) == FOV_RANGE
        await press_on(pilot, fov, "right")
        assert scene.camera.fov == 45.5 and app.edits[2:] == ["fov"]
        assert app.leaked == []


# --------------------------------------------------------------------------------------------
# The scalar slider table.

# Written out here, independently of the table: the scene field each slider must change (seed's
# first object, "cube", and first light) and the edit it reports.
SCALAR_FIELDS: dict[str, tuple[Callable[[Scene], float], str]] = {
    **{f"object-{axis}": ((lambda s, i=i: s.objects[0].position[i]), "cube: position")
       for i, axis in enumerate("xyz")},
    "size": (lambda s: s.objects[0].scale[0], "cube: size"),
    "spin": (lambda s: s.objects[0].spin, "cube: spin"),
    "mix-t": (lambda s: s.objects[0].material.t, "cube: mix t"),
    "shininess": (lambda s: s.objects[0].material.custom.shininess, "cube: shininess"),
    **{f"light-{axis}": ((lambda s, i=i: s.lights[0].position[i]), "light 1: position")
       for i, axis in enumerate("xyz")},
    "fov": (lambda s: s.camera.fov, "fov"),
    "ao-radius": (lambda s: s.ambient_occlusion.radius, "AO radius"),
    "ao-samples": (lambda s: s.ambient_occlusion.samples, "AO samples"),
}
MODE_FOR = {  # sliders shown only in one material mode
    "mix-t": MaterialSpec("mix", mix_a="gold", mix_b="ruby"),
    "shininess": MaterialSpec("custom", custom=PRESETS["ruby"]),
}


def _read(field: Callable[[Scene], float], scene: Scene) -> float | None:
    try:
        return field(scene)
    except AttributeError:  # the shininess of a material that is not custom
        return None


@run_async
async def test_the_slider_table_drives_every_scalar_slider() -> None:
    assert set(SCALARS) == set(SCALAR_FIELDS)
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        for id, (field, what) in SCALAR_FIELDS.items():
            scene = seed()
            if id in MODE_FOR:
                scene.objects[0].material = MODE_FOR[id]
            app.panel.sync_from_scene(scene)
            await settle(pilot)
            slider = app.get(f"#{id}", Slider)
            assert slider.value == field(scene), id  # shown from the scene
            before = copy.deepcopy(scene)
            app.edits.clear()
            await press_on(pilot, slider, "right")
            assert field(scene) == slider.value == pytest.approx(field(before) + slider.step), id
            assert app.edits == [what]
            for other, (other_field, _) in SCALAR_FIELDS.items():  # and nothing else
                if other != id:
                    assert _read(other_field, scene) == _read(other_field, before), (id, other)
        assert app.leaked == []


# --------------------------------------------------------------------------------------------
# Shaders.


@run_async
async def test_shader_pick_posts_shader_picked() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        shaders = app.get("#shader", OptionList)
        await press_on(pilot, shaders, "up", "enter")  # from blinn up to phong
        assert app.picks == ["phong"] and app.edits == []
        assert app.panel.shader == "phong"
        assert str(shaders.get_option("phong").prompt.renderables[0]).startswith("● Phong")
        await pilot.press("enter")  # the shader in use again: nothing to tell
        await settle(pilot)
        assert app.picks == ["phong"] and app.leaked == []


@run_async
async def test_show_shader_posts_nothing() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        app.panel.show_shader("flat")
        await settle(pilot)
        shaders = app.get("#shader", OptionList)
        assert shaders.highlighted == 0
        prompts = [str(o.prompt.renderables[0]) for o in shaders.options]
        assert prompts[0].startswith("● Flat")
        assert sum(p.startswith("●") for p in prompts) == 1
        assert app.picks == [] and app.edits == [] and app.leaked == []


# --------------------------------------------------------------------------------------------
# Syncing from the scene.


@run_async
async def test_sync_from_a_new_scene_updates_the_controls_silently() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        old = copy.deepcopy(app.scene)
        new = termphong.load_scene(SCENES / "lights.toml")
        new.objects[0].material = MaterialSpec("custom", custom=PRESETS["ruby"])
        new.camera.fov = 30.0
        app.panel.sync_from_scene(new)
        await settle(pilot)
        assert app.edits == [] and app.picks == [] and app.leaked == []
        assert app.get("#kind", Choice).choice == "custom"
        assert app.get("#diffuse", ColorEditor).rgb == PRESETS["ruby"].diffuse
        assert app.get("#fov", Slider).value == 30.0
        assert app.get("#gamma", Choice).choice == "srgb"
        assert app.get("#background", ColorEditor).rgb == new.background
        assert app.get("#light-x", Slider).value == new.lights[0].position[0]
        assert app.get("#lights-section").title == f"Lights ({len(new.lights)})"

        # Edits now go to the new scene; the old one is left alone.
        await press_on(pilot, app.get("#fov", Slider), "right")
        assert new.camera.fov == 30.5 and app.scene.camera.fov == old.camera.fov
        assert app.scene == old
        assert app.edits == ["fov"]


@run_async
async def test_sync_after_an_edit_elsewhere() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        app.scene.camera.fov = 60.0  # say, the mouse wheel zoomed
        app.scene.objects[0].material.preset = "ruby"
        app.panel.sync_from_scene(app.scene)
        await settle(pilot)
        assert app.get("#fov", Slider).value == 60.0
        assert app.get("#preset", Select).value == "ruby"
        assert app.edits == [] and app.leaked == []


@run_async
async def test_a_message_from_before_a_sync_writes_nothing_back() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        new = seed()
        new.camera.fov = 30.0
        app.get("#fov", Slider).value = 80.0  # a user edit, its message still queued...
        app.panel.sync_from_scene(new)  # ...when another scene arrives
        await settle(pilot)
        assert new.camera.fov == 30.0
        assert app.get("#fov", Slider).value == 30.0
        assert app.edits == []


# --------------------------------------------------------------------------------------------
# A mesh file's own materials.

MARKUP_NAME = "[b]blue"  # read as Textual markup it would show as a bold "blue"
TWO_OBJ = """mtllib two.mtl
v -1 -0.5 0
v 0 -0.5 0
v 0 0.5 0
v -1 0.5 0
v 1 -0.5 0
v 1 0.5 0
usemtl red
f 1 2 3
f 1 3 4
usemtl [b]blue
f 2 5 6
f 2 6 3
"""
TWO_MTL = """newmtl red
Ka 0.1 0 0
Kd 0.8 0.1 0.1
Ks 0.5 0.5 0.5
Ns 64
newmtl [b]blue
Ka 0 0 0.1
Kd 0.1 0.1 0.8
Ks 0.2 0.2 0.2
Ns 8
"""


@pytest.fixture
def two_materials(tmp_path, monkeypatch) -> Scene:
    """A hand-written OBJ+MTL with two materials, one named like markup, as a scene."""
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "two.obj").write_text(TWO_OBJ)
    (tmp_path / "two.mtl").write_text(TWO_MTL)
    return termphong.load_scene(tmp_path / "two.obj")


def drawn_materials(scene: Scene) -> dict[str, list[float]]:
    """What the next frame draws each part with: [ka, kd, ks, exponent] by item name."""
    from termphong.renderer import pipeline
    from termphong.shading.registry import get_shader

    setup = pipeline.prepare(scene, 40, 30, get_shader("blinn"))
    return {item.name: item.material.tolist() for item in setup.items
            if not item.name.startswith("lamp")}


@run_async
async def test_the_file_materials_are_listed_by_name_and_each_edited(two_materials,
                                                                      tmp_path) -> None:
    app = PanelApp(two_materials)
    async with app.run_test(size=(PANEL_WIDTH, 80)) as pilot:
        await settle(pilot)
        assert app.get("#kind", Choice).choice == "file"
        picker = app.get("#file-material", Select)
        names = ["[b]blue", "red"]  # the file's order (trimesh's)
        assert [str(prompt) for prompt, _ in picker._options] == names  # noqa: SLF001
        shown = picker.value
        lines = screen_lines(app)
        assert any(f" {names[shown]} " in line for line in lines)  # literally, not as markup
        assert app.edits == [] and app.leaked == []

        picker.value = names.index("red")  # what the Select does for a user's pick
        await settle(pilot)
        assert app.edits == []  # picking what to edit edits nothing
        assert app.get("#file-diffuse", ColorEditor).rgb == (0.8, 0.1, 0.1)
        assert app.get("#file-exponent", Slider).value == 64.0
        assert "exponent 64 (the file's own: unscaled)" in str(app.get("#exponent").render())

        green = app.get("#file-diffuse", ColorEditor).query_one("#green", Slider)
        await press_on(pilot, green, "end")
        await press_on(pilot, app.get("#file-exponent", Slider), "right")
        assert app.edits == ["two: red diffuse", "two: red exponent"]
        assert "exponent 64.1 (the file's own: unscaled)" in str(app.get("#exponent").render())
        drawn = drawn_materials(app.scene)
        assert drawn["two: red"] == pytest.approx([0.1, 0, 0, 0.8, 1.0, 0.1, 0.5, 0.5, 0.5,
                                                   64.1])
        assert drawn[f"two: {MARKUP_NAME}"] == [0, 0, 0.1, 0.1, 0.1, 0.8, 0.2, 0.2, 0.2, 8]

        picker.value = names.index(MARKUP_NAME)
        await settle(pilot)
        blue = app.get("#file-specular", ColorEditor).query_one("#red", Slider)
        await press_on(pilot, blue, "home")
        assert app.edits[2:] == [f"two: {MARKUP_NAME} specular"]
        assert drawn_materials(app.scene)[f"two: {MARKUP_NAME}"][6:9] == [0.0, 0.2, 0.2]

        # Saving keeps every edit; the file loads back equal.
        out = tmp_path / "saved.toml"
        termphong.save_scene(app.scene, out)
        assert termphong.load_scene(out) == app.scene
        assert drawn_materials(termphong.load_scene(out)) == drawn_materials(app.scene)

        # A preset overrides all of the file's materials; back to "file", the edits are back.
        edited = drawn_materials(app.scene)
        await pick_kind(pilot, app, "preset")
        assert app.scene.objects[0].material == MaterialSpec("preset", preset="pearl")
        assert list(drawn_materials(app.scene)) == ["two"]
        await pick_kind(pilot, app, "file")
        assert drawn_materials(app.scene) == edited
        assert app.edits[3:] == ["two: material preset", "two: material file"]
        assert app.leaked == []


@run_async
async def test_file_mode_is_offered_for_mesh_files_only(two_materials) -> None:
    scene = two_materials
    scene.objects.append(SceneObject(name="cube", mesh="cube"))
    app = PanelApp(scene)
    async with app.run_test(size=(100, 80)) as pilot:
        await settle(pilot)
        file_button = next(b for b in app.get("#kind", Choice).query(RadioButton)
                           if b.name == "file")
        assert file_button.display
        panel, inner = app.panel, app.panel.scrollable_content_region.width
        for widget in panel.query("*"):  # four modes still fit in the panel
            if widget.display and widget.is_mounted:
                assert widget.outer_size.width <= inner, widget
        app.get("#object", Select).value = 1
        await settle(pilot)
        assert not file_button.display and file_button.disabled
        assert app.edits == []


@run_async
async def test_a_mesh_file_without_materials_says_so(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "plain.obj").write_text(TWO_OBJ.replace("mtllib two.mtl\n", "")
                                        .replace("usemtl red\n", "")
                                        .replace("usemtl [b]blue\n", ""))
    app = PanelApp(termphong.load_scene(tmp_path / "plain.obj"))
    async with app.run_test(size=(PANEL_WIDTH, 80)) as pilot:
        await settle(pilot)
        assert app.get("#kind", Choice).choice == "file"
        assert app.get("#file-none").display and not app.get("#file-material").display
        assert not app.get("#file-fields").display
        assert any("the file defines none: drawn pearl" in line for line in screen_lines(app))
        assert app.edits == [] and app.leaked == []


# Ambient occlusion.


@run_async
async def test_ao_method_pick_with_the_keyboard_edits_the_scene_only() -> None:
    app = PanelApp()
    async with app.run_test(size=(PANEL_WIDTH, 60)) as pilot:
        await settle(pilot)
        choice = app.get("#ao-method", Choice)
        names = [b.name for b in choice.query(RadioButton)]
        assert names == termphong.occlusion.names() and choice.choice == "off"
        assert app.get("#ao-note").display is False
        assert app.get("#ao-radius", Slider).value == app.scene.ambient_occlusion.radius
        assert app.get("#ao-samples", Slider).value == app.scene.ambient_occlusion.samples
        await press_on(pilot, choice, "down", "enter")  # the cursor starts on "off"
        assert app.scene.ambient_occlusion.method == names[1]
        assert app.edits == [f"AO method {names[1]}"] and app.leaked == []
        scene = seed()
        scene.ambient_occlusion.method = "raytraced"
        app.edits.clear()
        app.panel.sync_from_scene(scene)  # silently
        await settle(pilot)
        assert app.get("#ao-method", Choice).choice == "raytraced" and app.edits == []
