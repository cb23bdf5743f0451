"""What `e`, shift+e and ctrl+s write: the view's state rendered again in a Textual thread
worker, as two PNGs (view size and --export-size) or a turntable GIF, and the scene saved.
Names never overwrite a file, nor each other while several exports run at once, and a
failed export leaves nothing half written. In a browser tab the files are downloads instead.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path

import numpy as np
from textual.app import App
from textual.worker import WorkerCancelled, get_current_worker

from termphong import occlusion
from termphong.renderer import pipeline
from termphong.renderer.compose import export_size, render_part, shown_gamma
from termphong.renderer.image import MAX_ANIMATION_BYTES, save_animation, save_image, to_rgb8
from termphong.scene import MESH_EXTENSIONS, Scene, SceneError, save_scene, scene_to_toml
from termphong.scene.camera import turntable
from termphong.tui import browser
from termphong.tui.options import ViewerOptions
from termphong.tui.view import Frame, ViewState
from termphong.util.text import safe_text

TURNTABLE_FPS = 30.0  # the turntable GIF's frame rate (render's default --fps)


def save_target(scene: Scene, fallback: Path) -> Path:
    """A scene file saves in place; a mesh gets a new file beside it, a bundled scene (or none)
    a new file in `fallback`, the export folder."""
    from termphong.scene import scenes_dir

    path = scene.path
    if path is None:
        return _free(fallback / "scene.toml")
    if path.suffix.lower() in MESH_EXTENSIONS:
        return _free(path.with_suffix(".toml"))
    if path.parent == scenes_dir().resolve():
        return _free(fallback / path.name)
    return path


def _free(path: Path, taken: Collection[Path] = ()) -> Path:
    """`path`, or `stem-2.toml`, `stem-3.toml`, ... if it exists or is in `taken`."""
    n = 2
    candidate = path
    while candidate.exists() or candidate in taken:
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
        n += 1
    return candidate


def export_names(folder: Path, size: tuple[int, int], now: datetime | None = None,
                 taken: Collection[Path] = ()) -> tuple[Path, Path]:
    stamp = (now or datetime.now()).strftime("termphong-%Y%m%d-%H%M%S")
    view = _free(folder / f"{stamp}.png", taken)
    return view, _free(folder / f"{view.stem}-{size[0]}x{size[1]}.png", taken)


_claimed: set[Path] = set()  # names of exports being written: taken, though not on disk yet
_claim_lock = threading.Lock()


@contextmanager
def claimed(pick: Callable[[Collection[Path]], tuple[Path, ...]]) -> Iterator[tuple[Path, ...]]:
    """The names `pick(taken)` chooses, kept from every other export until the block ends.

    Exports run in threads, and a name is only on disk once its file is written: five quick
    presses of `e` would otherwise all pick the one name that was free when they started.
    """
    with _claim_lock:
        paths = pick(set(_claimed))
        _claimed.update(paths)
    try:
        yield paths
    finally:
        with _claim_lock:
            _claimed.difference_update(paths)


def _export_occlusion(scene: Scene) -> occlusion.Occlusion | None:
    """The scene's AO for an export, fresh (None when off, or its method is unknown: the
    view drew it without, and said so)."""
    try:
        return pipeline.scene_occlusion(scene)
    except SceneError:
        return None


class Exports:
    """The exports and saving of one viewer `app`, whose notices tell how they went. The
    writers are injectable: a test can make a disk slow or full."""

    def __init__(self, app: App, options: ViewerOptions, *,
                 write_image: Callable[..., None] = save_image,
                 write_animation: Callable[..., None] = save_animation) -> None:
        self._app = app
        self.folder = Path(options.export_dir)
        self.size = options.export_size
        self.turntable_frames = options.turntable_frames
        self.turntable_size = options.turntable_size
        self.write_image, self.write_animation = write_image, write_animation

    @property
    def in_browser(self) -> bool:
        """Where files go, decided here only: in a browser tab (textual-serve's web driver)
        every file is a download, and nothing is written on this machine."""
        return self._app.is_web

    def _writers(self) -> tuple[Callable[..., None], Callable[..., None]]:
        """(write_image, write_animation) for where files go (in_browser)."""
        if self.in_browser:
            return (functools.partial(browser.deliver_image, self._app),
                    functools.partial(browser.deliver_animation, self._app))
        return self.write_image, self.write_animation

    def _notify(self, message: str, **kwargs) -> None:
        """A notice; thread-safe, and unlike call_from_thread never waits on a closing app."""
        self._app.notify(message, **kwargs)

    def still(self, frame: Frame | None) -> None:
        """`e`: the frame shown, again, as two PNGs."""
        if frame is None:
            self._notify("nothing to export yet: no frame has been drawn", severity="warning")
            return
        self._app.run_worker(functools.partial(self._export, frame), name="_export",
                             group="export", thread=True)

    def _export(self, frame: Frame) -> None:
        """Render the shown state again (left shader), at view size and at --export-size,
        with the scene's ambient occlusion refined to its goal (raytraced: the reference)."""
        state, (write_image, _) = frame.state, self._writers()
        with claimed(lambda taken: export_names(self.folder, self.size,
                                                taken=taken)) as (small, large):
            written: list[Path] = []
            try:  # both rendered before either is written: a failure leaves neither file
                images = [self._image(state, frame.time, w, h)
                          for w, h in (export_size(state.composition), self.size)]
                for path, image in zip((small, large), images, strict=True):
                    write_image(image, path, shown_gamma(state.composition))
                    written.append(path)
            except Exception as exc:  # a full disk or a bad folder must not end the session
                for path in [] if self.in_browser else written:
                    path.unlink(missing_ok=True)
                self._notify(f"export failed, nothing written: {safe_text(exc)}",
                             severity="error", markup=False)
                return
        where = "sent to the browser" if self.in_browser else "exported"
        self._notify(f"{safe_text(small)}\n{safe_text(large)}", title=where, markup=False)

    def _image(self, state: ViewState, t: float, width: int, height: int) -> np.ndarray:
        """One exported image of `state`, its AO converged; a converging method's progress
        is shown every quarter of its goal."""
        ao = _export_occlusion(state.scene)
        said = [-1]  # the last quarter of the goal told: the first step is told at once

        def progress(done: int, goal: int) -> None:
            quarter = 4 * done // max(goal, 1)
            if quarter > said[0] and done < goal:
                said[0] = quarter
                self._notify(f"{width}x{height}: AO {done}/{goal} spp", title="exporting",
                             timeout=2)

        return render_part(state.scene, width, height, state.shaders[0], t, ao=ao,
                           ao_only=state.ao_only, converged=True, progress=progress,
                           term=state.term, light=state.light, cull=state.cull)[0]

    def turntable(self, frame: Frame | None) -> None:
        """Shift+e: one camera turn of the frame shown, as a looping GIF."""
        if frame is None:
            self._notify("nothing to export yet: no frame has been drawn", severity="warning")
            return
        w, h = self.turntable_size or export_size(frame.state.composition)
        if self.turntable_frames * w * h * 3 > MAX_ANIMATION_BYTES:
            self._notify(f"{self.turntable_frames} frames at {w}x{h} exceed "
                         f"{MAX_ANIMATION_BYTES / 1e9:g} GB", title="no turntable",
                         severity="error")
            return
        self._app.run_worker(functools.partial(self._turntable, frame, (w, h)),
                             name="_export_turntable", group="export", thread=True)

    def _turntable(self, frame: Frame, size: tuple[int, int]) -> None:
        """One camera turn of the shown state (left shader) as a looping GIF, which plays
        anywhere; scene time steps at TURNTABLE_FPS if the view is playing, else stands."""
        name = datetime.now().strftime("termphong-%Y%m%d-%H%M%S.gif")
        with claimed(lambda taken: (_free(self.folder / name, taken),)) as (path,):
            self._write_turntable(frame, size, path)

    def _write_turntable(self, frame: Frame, size: tuple[int, int], path: Path) -> None:
        """Render and write the turntable to `path`, a name claimed for it."""
        state, n, worker = frame.state, self.turntable_frames, get_current_worker()
        step = 1.0 / TURNTABLE_FPS if state.clock.playing else 0.0
        self._notify(f"{n} frames at {size[0]}x{size[1]}: {safe_text(path.name)}",
                     title="turntable", markup=False)

        ao = _export_occlusion(state.scene)  # one for every frame: a BVH is built once

        def frames():
            for i in range(n):
                if worker.is_cancelled:  # the app is closing: stop, leave no file
                    raise WorkerCancelled()
                scene = dataclasses.replace(state.scene,
                                            camera=turntable(state.scene.camera, i / n))
                image, _ = render_part(scene, *size, state.shaders[0], frame.time + i * step,
                                       ao=ao, ao_only=state.ao_only, converged=True,
                                       term=state.term, light=state.light, cull=state.cull)
                yield to_rgb8(image, shown_gamma(state.composition))
                if (i + 1) % max(1, n // 4) == 0 and i + 1 < n:
                    self._notify(f"frame {i + 1}/{n}", title="turntable", timeout=2)

        try:
            self._writers()[1](frames(), path, TURNTABLE_FPS)
        except WorkerCancelled:
            return
        except Exception as exc:  # a full disk or a bad folder must not end the session
            self._notify(f"turntable failed: {safe_text(exc)}", severity="error", markup=False)
            return
        where = "sent to the browser" if self.in_browser else "exported"
        self._notify(safe_text(path), title=where, markup=False)

    def save(self, scene: Scene, shader: str) -> bool:
        """Ctrl+s: `scene`, drawn with `shader`, to its file (save_target); True once saved,
        the scene then naming that file and shader."""
        if self.in_browser:
            return self._offer(scene, shader)
        target = save_target(scene, self.folder)
        try:
            save_scene(dataclasses.replace(scene, shader=shader), target)
        except SceneError as exc:
            self._notify(safe_text(exc), title="not saved", severity="error", timeout=8,
                         markup=False)
            return False
        scene.path = target.resolve()
        scene.shader = shader
        self._notify(safe_text(target), title="saved", markup=False)
        return True

    def _offer(self, scene: Scene, shader: str) -> bool:
        """Ctrl+s in a browser tab: the scene file as a download, named as the scene's file:
        the scene's own TOML edited as a save over it would (its comments kept), else a new
        file; the server's file is only read."""
        saved = dataclasses.replace(scene, shader=shader)
        base = scene.path.parent if scene.path is not None else self.folder
        name = scene.path.with_suffix(".toml").name if scene.path is not None else "scene.toml"
        try:
            text = _edited_text(scene.path, saved)
            if text is None:
                text = scene_to_toml(saved, base)
        except (TypeError, ValueError, AttributeError, KeyError) as exc:
            self._notify(safe_text(exc), title="not saved", severity="error", markup=False)
            return False
        browser.deliver_scene(self._app, text, name)
        scene.shader = shader
        self._notify(safe_text(name), title="sent to the browser", markup=False)
        return True


def _edited_text(path: Path | None, scene: Scene) -> str | None:
    """The scene file at `path` edited to load as `scene` (what save_scene would write over
    it), or None when there is none to edit, or the edit does not load as `scene`."""
    from termphong.scene.load import parse_text
    from termphong.scene.save import edit_toml

    if path is None or path.suffix.lower() != ".toml":
        return None
    try:
        text = edit_toml(path.read_text(encoding="utf-8"), scene, path.parent, str(path))
        return text if parse_text(text, str(path), path.parent) == scene else None
    except Exception:  # noqa: BLE001 - any failure of the edit: a new file instead
        return None
