"""Mesa's OpenGL (llvmpipe, through moderngl and EGL) drawing the same world-space triangles.

The rasterizer and lighting claim to follow OpenGL and docs/lighting.md: this renders the same
triangles with a real GL and GLSL written from that document, sharing no code with the
renderer, so the bench's GL column and the pixel tests can diff the two images. moderngl is
optional (the bench and test extras): without it, or without a context, `available()` says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

MAX_LIGHTS = 16
MODELS = ("flat", "gouraud", "phong", "blinn")

__all__ = [
    "MAX_LIGHTS",
    "MODELS",
    "DrawItem",
    "available",
    "compare",
    "gl_info",
    "interior",
    "render_gl",
]


@dataclass
class DrawItem:
    """One mesh to draw: world-space geometry plus its material (or a flat unlit colour)."""

    positions: np.ndarray  # (n, 3) float64, world space
    normals: np.ndarray  # (n, 3) float64, world space, unit
    faces: np.ndarray  # (m, 3) int32
    material: np.ndarray  # (10,) ka_rgb, kd_rgb, ks_rgb, exponent
    unlit: tuple[float, float, float] | None = None


# --------------------------------------------------------------------------- GL context

_ctx: Any = None
_ctx_error: str | None = None
_programs: dict[str, Any] = {}
_fbos: dict[tuple[int, int], Any] = {}


def _context() -> Any:
    """The one standalone EGL context of this process (created lazily: import stays cheap)."""
    global _ctx, _ctx_error
    if _ctx is not None:
        return _ctx
    if _ctx_error is not None:
        raise RuntimeError(_ctx_error)
    try:
        import moderngl

        _ctx = moderngl.create_standalone_context(backend="egl", require=450)
    except Exception as exc:  # any failure means "no oracle here"
        _ctx_error = f"no OpenGL 4.5 EGL context: {type(exc).__name__}: {exc}"
        raise RuntimeError(_ctx_error) from exc
    return _ctx


def available() -> tuple[bool, str]:
    """Whether an EGL context can be made; if not, the reason (tests skip with it)."""
    try:
        _context()
    except Exception as exc:
        return False, str(exc)
    return True, gl_info()


def gl_info() -> str:
    """The GL_RENDERER string, e.g. 'llvmpipe (LLVM 15.0.6, 256 bits)'."""
    return str(_context().info["GL_RENDERER"])


# --------------------------------------------------------------------------- shaders

_VS = """
#version 450 core
in vec4 in_clip;
in vec3 in_pos;
in vec3 in_nrm;
out vec3 vs_pos;
out vec3 vs_nrm;
void main() {
    gl_Position = in_clip;
    vs_pos = in_pos;
    vs_nrm = in_nrm;
}
"""

# The lights, the material and the specular power of docs/lighting.md (the texture oracle's
# shaders declare them with this too).
UNIFORMS = """
#define MAX_LIGHTS @MAX_LIGHTS@
uniform int n_lights;
uniform vec3 light_pos[MAX_LIGHTS];
uniform vec3 light_amb[MAX_LIGHTS];
uniform vec3 light_dif[MAX_LIGHTS];
uniform vec3 light_spe[MAX_LIGHTS];
uniform vec3 eye;
uniform vec3 ka;
uniform vec3 kd;
uniform vec3 ks;
uniform float shininess;

float spec_pow(float x) {
    // max(x, 0)^e with 0^0 = 1 (as Python/numpy), and no GLSL-undefined pow(0, e).
    if (x <= 0.0) return shininess == 0.0 ? 1.0 : 0.0;
    return pow(x, shininess);
}
""".replace("@MAX_LIGHTS@", str(MAX_LIGHTS))

# The lighting equations of docs/lighting.md, shared by every model (BLINN selects the specular).
_LIGHTING = UNIFORMS + """
vec3 shade(vec3 P, vec3 N) {
    vec3 V = normalize(eye - P);
    vec3 c = vec3(0.0);
    for (int i = 0; i < n_lights; ++i) {
        vec3 L = normalize(light_pos[i] - P);
        float ndl = dot(N, L);
        c += light_amb[i] * ka + light_dif[i] * kd * max(ndl, 0.0);
        if (ndl > 0.0) {
#ifdef BLINN
            vec3 h = L + V;
            float hl = length(h);
            if (hl > 1e-6) {
                c += light_spe[i] * ks * spec_pow(max(dot(N, h / hl), 0.0));
            }
#else
            vec3 R = 2.0 * ndl * N - L;
            c += light_spe[i] * ks * spec_pow(max(dot(R, V), 0.0));
#endif
        }
    }
    return c;
}
"""

# One geometry shader for all models: it has the whole triangle, so it can build the oriented
# face normal (flat shading, and the fallback for zero-length vertex normals).
_GS = """
#version 450 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 vs_pos[];
in vec3 vs_nrm[];
out vec3 g_pos;
out vec3 g_nrm;
out vec3 g_col;
flat out vec3 g_flat;
flat out vec3 g_fn;
@HEAD@
vec3 unit_or(vec3 n, vec3 fallback) {
    return dot(n, n) > 1e-24 ? normalize(n) : fallback;
}
void main() {
    vec3 nsum = vs_nrm[0] + vs_nrm[1] + vs_nrm[2];
    vec3 fn = unit_or(cross(vs_pos[1] - vs_pos[0], vs_pos[2] - vs_pos[0]),
                      unit_or(nsum, vec3(0.0, 0.0, 1.0)));
    if (dot(fn, nsum) < 0.0) fn = -fn;
#ifdef FLAT
    vec3 fcol = shade((vs_pos[0] + vs_pos[1] + vs_pos[2]) / 3.0, fn);
#else
    vec3 fcol = vec3(0.0);
#endif
    for (int i = 0; i < 3; ++i) {
        gl_Position = gl_in[i].gl_Position;
        vec3 n = unit_or(vs_nrm[i], fn);
        g_pos = vs_pos[i];
        g_nrm = n;
#ifdef GOURAUD
        g_col = shade(vs_pos[i], n);
#else
        g_col = vec3(0.0);
#endif
        g_flat = fcol;
        g_fn = fn;
        EmitVertex();
    }
    EndPrimitive();
}
"""

_FS = """
#version 450 core
in vec3 g_pos;
in vec3 g_nrm;
in vec3 g_col;
flat in vec3 g_flat;
flat in vec3 g_fn;
out vec4 frag;
@HEAD@
void main() {
#if defined(FLAT)
    frag = vec4(g_flat, 1.0);
#elif defined(GOURAUD)
    frag = vec4(g_col, 1.0);
#else
    vec3 N = dot(g_nrm, g_nrm) > 1e-24 ? normalize(g_nrm) : g_fn;
    frag = vec4(shade(g_pos, N), 1.0);
#endif
}
"""

_UNLIT_VS = """
#version 450 core
in vec4 in_clip;
void main() { gl_Position = in_clip; }
"""

_UNLIT_FS = """
#version 450 core
uniform vec3 color;
out vec4 frag;
void main() { frag = vec4(color, 1.0); }
"""

_DEFINES = {"flat": "FLAT", "gouraud": "GOURAUD", "phong": "PHONG", "blinn": "BLINN"}


def _program(model: str) -> Any:
    """Compiled program for a model (or 'unlit'), cached: llvmpipe's JIT is slow."""
    prog = _programs.get(model)
    if prog is not None:
        return prog
    ctx = _context()
    if model == "unlit":
        prog = ctx.program(vertex_shader=_UNLIT_VS, fragment_shader=_UNLIT_FS)
    else:
        head = f"#define {_DEFINES[model]}\n" + _LIGHTING
        prog = ctx.program(
            vertex_shader=_VS,
            geometry_shader=_GS.replace("@HEAD@", head),
            fragment_shader=_FS.replace("@HEAD@", head),
        )
    _programs[model] = prog
    return prog


def _framebuffer(width: int, height: int) -> Any:
    """Float32 RGBA + depth FBO per size, reused: values above 1 must survive."""
    fbo = _fbos.get((width, height))
    if fbo is None:
        ctx = _context()
        colour = ctx.renderbuffer((width, height), components=4, dtype="f4")
        depth = ctx.depth_renderbuffer((width, height))
        fbo = ctx.framebuffer(color_attachments=[colour], depth_attachment=depth)
        _fbos[(width, height)] = fbo
    return fbo


# --------------------------------------------------------------------------- rendering


def _set(prog: Any, name: str, value: Any) -> None:
    """Set a uniform if the compiler kept it (unused uniforms are optimised away)."""
    if name in prog:
        prog[name].value = value


def _vec3_array(values: np.ndarray) -> bytes:
    """Pad a (k, 3) array to MAX_LIGHTS rows as tightly packed float32 (glUniform3fv)."""
    out = np.zeros((MAX_LIGHTS, 3), dtype=np.float32)
    out[: len(values)] = values
    return out.tobytes()


def render_gl(
    items: list[Any],
    view: np.ndarray,
    proj: np.ndarray,
    eye: np.ndarray,
    lights: np.ndarray,
    background: np.ndarray,
    width: int,
    height: int,
    model: str,
    *,
    image_top_left: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Render items with OpenGL; returns (rgb float32 (h, w, 3) unclamped, covered bool (h, w)).

    ``items`` are DrawItem or any object with the same attributes (the pipeline has its own
    class). ``view`` and ``proj`` are column-vector 4x4 matrices (clip = proj @ view @ p); clip
    coordinates are made here in float64, so only GL's own float32 rasterization and shading
    differ from an exact renderer. ``lights`` is (k, 12): position, ambient, diffuse, specular
    per light. The output is linear and unclamped; row 0 is the top of the image.

    Fill rule: GL leaves the owner of a pixel centre exactly on an edge to the implementation.
    llvmpipe applies a top-left rule in its own y-down memory rows, where an FBO's row 0 is
    GL's bottom row: read back and flipped, that is a bottom-left rule in image terms. With
    ``image_top_left`` (the default) clip y is negated and nothing flipped, so memory rows are
    image rows and ties follow the top-left rule in image rows, as docs/lighting.md asks of
    our rasterizer; ``False`` renders the plain GL way. Only exact ties differ.
    """
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    lights = np.asarray(lights, dtype=np.float64).reshape(-1, 12)
    if len(lights) > MAX_LIGHTS:
        raise ValueError(f"at most {MAX_LIGHTS} lights, got {len(lights)}")
    width, height = int(width), int(height)
    ctx = _context()
    import moderngl

    mvp = np.asarray(proj, dtype=np.float64) @ np.asarray(view, dtype=np.float64)
    if image_top_left:
        mvp = np.diag([1.0, -1.0, 1.0, 1.0]) @ mvp  # GL memory row 0 becomes image row 0
    bg = np.asarray(background, dtype=np.float64).reshape(3)

    fbo = _framebuffer(width, height)
    fbo.use()
    ctx.viewport = (0, 0, width, height)
    ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
    ctx.enable(moderngl.DEPTH_TEST)
    ctx.depth_func = "<"
    fbo.clear(float(bg[0]), float(bg[1]), float(bg[2]), 0.0, depth=1.0)

    lit = _program(model)
    _set(lit, "n_lights", len(lights))
    for name, cols in (("light_pos", 0), ("light_amb", 3), ("light_dif", 6), ("light_spe", 9)):
        if name in lit:
            lit[name].write(_vec3_array(lights[:, cols : cols + 3]))
    _set(lit, "eye", tuple(float(v) for v in np.asarray(eye, dtype=np.float64).reshape(3)))
    unlit_prog = _program("unlit")

    for item in items:
        faces = np.ascontiguousarray(np.asarray(item.faces).reshape(-1, 3), dtype=np.int32)
        if len(faces) == 0:
            continue
        pos = np.asarray(item.positions, dtype=np.float64).reshape(-1, 3)
        if faces.min() < 0 or faces.max() >= len(pos):  # GL would read garbage, not fail
            raise ValueError(f"face index out of range for {len(pos)} vertices")
        clip = np.hstack([pos, np.ones((len(pos), 1))]) @ mvp.T  # float64, then to GL
        ibo = ctx.buffer(faces.tobytes())
        colour = getattr(item, "unlit", None)
        if colour is not None:
            vbo = ctx.buffer(np.ascontiguousarray(clip, dtype=np.float32).tobytes())
            unlit_prog["color"].value = tuple(float(c) for c in colour)
            vao = ctx.vertex_array(unlit_prog, [(vbo, "4f", "in_clip")], index_buffer=ibo)
        else:
            nrm = np.asarray(item.normals, dtype=np.float64).reshape(-1, 3)
            data = np.ascontiguousarray(np.hstack([clip, pos, nrm]), dtype=np.float32)
            vbo = ctx.buffer(data.tobytes())
            mat = np.asarray(item.material, dtype=np.float64).reshape(10)
            _set(lit, "ka", tuple(float(v) for v in mat[0:3]))
            _set(lit, "kd", tuple(float(v) for v in mat[3:6]))
            _set(lit, "ks", tuple(float(v) for v in mat[6:9]))
            _set(lit, "shininess", float(mat[9]))
            parts, attrs = [], []
            for name, size in (("in_clip", 4), ("in_pos", 3), ("in_nrm", 3)):
                if name in lit:
                    parts.append(f"{size}f")
                    attrs.append(name)
                else:  # optimised away by the compiler: skip its bytes
                    parts.append(f"{4 * size}x")
            fmt = " ".join(parts)
            vao = ctx.vertex_array(lit, [(vbo, fmt, *attrs)], index_buffer=ibo)
        vao.render(moderngl.TRIANGLES)
        vao.release()
        vbo.release()
        ibo.release()

    raw = fbo.read(components=4, dtype="f4")
    rgba = np.frombuffer(raw, dtype=np.float32).reshape(height, width, 4)
    if not image_top_left:
        rgba = rgba[::-1]  # GL's origin is the bottom-left corner
    rgb = np.ascontiguousarray(rgba[:, :, :3])
    covered = np.ascontiguousarray(rgba[:, :, 3] > 0.5)
    return rgb, covered


# --------------------------------------------------------------------------- comparison


def interior(mask: np.ndarray, iterations: int = 1) -> np.ndarray:
    """Erode a coverage mask with the 8-neighbourhood (outside the image counts as uncovered).

    Why: with 8 sub-pixel bits, pixels whose centres lie within ~1/256 px of an edge may
    legitimately differ between rasterizers; colours are compared away from edges.
    """
    out = np.asarray(mask, dtype=bool)
    for _ in range(int(iterations)):
        p = np.pad(out, 1, constant_values=False)
        h, w = out.shape
        acc = np.ones_like(out)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                acc &= p[dy : dy + h, dx : dx + w]
        out = acc
    return out


def compare(
    ours_rgb: np.ndarray, ours_mask: np.ndarray, gl_rgb: np.ndarray, gl_mask: np.ndarray
) -> dict[str, Any]:
    """Differences in display range ([0, 1] clamped) over the interior of both coverages.

    Returns max_abs and mean_abs (over all channels of the interior pixels; NaN when there is
    no interior, so a test cannot pass on an empty image), their per-channel versions,
    interior_pixels, coverage_mismatch (count of XOR) and coverage_mismatch_fraction
    (XOR / OR, 0 when neither covers anything).
    """
    a = np.clip(np.asarray(ours_rgb, dtype=np.float64), 0.0, 1.0)
    b = np.clip(np.asarray(gl_rgb, dtype=np.float64), 0.0, 1.0)
    ma = np.asarray(ours_mask, dtype=bool)
    mb = np.asarray(gl_mask, dtype=bool)
    inner = interior(ma) & interior(mb)
    diff = np.abs(a - b)[inner]  # (n, 3)
    n = int(inner.sum())
    if n:
        max_c = diff.max(axis=0)
        mean_c = diff.mean(axis=0)
        max_abs, mean_abs = float(max_c.max()), float(diff.mean())
    else:
        max_c = mean_c = np.full(3, np.nan)
        max_abs = mean_abs = float("nan")
    xor = int((ma ^ mb).sum())
    union = int((ma | mb).sum())
    return {
        "max_abs": max_abs,
        "mean_abs": mean_abs,
        "max_abs_per_channel": tuple(float(v) for v in max_c),
        "mean_abs_per_channel": tuple(float(v) for v in mean_c),
        "interior_pixels": n,
        "coverage_mismatch": xor,
        "coverage_mismatch_fraction": xor / union if union else 0.0,
    }
