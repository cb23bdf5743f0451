"""The kitty graphics protocol: an RGB frame as one image, placed over the view's cells.

One image id and one placement id per view; sending a frame under the same ids replaces the
image and its placement (``a=T``), so nothing accumulates in the terminal. ``q=2`` silences
every reply: once Textual owns stdin a reply would be read as key presses. The placement names
the view's cell box (``c=``/``r=``), so a frame rendered smaller than the box is scaled up by
the terminal, and ``C=1`` leaves the cursor where Textual put it.

The image is drawn above the text layer, so the view takes it away (`hide`) while Textual
draws anything over the view (a dialog, a toast) and puts it back (`place`) afterwards.

Transmission: ``direct`` sends zlib-compressed pixels inline in base64 chunks of at most 4096
bytes (works over SSH); ``file`` writes the raw pixels to a temporary file that the terminal
reads and deletes (``t=t``: only on the terminal's own machine, but no base64 and no zlib).
"""

from __future__ import annotations

import base64
import os
import tempfile
import zlib

CHUNK = 4096  # bytes of base64 per escape, the protocol's limit
ZLIB_LEVEL = 1  # a rendered frame is mostly flat runs: level 1 gets most of the gain, fast
MEDIA = ("direct", "file")


def _apc(control: str, payload: str = "") -> str:
    return f"\x1b_G{control};{payload}\x1b\\" if payload else f"\x1b_G{control}\x1b\\"


def transmit(rgb8, image_id: int, cells: tuple[int, int], medium: str = "direct") -> str:
    """The escapes that show `rgb8` ((h, w, 3) uint8) at the cursor over `cells` (cols, rows)."""
    height, width = rgb8.shape[:2]
    keys = f"a=T,q=2,i={image_id},p=1,f=24,s={width},v={height},c={cells[0]},r={cells[1]},C=1"
    data = memoryview(rgb8).cast("B") if rgb8.flags.c_contiguous else rgb8.tobytes()
    if medium == "file":
        return _apc(f"{keys},t=t", base64.b64encode(_temporary_file(data)).decode())
    encoded = base64.b64encode(zlib.compress(data, ZLIB_LEVEL)).decode()
    chunks = [encoded[i:i + CHUNK] for i in range(0, len(encoded), CHUNK)] or [""]
    out = [_apc(f"{keys},o=z,m={int(len(chunks) > 1)}", chunks[0])]
    for i, chunk in enumerate(chunks[1:], 2):
        out.append(_apc(f"q=2,m={int(i < len(chunks))}", chunk))
    return "".join(out)


def _temporary_file(data) -> bytes:
    """A file the terminal reads and deletes; kitty insists on this marker in its name."""
    fd, path = tempfile.mkstemp(prefix="tty-graphics-protocol-termphong-", suffix=".rgb")
    try:
        os.write(fd, data)
    finally:
        os.close(fd)
    return path.encode()


def place(image_id: int, cells: tuple[int, int]) -> str:
    """Show the image already sent under `image_id` again, at the cursor (no pixels resent)."""
    return _apc(f"a=p,q=2,i={image_id},p=1,c={cells[0]},r={cells[1]},C=1")


def hide(image_id: int) -> str:
    """Remove the image's placements, keeping its pixels for `place`."""
    return _apc(f"a=d,d=i,q=2,i={image_id}")


def delete(image_id: int) -> str:
    """Remove the image and free its pixels (on exit, or a switch to half-blocks)."""
    return _apc(f"a=d,d=I,q=2,i={image_id}")
