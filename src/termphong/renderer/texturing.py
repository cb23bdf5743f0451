"""Per-pixel albedo: texture sampling (wrap repeat, bilinear, trilinear) and vertex colours.

Sampling follows OpenGL's rules so the GL oracle can check it (docs/lighting.md); the
derivatives that pick the mip level are exact, from each triangle's clip-space corners
(homogeneous rasterization, Olano and Greer 1997), not differences between neighbouring pixels,
so a triangle clipped by the near plane needs nothing special.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _clip_xyw(positions, mvp, i):
    px, py, pz = positions[i, 0], positions[i, 1], positions[i, 2]
    return (mvp[0, 0] * px + mvp[0, 1] * py + mvp[0, 2] * pz + mvp[0, 3],
            mvp[1, 0] * px + mvp[1, 1] * py + mvp[1, 2] * pz + mvp[1, 3],
            mvp[3, 0] * px + mvp[3, 1] * py + mvp[3, 2] * pz + mvp[3, 3])


@njit(cache=True, nogil=True, error_model="numpy")
def face_inverse(positions, mvp, faces, face_obj, obj_texture, out):
    """Row t of `out` (9 floats) is M^-1 of face t (row-major), zeros for untextured faces
    and for triangles seen edge-on through the eye (singular M: level 0 is then sampled)."""
    for t in range(faces.shape[0]):
        for k in range(9):
            out[t, k] = 0.0
        if obj_texture[face_obj[t]] < 0:
            continue
        i0, i1, i2 = faces[t, 0], faces[t, 1], faces[t, 2]
        x0, y0, w0 = _clip_xyw(positions, mvp, i0)
        x1, y1, w1 = _clip_xyw(positions, mvp, i1)
        x2, y2, w2 = _clip_xyw(positions, mvp, i2)
        a, b, c_ = x0, x1, x2  # M, row by row: its columns are the corners (x, y, w)
        d, e, f = y0, y1, y2
        g, h, i_ = w0, w1, w2
        co0, co1, co2 = e * i_ - f * h, f * g - d * i_, d * h - e * g
        det = a * co0 + b * co1 + c_ * co2
        if det == 0.0 or not math.isfinite(det):
            continue
        inv = 1.0 / det
        out[t, 0], out[t, 1], out[t, 2] = co0 * inv, (c_ * h - b * i_) * inv, (b * f - c_ * e) * inv
        out[t, 3], out[t, 4], out[t, 5] = co1 * inv, (a * i_ - c_ * g) * inv, (c_ * d - a * f) * inv
        out[t, 6], out[t, 7], out[t, 8] = co2 * inv, (b * g - a * h) * inv, (a * e - b * d) * inv


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _uv_of(k0, k1, k2, u0, v0, u1, v1, u2, v2):
    s = k0 + k1 + k2
    if s == 0.0:
        return u0, v0
    return (k0 * u0 + k1 * u1 + k2 * u2) / s, (k0 * v0 + k1 * v1 + k2 * v2) / s


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def lod(inv, t, x, y, width, height, u0, v0, u1, v1, u2, v2, tw, th):
    """lambda = log2(rho) at pixel (x, y) of face t, for a texture of tw x th texels."""
    X = 2.0 * (x + 0.5) / width - 1.0
    Y = 1.0 - 2.0 * (y + 0.5) / height
    dX = 2.0 / width
    dY = -2.0 / height  # one pixel down is -2/height in NDC
    k0 = inv[t, 0] * X + inv[t, 1] * Y + inv[t, 2]
    k1 = inv[t, 3] * X + inv[t, 4] * Y + inv[t, 5]
    k2 = inv[t, 6] * X + inv[t, 7] * Y + inv[t, 8]
    uc, vc = _uv_of(k0, k1, k2, u0, v0, u1, v1, u2, v2)
    ux, vx = _uv_of(k0 + inv[t, 0] * dX, k1 + inv[t, 3] * dX, k2 + inv[t, 6] * dX,
                    u0, v0, u1, v1, u2, v2)
    uy, vy = _uv_of(k0 + inv[t, 1] * dY, k1 + inv[t, 4] * dY, k2 + inv[t, 7] * dY,
                    u0, v0, u1, v1, u2, v2)
    ax, bx = (ux - uc) * tw, (vx - vc) * th
    ay, by = (uy - uc) * tw, (vy - vc) * th
    rho2 = max(ax * ax + bx * bx, ay * ay + by * by)
    if not rho2 > 0.0 or not math.isfinite(rho2):
        return 0.0
    return 0.5 * math.log2(rho2)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def bilinear(texels, levels, level, u, v):
    """GL_LINEAR on one level with wrap repeat."""
    offset, w, h = levels[level, 0], levels[level, 1], levels[level, 2]
    fx = u * w - 0.5
    fy = v * h - 0.5
    x0f = math.floor(fx)
    y0f = math.floor(fy)
    ax = fx - x0f
    ay = fy - y0f
    x0 = int(x0f) % w
    y0 = int(y0f) % h
    x1 = (x0 + 1) % w
    y1 = (y0 + 1) % h
    r0 = offset + y0 * w
    r1 = offset + y1 * w
    wa, wb = (1.0 - ax) * (1.0 - ay), ax * (1.0 - ay)
    wc, wd = (1.0 - ax) * ay, ax * ay
    p, q, r, s = r0 + x0, r0 + x1, r1 + x0, r1 + x1
    return (wa * texels[p, 0] + wb * texels[q, 0] + wc * texels[r, 0] + wd * texels[s, 0],
            wa * texels[p, 1] + wb * texels[q, 1] + wc * texels[r, 1] + wd * texels[s, 1],
            wa * texels[p, 2] + wb * texels[q, 2] + wc * texels[r, 2] + wd * texels[s, 2])


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sample(texels, levels, first, count, u, v, lam):
    """GL_LINEAR_MIPMAP_LINEAR (GL_LINEAR when lam <= 0 or there is one level)."""
    if not (math.isfinite(u) and math.isfinite(v)):
        u = 0.0
        v = 0.0
    if lam <= 0.0 or count == 1:
        return bilinear(texels, levels, first, u, v)
    top = count - 1
    if lam >= top:
        return bilinear(texels, levels, first + top, u, v)
    d = int(math.floor(lam))
    f = lam - d
    a = bilinear(texels, levels, first + d, u, v)
    b = bilinear(texels, levels, first + d + 1, u, v)
    return ((1.0 - f) * a[0] + f * b[0], (1.0 - f) * a[1] + f * b[1],
            (1.0 - f) * a[2] + f * b[2])


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def albedo(t, x, y, b0, b1, b2, faces, face_obj, uvs, colors, obj_texture, tex_first, texels,
           levels, inv, width, height):
    """The albedo of pixel (x, y) of face t with barycentrics b0, b1, b2."""
    i0, i1, i2 = faces[t, 0], faces[t, 1], faces[t, 2]
    r = b0 * colors[i0, 0] + b1 * colors[i1, 0] + b2 * colors[i2, 0]
    g = b0 * colors[i0, 1] + b1 * colors[i1, 1] + b2 * colors[i2, 1]
    b = b0 * colors[i0, 2] + b1 * colors[i1, 2] + b2 * colors[i2, 2]
    tex = obj_texture[face_obj[t]]
    if tex < 0:
        return r, g, b
    u0, v0, u1, v1, u2, v2 = (uvs[i0, 0], uvs[i0, 1], uvs[i1, 0], uvs[i1, 1], uvs[i2, 0],
                              uvs[i2, 1])
    u = b0 * u0 + b1 * u1 + b2 * u2
    v = b0 * v0 + b1 * v1 + b2 * v2
    first, count = tex_first[tex, 0], tex_first[tex, 1]
    lam = 0.0
    if count > 1:
        lam = lod(inv, t, x, y, width, height, u0, v0, u1, v1, u2, v2, levels[first, 1],
                  levels[first, 2])
    c = sample(texels, levels, first, count, u, v, lam)
    return r * c[0], g * c[1], b * c[2]


@njit(cache=True, nogil=True, error_model="numpy")
def resolve(tri_id, bary, y0, faces, face_obj, lit, spec, per_vertex, uvs, colors, obj_texture,
            tex_first, texels, levels, inv, width, height, background, out, albedo_out):
    """Flat and vertex stages, textured: albedo x (ambient + diffuse) + specular per pixel,
    the lit colours per face (`per_vertex` False) or interpolated from the vertices. Rows
    y0.. of the frame (a band); `albedo_out` gets each pixel's albedo (ones off the mesh)."""
    h, w = tri_id.shape
    for y in range(h):
        for x in range(w):
            t = tri_id[y, x]
            if t < 0:
                for k in range(3):
                    out[y, x, k] = background[k]
                    albedo_out[y, x, k] = 1.0
                continue
            b1 = bary[y, x, 0]
            b2 = bary[y, x, 1]
            b0 = 1.0 - b1 - b2
            a = albedo(t, x, y0 + y, b0, b1, b2, faces, face_obj, uvs, colors, obj_texture,
                       tex_first, texels, levels, inv, width, height)
            if per_vertex:
                i0, i1, i2 = faces[t, 0], faces[t, 1], faces[t, 2]
                d0 = b0 * lit[i0, 0] + b1 * lit[i1, 0] + b2 * lit[i2, 0]
                d1 = b0 * lit[i0, 1] + b1 * lit[i1, 1] + b2 * lit[i2, 1]
                d2 = b0 * lit[i0, 2] + b1 * lit[i1, 2] + b2 * lit[i2, 2]
                s0 = b0 * spec[i0, 0] + b1 * spec[i1, 0] + b2 * spec[i2, 0]
                s1 = b0 * spec[i0, 1] + b1 * spec[i1, 1] + b2 * spec[i2, 1]
                s2 = b0 * spec[i0, 2] + b1 * spec[i1, 2] + b2 * spec[i2, 2]
            else:
                d0, d1, d2 = lit[t, 0], lit[t, 1], lit[t, 2]
                s0, s1, s2 = spec[t, 0], spec[t, 1], spec[t, 2]
            out[y, x, 0] = a[0] * d0 + s0
            out[y, x, 1] = a[1] * d1 + s1
            out[y, x, 2] = a[2] * d2 + s2
            albedo_out[y, x, 0], albedo_out[y, x, 1], albedo_out[y, x, 2] = a[0], a[1], a[2]
