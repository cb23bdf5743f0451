"""Make the README's and docs/equation.md's pictures with `termphong render` and `termphong
inspect` (run from the repository root).

    python docs/make-images.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

MODELS = ("flat", "gouraud", "phong", "blinn")
HERE = Path(__file__).resolve().parent


def render(out: Path, *args: str, scene: str = "seed") -> Image.Image:
    subprocess.run([sys.executable, "-m", "termphong", "render", scene, "-o", str(out),
                    *args], check=True)
    return Image.open(out).convert("RGB")


def terms(tmp: Path) -> Path:
    """The terms side by side, as the report's Figure 2.1: the picture, then ambient, diffuse
    and specular alone (each drawn by Phong itself); the seed scene, then three coloured
    lights (whose materials shine more)."""
    rows = []
    for scene in ("seed", "lights"):
        tiles = []
        for term in (None, "ambient", "diffuse", "specular"):
            extra = ["--term", term] if term else []
            tile = render(tmp / f"{scene}-{term}.png", "--size", "320x240", "--shader", "phong",
                          "--time", "0.8", *extra, scene=scene)
            ImageDraw.Draw(tile).text((8, 6), f"{scene}: {term or 'all terms'}",
                                      fill=(255, 255, 255))
            tiles.append(tile)
        rows.append(tiles)
    w, h = rows[0][0].size
    strip = Image.new("RGB", (4 * w, 2 * h))
    for j, tiles in enumerate(rows):
        for i, tile in enumerate(tiles):
            strip.paste(tile, (i * w, j * h))
    strip.save(HERE / "seed-terms.png", optimize=True)
    return HERE / "seed-terms.png"


def probe(tmp: Path) -> Path:
    """A probe on the gold octahedron: its vectors over the wireframe, cropped and enlarged,
    beside what `termphong inspect` says there."""
    size, x, y = (480, 360), 150, 236
    args = ["--size", f"{size[0]}x{size[1]}", "--shader", "blinn", "--time", "0.8"]
    found = json.loads(subprocess.run(
        [sys.executable, "-m", "termphong", "inspect", "seed", "--pixel", f"{x},{y}", *args],
        check=True, capture_output=True, text=True).stdout)
    assert found["object"] == "pyramid", found["object"]
    picture = render(tmp / "probe.png", *args, "--probe", f"{x},{y}", "--overlay", "wireframe")
    crop = picture.crop((x - 90, y - 90, x + 90, y + 90)).resize((360, 360), Image.NEAREST)
    light = found["lights"][0]
    lines = [f"pixel {x},{y}: {found['object']}, triangle {found['face']}",
             "P " + _triple(found["position"]), "N " + _triple(found["normal"]) + " pink",
             "V " + _triple(found["view"]) + " cyan", "L " + _triple(light["L"]) + " white",
             "H " + _triple(light["H"]) + " yellow",
             f"N.L {light['n_dot_l']:.3f}   N.H {light['n_dot_h']:.3f}",
             "ambient  " + _triple(found["ambient"]), "diffuse  " + _triple(found["diffuse"]),
             "specular " + _triple(found["specular"]), "linear   " + _triple(found["linear"]),
             f"shown    {tuple(found['display'])}"]
    panel = Image.new("RGB", (360, 360), (24, 24, 24))
    for i, line in enumerate(lines):
        ImageDraw.Draw(panel).text((10, 12 + 26 * i), line, fill=(230, 230, 230))
    out = Image.new("RGB", (720, 360))
    out.paste(crop, (0, 0))
    out.paste(panel, (360, 0))
    out.save(HERE / "seed-probe.png", optimize=True)
    return HERE / "seed-probe.png"


def _triple(values: list[float]) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in values) + ")"


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        print(terms(Path(tmp)))
        print(probe(Path(tmp)))
    scene = "seed"  # the bundled scene, by name
    tiles = []
    with tempfile.TemporaryDirectory() as tmp:
        for model in MODELS:
            out = Path(tmp) / f"{model}.png"
            subprocess.run([sys.executable, "-m", "termphong", "render", scene, "-o",
                            str(out), "--size", "480x360", "--shader", model, "--time", "0.8"],
                           check=True)
            tile = Image.open(out).convert("RGB")
            ImageDraw.Draw(tile).text((10, 8), model, fill=(255, 255, 255))
            tiles.append(tile)
    w, h = tiles[0].size
    strip = Image.new("RGB", (2 * w, 2 * h))
    for i, tile in enumerate(tiles):  # a 2 x 2 grid: flat, gouraud / phong, blinn
        strip.paste(tile, ((i % 2) * w, (i // 2) * h))
    strip.save(HERE / "seed-shaders.png", optimize=True)
    print(HERE / "seed-shaders.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
