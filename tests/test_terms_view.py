"""The terms view in the viewer, headless: `t` cycles the terms of the equation, the panel's
"view only this light" picks one light's share, compare mode shows one term on both halves.
What reaches the screen is compared with termphong.render of the same term at the view's size.
"""

from __future__ import annotations

import numpy as np
import pytest
from textual.widgets import Checkbox

import termphong
from termphong.renderer.compose import Composition, render_composition
from termphong.tui.live_occlusion import LiveOcclusion
from test_occlusion_view import make_app, run_async, screen_pixels, settle, status, view_size


@pytest.fixture(autouse=True)
def _warm(warm_shaders):
    return warm_shaders


@run_async
async def test_t_cycles_the_terms_and_the_screen_shows_each():
    scene = termphong.load_scene("seed")
    app = make_app(scene, show_panel=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot, app)
        w, h = view_size(app)
        t = app.view.frame.time
        for term in ("ambient", "diffuse", "specular", None):
            await pilot.press("t")
            assert app.view.term == term and not app.view.ao_only
            await settle(pilot, app)
            want = termphong.to_rgb8(termphong.render(app.scene, w, h, time=t, term=term),
                                     app.scene.gamma)
            np.testing.assert_array_equal(screen_pixels(app), want)
            assert (f"{term} term" in status(app)) == (term is not None)


@run_async
async def test_with_ambient_occlusion_on_the_cycle_ends_with_the_occlusion_factor():
    scene = termphong.load_scene("ao")
    scene.ambient_occlusion.method = "ssao"
    app = make_app(scene, show_panel=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot, app)
        for _ in range(4):
            await pilot.press("t")
        assert app.view.ao_only and app.view.term is None
        await pilot.press("t")
        assert not app.view.ao_only and app.view.term is None


@run_async
async def test_compare_mode_shows_the_same_term_on_both_halves():
    app = make_app(termphong.load_scene("seed"), show_panel=False)
    async with app.run_test(size=(81, 24)) as pilot:
        await settle(pilot, app)
        await pilot.press("c")
        await pilot.press("t", "t")  # diffuse
        await settle(pilot, app)
        state = app.view.frame.state
        assert state.term == "diffuse" and len(state.shaders) == 2
        want, _ = render_composition(Composition(app.scene, state.shaders, state.pixels,
                                                 term="diffuse"), app.view.frame.time,
                                     [LiveOcclusion(), LiveOcclusion()])
        np.testing.assert_array_equal(screen_pixels(app), want)


@run_async
async def test_the_panel_restricts_the_view_to_one_light():
    scene = termphong.load_scene("lights")
    app = make_app(scene, show_panel=True)
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot, app)
        w, h = view_size(app)
        t = app.view.frame.time
        solo = app.panel.query_one("#solo", Checkbox)
        solo.scroll_visible(animate=False, immediate=True)
        await pilot.pause()
        assert await pilot.click(solo)
        await pilot.pause()
        assert app.view.light == 0 and not app.dirty  # a view of the scene, not an edit
        await settle(pilot, app)
        want = termphong.to_rgb8(termphong.render(app.scene, w, h, time=t, light=0),
                                 app.scene.gamma)
        np.testing.assert_array_equal(screen_pixels(app), want)
        assert "light 1 only" in status(app)
        assert await pilot.click(solo)
        await pilot.pause()
        assert app.view.light is None


@run_async
async def test_e_exports_the_term_the_view_shows(tmp_path):
    from PIL import Image

    from test_occlusion_view import wait_for

    app = make_app(termphong.load_scene("seed"), show_panel=False, export_dir=tmp_path,
                   export_size=(48, 30))
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot, app)
        await pilot.press("t", "t")  # diffuse
        await settle(pilot, app)
        t = app.view.frame.time
        await pilot.press("e")
        await wait_for(pilot, lambda: len(list(tmp_path.glob("*.png"))) >= 2, "no export")
        await app.workers.wait_for_complete()
        large = next(p for p in tmp_path.glob("termphong-*.png") if "48x30" in p.name)
        want = termphong.render(app.scene, 48, 30, time=t, term="diffuse", converged=True)
        np.testing.assert_array_equal(np.asarray(Image.open(large).convert("RGB")),
                                      termphong.to_rgb8(want, app.scene.gamma))
