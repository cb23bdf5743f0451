"""Colour quantisation with ordered (Bayer) dithering, per terminal colour mode.

Every function turns an 8-bit RGB frame (H, W, 3) into one uint32 colour code per pixel. The
indexed modes dither between the four palette entries around a colour, so a small area keeps its
mean colour (a teal that a nearest match turns grey stays teal); the dither is ordered, so a
still picture quantises identically every frame (no flicker) and a pixel's code depends on that
pixel alone (a change redraws only the rows it touches). A 256-colour frame that stays may be
diffused instead (``diffuse``): every area's mean kept where the ordered pattern misses it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from .colors import VIEW_MODES as MODES

# The kernels are numba njit(cache=True): palettes and lookup tables are passed in as arguments,
# since module globals would be frozen into the cached machine code.
NEIGHBOUR = 12.0  # only entries this close (8-bit units) to one kept are dropped
SLACK = 3.0  # 8-bit units a dither's mean may miss its colour by to save a colour (see below)
CARRY = 64.0  # 8-bit units beyond 0..255 a diffused colour may reach (outside: error dropped)
MONO_LEVELS = 5  # ' ', '░', '▒', '▓', '█'


def _bayer(n: int) -> np.ndarray:
    """Bayer index matrix of size n x n (n a power of two), values 0..n*n-1."""
    m = np.zeros((1, 1), dtype=np.int64)
    while m.shape[0] < n:
        m = np.block([[4 * m, 4 * m + 2], [4 * m + 3, 4 * m + 1]])
    return m


#: Dither thresholds in (0, 1), indexed [y & 7, x & 7] over half-block pixels (square in a 1:2
#: cell); their mean is exactly 0.5. Transposed, so that the matrix's weaker balance (up to a
#: third of a palette step between 2-pixel bands) lies across rows: no vertical stripes.
BAYER8 = np.ascontiguousarray((_bayer(8).T + 0.5) / 64.0)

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


def _oklab(rgb8: np.ndarray) -> np.ndarray:
    """sRGB bytes (..., 3) to OKLab (Ottosson 2020)."""
    c = np.asarray(rgb8, dtype=np.float64) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    lms = lin @ np.array([[0.4122214708, 0.2119034982, 0.0883024619],
                          [0.5363325363, 0.6806995451, 0.2817188376],
                          [0.0514459929, 0.1073969566, 0.6299787005]])
    return np.cbrt(lms) @ np.array([[0.2104542553, 1.9779984951, 0.0259040371],
                                    [0.7936177850, -2.4285922050, 0.7827717662],
                                    [-0.0040720468, 0.4505937099, -0.8086757660]])


def _perceptual_map() -> np.ndarray:
    """OKLab's Jacobian at mid-grey: a linear map of RGB under which distances are perceptual.

    Linear on purpose: an affine map keeps barycentric weights, so tetrahedra chosen in this
    space still mix to the exact RGB colour.
    """
    h = 1.0
    grey = np.full(3, 128.0)
    cols = [(_oklab(grey + h * e) - _oklab(grey - h * e)) / (2 * h) for e in np.eye(3)]
    return np.stack(cols, axis=0)  # rgb @ M: row vector convention


@dataclass(frozen=True)
class Tetrahedra:
    """A palette cut into tetrahedra: the dither mixes a colour from the four around it.

    The cut is the Delaunay tetrahedralisation in the perceptual map's space: among all ways to
    mix a colour exactly from palette entries, Delaunay's minimises the mean squared distance of
    the mixed entries from the colour (the lifting argument), i.e. the visible dither noise.
    """

    colors: np.ndarray  # (n, 3) float64 RGB of the entries
    codes: np.ndarray  # (n,) uint32 terminal colour index of each entry
    simplices: np.ndarray  # (s, 4) int64 entry ids, darkest first (the dither's order)
    neighbors: np.ndarray  # (s, 4) int64 the tetrahedron opposite each vertex (-1: none)
    inverse: np.ndarray  # (s, 3, 3) float64 barycentric coordinates of vertices 1..3
    start: np.ndarray  # (32, 32, 32) int64 a tetrahedron at or near each 8x8x8 RGB cell


def _tetrahedra(colors: np.ndarray, codes: np.ndarray) -> Tetrahedra:
    from scipy.spatial import Delaunay  # only the indexed modes need it (~0.3 s to import)

    colors = np.asarray(colors, dtype=np.float64)
    space = colors @ _perceptual_map()
    tri = Delaunay(space)
    simplices = tri.simplices.astype(np.int64)
    neighbors = tri.neighbors.astype(np.int64)
    lum = colors @ np.array([0.2126, 0.7152, 0.0722])
    order = np.argsort(lum[simplices], axis=1, kind="stable")
    simplices = np.take_along_axis(simplices, order, axis=1)
    neighbors = np.take_along_axis(neighbors, order, axis=1)
    v = colors[simplices]  # (s, 4, 3)
    edges = np.transpose(v[:, 1:] - v[:, :1], (0, 2, 1))  # columns v1-v0, v2-v0, v3-v0
    keep = np.abs(np.linalg.det(edges)) > 1e-6
    inverse = np.zeros_like(edges)
    inverse[keep] = np.linalg.inv(edges[keep])
    centres = np.stack(np.meshgrid(*[np.arange(32) * 8.0 + 3.5] * 3, indexing="ij"), axis=-1)
    centres = centres.reshape(-1, 3)
    start = tri.find_simplex(centres @ _perceptual_map())
    outside = start < 0
    if outside.any():  # outside the palette's hull (16 colours): start at the nearest face
        hull = np.flatnonzero((neighbors < 0).any(axis=1) & keep)
        middle = v[hull].mean(axis=1)
        near = np.argmin(((centres[outside, None] - middle[None]) ** 2).sum(-1), axis=1)
        start[outside] = hull[near]
    return Tetrahedra(
        colors=np.ascontiguousarray(colors), codes=np.ascontiguousarray(codes, dtype=np.uint32),
        simplices=np.ascontiguousarray(simplices), neighbors=np.ascontiguousarray(neighbors),
        inverse=np.ascontiguousarray(inverse),
        start=np.ascontiguousarray(start.reshape(32, 32, 32).astype(np.int64)),
    )


@lru_cache(maxsize=2)
def tetrahedra(mode: str) -> Tetrahedra:
    """The tetrahedra of the ``256`` palette (the 6x6x6 cube and the 24 greys: the 16 system
    colours vary with the theme) or of the ``16`` palette, built once per process."""
    if mode == "256":
        return _tetrahedra(PALETTE_256[16:], np.arange(16, 256))
    if mode == "16":
        return _tetrahedra(PALETTE_16, np.arange(16))
    raise ValueError(f"no palette tetrahedra for mode {mode!r}")


@njit(cache=True, nogil=True)
def _mix_without(wt, k, s, colors, simplices, c0, c1, c2):
    """How far (8-bit units, worst channel) the mix misses c once entry k is dropped."""
    rest = 1.0 - wt[k]
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    for j in range(4):
        if j != k and wt[j] > 0.0:
            v = simplices[s, j]
            m0 += wt[j] * colors[v, 0]
            m1 += wt[j] * colors[v, 1]
            m2 += wt[j] * colors[v, 2]
    return max(abs(m0 / rest - c0), abs(m1 / rest - c1), abs(m2 / rest - c2))


@njit(cache=True, nogil=True)
def _drop_light(wt, s, c0, c1, c2, colors, simplices, slack, neighbour):
    """Zero light weights (renormalising) while the mix stays within slack of c; only entries
    within ``neighbour`` of one kept go (a grey next to a grey, not the colour's one tint)."""
    for _round in range(3):
        k = -1
        for j in range(4):
            if wt[j] <= 0.0 or wt[j] >= 1.0 or (k >= 0 and wt[j] >= wt[k]):
                continue
            vj = simplices[s, j]
            near = 1e30
            for i in range(4):
                if i != j and wt[i] > 0.0:
                    v = simplices[s, i]
                    near = min(near, max(abs(colors[v, 0] - colors[vj, 0]),
                                         abs(colors[v, 1] - colors[vj, 1]),
                                         abs(colors[v, 2] - colors[vj, 2])))
            if near <= neighbour and _mix_without(wt, j, s, colors, simplices,
                                                  c0, c1, c2) <= slack:
                k = j
        if k < 0:
            return
        rest = 1.0 - wt[k]
        wt[k] = 0.0
        for j in range(4):
            wt[j] /= rest


@njit(cache=True, nogil=True)
def _tetra_kernel(rgb, thresholds, colors, codes, simplices, neighbors, inverse, start, slack,
                  neighbour, out):
    """Ordered dither between the four palette entries around each pixel's colour.

    Walks from the tetrahedron the 32^3 table names to the one holding the colour (a step or
    two), takes the colour's barycentric weights there, and picks the entry whose share of the
    cumulative weights (darkest first) holds the pixel's threshold: over the threshold matrix
    each entry appears in proportion to its weight, so the mean is the colour itself.
    A colour outside the palette's hull gets its weights clamped (the nearest mix there is).

    Then the lightest-weighted entries are dropped while the mix of the rest stays within
    ``slack`` (8-bit units, every channel) of the colour: each extra colour in a dither breaks
    the encoder's two-colour runs, and a 6% share of a grey 10 levels away is not worth a
    segment in every few cells.
    """
    h, w, _ = rgb.shape
    wt = np.empty(4)
    for y in range(h):
        for x in range(w):
            c0 = float(rgb[y, x, 0])
            c1 = float(rgb[y, x, 1])
            c2 = float(rgb[y, x, 2])
            s = start[rgb[y, x, 0] >> 3, rgb[y, x, 1] >> 3, rgb[y, x, 2] >> 3]
            for _step in range(64):
                v0 = simplices[s, 0]
                d0 = c0 - colors[v0, 0]
                d1 = c1 - colors[v0, 1]
                d2 = c2 - colors[v0, 2]
                total = 0.0
                for k in range(3):
                    wk = inverse[s, k, 0] * d0 + inverse[s, k, 1] * d1 + inverse[s, k, 2] * d2
                    wt[k + 1] = wk
                    total += wk
                wt[0] = 1.0 - total
                worst = 0
                for k in range(1, 4):
                    if wt[k] < wt[worst]:
                        worst = k
                if wt[worst] >= -1e-9:
                    break
                n = neighbors[s, worst]
                if n < 0:  # outside the hull: clamp
                    total = 0.0
                    for k in range(4):
                        wt[k] = max(wt[k], 0.0)
                        total += wt[k]
                    for k in range(4):
                        wt[k] /= total
                    break
                s = n
            _drop_light(wt, s, c0, c1, c2, colors, simplices, slack, neighbour)
            t = thresholds[y & 7, x & 7]
            pick = 3
            acc = 0.0
            for k in range(4):
                acc += wt[k]
                if t < acc:
                    pick = k
                    break
            out[y, x] = codes[simplices[s, pick]]


@njit(cache=True, nogil=True)
def _diffuse_kernel(rgb, colors, codes, carry, out):
    """Floyd-Steinberg error diffusion (serpentine) to the nearest entry by RGB distance.

    Where the palette is sparse (dark saturated colours lie 50-100 levels from every entry) an
    ordered mix is noisy, and an area holding part of its pattern (at an object's edge) misses
    its mean by up to 9 levels; carried error keeps every area's mean. The colour plus its error
    is clamped ``carry`` beyond 0..255, not to it: a colour on the cube's face (no red) pays
    back a nearest grey's red. Any change moves every later pixel's pattern: a frame that stays.
    """
    h, w, _ = rgb.shape
    n = colors.shape[0]
    err = np.zeros((2, w + 2, 3))  # this row's and the next row's carried error, 1-padded
    c = np.empty(3)
    for y in range(h):
        cur = err[y & 1]
        below = err[(y + 1) & 1]
        below[:, :] = 0.0
        d = 1 if (y & 1) == 0 else -1
        for i in range(w):
            x = i if d == 1 else w - 1 - i
            for k in range(3):
                c[k] = min(max(rgb[y, x, k] + cur[x + 1, k], -carry), 255.0 + carry)
            best = 0
            near = 1e30
            for j in range(n):
                dist = 0.0
                for k in range(3):
                    t = c[k] - colors[j, k]
                    dist += t * t
                if dist < near:
                    near = dist
                    best = j
            out[y, x] = codes[best]
            for k in range(3):
                e = c[k] - colors[best, k]
                cur[x + 1 + d, k] += e * (7.0 / 16.0)
                below[x + 1 - d, k] += e * (3.0 / 16.0)
                below[x + 1, k] += e * (5.0 / 16.0)
                below[x + 1 + d, k] += e * (1.0 / 16.0)


@njit(cache=True, nogil=True)
def _mono_kernel(rgb, levels, thresholds, out):
    h, w, _ = rgb.shape
    top = levels - 1
    for y in range(h):
        for x in range(w):
            lum = 0.2126 * rgb[y, x, 0] + 0.7152 * rgb[y, x, 1] + 0.0722 * rgb[y, x, 2]
            q = int(lum * top / 255.0 + thresholds[y & 7, x & 7])
            out[y, x] = min(q, top)


def quantize(rgb8: np.ndarray, mode: str, bits: int = 8, dither: bool = True,
             diffuse: bool = False) -> np.ndarray:
    """Quantise an (H, W, 3) uint8 frame to (H, W) uint32 colour codes for ``mode``: packed
    0xRRGGBB (``truecolor``, each channel cut to ``bits`` and re-expanded to 0..255), an xterm
    palette index (``256``: the cube and the greys, 16..255; ``16``: 0..15) or a luminance
    level 0..MONO_LEVELS-1 (``mono``).

    ``bits`` (4..8) applies to truecolor only. ``dither=False`` rounds to the nearest level
    instead (fewer colour changes along a row, so fewer bytes, but visible banding).
    ``diffuse=True`` error-diffuses 256 colours instead of the ordered dither, for a frame that
    stays: closer means (issue 22's dark scene: 93.7% -> 100% of its 4x4-cell blocks within
    6/255), but 2.5-5x the bytes a frame if the view moves. The other modes ignore it (in 16
    colours diffused means are worse: 48-83% of the blocks against 74-97%).
    """
    rgb8 = _check(rgb8)
    out = np.empty(rgb8.shape[:2], dtype=np.uint32)
    thresholds = BAYER8 if dither else np.full((8, 8), 0.5)
    if mode == "truecolor":
        if not 4 <= bits <= 8:
            raise ValueError(f"bits must be in 4..8, got {bits}")
        _truecolor_kernel(rgb8, int(bits), thresholds, out)
    elif mode in ("256", "16"):
        t = tetrahedra(mode)
        if diffuse and dither and mode == "256":
            _diffuse_kernel(rgb8, t.colors, t.codes, CARRY, out)
            return out
        _tetra_kernel(rgb8, thresholds, t.colors, t.codes, t.simplices, t.neighbors, t.inverse,
                      t.start, SLACK, NEIGHBOUR, out)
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
