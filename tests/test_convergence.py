"""Issue 2, "against the true sphere": how fast each model's error falls as the mesh is refined.

640x480, exponent 32, rings = sectors (FIELD-NOTES' accuracy table). Flat's mean error halves
per doubling of the tessellation (first order); Gouraud, Phong and Blinn quarter (second order).
"""

from __future__ import annotations

import math

import pytest

from termphong.bench import references, sweep
from termphong.renderer import pipeline
from termphong.shading.registry import get_shader

W, H = 640, 480
RINGS = (8, 16, 32, 64, 128)
MODELS = ("flat", "gouraud", "phong", "blinn")


@pytest.fixture(scope="module")
def errors() -> dict[str, dict[int, float]]:
    base = sweep.bench_scene(8)
    prims, gbuf = references.geometry(base, W, H)
    refs = {m: references.shade_reference(base, prims, gbuf, get_shader(m)) for m in MODELS}
    out: dict[str, dict[int, float]] = {m: {} for m in MODELS}
    for rings in RINGS:
        scene = sweep.bench_scene(8)
        scene.objects[0].segments = (rings, rings)
        setup = pipeline.prepare(scene, W, H, get_shader("phong"))  # fixed segments
        for m in MODELS:
            frame, covered = references.render_with_coverage(setup, get_shader(m))
            out[m][rings] = references.measure(frame, covered, refs[m]).mean
    return out


def rate(errs: dict[int, float], lo: int = 16, hi: int = 128) -> float:
    """Mean factor by which the error falls per doubling of rings, from lo to hi."""
    return (errs[lo] / errs[hi]) ** (1.0 / math.log2(hi / lo))


def test_error_falls_at_every_refinement(errors):
    for m in MODELS:
        seq = [errors[m][r] for r in RINGS]
        assert all(a > b for a, b in zip(seq, seq[1:], strict=False)), (m, seq)


def test_flat_halves_per_doubling(errors):
    # measured ~2.0 (3.7e-2 at 8 rings to 3.0e-3 at 128)
    assert 1.7 < rate(errors["flat"]) < 2.4, errors["flat"]


@pytest.mark.parametrize("model,lo,hi", [("gouraud", 2.7, 4.5), ("phong", 3.6, 4.4),
                                         ("blinn", 3.6, 4.4)])
def test_smooth_models_quarter_per_doubling(errors, model, lo, hi):
    # measured: Gouraud ~3.2 (it reaches 4 only once the highlight spans many triangles),
    # Phong and Blinn ~4.0
    assert lo < rate(errors[model]) < hi, errors[model]


def test_at_equal_triangles_phong_beats_gouraud_beats_flat(errors):
    for rings in RINGS:
        assert errors["phong"][rings] < errors["gouraud"][rings] < errors["flat"][rings]


def test_phong_at_32_beats_gouraud_at_64(errors):
    # FIELD-NOTES: per-pixel shading buys more than four times the triangles
    assert errors["phong"][32] < errors["gouraud"][64]
