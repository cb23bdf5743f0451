"""Sixel: an RGB frame as a DCS image of at most 256 colours, encoded in numba.

The palette is a median cut over the frame's 5-bit histogram, so a pixel's index is its bin's
box (no nearest-colour search); a shaded scene's smooth gradients over few hues need no dither,
and undithered frames of a still scene compress to long runs. The background is transparent
(``P2=1``), so only the image's own pixels are drawn.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .digits import put_int

MAX_COLORS = 256
BINS = 32 * 32 * 32  # 5 bits per channel


@njit(cache=True, nogil=True)
def _histogram(rgb8, bins, sums):
    """Per pixel its 15-bit bin; per bin its pixel count (sums[:, 3]) and channel sums."""
    height, width = rgb8.shape[0], rgb8.shape[1]
    for y in range(height):
        for x in range(width):
            r, g, b = rgb8[y, x, 0], rgb8[y, x, 1], rgb8[y, x, 2]
            k = ((r >> 3) << 10) | ((g >> 3) << 5) | (b >> 3)
            bins[y, x] = k
            sums[k, 0] += r
            sums[k, 1] += g
            sums[k, 2] += b
            sums[k, 3] += 1


@njit(cache=True, nogil=True)
def _median_cut(sums, max_colors, lut, palette):
    """Split the occupied bins into at most `max_colors` boxes; fill lut (bin -> index) and
    palette (index -> mean 8-bit colour). Returns the number of colours."""
    occupied = np.nonzero(sums[:, 3])[0]
    n = occupied.size
    comp = np.empty((n, 3), dtype=np.int64)
    for i in range(n):
        k = occupied[i]
        comp[i, 0], comp[i, 1], comp[i, 2] = k >> 10, (k >> 5) & 31, k & 31
    starts = np.zeros(max_colors + 1, dtype=np.int64)
    ends = np.zeros(max_colors + 1, dtype=np.int64)
    ends[0] = n
    boxes = 1 if n else 0
    while boxes < max_colors:
        best, best_score, best_axis = -1, 0.0, 0
        for b in range(boxes):  # the box with the widest, heaviest spread
            s, e = starts[b], ends[b]
            if e - s < 2:
                continue
            count = 0.0
            for i in range(s, e):
                count += sums[occupied[i], 3]
            for axis in range(3):
                lo, hi = comp[s:e, axis].min(), comp[s:e, axis].max()
                score = (hi - lo) * (hi - lo) * count
                if score > best_score:
                    best, best_score, best_axis = b, score, axis
        if best < 0:
            break
        s, e = starts[best], ends[best]
        order = np.argsort(comp[s:e, best_axis], kind="mergesort") + s
        occupied[s:e] = occupied[order]
        comp[s:e] = comp[order]
        total = 0.0
        for i in range(s, e):
            total += sums[occupied[i], 3]
        acc, cut = 0.0, s + 1
        for i in range(s, e - 1):  # the weighted median, never leaving a side empty
            acc += sums[occupied[i], 3]
            cut = i + 1
            if acc * 2.0 >= total:
                break
        starts[boxes], ends[boxes], ends[best] = cut, e, cut
        boxes += 1
    for b in range(boxes):
        acc = np.zeros(4)
        for i in range(starts[b], ends[b]):
            k = occupied[i]
            lut[k] = b
            for c in range(4):
                acc[c] += sums[k, c]
        for c in range(3):
            palette[b, c] = int(acc[c] / acc[3] + 0.5)
    return boxes


@njit(cache=True, nogil=True)
def _indices(bins, lut, out):
    height, width = bins.shape
    for y in range(height):
        for x in range(width):
            out[y, x] = lut[bins[y, x]]


@njit(cache=True, nogil=True)
def _flush(buf, pos, char, run):
    if run >= 4:
        buf[pos] = 33  # '!'
        pos += 1
        pos = put_int(buf, pos, run)
        buf[pos] = char
        return pos + 1
    for _ in range(run):
        buf[pos] = char
        pos += 1
    return pos


@njit(cache=True, nogil=True)
def _bands(index, colors, buf):
    """The sixel data of `index` ((h, w) palette indices) into buf; the byte count, or -1 if
    buf is too small (the caller grows it). Six pixel rows make a band: per colour present in
    it one line of sixels (runs of four or more as ``!n``, trailing empty sixels dropped), the
    lines joined by ``$`` (back to the band's start) and the bands by ``-``."""
    height, width = index.shape
    limit = buf.size - 16
    pos = 0
    present = np.zeros(colors, dtype=np.bool_)
    for top in range(0, height, 6):
        rows = min(6, height - top)
        present[:] = False
        for y in range(top, top + rows):
            for x in range(width):
                present[index[y, x]] = True
        first = True
        for c in range(colors):
            if not present[c]:
                continue
            if pos + width + 16 > limit:
                return -1
            if not first:
                buf[pos] = 36  # '$': back to the start of the band
                pos += 1
            first = False
            buf[pos] = 35  # '#'
            pos += 1
            pos = put_int(buf, pos, c)
            run, char = 0, 0
            empty = 0  # empty sixels pending (dropped if the line ends with them)
            for x in range(width):
                bits = 0
                for k in range(rows):
                    if index[top + k, x] == c:
                        bits |= 1 << k
                ch = 63 + bits
                if bits == 0:
                    if run:
                        pos = _flush(buf, pos, char, run)
                        run = 0
                    empty += 1
                    continue
                if empty:
                    pos = _flush(buf, pos, 63, empty)
                    empty = 0
                if run and ch != char:
                    pos = _flush(buf, pos, char, run)
                    run = 0
                char = ch
                run += 1
            if run:
                pos = _flush(buf, pos, char, run)
        buf[pos] = 45  # '-': the next band
        pos += 1
    return pos


def palette_of(rgb8: np.ndarray, max_colors: int = MAX_COLORS) -> tuple[np.ndarray, np.ndarray]:
    """(indices (h, w) uint8, palette (n, 3) uint8): the median-cut image of `rgb8`."""
    rgb8 = np.ascontiguousarray(rgb8, dtype=np.uint8)
    bins = np.empty(rgb8.shape[:2], dtype=np.int32)
    sums = np.zeros((BINS, 4), dtype=np.int64)
    _histogram(rgb8, bins, sums)
    lut = np.zeros(BINS, dtype=np.int32)
    palette = np.zeros((max_colors, 3), dtype=np.int64)
    n = _median_cut(sums, max_colors, lut, palette)
    index = np.empty(rgb8.shape[:2], dtype=np.uint8)
    _indices(bins, lut, index)
    return index, palette[:n].astype(np.uint8)


def encode(rgb8: np.ndarray, max_colors: int = MAX_COLORS) -> str:
    """The whole DCS sequence (``ESC P 0;1;0 q`` ... ``ESC \\``) for one frame."""
    height, width = rgb8.shape[:2]
    index, palette = palette_of(rgb8, max_colors)
    percent = (palette.astype(np.int64) * 100 + 127) // 255
    header = f'\x1bP0;1;0q"1;1;{width};{height}' + "".join(
        f"#{i};2;{r};{g};{b}" for i, (r, g, b) in enumerate(percent.tolist()))
    buf = np.empty(width * height + 65536, dtype=np.uint8)
    while (n := _bands(index, len(palette), buf)) < 0:
        buf = np.empty(2 * buf.size, dtype=np.uint8)
    return header + buf[:n].tobytes().decode("ascii") + "\x1b\\"
