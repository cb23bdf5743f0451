"""The probe in the viewer, headless: `i` pins it at the centre, the arrows move it, a click
pins it where it lands; the panel shows the numbers `termphong inspect` gives for the frame
on screen, whose `linear` is the very pixel the screen shows."""

from __future__ import annotations

import numpy as np
import pytest

import termphong
from termphong.renderer.inspection import inspect_pixel
from termphong.tui.probe import describe
from test_occlusion_view import make_app, run_async, screen_pixels, settle, view_size


@pytest.fixture(autouse=True)
def _warm(warm_shaders):
    return warm_shaders


async def _numbers(pilot, app, what: str) -> str:
    report = app.panel.probe_report
    for _ in range(500):
        text = str(report.render())
        if what in text:
            return text
        await pilot.pause(0.02)
    raise AssertionError(f"the panel never showed {what!r}: {report.render()}")


@run_async
async def test_i_pins_the_probe_and_the_panel_shows_the_frames_own_pixel():
    scene = termphong.load_scene("seed")
    app = make_app(scene, show_panel=True)
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot, app)
        w, h = view_size(app)
        await pilot.press("i")
        assert app.pinned is not None and (app.pinned.x, app.pinned.y) == (w // 2, h // 2)
        want = inspect_pixel(app.scene, w, h, w // 2, h // 2, app.view.frame.state.shaders[0],
                             app.view.frame.time, pixel_aspect=app.view.frame.state.pixel_aspect)
        text = await _numbers(pilot, app, f"pixel {w // 2},{h // 2}")
        assert text == describe(want)
        shown = screen_pixels(app)[h // 2, w // 2]
        assert want["display"] == list(shown)  # the numbers explain the pixel on screen
        await pilot.press("right", "right", "down")  # the arrows move the probe, not the camera
        camera = app.scene.camera
        assert (app.pinned.x, app.pinned.y) == (w // 2 + 2, h // 2 + 1)
        await _numbers(pilot, app, f"pixel {w // 2 + 2},{h // 2 + 1}")
        assert app.scene.camera == camera
        app.update_status()
        assert f"probe {w // 2 + 2},{h // 2 + 1}" in app.status.text
        await pilot.press("i")
        assert app.pinned is None
        await _numbers(pilot, app, "No probe")


@run_async
async def test_a_click_pins_the_probe_on_the_pixel_under_it():
    scene = termphong.load_scene("seed")
    app = make_app(scene, show_panel=True)
    async with app.run_test(size=(120, 40)) as pilot:
        await settle(pilot, app)
        region = app.view.region
        assert await pilot.click(app.view, offset=(10, 7))
        assert app.pinned is not None and (app.pinned.x, app.pinned.y) == (10, 14)
        text = await _numbers(pilot, app, "pixel 10,14")
        assert region.width > 10 and "linear" in text
        assert np.isfinite([float(v) for v in text.split("linear (")[1].split(")")[0]
                            .split(", ")]).all()
