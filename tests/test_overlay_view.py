"""The overlays in the viewer, headless: f (wireframe), n (normals), b (culling) and the
probe's arrows reach the screen as render_composition draws them."""

from __future__ import annotations

import numpy as np
import pytest

import termphong
from termphong.renderer.compose import Composition, render_composition
from termphong.renderer.overlay import Overlays
from termphong.tui.live_occlusion import LiveOcclusion
from test_occlusion_view import make_app, run_async, screen_pixels, settle, status


@pytest.fixture(autouse=True)
def _warm(warm_shaders):
    return warm_shaders


def _expected(app, **kw) -> np.ndarray:
    state = app.view.frame.state
    c = Composition(app.scene, state.shaders, state.pixels, state.pixel_aspect, **kw)
    rgb8, _ = render_composition(c, app.view.frame.time, [LiveOcclusion()])
    return rgb8


@run_async
async def test_f_n_b_and_the_probe_draw_over_the_view():
    app = make_app(termphong.load_scene("seed"), show_panel=False)
    async with app.run_test(size=(100, 40)) as pilot:
        await settle(pilot, app)
        plain = screen_pixels(app)
        await pilot.press("f")
        await settle(pilot, app)
        wired = screen_pixels(app)
        assert not np.array_equal(wired, plain)
        np.testing.assert_array_equal(wired, _expected(app, overlays=Overlays(wireframe=True)))
        assert "wireframe" in status(app)
        await pilot.press("f", "n", "b")
        await settle(pilot, app)
        np.testing.assert_array_equal(screen_pixels(app),
                                      _expected(app, overlays=Overlays(normals=True), cull=True))
        assert "normals" in status(app) and "back faces culled" in status(app)
        await pilot.press("n", "b", "i")
        await settle(pilot, app)
        probe = (app.pinned.x, app.pinned.y)
        np.testing.assert_array_equal(screen_pixels(app),
                                      _expected(app, overlays=Overlays(probe=probe)))
        await pilot.press("i")
        await settle(pilot, app)
        np.testing.assert_array_equal(screen_pixels(app), plain)


@run_async
async def test_ctrl_drag_moves_the_light_about_the_target_and_r_puts_it_back():
    from termphong.tui.slider import Slider

    scene = termphong.load_scene("seed")
    scene.lights[0].position = (3.0, 2.0, 4.0)  # the seed's light sits at the target
    app = make_app(scene, show_panel=True)
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot, app)
        light, target = app.scene.lights[0], np.array(app.scene.camera.target)
        start = np.array(light.position)
        camera = app.scene.camera
        await pilot.mouse_down(app.view, offset=(20, 10), control=True)
        await pilot.hover(app.view, offset=(30, 12))
        await pilot.mouse_up(app.view, offset=(30, 12), control=True)
        await pilot.pause()
        moved = np.array(app.scene.lights[0].position)
        assert not np.allclose(moved, start) and app.scene.camera == camera  # the light moved
        assert np.linalg.norm(moved - target) == pytest.approx(np.linalg.norm(start - target))
        sliders = [s for s in app.panel.light_editor.query(Slider) if "x" in (s.id or "")]
        assert sliders and any(abs(s.value - moved[0]) < 0.05 for s in sliders)  # it follows
        await settle(pilot, app)
        np.testing.assert_array_equal(screen_pixels(app), _expected(app))
        await pilot.press("escape", "l")  # a mode key does the same without ctrl
        assert app.light_drag
        await pilot.mouse_down(app.view, offset=(20, 10))
        await pilot.hover(app.view, offset=(14, 10))
        await pilot.mouse_up(app.view, offset=(14, 10))
        await pilot.pause()
        assert not np.allclose(app.scene.lights[0].position, moved)
        await pilot.press("r")
        assert np.allclose(app.scene.lights[0].position, start) and app.scene.camera == camera
