"""Small decoders for the pixel protocols, as a terminal would read them (tests only).

`kitty_images(raw)` reads kitty graphics APCs (``ESC _ G keys ; payload ESC \\``): chunked
transmissions (``m=1`` ... ``m=0``), zlib (``o=z``), direct or temporary-file (``t=t``) data,
RGB or RGBA, and deletions. `sixel_images(raw)` reads sixel DCSs (``ESC P ... q ... ESC \\``):
raster attributes, RGB palette definitions in percent, ``!n`` runs, ``$`` and ``-``.
`strip_graphics` removes both from a byte stream, so pyte sees only the text.
"""

from __future__ import annotations

import base64
import os
import re
import zlib
from dataclasses import dataclass, field

import numpy as np

APC = re.compile(rb"\x1b_G([^;\x1b]*)(?:;([^\x1b]*))?\x1b\\")
DCS_SIXEL = re.compile(rb"\x1bP([\d;]*)q(.*?)\x1b\\", re.S)
GRAPHICS = re.compile(rb"\x1b_G.*?\x1b\\|\x1bP[\d;]*q.*?\x1b\\", re.S)
_FILES: dict[str, bytes] = {}  # temporary files read (and deleted), by path
PARTIAL = re.compile(rb"(\x1b_G|\x1bP[\d;]*q)(?:(?!\x1b\\).)*\Z|\x1b\Z", re.S)


@dataclass
class KittyEvent:
    """One complete command: a transmission (with its pixels) or a deletion / placement."""

    keys: dict[str, str]
    image: np.ndarray | None = None
    offset: int = 0  # where in the stream the command ended


@dataclass
class GraphicsStripper:
    """Removes graphics escapes from a stream fed in pieces (a split escape is held back)."""

    pending: bytes = b""
    removed: int = field(default=0)

    def feed(self, data: bytes) -> bytes:
        data = self.pending + data
        partial = PARTIAL.search(data)
        if partial:
            data, self.pending = data[:partial.start()], data[partial.start():]
        else:
            self.pending = b""
        out, n = GRAPHICS.subn(b"", data)
        self.removed += n
        return out


def _keys(control: bytes) -> dict[str, str]:
    return dict(item.split("=", 1) for item in control.decode().split(",") if "=" in item)


def kitty_events(raw: bytes) -> list[KittyEvent]:
    """Every kitty graphics command in `raw`, chunked transmissions joined."""
    events: list[KittyEvent] = []
    first: dict[str, str] | None = None
    parts: list[bytes] = []
    for m in APC.finditer(raw):
        keys, payload = _keys(m.group(1)), m.group(2) or b""
        if first is None:
            if set(keys) <= {"m", "q"}:  # the tail of a transmission begun before `raw`
                continue
            if keys.get("a", "t") not in ("t", "T"):
                events.append(KittyEvent(keys, offset=m.end()))
                continue
            first, parts = keys, []
        parts.append(payload)
        if keys.get("m", "0") == "1":
            continue
        events.append(KittyEvent(first, _kitty_pixels(first, b"".join(parts)), m.end()))
        first = None
    return events


def _kitty_pixels(keys: dict[str, str], payload: bytes) -> np.ndarray:
    data = base64.b64decode(payload)
    if keys.get("t", "d") == "t":  # a temporary file: read it and delete it, as kitty does
        path = data.decode()
        assert "tty-graphics-protocol" in path, path
        if path not in _FILES:  # the stream is decoded again and again: keep what was read
            with open(path, "rb") as f:
                _FILES[path] = f.read()
            os.unlink(path)
        data = _FILES[path]
    if keys.get("o") == "z":
        data = zlib.decompress(data)
    channels = {"24": 3, "32": 4}[keys.get("f", "32")]
    width, height = int(keys["s"]), int(keys["v"])
    return np.frombuffer(data, dtype=np.uint8).reshape(height, width, channels)[..., :3]


def sixel_images(raw: bytes) -> list[np.ndarray]:
    """Every sixel image in `raw` as (h, w, 3) uint8; pixels never drawn are 0."""
    return [decode_sixel(m.group(2)) for m in DCS_SIXEL.finditer(raw)]


_SIXEL_TOKEN = re.compile(rb'"([\d;]*)|#(\d+)(?:;(\d+);(\d+);(\d+);(\d+))?|!(\d+)(.)|([?-~])|\$|-',
                          re.S)


def decode_sixel(body: bytes) -> np.ndarray:
    palette: dict[int, tuple[int, int, int]] = {}
    width = height = 0
    pixels: dict[tuple[int, int], tuple[int, int, int]] = {}
    colour = (0, 0, 0)
    x = band = 0
    for m in _SIXEL_TOKEN.finditer(body):
        text = m.group(0)
        if text.startswith(b'"'):
            values = [int(v) for v in m.group(1).split(b";") if v]
            if len(values) >= 4:
                width, height = values[2], values[3]
        elif text.startswith(b"#"):
            index = int(m.group(2))
            if m.group(3) is not None:
                assert m.group(3) == b"2", "only RGB colours are expected"
                palette[index] = tuple(round(int(m.group(k)) * 255 / 100) for k in (4, 5, 6))
            colour = palette[index]
        elif text == b"$":
            x = 0
        elif text == b"-":
            x, band = 0, band + 1
        else:
            count, char = (int(m.group(7)), m.group(8)) if m.group(7) else (1, m.group(9))
            bits = char[0] - 63
            for k in range(6):
                if bits >> k & 1:
                    for dx in range(count):
                        pixels[(6 * band + k, x + dx)] = colour
            x += count
    ys = [p[0] for p in pixels] or [0]
    xs = [p[1] for p in pixels] or [0]
    out = np.zeros((max(height, max(ys) + 1), max(width, max(xs) + 1), 3), dtype=np.uint8)
    for (y, px), rgb in pixels.items():
        out[y, px] = rgb
    return out
