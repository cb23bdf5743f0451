"""From the linear float frame to 8-bit pixels and files (PNG via Pillow, NPY via numpy)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np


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


def atomic_write(path: str | Path, write) -> Path:
    """Call write(file_object) on a temporary file beside `path`, then rename it into place.

    A failure leaves no partial file; the data is on disk before the rename, and the file gets
    the permissions the old one had (or 0644: mkstemp's 0600 would hide it from other users).
    A symbolic link is written through, not replaced.
    """
    target = Path(path).resolve()
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, target.stat().st_mode & 0o777 if target.exists() else 0o644)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return Path(path)


def save_image(frame: np.ndarray, path: str | Path, gamma: str = "linear") -> Path:
    """Write a frame as PNG (8-bit, display-encoded) or NPY (the raw float32 frame)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        data = np.ascontiguousarray(frame, dtype=np.float32)
        return atomic_write(path, lambda f: np.save(f, data))
    if suffix == ".png":
        from PIL import Image

        img = Image.fromarray(to_rgb8(frame, gamma), "RGB")
        return atomic_write(path, lambda f: img.save(f, format="PNG"))
    raise ValueError(f"{path}: the output must end in .png or .npy")
