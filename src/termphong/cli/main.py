"""The `termphong` command: the viewer, and the sub-commands of `args.COMMANDS`.

Exit status: 0 done, 2 bad input (one clear message, no traceback), 1 a fault of our own.
Heavy modules (numba kernels, Textual) are imported only by the subcommand that needs them.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from termphong.cli.args import (
    COMMANDS,
    MAX_FRAMES,
    MAX_TIME,
    UsageError,
    g,
    listing_parser,
    render_parser,
    shader_for,
    viewer_parser,
)
from termphong.util.limits import LimitError
from termphong.util.text import safe_text


def _use_threads(requested: int | None, viewer: bool = False) -> None:
    from termphong.util import threads

    try:
        threads.use(requested if requested is not None else threads.default(viewer))
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] in COMMANDS:
            return COMMANDS[argv[0]].function()(argv[1:])
        return cmd_view(argv)
    except (UsageError, LimitError) as exc:  # the message may quote a file: escape it
        # one line; with TERMPHONG_DEBUG a plugin's whole numba report follows, line by line
        lines = str(exc).splitlines() if os.environ.get("TERMPHONG_DEBUG") else [str(exc)]
        print("\n".join(f"termphong: {safe_text(lines[0])}" if i == 0 else safe_text(line)
                        for i, line in enumerate(lines or [""])), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("termphong: interrupted", file=sys.stderr)
        return 130
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0) if isinstance(exc.code, int) else 2
    except BrokenPipeError:  # `termphong materials | head`: the reader left, nothing is wrong
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # a fault of our own: one line, the traceback only on request
        if os.environ.get("TERMPHONG_DEBUG"):
            raise
        print(f"termphong: internal error: {type(exc).__name__}: {safe_text(exc)} "
              "(set TERMPHONG_DEBUG=1 for the traceback)", file=sys.stderr)
        return 1


def _load(path: str):
    from termphong.scene import SceneError, load_scene

    try:
        return load_scene(path)
    except SceneError as exc:
        raise UsageError(str(exc)) from None


def _occlusion(scene):
    """The scene's ambient occlusion (pipeline.scene_occlusion), its method name resolved
    here, once, and reported with the scene's file and key when unknown."""
    from termphong.renderer.pipeline import scene_occlusion
    from termphong.scene import SceneError

    try:
        return scene_occlusion(scene)
    except SceneError as exc:
        where = "" if scene.path is None else f"{scene.path}: ambient_occlusion.method: "
        raise UsageError(f"{where}{exc}") from None


def _occlusion_progress(done: int, goal: int, width: int = 20) -> None:
    """'ambient occlusion 96/256 rays [#######.............]' on stderr, redrawn in place."""
    bar = "#" * round(width * min(done, goal) / goal)
    end = "\n" if done >= goal else ""
    print(f"\rambient occlusion {min(done, goal)}/{goal} rays [{bar:.<{width}}]", end=end,
          file=sys.stderr, flush=True)


def _shader_failure(exc: Exception) -> str:
    """A broken plugin's one line; with TERMPHONG_DEBUG, numba's whole report after it."""
    error = getattr(exc, "error", None)
    detail = getattr(error, "detail", "") if os.environ.get("TERMPHONG_DEBUG") else ""
    return f"{exc}\n{detail}" if detail else str(exc)


def _in_thread(work):
    """`work()` run in a daemon thread while this one waits for it: a plugin kernel that never
    returns runs without the GIL and cannot be interrupted, but Ctrl-C still reaches this
    thread (KeyboardInterrupt: exit 130), and a daemon thread does not hold the process."""
    import threading

    result: list = []
    failed: list[BaseException] = []

    def run() -> None:
        try:
            result.append(work())
        except BaseException as exc:  # raised again in the waiting thread
            failed.append(exc)

    thread = threading.Thread(target=run, daemon=True, name="termphong-render")
    thread.start()
    while thread.is_alive():
        thread.join(0.1)
    if failed:
        raise failed[0]
    return result[0]


def _progress(done: int, total: int, width: int = 20) -> None:
    """'frame 12/90 [####................]' on stderr, redrawn in place."""
    bar = "#" * round(width * done / total)
    print(f"\rframe {done}/{total} [{bar:.<{width}}]", end="", file=sys.stderr, flush=True)


def _cleanly_on_signals(command):
    """Run `command` so a terminating signal (SIGTERM, SIGHUP, ...) unwinds it like Ctrl-C:
    the atomic writes under way delete their temporary files; exit status 128 + the signal."""
    import functools

    @functools.wraps(command)
    def run(argv: list[str]) -> int:
        from termphong.util.signals import Terminated, raising

        try:
            with raising():
                return command(argv)
        except Terminated as exc:
            print(f"termphong: {exc}; no partial file left", file=sys.stderr)
            return exc.exit_status

    return run


@_cleanly_on_signals
def cmd_render(argv: list[str]) -> int:
    args = render_parser().parse_args(argv)
    from termphong.renderer.image import ANIMATION_FORMATS, MAX_ANIMATION_BYTES, check_fps
    from termphong.util.files import regular_target

    out = Path(args.output)
    suffix = out.suffix.lower()
    animation = suffix in ANIMATION_FORMATS
    if suffix not in (*ANIMATION_FORMATS, ".png", ".npy"):
        raise UsageError(f"{out}: the output must end in {', '.join(ANIMATION_FORMATS)}, "
                         ".png or .npy")
    if args.frames and suffix == ".npy":
        raise UsageError("--frames writes a PNG sequence or an animation: give -o NAME.png, "
                         "NAME.gif, NAME.apng or NAME.webp")
    if (args.overlay or args.probe) and suffix == ".npy":
        raise UsageError("--overlay and --probe draw into the 8-bit picture: give -o NAME.png "
                         "or an animation, not .npy")
    if args.probe and not (0 <= args.probe[0] < args.size[0] and 0 <= args.probe[1] < args.size[1]):
        raise UsageError(f"--probe {args.probe[0]},{args.probe[1]}: outside the "
                         f"{args.size[0]}x{args.size[1]} frame")
    if args.frames and args.frames > MAX_FRAMES:
        raise UsageError(f"--frames: at most {MAX_FRAMES}")
    if args.turntable and not args.frames:
        raise UsageError("--turntable needs --frames N: the frames of one turn")
    count = args.frames or 1
    if animation:
        try:
            check_fps(suffix, args.fps)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    w, h = args.size
    if animation and count * w * h * 3 > MAX_ANIMATION_BYTES:
        raise UsageError(f"--frames {count} at {w}x{h} is {count * w * h * 3 / 1e9:.1f} GB of "
                         "frames, held in memory until the animation is written: at most "
                         f"{MAX_ANIMATION_BYTES / 1e9:.1f} GB (fewer frames or a smaller --size)")
    if not out.parent.is_dir():  # Path("x.png").parent is "."
        raise UsageError(f"{out}: the folder {out.parent} does not exist")
    _use_threads(args.threads)
    last = args.time + (count - 1) / args.fps
    if not abs(last) <= MAX_TIME:
        raise UsageError(f"--frames {count} at --fps {g(args.fps)} end at scene time "
                         f"{g(last)}: at most {g(MAX_TIME)} seconds")
    try:  # refuse a device or FIFO before rendering, not after (atomic_write checks again)
        for i in range(count if args.frames and not animation else 1):
            regular_target(out.with_name(f"{out.stem}_{i:04d}{out.suffix}")
                           if args.frames and not animation else out)
    except OSError as exc:  # not a regular file, or a link loop
        raise UsageError(f"{exc.filename or out}: cannot write: {exc.strerror or exc}") from None
    scene = _load(args.scene)
    shader = shader_for(args.shader, scene)
    light = None if args.light is None else args.light - 1  # the panel's numbers, from 1
    if light is not None and not 0 <= light < len(scene.lights):
        raise UsageError(f"--light {args.light}: the scene has lights 1..{len(scene.lights)}"
                         if scene.lights else f"--light {args.light}: the scene has no lights")
    occlusion = _occlusion(scene)  # one per run: a converging method keeps its tree in it
    import dataclasses

    import numpy as np

    from termphong.mesh import MeshError
    from termphong.occlusion import OcclusionFailed
    from termphong.renderer.compose import Composition, overlaid
    from termphong.renderer.image import save_animation, save_image, to_rgb8
    from termphong.renderer.overlay import Overlays
    from termphong.renderer.pipeline import render
    from termphong.scene.camera import turntable
    from termphong.shading.registry import ShaderError

    overlays = Overlays(wireframe="wireframe" in args.overlay, normals="normals" in args.overlay,
                        probe=args.probe)
    show_progress = bool(args.frames) and sys.stderr.isatty()
    # a converging method's rays take seconds a frame: say how far they are (one frame only)
    ao_progress = (_occlusion_progress if sys.stderr.isatty() and not args.frames
                   and occlusion is not None and occlusion.method.converges else None)

    def frame(i: int):
        placed = (dataclasses.replace(scene, camera=turntable(scene.camera, i / count))
                  if args.turntable else scene)
        image = _in_thread(lambda: render(placed, w, h, shader=shader,
                                          time=args.time + i / args.fps, occlusion=occlusion,
                                          converged=True, progress=ao_progress,
                                          term=args.term, light=light, cull=args.cull))
        if not np.isfinite(image).all():  # black in a PNG, NaN in an NPY: never written
            raise UsageError(f"shading plugin {shader.name!r} ({shader.distribution or '?'}) "
                             f"returned NaN or infinite colours (frame {i}: not written)")
        if show_progress:
            _progress(i + 1, count)
        if overlays:
            composition = Composition(placed, (shader,), (w, h), term=args.term, light=light,
                                      overlays=overlays, cull=args.cull)
            return overlaid(composition, to_rgb8(image, scene.gamma), args.time + i / args.fps)
        return image

    try:
        if animation:
            save_animation((_rgb8(frame(i), scene.gamma) for i in range(count)), out,
                           args.fps)
        else:
            for i in range(count):
                path = out.with_name(f"{out.stem}_{i:04d}{out.suffix}") if args.frames else out
                save_image(frame(i), path, scene.gamma)
    except MeshError as exc:
        raise UsageError(str(exc)) from None
    except ShaderError as exc:  # a plugin that won't compile: one line, the rest on request
        raise UsageError(_shader_failure(exc)) from None
    except OcclusionFailed as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"{exc.filename or out}: cannot write: {exc.strerror or exc}") from None
    finally:
        if show_progress:
            print(file=sys.stderr)
    return 0


def _rgb8(frame, gamma: str):
    """An animation's frame in 8 bits: to_rgb8's, unless overlays made it 8-bit already."""
    from termphong.renderer.image import to_rgb8

    return frame if frame.dtype.kind == "u" else to_rgb8(frame, gamma)


def cmd_shaders(argv: list[str]) -> int:
    listing_parser("shaders").parse_args(argv)
    from termphong import occlusion
    from termphong.shading.registry import discover

    models, errors = discover()
    for m in models.values():  # a plugin's strings are its author's: escape them
        print(safe_text(f"{m.name:<10} {m.stage.value:<7} {m.distribution:<16} "
                        f"{m.description}"))
    methods, ao_errors = occlusion.discover()
    for a in methods.values():
        print(safe_text(f"{a.name:<10} {'ao':<7} {a.distribution:<16} {a.description}"))
    debug = bool(os.environ.get("TERMPHONG_DEBUG"))
    for e in [*errors, *ao_errors]:  # one line each; numba's whole report on request
        detail = e.detail.splitlines() if debug and e.detail else []
        print("\n".join([f"termphong: {safe_text(e)}", *map(safe_text, detail)]),
              file=sys.stderr)
    return 0


def cmd_materials(argv: list[str]) -> int:
    listing_parser("materials").parse_args(argv)
    from termphong.scene.materials import PRESETS

    def rgb(c):
        return " ".join(f"{v:.6g}" for v in c)

    print(f"{'name':<15} {'ambient':<26} {'diffuse':<26} {'specular':<26} shininess")
    for name, m in PRESETS.items():
        print(f"{name:<15} {rgb(m.ambient):<26} {rgb(m.diffuse):<26} {rgb(m.specular):<26} "
              f"{m.shininess:.8g}")
    return 0


def cmd_scenes(argv: list[str]) -> int:
    listing_parser("scenes").parse_args(argv)
    from termphong.scene import bundled_scenes

    scenes = bundled_scenes()
    width = max((len(name) for name, _ in scenes), default=0)
    for name, title in scenes:
        print(safe_text(f"{name:<{width}}  {title}".rstrip()))
    return 0


def cmd_bench(argv: list[str]) -> int:
    try:
        from termphong.bench.sweep import main as bench_main
    except ImportError as exc:
        print(f"termphong bench needs matplotlib: pip install 'termphong[bench]' ({exc})",
              file=sys.stderr)
        return 2
    return bench_main(argv)


def cmd_view(argv: list[str]) -> int:
    args = viewer_parser().parse_args(argv)
    _use_threads(args.threads, viewer=True)
    from termphong.tui.run import run_viewer

    return run_viewer(args)
