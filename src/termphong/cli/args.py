"""The command line's grammar: the table of sub-commands, argparse with one-line errors, and
the value types it checks.

Kept apart from the commands so the benchmark (a face of its own) can build its parser with
the same errors without importing the commands, which import it.
"""

from __future__ import annotations

import argparse
import importlib
import textwrap
from dataclasses import dataclass
from pathlib import Path

from termphong.renderer.terms import TERMS
from termphong.util.limits import MAX_FRAME_SIDE
from termphong.util.text import safe_text


@dataclass(frozen=True)
class Command:
    """A sub-command: its line in `termphong --help`, and the function that runs it, named as
    "module:function" and imported only when the command runs (its heavy imports stay its own)."""

    summary: str
    target: str

    def function(self):
        module, _, name = self.target.partition(":")
        return getattr(importlib.import_module(module), name)


# The sub-commands, in the order `termphong --help` lists them; a new command is one entry.
COMMANDS: dict[str, Command] = {
    "render": Command("Render a scene or mesh to PNG, NPY, GIF, APNG or WebP, no terminal",
                      "termphong.cli.main:cmd_render"),
    "inspect": Command("Print the numbers behind one pixel, as JSON",
                       "termphong.cli.inspect:cmd_inspect"),
    "serve": Command("Serve the viewer to web browsers: a viewer of its own per tab",
                     "termphong.cli.serve:cmd_serve"),
    "scenes": Command("List the bundled scenes: name and title",
                      "termphong.cli.main:cmd_scenes"),
    "shaders": Command("List the shading plugins and the ambient occlusion methods",
                       "termphong.cli.main:cmd_shaders"),
    "materials": Command("List the material presets", "termphong.cli.main:cmd_materials"),
    "bench": Command("Measure speed against accuracy of every shading model, with charts",
                     "termphong.cli.main:cmd_bench"),
}
MAX_PIXELS = 8192 * 8192
MAX_FRAMES = 100_000
MAX_TIME = 1e9  # seconds of scene time: spin * time stays finite (spin < 1e6 degrees/s)


class UsageError(Exception):
    """Bad input found after argument parsing: printed as one line, exit status 2."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors: "termphong render: the following arguments are
    required: scene (termphong render --help)" instead of a usage block and the error."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: {safe_text(message)} (see {self.prog} --help)\n")


def g(x: float) -> str:
    """1e9 rather than 1e+09."""
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT such as 640x480, not {text!r}") from None
    if w < 1 or h < 1 or w * h > MAX_PIXELS or max(w, h) > MAX_FRAME_SIDE:
        raise argparse.ArgumentTypeError(
            f"{text}: width and height must be 1 to {MAX_FRAME_SIDE} and at most {MAX_PIXELS} "
            "pixels in all")
    return w, h


def pixel(text: str) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y such as 320,240, not {text!r}") from None
    return x, y


def positive(kind):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, not {text!r}") from None
        if not value > 0 or value != value or value == float("inf"):
            raise argparse.ArgumentTypeError(f"must be a positive number, not {text}")
        return value
    return parse


def bandwidth(text: str) -> float:
    from termphong.terminal.link import parse_bandwidth

    try:
        return parse_bandwidth(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--bandwidth: ")) from None


def finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, not {text!r}") from None
    if not abs(value) <= MAX_TIME:
        raise argparse.ArgumentTypeError(f"must be a number from -{g(MAX_TIME)} to "
                                         f"{g(MAX_TIME)} (seconds), not {text}")
    return value


def shader_for(name: str | None, scene):
    """The ShadingModel `--shader` (or else the scene) names, resolved at the command's edge,
    once; a name from the scene is reported with the scene's file and key (UsageError)."""
    from termphong.shading.registry import ShaderError, get_shader

    try:
        return get_shader(name or scene.shader)
    except ShaderError as exc:
        where = "" if name or scene.path is None else f"{scene.path}: shader: "
        raise UsageError(f"{where}{exc}") from None


SOURCE_PYPROJECT = Path(__file__).resolve().parents[3] / "pyproject.toml"  # in a checkout


def version(pyproject: Path = SOURCE_PYPROJECT) -> str:
    """The installed distribution's version; run from a source tree that was never installed
    (PYTHONPATH=src), the tree's pyproject.toml says it; else "unknown"."""
    from importlib import metadata

    try:
        return metadata.version("termphong")
    except metadata.PackageNotFoundError:
        pass
    import tomllib

    try:
        project = tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]
        if project["name"] == "termphong":
            return str(project["version"])
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError):
        pass
    return "unknown"


class _Version(argparse.Action):
    """`--version`, looked up only when asked: the metadata scan costs the viewer's start 10 ms."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"termphong {version()}")  # on stdout, as argparse's own version action
        parser.exit()


def commands_help() -> str:
    """The sub-commands, one line each, as git and pip list theirs."""
    column = max(map(len, COMMANDS)) + 4
    lines = [f"  {name:<{column - 2}}{command.summary}" for name, command in COMMANDS.items()]
    return "commands (termphong COMMAND --help for its options):\n" + "\n".join(lines)


def viewer_parser() -> argparse.ArgumentParser:
    intro = ("A shading-model viewer for the terminal: flat, Gouraud, Phong and Blinn-Phong, "
             "live, on a scene or a mesh file; or one of the commands below.")
    p = ArgumentParser(
        prog="termphong",
        usage="termphong [SCENE|MESH] [options]\n       termphong COMMAND [options]",
        description=f"{textwrap.fill(intro, 79)}\n\n{commands_help()}",
        epilog="Inside the viewer press ? for every key binding.",
        formatter_class=argparse.RawDescriptionHelpFormatter,  # the commands' lines as written
    )
    p.add_argument("--version", action=_Version, help="print termphong's version and exit")
    p.add_argument("scene", nargs="?", metavar="SCENE|MESH",
                   help="a scene (.toml), a mesh file (OBJ, STL, PLY, GLB, OFF) or a bundled "
                   "scene's name (termphong scenes lists them); default: the bundled demo "
                   "scene, seed")
    p.add_argument("--shader", help="the shader to start with (termphong shaders lists them)")
    p.add_argument("--fps", type=positive(float), help="frame cap (default 60; 30 over SSH)")
    p.add_argument("--colors", choices=("auto", "truecolor", "256", "16"), default="auto",
                   help="colour mode (default: detected from COLORTERM and TERM)")
    p.add_argument("--graphics", choices=("auto", "kitty", "sixel", "halfblocks"),
                   default="auto",
                   help="how the view is drawn: real pixels through the kitty graphics "
                   "protocol or sixel, or two half-block pixels per cell (default: ask the "
                   "terminal; half-blocks inside tmux or screen)")
    p.add_argument("--bandwidth", type=bandwidth, metavar="BYTES/S",
                   help="the link's byte budget for every presenter, e.g. 4M or 500K: frames "
                   "are skipped (never queued) to stay under it (default: none locally; over "
                   "SSH 4M for pixels, 1M for half-blocks, 300K in 256 or 16 colours)")
    p.add_argument("--quality", type=int, choices=range(4, 9), metavar="BITS",
                   help="truecolor bits per channel, 4..8 (default 8): fewer bits send fewer "
                   "bytes, undithered (dithering would cost more bytes than it saves), so "
                   "with some banding; 256 and 16 colours are always dithered")
    p.add_argument("--exit-after", type=positive(float), metavar="SECONDS",
                   help="quit SECONDS after the first frame and print a JSON stats line to "
                   "stderr")
    p.add_argument("--export-dir", default=".",
                   help="where exported PNGs and turntables go (default: here)")
    p.add_argument("--export-size", type=size, default=(1920, 1080), metavar="WxH",
                   help="size of the high-resolution export (default 1920x1080)")
    p.add_argument("--turntable-frames", type=positive(int), default=60, metavar="N",
                   help="frames of the turntable GIF that shift+e exports: one camera turn "
                   "at 30 fps (default 60)")
    p.add_argument("--turntable-size", type=size, metavar="WxH",
                   help="size of the turntable GIF (default: the view's size in square pixels)")
    threads_option(p, "every core; one fewer on machines with 2 or fewer, for the UI")
    return p


def threads_option(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--threads", type=positive(int), metavar="N",
                   help=f"threads that draw a frame (default: TERMPHONG_THREADS, else {default})")


def render_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="termphong render",
                                description="Render a scene or mesh to PNG, NPY or an animation "
                                "(GIF, APNG, WebP), no terminal needed.")
    p.add_argument("scene", help="a scene (.toml), a mesh file or a bundled scene's name")
    p.add_argument("-o", "--output", required=True,
                   help="OUT.png (8-bit, display-encoded), OUT.npy (the float32 linear frame), "
                   "or one looping animation OUT.gif (256 colours a frame), OUT.apng or "
                   "OUT.webp (lossless); an animation without --frames has one frame")
    p.add_argument("--size", type=size, default=(640, 480), metavar="WxH",
                   help="frame size (default 640x480)")
    p.add_argument("--shader", help="shading model (default: the scene's)")
    p.add_argument("--time", type=finite, default=0.0, metavar="T",
                   help="scene time in seconds (objects spin with time)")
    p.add_argument("--frames", type=positive(int), metavar="N",
                   help="N frames at --fps steps of scene time: OUT_0000.png ... for .png, "
                   "else the frames of one animation")
    p.add_argument("--fps", type=positive(float), default=30.0,
                   help="frames per second of scene time and of the animation (default 30)")
    p.add_argument("--term", choices=TERMS,
                   help="one term of the lighting equation alone (docs/lighting.md), drawn by "
                   "the shader itself; the three add up to the full frame")
    p.add_argument("--light", type=int, metavar="I",
                   help="only light I's share (the scene's lights in file order, from 1, as "
                   "the viewer's panel numbers them)")
    p.add_argument("--overlay", action="append", choices=("wireframe", "normals"), default=[],
                   help="draw the triangles drawn (wireframe) or the vertex normals over the "
                   "picture, as the viewer's f and n do; repeat for both (not with .npy)")
    p.add_argument("--probe", type=pixel, metavar="X,Y",
                   help="draw the equation's vectors (N, L, R or H, V) at pixel X,Y, as the "
                   "viewer's probe does (not with .npy)")
    p.add_argument("--cull", action="store_true", help="drop back faces (culling)")
    p.add_argument("--turntable", action="store_true",
                   help="orbit the camera one turn about its up axis through the target over "
                   "the --frames (frame i at i/N of a turn, so the loop is seamless); scene "
                   "time still steps at --fps, so a spinning scene keeps spinning")
    threads_option(p, "every core")
    return p


# The listing commands take no options: what each lists, for its --help.
LISTINGS = {
    "shaders": "List the shading plugins (name, stage, distribution, description), then the "
               "ambient occlusion methods (stage \"ao\").",
    "materials": "List the material presets (ambient, diffuse, specular, shininess).",
    "scenes": "List the bundled scenes: name and title. A name works wherever a scene path "
              "does (termphong mix, termphong render seed -o seed.png); an existing file of "
              "that name wins.",
}


def listing_parser(command: str) -> ArgumentParser:
    return ArgumentParser(prog=f"termphong {command}", description=LISTINGS[command])
