"""The viewer's start: every shader's kernels loaded (or compiled) in the background, so a
later key press is instant, and the plugins that cannot be used told once. A plugin that
never returns is given up on by the one hang watch, so the warm-up always ends.
"""

from __future__ import annotations

import functools
import threading

from textual.app import App
from textual.worker import get_current_worker

from termphong import occlusion
from termphong.renderer.kernels import ShadingPass, pass_for
from termphong.renderer.warmup import compile_check
from termphong.scene import Scene, SceneError
from termphong.shading import ShadingModel
from termphong.shading.registry import ShaderError, discover
from termphong.tui.view import WATCH_PERIOD, ShadedView
from termphong.util import hang
from termphong.util.text import safe_text


def warm_up(app: App, models: list[ShadingModel], first: ShadingModel, view: ShadedView,
            scene: Scene) -> None:
    """At the start: tell the broken plugins, check the kernels in the background, and say
    why the scene's ambient occlusion is not drawn if it is not."""
    tell_broken_plugins(app)
    warm_kernels(app, models, first, view)
    tell_occlusion(app, scene)


def tell_broken_plugins(app: App) -> None:
    """A notice per shading plugin that failed to load."""
    for error in discover()[1]:
        app.notify(safe_text(error), title="shading plugin", severity="warning", timeout=8,
                   markup=False)


def tell_occlusion(app: App, scene: Scene) -> None:
    """Say once why the scene's AO method is not drawn (unknown, or a broken plugin); the
    scene keeps its value, so saving does not drop it."""
    for error in occlusion.discover()[1]:
        app.notify(safe_text(error), title="occlusion plugin", severity="warning",
                   timeout=8, markup=False)
    try:
        occlusion.get_method(scene.ambient_occlusion.method)
    except SceneError as exc:
        app.notify(f"{safe_text(exc)}; drawn without it", title="ambient occlusion",
                   severity="warning", timeout=8, markup=False)


def warm_kernels(app: App, models: list[ShadingModel], first: ShadingModel,
                 view: ShadedView) -> None:
    """Check every model's shading pass in a thread worker, `first` first: the render thread
    needs it for the first frame. A check past `view.hang_seconds` is given up on."""
    app.run_worker(functools.partial(_warm, app, models, first, view), name="_warm_kernels",
                   group="warm", exclusive=True, thread=True)


def _warm(app: App, models: list[ShadingModel], first: ShadingModel, view: ShadedView) -> None:
    """Each check runs in a daemon thread of its own, holding only its own pass's lock: a
    plugin that never returns is reported and left to spin; this worker always ends, so
    quitting never waits on it (Textual's thread workers are joined at exit, daemon threads
    are not)."""
    worker = get_current_worker()
    for model in sorted(models, key=lambda m: m is not first):
        check = pass_for(model)  # each model's own (illuminate, stage) pass
        if check.checked or check.broken is not None:
            continue
        failed: list[BaseException] = []
        thread = threading.Thread(target=_check, args=(check, failed), daemon=True,
                                  name=f"termphong-check-{model.name}")
        thread.start()
        while thread.is_alive() and not worker.is_cancelled:
            thread.join(WATCH_PERIOD)
            watch = hang.Watch(view.hang_seconds)  # as it is now: a test may lower it
            call = watch.overdue(thread)
            if call is not None:
                failed.append(ShaderError(str(call.give_up(watch.bound(call)))))
                break
        if worker.is_cancelled:
            return
        for exc in failed:  # notify is thread-safe and never waits on a closing app
            app.notify(safe_text(exc), title="shading plugin", severity="warning",
                       timeout=8, markup=False)


def _check(check: ShadingPass, failed: list[BaseException]) -> None:
    """A warm-up compile check, its failure kept for the warm-up to report."""
    try:
        compile_check(check)
    except (ShaderError, ImportError, OSError) as exc:
        failed.append(exc)
