"""The OpenGL oracle under its old name, for the tests and benchmarks that import it so: it
lives in termphong.bench.gl_oracle, since `termphong bench` draws its GL column with it. The
texture oracle (gl_texture_oracle.py) builds on its context, framebuffers and uniforms too."""

from termphong.bench.gl_oracle import (  # noqa: F401
    MAX_LIGHTS,
    MODELS,
    UNIFORMS,
    DrawItem,
    _context,
    _framebuffer,
    _set,
    _vec3_array,
    available,
    compare,
    gl_info,
    interior,
    render_gl,
)

__all__ = ["MAX_LIGHTS", "MODELS", "DrawItem", "available", "compare", "gl_info", "interior",
           "render_gl"]
