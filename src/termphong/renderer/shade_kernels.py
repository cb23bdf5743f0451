"""The shading passes: where a plugin's `illuminate` is called, per face, vertex or pixel.

This file is also a template: numba cannot cache a kernel that takes a plugin's function as an
argument, so `kernels.py` writes a copy per plugin with the marked import below replaced
(`kernels.MARKER`: generation fails loudly without it); as it stands, it is the built-in Phong's.
Every kernel reads the frame as one `frame.ShadingFrame`, built in one place for all of them.
"""

import math

from numba import njit

from termphong.renderer.surfaces import surface_point
from termphong.renderer.texturing import albedo

# placeholder: kernels.py replaces this exact line with the plugin's import
from termphong.shading import phong_lighting as illuminate  # @plugin-import
from termphong.shading.lighting import EPS
from termphong.util.borrow import borrowed


@njit(cache=True, nogil=True, error_model="numpy")
def shade_faces(frame, start, stop, out):
    """Stage.FACE: faces start..stop-1 of `frame` (a frame.ShadingFrame), one colour each into
    the same rows of `out`, lit at its centroid with its geometric normal. (The loop runs over
    slices: indexing from `start` made it slower.)"""
    positions, unlit = frame.positions, frame.unlit
    faces, face_obj = frame.faces[start:stop], frame.face_obj[start:stop]
    face_normals, out = frame.face_normals[start:stop], out[start:stop]
    eye, materials, lights = borrowed(frame.eye), borrowed(frame.materials), borrowed(frame.lights)
    for t in range(faces.shape[0]):
        o = face_obj[t]
        if unlit[o, 0] > 0.0:
            out[t, 0], out[t, 1], out[t, 2] = unlit[o, 1], unlit[o, 2], unlit[o, 3]
            continue
        i0, i1, i2 = faces[t, 0], faces[t, 1], faces[t, 2]
        p = (
            (positions[i0, 0] + positions[i1, 0] + positions[i2, 0]) / 3.0,
            (positions[i0, 1] + positions[i1, 1] + positions[i2, 1]) / 3.0,
            (positions[i0, 2] + positions[i1, 2] + positions[i2, 2]) / 3.0,
        )
        n = (face_normals[t, 0], face_normals[t, 1], face_normals[t, 2])
        v = _unit_towards(eye, p)
        out[t, 0], out[t, 1], out[t, 2] = illuminate(p, n, v, materials[o], lights)


@njit(cache=True, nogil=True, error_model="numpy")
def shade_vertices(frame, start, stop, out):
    """Stage.VERTEX: vertices start..stop-1, one colour each, with the vertex normal."""
    positions, normals = frame.positions[start:stop], frame.normals[start:stop]
    vertex_obj, out, unlit = frame.vertex_obj[start:stop], out[start:stop], frame.unlit
    eye, materials, lights = borrowed(frame.eye), borrowed(frame.materials), borrowed(frame.lights)
    for i in range(positions.shape[0]):
        o = vertex_obj[i]
        if unlit[o, 0] > 0.0:
            out[i, 0], out[i, 1], out[i, 2] = unlit[o, 1], unlit[o, 2], unlit[o, 3]
            continue
        p = (positions[i, 0], positions[i, 1], positions[i, 2])
        n = (normals[i, 0], normals[i, 1], normals[i, 2])
        v = _unit_towards(eye, p)
        out[i, 0], out[i, 1], out[i, 2] = illuminate(p, n, v, materials[o], lights)


@njit(cache=True, nogil=True, error_model="numpy")
def shade_pixels(frame, tri_id, bary, out):
    """Stage.PIXEL: interpolate position and normal at each visible pixel, then light it.
    Called per row band from several threads: the shared inputs are borrowed (see borrow)."""
    positions, normals, faces, face_obj = (frame.positions, frame.normals, frame.faces,
                                           frame.face_obj)
    face_normals, unlit, background = frame.face_normals, frame.unlit, frame.background
    eye, materials, lights = borrowed(frame.eye), borrowed(frame.materials), borrowed(frame.lights)
    h, w = tri_id.shape
    for y in range(h):
        for x in range(w):
            t = tri_id[y, x]
            if t < 0:
                for k in range(3):
                    out[y, x, k] = background[k]
                continue
            o = face_obj[t]
            if unlit[o, 0] > 0.0:
                out[y, x, 0], out[y, x, 1], out[y, x, 2] = unlit[o, 1], unlit[o, 2], unlit[o, 3]
                continue
            b1 = bary[y, x, 0]
            b2 = bary[y, x, 1]
            p, n = surface_point(t, b1, b2, positions, normals, faces, face_normals)
            v = _unit_towards(eye, p)
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = illuminate(p, n, v, materials[o], lights)


@njit(cache=True, nogil=True, error_model="numpy")
def shade_pixels_textured(frame, spec_materials, tex, tri_id, bary, y0, out, albedo_out):
    """Stage.PIXEL for a frame with textures or vertex colours (`tex`, a frame.AlbedoInputs;
    rows from y0 of the frame): `illuminate` twice per pixel, with `frame.materials` (specular
    zeroed: ambient + diffuse, times the albedo) and with `spec_materials` (specular alone,
    added after). `albedo_out` gets the albedo."""
    positions, normals, unlit, background = (frame.positions, frame.normals, frame.unlit,
                                             frame.background)
    face_normals = frame.face_normals
    eye, lights = borrowed(frame.eye), borrowed(frame.lights)
    lit_materials, spec_materials = borrowed(frame.materials), borrowed(spec_materials)
    faces, face_obj = borrowed(frame.faces), borrowed(frame.face_obj)
    uvs, colors = borrowed(tex.uvs), borrowed(tex.colors)
    obj_texture, tex_first, texels = borrowed(tex.obj_texture), borrowed(tex.first), borrowed(
        tex.texels)
    levels, inv = borrowed(tex.levels), borrowed(tex.inv)
    width, height = tex.width, tex.height
    h, w = tri_id.shape
    for y in range(h):
        for x in range(w):
            t = tri_id[y, x]
            for k in range(3):
                albedo_out[y, x, k] = 1.0
            if t < 0:
                for k in range(3):
                    out[y, x, k] = background[k]
                continue
            o = face_obj[t]
            if unlit[o, 0] > 0.0:
                out[y, x, 0], out[y, x, 1], out[y, x, 2] = unlit[o, 1], unlit[o, 2], unlit[o, 3]
                continue
            b1 = bary[y, x, 0]
            b2 = bary[y, x, 1]
            b0 = 1.0 - b1 - b2
            p, n = surface_point(t, b1, b2, positions, normals, faces, face_normals)
            v = _unit_towards(eye, p)
            a = albedo(t, x, y0 + y, b0, b1, b2, faces, face_obj, uvs, colors, obj_texture,
                       tex_first, texels, levels, inv, width, height)
            d = illuminate(p, n, v, lit_materials[o], lights)
            s = illuminate(p, n, v, spec_materials[o], lights)
            out[y, x, 0] = a[0] * d[0] + s[0]
            out[y, x, 1] = a[1] * d[1] + s[1]
            out[y, x, 2] = a[2] * d[2] + s[2]
            albedo_out[y, x, 0], albedo_out[y, x, 1], albedo_out[y, x, 2] = a[0], a[1], a[2]


@njit(cache=True, nogil=True, error_model="numpy")
def _unit_towards(eye, p):
    dx, dy, dz = eye[0] - p[0], eye[1] - p[1], eye[2] - p[2]
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    if length < EPS:
        return (0.0, 0.0, 0.0)
    return (dx / length, dy / length, dz / length)
