"""The GL oracle with textures: textured items drawn by OpenGL (moderngl, Mesa llvmpipe).

Like gl_oracle.py (whose context, framebuffers and comparison it uses), it shares no code with
termphong's rasterizer or sampler. The lighting is docs/lighting.md's, split GL's way into
ambient + diffuse, multiplied by the albedo (texture x vertex colour), and specular, added
after (GL's separate specular colour). The texture's levels are uploaded as given (float32),
so only GL's own filtering differs: GL_LINEAR for `mipmaps=False`, GL_LINEAR_MIPMAP_LINEAR
(GL picks the level) for `mipmaps=True`. Items carry `uvs` (n, 2), `colors` (n, 3) or None,
and `texture` (an object with `levels`, row 0 the bottom row: GL's t = 0) or None.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import gl_oracle

MODELS = ("gouraud", "phong", "blinn")

_LIGHTS = gl_oracle.UNIFORMS + """
// ambient + diffuse into ad, specular into sp
void light(vec3 P, vec3 N, out vec3 ad, out vec3 sp) {
    vec3 V = normalize(eye - P);
    ad = vec3(0.0);
    sp = vec3(0.0);
    for (int i = 0; i < n_lights; ++i) {
        vec3 L = normalize(light_pos[i] - P);
        float ndl = dot(N, L);
        ad += light_amb[i] * ka + light_dif[i] * kd * max(ndl, 0.0);
        if (ndl > 0.0) {
#ifdef BLINN
            vec3 h = L + V;
            float hl = length(h);
            if (hl > 1e-6) sp += light_spe[i] * ks * spec_pow(max(dot(N, h / hl), 0.0));
#else
            vec3 R = 2.0 * ndl * N - L;
            sp += light_spe[i] * ks * spec_pow(max(dot(R, V), 0.0));
#endif
        }
    }
}
"""

_VS = """
#version 450 core
in vec4 in_clip;
in vec3 in_pos;
in vec3 in_nrm;
in vec2 in_uv;
in vec3 in_col;
out vec3 v_pos;
out vec3 v_nrm;
out vec2 v_uv;
out vec3 v_col;
out vec3 v_ad;
out vec3 v_sp;
@HEAD@
void main() {
    gl_Position = in_clip;
    v_pos = in_pos;
    v_nrm = in_nrm;
    v_uv = in_uv;
    v_col = in_col;
#ifdef GOURAUD
    light(in_pos, normalize(in_nrm), v_ad, v_sp);
#else
    v_ad = vec3(0.0);
    v_sp = vec3(0.0);
#endif
}
"""

_FS = """
#version 450 core
in vec3 v_pos;
in vec3 v_nrm;
in vec2 v_uv;
in vec3 v_col;
in vec3 v_ad;
in vec3 v_sp;
uniform sampler2D tex;
uniform int textured;
out vec4 frag;
@HEAD@
void main() {
    vec3 albedo = v_col;
    if (textured != 0) albedo *= texture(tex, v_uv).rgb;
#ifdef GOURAUD
    frag = vec4(albedo * v_ad + v_sp, 1.0);
#else
    vec3 ad, sp;
    light(v_pos, normalize(v_nrm), ad, sp);
    frag = vec4(albedo * ad + sp, 1.0);
#endif
}
"""

_programs: dict[str, Any] = {}


def _program(model: str) -> Any:
    if model not in _programs:
        head = f"#define {model.upper()}\n" + _LIGHTS
        _programs[model] = gl_oracle._context().program(
            vertex_shader=_VS.replace("@HEAD@", head), fragment_shader=_FS.replace("@HEAD@", head))
    return _programs[model]


def _texture(texture, mipmaps: bool) -> Any:
    import moderngl

    ctx = gl_oracle._context()
    base = np.ascontiguousarray(texture.levels[0], dtype=np.float32)
    h, w = base.shape[:2]
    tex = ctx.texture((w, h), 3, base.tobytes(), dtype="f4", alignment=1)
    if mipmaps and len(texture.levels) > 1:
        tex.build_mipmaps()  # allocates the levels; ours replace GL's own
        for i, level in enumerate(texture.levels[1:], start=1):
            tex.write(np.ascontiguousarray(level, dtype=np.float32).tobytes(), level=i,
                      alignment=1)
        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    else:
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    tex.repeat_x = tex.repeat_y = True
    return tex


def render_gl(items, view, proj, eye, lights, background, width, height, model: str, *,
              mipmaps: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(rgb float32 (h, w, 3), covered (h, w)); row 0 the top, as gl_oracle.render_gl."""
    import moderngl

    ctx = gl_oracle._context()
    lights = np.asarray(lights, dtype=np.float64).reshape(-1, 12)
    mvp = np.diag([1.0, -1.0, 1.0, 1.0]) @ np.asarray(proj) @ np.asarray(view)
    fbo = gl_oracle._framebuffer(width, height)
    fbo.use()
    ctx.viewport = (0, 0, width, height)
    ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
    ctx.enable(moderngl.DEPTH_TEST)
    ctx.depth_func = "<"
    bg = np.asarray(background, dtype=np.float64).reshape(3)
    fbo.clear(float(bg[0]), float(bg[1]), float(bg[2]), 0.0, depth=1.0)
    prog = _program(model)
    gl_oracle._set(prog, "n_lights", len(lights))
    for name, cols in (("light_pos", 0), ("light_amb", 3), ("light_dif", 6), ("light_spe", 9)):
        if name in prog:
            prog[name].write(gl_oracle._vec3_array(lights[:, cols:cols + 3]))
    gl_oracle._set(prog, "eye", tuple(float(v) for v in np.asarray(eye).reshape(3)))
    for item in items:
        if item.unlit is not None:
            raise ValueError("the textured oracle draws lit items only")
        pos = np.asarray(item.positions, dtype=np.float64)
        n = len(pos)
        clip = np.hstack([pos, np.ones((n, 1))]) @ mvp.T
        uv = item.uvs if item.uvs is not None else np.zeros((n, 2))
        col = item.colors if item.colors is not None else np.ones((n, 3))
        data = np.ascontiguousarray(np.hstack([clip, pos, item.normals, uv, col]), np.float32)
        vbo = ctx.buffer(data.tobytes())
        ibo = ctx.buffer(np.ascontiguousarray(item.faces, dtype=np.int32).tobytes())
        mat = np.asarray(item.material, dtype=np.float64)
        for name, value in (("ka", mat[0:3]), ("kd", mat[3:6]), ("ks", mat[6:9])):
            gl_oracle._set(prog, name, tuple(float(v) for v in value))
        gl_oracle._set(prog, "shininess", float(mat[9]))
        tex = None
        if item.texture is not None and item.uvs is not None:
            tex = _texture(item.texture, mipmaps)
            tex.use(0)
            gl_oracle._set(prog, "tex", 0)
        gl_oracle._set(prog, "textured", int(tex is not None))
        parts, attrs = [], []
        for name, size in (("in_clip", 4), ("in_pos", 3), ("in_nrm", 3), ("in_uv", 2),
                           ("in_col", 3)):
            if name in prog:
                parts.append(f"{size}f")
                attrs.append(name)
            else:
                parts.append(f"{4 * size}x")
        vao = ctx.vertex_array(prog, [(vbo, " ".join(parts), *attrs)], index_buffer=ibo)
        vao.render(moderngl.TRIANGLES)
        for thing in (vao, vbo, ibo, tex):
            if thing is not None:
                thing.release()
    rgba = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(height, width, 4)
    return np.ascontiguousarray(rgba[:, :, :3]), np.ascontiguousarray(rgba[:, :, 3] > 0.5)
