"""The viewer's ways to see the equation: its terms alone (t, one light from the panel), the
probe's numbers and vectors (i, a click), the wireframe, normals and culling (f, n, b) and a
light dragged by hand (l, ctrl+drag). A mixin of the app: its actions are the app's, what it
keeps is the app's view and panel.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

from textual.worker import Worker, WorkerState

from termphong.renderer.terms import TERMS
from termphong.scene.camera import orbit
from termphong.tui.panel.light_editor import LightEditor
from termphong.tui.probe import Pinned, inspect_state
from termphong.tui.view import ShadedView


class EquationActions:
    """The app's actions that show how a pixel's colour is made (see the module)."""

    pinned: Pinned | None = None  # the probe's pixel (i, a click)
    light_drag = False  # l: the mouse moves the panel's light
    _probed: tuple = ()  # (version, time, pixel) the probe's numbers were last asked for
    view: ShadedView
    panel: Any
    scene: Any

    def action_light_drag(self) -> None:
        """l: the mouse drags the panel's light instead of the camera (or ctrl+drag)."""
        self.light_drag = not self.light_drag
        self.update_status()

    def _move_light(self, yaw: float, pitch: float) -> None:
        """The panel's light over the sphere about the target at its distance, live."""
        index = self.panel.light_editor.index
        if not 0 <= index < len(self.scene.lights):
            return
        light, cam = self.scene.lights[index], self.scene.camera
        if math.dist(light.position, cam.target) < 1e-9:  # no sphere to move it over
            self.notify("the light is at the target: move it off with the panel first",
                        title="light")
            return
        self._moved_lights.setdefault(index, light.position)
        around = dataclasses.replace(cam, position=light.position)
        light.position = orbit(around, yaw, pitch).position
        self.panel.sync_from_scene(self.scene)
        self.scene_edited()

    def action_terms(self) -> None:
        """t: the next term of the equation alone (ambient, diffuse, specular; the occlusion
        factor while AO is on), then the full colour again."""
        steps = [None, *TERMS] + (["occlusion"]
                                  if self.scene.ambient_occlusion.method != "off" else [])
        now = "occlusion" if self.view.ao_only else self.view.term
        shown = steps[(steps.index(now) + 1) % len(steps)] if now in steps else None
        self.view.term = shown if shown in TERMS else None
        self.view.ao_only = shown == "occlusion"
        self.update_status()

    def on_light_editor_solo(self, message: LightEditor.Solo) -> None:
        """The panel's "only this light": the view shows that light's share alone."""
        self.view.light = message.index
        self.update_status()

    # the probe ---------------------------------------------------------------------------

    def action_probe(self) -> None:
        """i: pin the probe at the view's centre (the arrows then move it), or free it."""
        frame = self.view.frame
        if self.pinned is None and frame is not None:
            w, h = frame.state.pixels
            self.pinned = Pinned(w // 2, h // 2)
        else:
            self.pinned = None
        self._inspect()

    def on_shaded_view_clicked(self, message: ShadedView.Clicked) -> None:
        """(A named handler: @on in a mixin is not seen by Textual.)"""
        self.pinned = Pinned(message.x, message.y)
        self._inspect()

    def action_overlay(self, name: str) -> None:
        """f, n: the wireframe, the vertex normals, drawn over the picture or not."""
        shown = self.view.overlays
        self.view.overlays = dataclasses.replace(shown, **{name: not getattr(shown, name)})
        self.update_status()

    def action_cull(self) -> None:
        """b: back-face culling on or off."""
        self.view.cull = not self.view.cull
        self.update_status()

    def _inspect(self) -> None:
        """The numbers behind the pinned pixel of the frame shown, worked out off the UI; its
        vectors drawn at it."""
        pinned = self.pinned
        self.view.overlays = dataclasses.replace(
            self.view.overlays, probe=None if pinned is None else (pinned.x, pinned.y))
        frame = self.view.frame
        if pinned is None or frame is None:
            self.panel.show_probe(None)
            return
        self._probed = (frame.state.version, frame.time, pinned)
        self.run_worker(functools.partial(inspect_state, frame.state, frame.time, pinned),
                        name="_probe", group="probe", thread=True, exclusive=True,
                        exit_on_error=False)

    def on_worker_state_changed(self, event: Worker.StateChanged) -> None:
        worker = event.worker
        if worker.group == "probe" and event.state == WorkerState.SUCCESS and self.pinned:
            self.panel.show_probe(worker.result)

    def _showing(self) -> str:
        """What the view shows if not the whole equation: "diffuse term, light 2"."""
        term = f"{self.view.term} term" if self.view.term else ""
        light = self.view.light
        if light is not None and light < len(self.scene.lights):
            term = f"{term or 'all terms'}, light {light + 1} only"
        shown = self.view.overlays
        extra = [f"probe {self.pinned.x},{self.pinned.y}" if self.pinned else "",
                 "drag moves the light" if self.light_drag else "",
                 "wireframe" if shown.wireframe else "", "normals" if shown.normals else "",
                 "back faces culled" if self.view.cull else ""]
        return ", ".join(filter(None, (term, *extra)))

    def probe_is_stale(self) -> bool:
        """Whether the frame changed under the pinned probe since its numbers were asked."""
        frame = self.view.frame
        return (self.pinned is not None and frame is not None
                and self._probed[:2] != (frame.state.version, frame.time))
