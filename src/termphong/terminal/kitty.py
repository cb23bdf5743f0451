"""The kitty graphics protocol: an RGB frame as one image, placed over the view's cells.

Each frame is sent under the same image and placement ids, which replaces the last (``a=T``), so
nothing accumulates in the terminal; ``q=2`` silences every reply, which Textual would read as
key presses. The image lies above the text, so the view takes it away (`hide`) while anything
is drawn over the view and puts it back (`place`) afterwards.
"""

from __future__ import annotations

import base64
import os
import tempfile
import zlib

CHUNK = 4096  # bytes of base64 per escape, the protocol's limit
ZLIB_LEVEL = 1  # a rendered frame is mostly flat runs: level 1 gets most of the gain, fast


def _apc(control: str, payload: str = "") -> str:
    return f"\x1b_G{control};{payload}\x1b\\" if payload else f"\x1b_G{control}\x1b\\"


def _keys(rgb8, image_id: int, cells: tuple[int, int]) -> str:
    """The placement names the view's cell box (``c=``/``r=``), so the terminal scales up a
    frame rendered smaller; ``C=1`` leaves the cursor where Textual put it."""
    height, width = rgb8.shape[:2]
    return f"a=T,q=2,i={image_id},p=1,f=24,s={width},v={height},c={cells[0]},r={cells[1]},C=1"


def _bytes(rgb8):
    return memoryview(rgb8).cast("B") if rgb8.flags.c_contiguous else rgb8.tobytes()


def transmit(rgb8, image_id: int, cells: tuple[int, int]) -> str:
    """The escapes that show `rgb8` ((h, w, 3) uint8) at the cursor over `cells` (cols, rows):
    zlib-compressed pixels inline, in base64 chunks of at most CHUNK bytes (works over SSH)."""
    keys = _keys(rgb8, image_id, cells)
    encoded = base64.b64encode(zlib.compress(_bytes(rgb8), ZLIB_LEVEL)).decode()
    chunks = [encoded[i:i + CHUNK] for i in range(0, len(encoded), CHUNK)] or [""]
    out = [_apc(f"{keys},o=z,m={int(len(chunks) > 1)}", chunks[0])]
    for i, chunk in enumerate(chunks[1:], 2):
        out.append(_apc(f"q=2,m={int(i < len(chunks))}", chunk))
    return "".join(out)


def transmit_file(rgb8, image_id: int, cells: tuple[int, int]) -> tuple[str, str]:
    """As `transmit`, by a temporary file the terminal reads and deletes: (escapes, path).
    Only on the terminal's own machine (``t=t``), but no base64 and no zlib; kitty insists on
    the marker in the file's name."""
    fd, path = tempfile.mkstemp(prefix="tty-graphics-protocol-termphong-", suffix=".rgb")
    try:
        os.write(fd, _bytes(rgb8))
    finally:
        os.close(fd)
    keys = _keys(rgb8, image_id, cells)
    return _apc(f"{keys},t=t", base64.b64encode(path.encode()).decode()), path


def place(image_id: int, cells: tuple[int, int]) -> str:
    """Show the image already sent under `image_id` again, at the cursor (no pixels resent)."""
    return _apc(f"a=p,q=2,i={image_id},p=1,c={cells[0]},r={cells[1]},C=1")


def hide(image_id: int) -> str:
    """Remove the image's placements, keeping its pixels for `place`."""
    return _apc(f"a=d,d=i,q=2,i={image_id}")


def delete(image_id: int) -> str:
    """Remove the image and free its pixels (on exit, or a switch to half-blocks)."""
    return _apc(f"a=d,d=I,q=2,i={image_id}")
