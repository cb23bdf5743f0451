"""Diffuse textures: images read with Pillow, each with its mip pyramid, built once.

A terminal view minifies a texture heavily; sampling the full image alone picks texels that
change as the object turns (shimmer), so level k + 1 is the 2x2 mean of level k, as
glGenerateMipmap makes it. Texels are used as stored (no sRGB decoding), row 0 the image's
bottom row (OBJ's v = 0). A texture that cannot be used is a warning: the mesh draws untextured.
"""

from __future__ import annotations

import io
import logging
import os
import re
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from termphong.util.files import read_regular
from termphong.util.limits import limit, override_hint
from termphong.util.text import safe_text

_embedded: dict[str, bytes] = {}  # "FILE#image index" -> a glTF image's bytes (gltf.py)


@dataclass(frozen=True, eq=False)
class Texture:
    """An image and its mip levels: float32 (h, w, 3) arrays, level 0 the full image."""

    name: str
    levels: tuple[np.ndarray, ...]


class TextureError(ValueError):
    """A texture that cannot be used; str() is the one line the warning shows."""


def keep_embedded(key: str, data: bytes) -> None:
    """Remember a glTF image's bytes under `key` (model.FileMaterial.texture_path); decoded
    once, when first asked for, however many materials use it."""
    if _embedded.get(key) != data:
        _embedded[key] = data
        _from_embedded.cache_clear()  # the file was read again, and its image changed


def pixels(path: str) -> int:
    """The pixel count of the texture at `path` from its header alone (0 if it has none), so
    a file's textures can be held to a total before any is decoded (load.py)."""
    from PIL import Image

    try:
        data = _embedded[path] if path in _embedded else _bytes(path)
        with _quiet(), Image.open(io.BytesIO(data)) as image:
            w, h = image.size
    except Exception:  # the decoder's turn to say what is wrong (problem)
        return 0
    return w * h


def pyramid(rgb: np.ndarray) -> tuple[np.ndarray, ...]:
    """Mip levels of a float32 (h, w, 3) image by the 2x2 box filter, down to 1x1."""
    levels = [np.ascontiguousarray(rgb, dtype=np.float32)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        a = levels[-1]
        h, w = a.shape[:2]
        if h > 1:
            a = np.float32(0.5) * (a[0:h - h % 2:2] + a[1:h:2])
        if w > 1:
            a = np.float32(0.5) * (a[:, 0:w - w % 2:2] + a[:, 1:w:2])
        levels.append(np.ascontiguousarray(a))
    for level in levels:
        level.setflags(write=False)
    return tuple(levels)


def from_image(name: str, image) -> Texture:
    """A Texture of a PIL image (checked against MAX_TEXTURE_PIXELS before it is decoded)."""
    most = limit("MAX_TEXTURE_PIXELS")
    w, h = image.size
    if w * h > most:
        raise TextureError(f"{w}x{h} pixels, over the limit of {most} "
                           + override_hint("MAX_TEXTURE_PIXELS"))
    if w < 1 or h < 1:
        raise TextureError("the image is empty")
    rgb = np.asarray(image.convert("RGB"))[::-1].astype(np.float32) / np.float32(255.0)
    return Texture(name, pyramid(rgb))


def load(path: str, shown: str = "") -> Texture | None:
    """The texture at `path` (or a glTF's embedded image), or None after a warning naming it
    (`shown`, the name the file gave). Cached by path, modification time, size and limit.
    load.load_file checks a file's textures with `problem` when it reads the file, so the
    warning comes with the mesh's own, before a viewer owns the terminal."""
    try:
        return _open(path)
    except (OSError, TextureError, ValueError) as exc:
        _warn(shown or path, _reason(exc))
        return None


def problem(path: str) -> str:
    """Why the texture at `path` cannot be used, or "" (and it is then decoded and cached)."""
    try:
        _open(path)
    except (OSError, TextureError, ValueError) as exc:
        return _reason(exc)
    return ""


def _open(path: str) -> Texture:
    if path in _embedded:
        return _from_embedded(path, limit("MAX_TEXTURE_PIXELS"))
    info = os.stat(path)
    return _load_cached(path, info.st_mtime_ns, info.st_size, limit("MAX_TEXTURE_PIXELS"))


def _bytes(path: str) -> bytes:
    """The file's bytes: a regular file only (never a FIFO: read_regular), within the limit."""
    most = limit("MAX_MESH_BYTES")
    data = read_regular(path, most)
    if len(data) > most:
        raise TextureError(f"the file is over the limit of {most} bytes "
                           + override_hint("MAX_MESH_BYTES"))
    return data


@contextmanager
def _quiet(tiff: bool = False):
    """Pillow's own warnings (DecompressionBombWarning, "Corrupt EXIF data") kept off stderr:
    termphong's warning says what is wrong. libtiff writes its complaints to fd 2 itself, so
    for a TIFF that is pointed at /dev/null while it decodes."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if not tiff:
            yield
            return
        saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, 2)
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            os.close(null)


def _decode(name: str, data: bytes) -> Texture:
    """The Texture of an image file's bytes; whatever Pillow raises for a broken one (a
    corrupt DDS's NotImplementedError included) is a TextureError."""
    from PIL import Image, UnidentifiedImageError

    if not data:
        raise TextureError("the file is empty")
    try:
        with _quiet(), Image.open(io.BytesIO(data)) as image:  # lazy: size before decoding
            with _quiet(image.format == "TIFF"):
                return from_image(name, image)
    except TextureError:
        raise
    except Image.DecompressionBombError as exc:  # Pillow's own limit, checked as it opens
        count = re.search(r"\((\d+) pixels\)", str(exc))
        raise TextureError(f"{count[1] if count else 'too many'} pixels, over the limit of "
                           f"{limit('MAX_TEXTURE_PIXELS')} "
                           + override_hint("MAX_TEXTURE_PIXELS")) from None
    except (UnidentifiedImageError, SyntaxError) as exc:
        raise TextureError(f"not an image Pillow can read ({type(exc).__name__})") from None
    except MemoryError:
        raise TextureError("not enough memory to decode it") from None
    except Exception as exc:  # Pillow's plugins raise many types for corrupt files
        raise TextureError(f"cannot decode it: {_reason(exc)}") from None


def _reason(exc: Exception) -> str:
    text = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return (text.splitlines() or ["cannot read"])[0]


_warned: set[tuple[str, str]] = set()


def _warn(shown: str, reason: str) -> None:
    """One warning line per texture and reason (load is called for every frame's setup)."""
    if (shown, reason) in _warned:
        return
    _warned.add((shown, reason))
    logging.getLogger("termphong").warning(
        "warning: texture %s: %s: drawn without it", safe_text(shown),
        safe_text(reason or "cannot read"))


@lru_cache(maxsize=16)
def _from_embedded(key: str, most: int) -> Texture:
    return _decode(key, _embedded[key])


@lru_cache(maxsize=16)
def _load_cached(path: str, mtime_ns: int, size: int, most: int) -> Texture:
    """`_open`'s work; the arguments after `path` only key the cache."""
    if size > limit("MAX_MESH_BYTES"):
        raise TextureError(f"the file is {size} bytes, over the limit of "
                           f"{limit('MAX_MESH_BYTES')} " + override_hint("MAX_MESH_BYTES"))
    return _decode(path, _bytes(path))


@dataclass
class Atlas:
    """Every texture of a frame, flattened for the kernels: `texels` (N, 3) float32 holds all
    levels row by row; `levels` (L, 3) int64 rows [offset, width, height]; `first` (T, 2)
    int64 rows [first level, level count] per texture."""

    texels: np.ndarray
    levels: np.ndarray
    first: np.ndarray


_atlases: dict[tuple[int, ...], tuple[tuple[Texture, ...], Atlas]] = {}


def atlas(textures: list[Texture]) -> Atlas:
    """The Atlas of these textures, made once per set (a frame must not copy megabytes of
    texels: the pipeline asks for it every frame)."""
    key = tuple(id(t) for t in textures)
    found = _atlases.get(key)
    if found is not None and all(a is b for a, b in zip(found[0], textures, strict=True)):
        return found[1]
    made = _flatten(textures)
    if len(_atlases) > 16:
        _atlases.clear()
    _atlases[key] = (tuple(textures), made)
    return made


def _flatten(textures: list[Texture]) -> Atlas:
    blocks, rows, first = [], [], []
    offset = 0
    for tex in textures:
        first.append((len(rows), len(tex.levels)))
        for level in tex.levels:
            h, w = level.shape[:2]
            rows.append((offset, w, h))
            blocks.append(level.reshape(-1, 3))
            offset += w * h
    if not blocks:
        return Atlas(np.ones((1, 3), np.float32), np.array([[0, 1, 1]], np.int64),
                     np.zeros((0, 2), np.int64))
    return Atlas(np.ascontiguousarray(np.concatenate(blocks)), np.array(rows, np.int64),
                 np.array(first, np.int64).reshape(-1, 2))
