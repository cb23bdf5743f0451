"""Decimal numbers into a byte buffer, for the numba escape writers (half-block SGR colours,
sixel palette indices and run lengths).

One writer for both; numbers below 1000, nearly all of an escape's, are written without a loop.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True, inline="always")
def put_int(buf, pos, value):
    """The decimal digits of `value` (>= 0) at buf[pos:]; returns the position after them."""
    if value >= 1000:
        return _put_long(buf, pos, value)
    if value >= 100:
        buf[pos] = 48 + value // 100
        pos += 1
    if value >= 10:
        buf[pos] = 48 + (value // 10) % 10
        pos += 1
    buf[pos] = 48 + value % 10
    return pos + 1


@njit(cache=True, nogil=True)
def _put_long(buf, pos, value):
    end = pos
    rest = value
    while rest > 0:
        end += 1
        rest //= 10
    at = end
    while value > 0:
        at -= 1
        buf[at] = 48 + value % 10
        value //= 10
    return end
