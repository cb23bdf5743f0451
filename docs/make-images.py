"""Make the README's pictures with `termphong render` (run from the repository root).

    python docs/make-images.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

MODELS = ("flat", "gouraud", "phong", "blinn")
HERE = Path(__file__).resolve().parent


def main() -> int:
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
