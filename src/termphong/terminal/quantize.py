"""Colour quantisation with ordered (Bayer) dithering, per terminal colour mode.

Every function here turns an 8-bit RGB frame (H, W, 3) into one uint32 "colour code" per pixel:

- ``truecolor``: packed 0xRRGGBB, each channel reduced to ``bits`` bits and re-expanded to 0..255;
- ``256``: an xterm-256 palette index (the 6x6x6 cube 16..231 or the grey ramp 232..255);
- ``16``: an index 0..15 into the standard xterm 16-colour palette;
- ``mono``: a luminance level 0..MONO_LEVELS-1.

Dithering is ordered: the threshold comes from an 8x8 Bayer matrix indexed by the pixel's (x, y),
so a static image quantises identically every frame (no flicker), and a flat area averages to
its true colour (no crushed dark shades, unlike Rich's per-colour nearest match).

The kernels are numba ``njit(cache=True)``; palettes and lookup tables are passed in as
arguments (module globals would be frozen into the cached machine code).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

MODES = ("truecolor", "256", "16", "mono")
MONO_LEVELS = 5  # ' ', '░', '▒', '▓', '█'


def _bayer(n: int) -> np.ndarray:
    """Bayer index matrix of size n x n (n a power of two), values 0..n*n-1."""
    m = np.zeros((1, 1), dtype=np.int64)
    while m.shape[0] < n:
        m = np.block([[4 * m, 4 * m + 2], [4 * m + 3, 4 * m + 1]])
    return m


#: Dither thresholds in (0, 1), indexed [y & 7, x & 7]; their mean is exactly 0.5.
BAYER8 = np.ascontiguousarray((_bayer(8) + 0.5) / 64.0)

#: Standard xterm values for the 16 system colours (terminal themes may differ).
PALETTE_16 = np.array(
    [
        (0, 0, 0),
        (205, 0, 0),
        (0, 205, 0),
        (205, 205, 0),
        (0, 0, 238),
        (205, 0, 205),
        (0, 205, 205),
        (229, 229, 229),
        (127, 127, 127),
        (255, 0, 0),
        (0, 255, 0),
        (255, 255, 0),
        (92, 92, 255),
        (255, 0, 255),
        (0, 255, 255),
        (255, 255, 255),
    ],
    dtype=np.uint8,
)

#: The six levels of each channel of the xterm 6x6x6 colour cube.
CUBE_LEVELS = np.array([0, 95, 135, 175, 215, 255], dtype=np.float64)


def _palette_256() -> np.ndarray:
    pal = np.zeros((256, 3), dtype=np.uint8)
    pal[:16] = PALETTE_16
    cube = CUBE_LEVELS.astype(np.uint8)
    for i in range(216):
        pal[16 + i] = (cube[i // 36], cube[(i // 6) % 6], cube[i % 6])
    for i in range(24):
        pal[232 + i] = 8 + 10 * i
    return pal


#: xterm-256 palette as (256, 3) uint8, for decoding ``256`` codes back to RGB.
PALETTE_256 = _palette_256()


def _grey_ladder() -> tuple[np.ndarray, np.ndarray]:
    """All neutral greys of the 256 palette (ramp 232..255 plus the cube's diagonal), sorted."""
    values = [8 + 10 * i for i in range(24)] + [int(c) for c in CUBE_LEVELS]
    index = list(range(232, 256)) + [16 + 43 * k for k in range(6)]
    order = np.argsort(values, kind="stable")
    return (
        np.ascontiguousarray(np.array(values, dtype=np.float64)[order]),
        np.ascontiguousarray(np.array(index, dtype=np.uint32)[order]),
    )


GREY_VALUES, GREY_INDEX = _grey_ladder()


def _check(rgb8: np.ndarray) -> np.ndarray:
    """Fixed dtype and contiguity, so numba compiles each kernel exactly once."""
    rgb8 = np.ascontiguousarray(rgb8, dtype=np.uint8)
    if rgb8.ndim != 3 or rgb8.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) uint8 frame, got shape {rgb8.shape}")
    return rgb8


@njit(cache=True, nogil=True)
def _truecolor_kernel(rgb, bits, thresholds, out):
    levels = (1 << bits) - 1
    h, w, _ = rgb.shape
    for y in range(h):
        for x in range(w):
            t = thresholds[y & 7, x & 7]
            code = 0
            for c in range(3):
                v = int(rgb[y, x, c])
                if levels != 255:
                    q = int(v * levels / 255.0 + t)  # floor: dithered rounding
                    if q > levels:
                        q = levels
                    v = (q * 255 + levels // 2) // levels
                code = (code << 8) | v
            out[y, x] = code


def _ladder_table(ladder: np.ndarray, values: np.ndarray) -> np.ndarray:
    """For each value: [index of the ladder step at or below it, fraction towards the next step].

    Precomputed so the 256-colour kernel does table look-ups instead of searches.
    """
    lo = np.clip(np.searchsorted(ladder, values, side="right") - 1, 0, len(ladder) - 2)
    frac = np.clip((values - ladder[lo]) / (ladder[lo + 1] - ladder[lo]), 0.0, 1.0)
    return np.ascontiguousarray(np.stack([lo.astype(np.float64), frac], axis=1))


#: Per channel value 0..255: position between two cube levels.
CUBE_TABLE = _ladder_table(CUBE_LEVELS, np.arange(256, dtype=np.float64))
#: Per channel sum r+g+b (0..765): position of the mean between two greys.
GREY_TABLE = _ladder_table(GREY_VALUES, np.arange(766, dtype=np.float64) / 3.0)


@njit(cache=True, nogil=True)
def _pick(table, v, t):
    """Ladder step below or above v, chosen by dither threshold t (t=0.5: the nearest)."""
    lo = int(table[v, 0])
    return lo + 1 if table[v, 1] > t else lo


@njit(cache=True, nogil=True)
def _xterm256_kernel(rgb, thresholds, cube, cube_table, grey_values, grey_table, grey_index, out):
    h, w, _ = rgb.shape
    for y in range(h):
        for x in range(w):
            t = thresholds[y & 7, x & 7]
            r = int(rgb[y, x, 0])
            g = int(rgb[y, x, 1])
            b = int(rgb[y, x, 2])
            # Which subset represents this colour better, the cube or the grey line? Decided on
            # the undithered colour so that a flat area never mixes the two.
            cr = cube[_pick(cube_table, r, 0.5)]
            cg = cube[_pick(cube_table, g, 0.5)]
            cb = cube[_pick(cube_table, b, 0.5)]
            err_cube = (r - cr) ** 2 + (g - cg) ** 2 + (b - cb) ** 2
            s = r + g + b
            gv = grey_values[_pick(grey_table, s, 0.5)]
            err_grey = (r - gv) ** 2 + (g - gv) ** 2 + (b - gv) ** 2
            if err_grey < err_cube:
                out[y, x] = grey_index[_pick(grey_table, s, t)]
            else:
                ri = _pick(cube_table, r, t)
                gi = _pick(cube_table, g, t)
                bi = _pick(cube_table, b, t)
                out[y, x] = 16 + 36 * ri + 6 * gi + bi


@njit(cache=True, nogil=True)
def _pair_lut_kernel(palette, noise_weight, lut):
    """For each 8x8x8 RGB cell, the two palette colours whose ordered mix best matches it.

    Cost of mixing a and b in ratio r: |v - mix|^2 + noise_weight * r(1-r)|b-a|^2 (the second
    term is the variance of the dithered pixels, so far-apart pairs are avoided).
    """
    n = palette.shape[0]
    for i in range(32):
        for j in range(32):
            for k in range(32):
                v0 = i * 8.0 + 4.0
                v1 = j * 8.0 + 4.0
                v2 = k * 8.0 + 4.0
                best = 1e30
                ba = 0
                bb = 0
                for a in range(n):
                    a0 = float(palette[a, 0])
                    a1 = float(palette[a, 1])
                    a2 = float(palette[a, 2])
                    for b in range(a, n):
                        d0 = palette[b, 0] - a0
                        d1 = palette[b, 1] - a1
                        d2 = palette[b, 2] - a2
                        dd = d0 * d0 + d1 * d1 + d2 * d2
                        r = 0.0
                        if dd > 0.0:
                            r = ((v0 - a0) * d0 + (v1 - a1) * d1 + (v2 - a2) * d2) / dd
                            r = min(max(r, 0.0), 1.0)
                        e0 = a0 + r * d0 - v0
                        e1 = a1 + r * d1 - v1
                        e2 = a2 + r * d2 - v2
                        cost = e0 * e0 + e1 * e1 + e2 * e2 + noise_weight * r * (1.0 - r) * dd
                        if cost < best:
                            best = cost
                            ba = a
                            bb = b
                lut[i, j, k, 0] = ba
                lut[i, j, k, 1] = bb


@lru_cache(maxsize=1)
def pair_lut_16() -> np.ndarray:
    """(32, 32, 32, 2) uint8 table of dithering pairs for the 16-colour palette (built once)."""
    lut = np.zeros((32, 32, 32, 2), dtype=np.uint8)
    _pair_lut_kernel(PALETTE_16.astype(np.float64), 0.1, lut)
    return lut


@njit(cache=True, nogil=True)
def _xterm16_kernel(rgb, thresholds, palette, lut, out):
    h, w, _ = rgb.shape
    for y in range(h):
        for x in range(w):
            v0 = float(rgb[y, x, 0])
            v1 = float(rgb[y, x, 1])
            v2 = float(rgb[y, x, 2])
            a = lut[rgb[y, x, 0] >> 3, rgb[y, x, 1] >> 3, rgb[y, x, 2] >> 3, 0]
            b = lut[rgb[y, x, 0] >> 3, rgb[y, x, 1] >> 3, rgb[y, x, 2] >> 3, 1]
            code = a
            if a != b:
                d0 = palette[b, 0] - palette[a, 0]
                d1 = palette[b, 1] - palette[a, 1]
                d2 = palette[b, 2] - palette[a, 2]
                dd = d0 * d0 + d1 * d1 + d2 * d2
                r = (
                    (v0 - palette[a, 0]) * d0
                    + (v1 - palette[a, 1]) * d1
                    + (v2 - palette[a, 2]) * d2
                ) / dd
                if r > thresholds[y & 7, x & 7]:
                    code = b
            out[y, x] = code


@njit(cache=True, nogil=True)
def _mono_kernel(rgb, levels, thresholds, out):
    h, w, _ = rgb.shape
    top = levels - 1
    for y in range(h):
        for x in range(w):
            lum = 0.2126 * rgb[y, x, 0] + 0.7152 * rgb[y, x, 1] + 0.0722 * rgb[y, x, 2]
            q = int(lum * top / 255.0 + thresholds[y & 7, x & 7])
            out[y, x] = min(q, top)


def quantize(rgb8: np.ndarray, mode: str, bits: int = 8, dither: bool = True) -> np.ndarray:
    """Quantise an (H, W, 3) uint8 frame to (H, W) uint32 colour codes for ``mode``.

    ``bits`` (4..8) applies to truecolor only. ``dither=False`` rounds to the nearest level
    instead (fewer colour changes along a row, so fewer bytes, but visible banding).
    """
    rgb8 = _check(rgb8)
    out = np.empty(rgb8.shape[:2], dtype=np.uint32)
    thresholds = BAYER8 if dither else np.full((8, 8), 0.5)
    if mode == "truecolor":
        if not 4 <= bits <= 8:
            raise ValueError(f"bits must be in 4..8, got {bits}")
        _truecolor_kernel(rgb8, int(bits), thresholds, out)
    elif mode == "256":
        _xterm256_kernel(
            rgb8, thresholds, CUBE_LEVELS, CUBE_TABLE, GREY_VALUES, GREY_TABLE, GREY_INDEX, out
        )
    elif mode == "16":
        _xterm16_kernel(rgb8, thresholds, PALETTE_16.astype(np.float64), pair_lut_16(), out)
    elif mode == "mono":
        _mono_kernel(rgb8, MONO_LEVELS, thresholds, out)
    else:
        raise ValueError(f"unknown colour mode {mode!r}; expected one of {', '.join(MODES)}")
    return out


def decode(codes: np.ndarray, mode: str) -> np.ndarray:
    """Colour codes back to (H, W, 3) uint8 RGB (mono: grey levels), for tests and previews."""
    codes = np.asarray(codes)
    if mode == "truecolor":
        shifts = np.array([16, 8, 0], dtype=np.uint32)
        return ((codes[..., None] >> shifts) & 0xFF).astype(np.uint8)
    if mode == "256":
        return PALETTE_256[codes]
    if mode == "16":
        return PALETTE_16[codes]
    if mode == "mono":
        grey = (codes.astype(np.uint32) * 255 + (MONO_LEVELS - 1) // 2) // (MONO_LEVELS - 1)
        return np.repeat(grey[..., None], 3, axis=-1).astype(np.uint8)
    raise ValueError(f"unknown colour mode {mode!r}")
