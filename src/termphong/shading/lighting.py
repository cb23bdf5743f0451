"""The lighting equations every built-in model shares (docs/lighting.md in code).

The built-in plugins are thin wrappers around `phong_lighting` and `blinn_lighting`; the
helpers are njit functions on float64 tuples so a plugin's `illuminate` inlines them.
"""

from __future__ import annotations

import math

from numba import njit

# A tiny length below which a vector counts as zero (a light on the surface, L = -V, ...).
EPS = 1e-12


# --- small vector helpers (tuples of float64, so numba keeps them in registers) ---


@njit(cache=True)
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def normalize(v):
    """Unit vector, or the zero vector where `v` has no direction."""
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n < EPS:
        return (0.0, 0.0, 0.0)
    return (v[0] / n, v[1] / n, v[2] / n)


@njit(cache=True)
def to_light(position, light):
    """Unit vector from the surface point to light row `light` ([x, y, z, ...])."""
    return normalize((light[0] - position[0], light[1] - position[1], light[2] - position[2]))


# --- the light terms (docs/lighting.md) ---


@njit(cache=True)
def phong_specular(normal, light_dir, view, n_dot_l, exponent):
    """max(R.V, 0)^e with R = 2(N.L)N - L; zero on the unlit side (N.L <= 0)."""
    if n_dot_l <= 0.0:
        return 0.0
    r = (
        2.0 * n_dot_l * normal[0] - light_dir[0],
        2.0 * n_dot_l * normal[1] - light_dir[1],
        2.0 * n_dot_l * normal[2] - light_dir[2],
    )
    r_dot_v = dot(r, view)
    if r_dot_v <= 0.0:
        return 0.0 if exponent > 0.0 else 1.0
    return math.pow(r_dot_v, exponent)


@njit(cache=True)
def blinn_specular(normal, light_dir, view, n_dot_l, exponent):
    """max(N.H, 0)^e with H = normalize(L + V); zero where N.L <= 0 or L + V vanishes."""
    if n_dot_l <= 0.0:
        return 0.0
    h = normalize((light_dir[0] + view[0], light_dir[1] + view[1], light_dir[2] + view[2]))
    if h[0] == 0.0 and h[1] == 0.0 and h[2] == 0.0:
        return 0.0
    n_dot_h = dot(normal, h)
    if n_dot_h <= 0.0:
        return 0.0 if exponent > 0.0 else 1.0
    return math.pow(n_dot_h, exponent)


@njit(cache=True)
def light_sum(material, light, n_dot_l, spec):
    """One light's ambient + diffuse + specular contribution, as an RGB tuple."""
    d = max(n_dot_l, 0.0)
    return (
        light[3] * material[0] + light[6] * material[3] * d + light[9] * material[6] * spec,
        light[4] * material[1] + light[7] * material[4] * d + light[10] * material[7] * spec,
        light[5] * material[2] + light[8] * material[5] * d + light[11] * material[8] * spec,
    )


@njit(cache=True)
def reflection_lighting(position, normal, view, material, lights, half_vector):
    """docs/lighting.md's sum over lights, with Blinn's half vector or Phong's reflected ray."""
    r = 0.0
    g = 0.0
    b = 0.0
    for i in range(lights.shape[0]):
        light = lights[i]
        ldir = to_light(position, light)
        n_dot_l = dot(normal, ldir)
        if half_vector:
            spec = blinn_specular(normal, ldir, view, n_dot_l, material[9])
        else:
            spec = phong_specular(normal, ldir, view, n_dot_l, material[9])
        c = light_sum(material, light, n_dot_l, spec)
        r += c[0]
        g += c[1]
        b += c[2]
    return r, g, b


@njit(cache=True)
def phong_lighting(position, normal, view, material, lights):
    """The Phong reflection model summed over all lights (linear, unclamped)."""
    return reflection_lighting(position, normal, view, material, lights, False)


@njit(cache=True)
def blinn_lighting(position, normal, view, material, lights):
    """The Blinn-Phong reflection model summed over all lights (linear, unclamped)."""
    return reflection_lighting(position, normal, view, material, lights, True)
