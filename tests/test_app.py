"""The viewer app, headless: what reaches the screen equals termphong.render of the same state.

The app runs paused at scene time 0 (`paused=True`), so every frame is reproducible.
"""

from __future__ import annotations

import asyncio
import dataclasses
import functools
import math
import time

import numpy as np
import pytest
from PIL import Image

import termphong
from screen import cell_colors, read_screen_cell
from termphong.shading import ShadingModel, Stage
from termphong.shading.registry import discover
from termphong.tui.app import TermphongApp
from termphong.tui.keys import help_rows
from termphong.tui.options import ViewerOptions

SCENES = termphong.scene.scenes_dir()
SIZE = (64, 20)


def run_async(test):
    @functools.wraps(test)
    def wrapper(*args, **kwargs):
        asyncio.run(test(*args, **kwargs))

    return wrapper


def seed() -> termphong.Scene:
    return termphong.load_scene(SCENES / "seed.toml")


def make_app(scene=None, recovery=None, **kw) -> TermphongApp:
    kw.setdefault("paused", True)
    kw.setdefault("color_reason", "truecolor: test")
    return TermphongApp(scene or seed(), ViewerOptions(**kw), recovery=recovery)


async def settle(pilot, app: TermphongApp, timeout: float = 60.0) -> None:
    """Wait until the frame on screen is the one for the app's latest state."""
    end = time.monotonic() + timeout
    while not app.view.up_to_date and time.monotonic() < end:
        await pilot.pause(0.02)
    assert app.view.up_to_date, "no frame arrived"
    await pilot.pause(0.05)


def screen_pixels(app: TermphongApp, x0: int = 0, width: int | None = None) -> np.ndarray:
    """The view's cells as read back from the screen: (2 * rows, width, 3) uint8."""
    region = app.view.region
    width = width or region.width
    out = np.zeros((2 * region.height, width, 3), np.uint8)
    for y in range(region.height):
        for x in range(width):
            char, style = read_screen_cell(app.screen, region.x + x0 + x, region.y + y)
            top, bottom = cell_colors(char, style)
            out[2 * y, x], out[2 * y + 1, x] = top, bottom
    return out


def expected(app: TermphongApp, shader: str, width: int | None = None) -> np.ndarray:
    w, rows = app.view.size
    frame = termphong.render(app.scene, width or w, 2 * rows, shader=shader, time=0.0)
    return termphong.to_rgb8(frame, app.scene.gamma)


@pytest.fixture(autouse=True)
def _warm(warm_shaders):
    return warm_shaders


@run_async
async def test_cells_equal_the_frame_and_shader_keys_change_them():
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        assert app.shaders[0] == "blinn"
        np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))
        seen = {}
        names = [m.name for m in app.models]
        for key in "1234":
            await pilot.press(key)
            await settle(pilot, app)
            name = names[int(key) - 1]
            assert app.shaders[0] == name
            shown = screen_pixels(app)
            np.testing.assert_array_equal(shown, expected(app, name))
            seen[name] = shown
        assert not np.array_equal(seen["flat"], seen["phong"])
        assert not np.array_equal(seen["phong"], seen["blinn"])
        status = app.status.text
        assert "flat" not in status and "blinn" in status and "truecolor: test" in status


@run_async
async def test_panel_edits_change_the_scene_and_the_screen():
    scene = seed()
    app = make_app(scene)
    async with app.run_test(size=(110, 30)) as pilot:
        await settle(pilot, app)
        before = screen_pixels(app)
        await pilot.press("f2")
        await pilot.pause(0.2)
        from textual.widgets import Button

        from termphong.tui.slider import Slider

        panel = app.query_one("#panel")
        assert panel.display
        panel.query_one("#add-light", Button).press()
        await pilot.pause(0.2)
        assert len(app.scene.lights) == 2 and app.dirty
        await settle(pilot, app)
        lit = screen_pixels(app)
        assert not np.array_equal(before, lit)
        np.testing.assert_array_equal(lit, expected(app, "blinn"))
        shininess = panel.query_one("#shininess", Slider)
        shininess.value = shininess.max
        await pilot.pause(0.2)
        await settle(pilot, app)
        np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))


@run_async
async def test_compare_mode_shows_both_shaders_labelled():
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        await pilot.press("c")
        await settle(pilot, app)
        assert app.shaders == ["phong", "blinn"]
        width = app.view.size.width
        left = (width - 1) // 2
        right = width - 1 - left
        np.testing.assert_array_equal(screen_pixels(app, 0, left),
                                      expected(app, "phong", left))
        np.testing.assert_array_equal(screen_pixels(app, left + 1, right),
                                      expected(app, "blinn", right))
        labels = str(app.query_one("#left-label").render()), str(
            app.query_one("#right-label").render())
        assert "Phong" in labels[0] and "Blinn" in labels[1]
        await pilot.press("right_square_bracket")  # right half: the shader after blinn
        await settle(pilot, app)
        names = [m.name for m in app.models]
        assert app.shaders[1] == names[(names.index("blinn") + 1) % len(names)]


@run_async
async def test_export_writes_pngs_equal_to_render(tmp_path):
    app = make_app(export_dir=tmp_path, export_size=(96, 54))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        await pilot.press("d", "left")  # move and orbit: the export follows the camera
        await settle(pilot, app)
        await pilot.press("e")
        end = time.monotonic() + 30
        while len(list(tmp_path.glob("*.png"))) < 2 and time.monotonic() < end:
            await pilot.pause(0.05)
        await app.workers.wait_for_complete()
        files = sorted(tmp_path.glob("termphong-*.png"), key=lambda p: len(p.name))
        assert len(files) == 2 and files[1].name.endswith("-96x54.png")
        w, rows = app.view.size
        for path, (ew, eh) in zip(files, [(w, 2 * rows), (96, 54)], strict=True):
            image = np.asarray(Image.open(path))
            want = termphong.to_rgb8(termphong.render(app.scene, ew, eh, "blinn", 0.0))
            np.testing.assert_array_equal(image, want)


@run_async
async def test_save_writes_a_scene_that_loads_back_equal(tmp_path):
    source = tmp_path / "mine.toml"
    termphong.save_scene(seed(), source)
    app = make_app(termphong.load_scene(source))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        app.scene.objects[0].spin = 12.5
        app.scene_edited()
        await pilot.press("2", "up", "ctrl+s")
        await pilot.pause(0.1)
        assert not app.dirty
        loaded = termphong.load_scene(source)
        assert loaded == app.scene and loaded.shader == app.models[1].name
        assert loaded.objects[0].spin == 12.5


@run_async
async def test_a_mesh_session_saves_a_new_scene_beside_the_mesh(tmp_path):
    mesh = tmp_path / "spot.obj"
    mesh.write_bytes((SCENES / "spot.obj").read_bytes())
    app = make_app(termphong.load_scene(mesh))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        await pilot.press("ctrl+s")
        await pilot.pause(0.1)
    saved = tmp_path / "spot.toml"
    assert saved.exists() and termphong.load_scene(saved) == app.scene


@run_async
async def test_quit_with_unsaved_edits_asks_first():
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        app.scene.background = (0.5, 0.1, 0.1)
        app.scene_edited()
        await pilot.press("q")
        await pilot.pause(0.1)
        assert type(app.screen).__name__ == "ConfirmQuit"
        await pilot.press("escape")
        await pilot.pause(0.1)
        assert app.is_running and type(app.screen).__name__ == "ViewerScreen"
        await pilot.press("question_mark")
        await pilot.pause(0.1)
        assert type(app.screen).__name__ == "HelpScreen"
        rows = dict(help_rows(app, app.models))
        assert "1 .. 9" in rows and "mouse drag" in rows and "tab" in rows
        await pilot.press("escape", "q", "q")
        await pilot.pause(0.1)
    assert app.return_code == 0


@run_async
async def test_resize_re_renders_and_too_small_shows_a_message():
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        await pilot.resize_terminal(80, 24)
        await settle(pilot, app)
        assert app.view.frame.state.cells == (80, 22)
        np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))
        await pilot.resize_terminal(20, 6)
        await pilot.pause(0.2)
        text = str(app.query_one("#too-small").render())
        assert "too small" in text and app.query_one("#too-small").display
        assert not app.query_one("#main").display
        await pilot.resize_terminal(70, 20)
        await settle(pilot, app)
        assert app.query_one("#main").display and app.view.frame.state.cells == (70, 18)
        np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))


@run_async
async def test_orbit_fly_and_zoom_move_the_camera_and_r_resets_it():
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        start = app.scene.camera
        await pilot.press("left", "w", "space")
        assert app.scene.camera.position != start.position
        for _ in range(40):
            await pilot.press("minus")
        assert app.scene.camera.fov == 120.0
        await pilot.press("r")
        assert app.scene.camera == start
        await settle(pilot, app)
        np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))


# A plugin that raises, and one that returns NaN: the app reports them and keeps running.


def raising_illuminate(position, normal, view, material, lights):  # not njit: cannot compile
    raise RuntimeError("this plugin is broken")


@pytest.fixture(scope="module")
def nan_model():
    import numba

    @numba.njit(cache=False)
    def nan_illuminate(position, normal, view, material, lights):
        return math.nan, 0.0, 0.0

    return ShadingModel("nan", "NaN", Stage.FACE, nan_illuminate, "returns NaN")


@run_async
async def _check_failing_plugin(model: ShadingModel):
    models = [*discover()[0].values(), model]
    app = make_app(models=models)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
        await pilot.press(str(len(models)))
        end = time.monotonic() + 120
        while not app._notifications and time.monotonic() < end:
            await pilot.pause(0.05)
        await settle(pilot, app)
        assert app.is_running and app.shaders[0] == "blinn"
        assert any(model.name in n.message for n in app._notifications)
        np.testing.assert_array_equal(screen_pixels(app), expected(app, "blinn"))


def test_a_raising_plugin_leaves_the_app_running():
    _check_failing_plugin(ShadingModel("broken", "Broken", Stage.FACE, raising_illuminate))


def test_a_nan_plugin_leaves_the_app_running(nan_model):
    _check_failing_plugin(nan_model)


@run_async
async def test_a_still_scene_is_drawn_once_per_change():
    """Nothing spins (and no lamp): playing the clock must not re-render the same picture."""
    scene = seed()
    for obj in scene.objects:
        obj.spin = 0.0
    for light in scene.lights:
        light.lamp = 0.0
    app = make_app(scene, paused=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot, app)
        frames = app.stats.frames
        await pilot.pause(0.5)  # 30 frame periods at the default 60 fps cap
        assert app.stats.frames == frames
        app.update_status()  # as its timer does; "still" once no edit came for 0.3 s
        assert "still" in app.status.text
        await pilot.press("w")  # an edit draws exactly the new picture
        await settle(pilot, app)
        assert app.stats.frames == frames + 1
        assert np.array_equal(screen_pixels(app), expected(app, app.shaders[0]))


def test_animated_is_what_moves_with_time():
    from termphong.renderer.pipeline import animated

    scene = seed()
    assert animated(scene)
    for obj in scene.objects:
        obj.spin = 0.0
    assert animated(scene)  # the lamp cube still spins
    scene.lights[0].lamp = 0.0
    assert not animated(scene)


def screen_text(app: TermphongApp) -> str:
    """What the screen shows, as text (the compositor's strips, one line per row)."""
    strips = app.screen._compositor.render_strips()  # noqa: SLF001
    return "\n".join("".join(segment.text for segment in strip).rstrip() for strip in strips)


@run_async
async def test_names_from_files_and_plugins_show_literally():
    """A "[" in an object's name or a plugin's name and title shows as written, never read as
    Textual or Rich markup ("[b]" and "[bold]" are styles to them); a control character shows
    escaped: the object picker, the compare label, the status bar and the help screen."""
    name = "a[b]c [bold]x"
    scene = seed()
    scene.objects[0].name = name
    models = list(discover()[0].values())
    blinn = next(m for m in models if m.name == "blinn")
    plugin = dataclasses.replace(blinn, name="[i]blinn", title=f"{name}\x1b")
    app = make_app(scene, models=[plugin, *models], shader=plugin, show_panel=True)
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot, app)
        await pilot.press("c")
        await settle(pilot, app)
        shown = screen_text(app)
        assert f"{name} ({scene.objects[0].mesh})" in shown  # the object picker
        assert f"◀ {name}\\x1b" in shown  # the compare label, the title's ESC escaped
        assert "[i]blinn | " in app.status.text
        await pilot.press("question_mark")
        await pilot.pause(0.2)
        assert "1 [i]blinn" in screen_text(app)


@run_async
async def test_a_file_material_edited_in_the_panel_is_saved(tmp_path, monkeypatch):
    """The panel's edit of one of the mesh file's materials reaches the frame and the saved
    scene (as [objects.file_materials.NAME]), not only the panel."""
    from termphong.tui.slider import Slider

    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "two.obj").write_text("mtllib two.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\n"
                                      "v -1 1 0\nusemtl red\nf 1 2 3\nf 1 3 4\n")
    (tmp_path / "two.mtl").write_text("newmtl red\nKa 0.1 0 0\nKd 0.8 0.1 0.1\n"
                                      "Ks 0.5 0.5 0.5\nNs 64\n")
    app = make_app(termphong.load_scene(tmp_path / "two.obj"), show_panel=True)
    async with app.run_test(size=(120, 80)) as pilot:
        await settle(pilot, app)
        green = app.panel.query_one("#file-diffuse").query_one("#green", Slider)
        green.focus()
        await pilot.pause()
        await pilot.press("end")
        await settle(pilot, app)
        assert app.dirty
        await pilot.press("ctrl+s")
        await pilot.pause(0.1)
        assert not app.dirty
    saved = termphong.load_scene(tmp_path / "two.toml")
    assert saved == app.scene
    assert saved.objects[0].material.file_edits["red"].diffuse == (0.8, 1.0, 0.1)


@run_async
async def test_a_detail_chain_finishing_as_the_app_closes_is_no_error(monkeypatch):
    """The status timer notices a mesh's detail chain becoming ready (lod.progress() empties)
    and redraws. The chain may be any earlier view's, finishing at any moment: also once the
    app's widgets are gone, which must change nothing and raise nothing."""
    from termphong.mesh import lod

    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot, app)
    shown = app.view.frame
    monkeypatch.setattr(lod, "progress", lambda: [("ball.ply", 0.5)])
    app.update_status()  # a chain is being built, with the app closed
    assert "(detail ball.ply 50%)" in app.status.text
    monkeypatch.setattr(lod, "progress", lambda: [])
    app.update_status()  # ... and is ready now: no redraw, nothing raised
    assert app.view.up_to_date and app.view.frame is shown
