"""From the linear float frame to 8-bit pixels and files: PNG and animations (GIF, APNG,
WebP) via Pillow, NPY via numpy."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO

import numpy as np

from termphong.util.files import atomic_write

# Pillow's format per animation suffix. GIF has 256 colours per frame (Pillow's adaptive
# palette, median cut, undithered); APNG and lossless WebP keep every pixel exact.
ANIMATION_FORMATS = {".gif": "GIF", ".apng": "PNG", ".webp": "WEBP"}
MAX_ANIMATION_BYTES = 2 * 10**9  # RGB frames held while an animation is written (Pillow's way)
# The frame delays each format can store, in ms (GIF: 1 to 65535 hundredths of a second;
# APNG: Pillow writes n/1000 s with a 16-bit n; WebP: a 24-bit count of ms), so `--fps` must
# lie between 1000 / longest and 1000 / shortest.
FRAME_DELAY_MS = {".gif": (10.0, 655350.0), ".apng": (1.0, 65535.0), ".webp": (1.0, 16777215.0)}


def fps_range(suffix: str) -> tuple[float, float]:
    """The (lowest, highest) frame rate an animation ending in `suffix` can store."""
    shortest, longest = FRAME_DELAY_MS[suffix.lower()]
    return 1000.0 / longest, 1000.0 / shortest


def check_fps(suffix: str, fps: float) -> None:
    """ValueError, naming the allowed range, when `fps` cannot be stored in that format."""
    low, high = fps_range(suffix)
    if not low <= fps <= high:
        raise ValueError(f"--fps {fps:g}: {suffix.lower()[1:].upper()} animations store "
                         f"{low:.4g} to {high:g} frames per second")


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) on values already clamped to [0, 1]."""
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def to_rgb8(frame: np.ndarray, gamma: str = "linear") -> np.ndarray:
    """Clamp to [0, 1], optionally encode sRGB, and round to uint8 (NaN shows as black)."""
    x = np.nan_to_num(np.asarray(frame, dtype=np.float32), nan=0.0, posinf=1.0, neginf=0.0)
    x = np.clip(x, 0.0, 1.0)
    if gamma == "srgb":
        x = linear_to_srgb(x)
    elif gamma != "linear":
        raise ValueError(f'gamma must be "linear" or "srgb", not {gamma!r}')
    return np.ascontiguousarray(np.rint(x * 255.0).astype(np.uint8))


def save_image(frame: np.ndarray, path: str | Path, gamma: str = "linear") -> Path:
    """Write a frame as PNG (8-bit, display-encoded) or NPY (the raw float32 frame); an
    8-bit frame (to_rgb8's, with overlays drawn in) is written to a PNG as it is."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        data = np.ascontiguousarray(frame, dtype=np.float32)
        return atomic_write(path, lambda f: np.save(f, data))
    if suffix == ".png":
        from PIL import Image

        rgb8 = frame if frame.dtype == np.uint8 else to_rgb8(frame, gamma)
        img = Image.fromarray(np.ascontiguousarray(rgb8), "RGB")
        return atomic_write(path, lambda f: img.save(f, format="PNG"))
    raise ValueError(f"{path}: the output must end in .png or .npy")


def save_animation(frames: Iterable[np.ndarray], path: str | Path, fps: float,
                   loop: int = 0) -> Path:
    """Write uint8 (h, w, 3) frames (to_rgb8's) as one animated GIF, APNG or WebP, `loop` 0
    playing forever. Frames are drawn from the iterable inside the atomic write, so a
    generator may render them and an exception or Ctrl-C from it leaves no file behind.
    Pillow holds every frame until the end: 1 byte a pixel for GIF, 3 for APNG and WebP."""
    path = Path(path)
    kind = ANIMATION_FORMATS.get(path.suffix.lower())
    if kind is None:
        raise ValueError(f"{path}: an animation must end in " + ", ".join(ANIMATION_FORMATS))
    check_fps(path.suffix, fps)
    return atomic_write(path, lambda f: write_animation(f, frames, kind, fps, loop, path))


def write_animation(f: BinaryIO, frames: Iterable[np.ndarray], kind: str, fps: float,
                    loop: int = 0, name: str | Path = "the animation") -> None:
    """Encode uint8 frames as one animation of Pillow format `kind` ("GIF", "PNG" for APNG,
    "WEBP") into the open file `f` (a file being written atomically, or memory)."""
    from PIL import Image

    extra = {"lossless": True, "method": 4} if kind == "WEBP" else {}
    images = (Image.fromarray(np.ascontiguousarray(a, dtype=np.uint8), "RGB") for a in frames)
    first = next(images, None)
    if first is None:
        raise ValueError(f"{name}: no frames to write")
    # Pillow's GIF writer reads append_images once, keeping each frame as 1-byte palette
    # indices; its APNG writer reads them twice and WebP's makes a list: give those a list.
    rest = images if kind == "GIF" else list(images)
    first.save(f, format=kind, save_all=True, append_images=rest, duration=1000.0 / fps,
               loop=loop, **extra)
