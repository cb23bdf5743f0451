"""`termphong inspect SCENE --pixel X,Y`: the numbers behind one pixel, as one JSON object."""

from __future__ import annotations

import json
import sys

from termphong.cli.args import ArgumentParser, UsageError, finite, pixel, shader_for, size


def inspect_parser() -> ArgumentParser:
    p = ArgumentParser(prog="termphong inspect",
                       description="Print the numbers behind one pixel of a frame as one JSON "
                       "object: the object and triangle, the surface point P, the normal N "
                       "as the model uses it, V, and for each light L, R, H, N.L, R.V, N.H "
                       "and its ambient, diffuse and specular terms; the sums, the occlusion "
                       "factor, the frame's own linear value and the displayed 8-bit colour.")
    p.add_argument("scene", help="a scene (.toml), a mesh file or a bundled scene's name")
    p.add_argument("--pixel", type=pixel, required=True, metavar="X,Y",
                   help="the pixel, from the top left (0,0)")
    p.add_argument("--size", type=size, default=(640, 480), metavar="WxH",
                   help="frame size (default 640x480, as termphong render)")
    p.add_argument("--shader", help="shading model (default: the scene's)")
    p.add_argument("--time", type=finite, default=0.0, metavar="T",
                   help="scene time in seconds")
    return p


def cmd_inspect(argv: list[str]) -> int:
    from termphong.cli.main import _load
    from termphong.renderer.inspection import inspect_pixel

    args = inspect_parser().parse_args(argv)
    scene = _load(args.scene)
    model = shader_for(args.shader, scene)
    (x, y), (w, h) = args.pixel, args.size
    try:
        report = inspect_pixel(scene, w, h, x, y, model, args.time, converged=True)
    except ValueError as exc:
        raise UsageError(f"--pixel: {exc}") from None
    json.dump(report, sys.stdout)
    print()
    return 0
