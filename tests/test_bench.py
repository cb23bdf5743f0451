"""`termphong bench --quick --out DIR` in the test suite: files, rows, and what they show."""

from __future__ import annotations

import csv
import json

import pytest

import termphong
from termphong.bench import sweep


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    status = sweep.main(["--quick", "--out", str(out)])
    return status, out


def test_exit_status_and_files(run):
    status, out = run
    assert status == 0
    for name in ("results.csv", "results.json", "chart.png", "chart_640x480.png",
                 "chart_200x120.png", "ao_results.csv", "chart_ao.png"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "chart.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob("*.tmp*"))


def rows(out):
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_a_row_for_every_model_tessellation_and_size(run):
    _, out = run
    got = {(r["model"], r["tessellation"], int(r["rings"]), r["width"]) for r in rows(out)}
    for m in termphong.shaders():  # plugins of other distributions too
        for w in ("200", "640"):
            for rings in sweep.QUICK.rings:
                assert (m.name, "fixed", rings, w) in got
            assert any(g[0] == m.name and g[1] == "auto" and g[3] == w for g in got)


def test_errors_fall_with_tessellation(run):
    _, out = run
    for model in ("flat", "gouraud", "phong", "blinn"):
        for w in ("200", "640"):
            seq = sorted((int(r["rings"]), float(r["err_mean"])) for r in rows(out)
                         if r["model"] == model and r["width"] == w
                         and r["tessellation"] == "fixed")
            errs = [e for _, e in seq]
            assert all(a > b for a, b in zip(errs, errs[1:], strict=False)), (model, w, seq)


def test_json_has_rows_auto_and_stability(run):
    _, out = run
    doc = json.loads((out / "results.json").read_text())
    assert doc["plan"] == "quick" and len(doc["rows"]) == len(rows(out))
    swing = {(r["model"], r["rings"]): r["peak_swing"] for r in doc["rows"]
             if r["width"] == 640 and r["tessellation"] == "fixed"}
    assert swing["gouraud", 16] > 0.2  # popping
    assert swing["phong", 16] < 0.01
    autos = [a for a in doc["auto"] if a["model"] in ("phong", "gouraud")]
    assert autos and all(a["auto_err_mean"] < a["auto_threshold"] for a in autos)
    assert all(a["saved_vs_fine"] > 0.5 for a in autos)
    assert any(r["pareto"] for r in doc["rows"])


def test_ambient_occlusion_rows(run):
    """The AO part of the quick plan, read back: every sample count for both methods, times
    positive, raytraced close to the formula and converging, ssao further from the reference."""
    _, out = run
    with open(out / "ao_results.csv", newline="") as f:
        ao = list(csv.DictReader(f))
    assert ao
    doc = json.loads((out / "results.json").read_text())
    assert len(doc["ambient_occlusion"]) == len(ao)
    assert all(float(r["ms"]) > 0 for r in ao)

    def pick(method, against, accumulated="False"):
        return sorted((int(r["samples"]), float(r["err_mean"]), float(r["ring_max"]))
                      for r in ao if r["method"] == method and r["against"] == against
                      and r["accumulated"] == accumulated)

    traced = pick("raytraced", "formula")
    assert [n for n, _, _ in traced] == list(sweep.QUICK.ao.samples)
    errs = [e for _, e, _ in traced]
    assert all(a > b for a, b in zip(errs, errs[1:], strict=False)), traced  # noise falls
    (rays, err, ring), = pick("raytraced", "formula", "True")
    assert rays >= 256 and err < 0.01 and ring < 0.01  # measured 0.004, 0.002
    ssao = pick("ssao", "raytraced")
    assert [n for n, _, _ in ssao] == list(sweep.QUICK.ao.samples)
    assert all(0.005 < e < 0.12 and r < 0.12 for _, e, r in ssao), ssao  # measured 0.017-0.07
    assert min(e for _, e, _ in ssao) > 2 * err  # the reference is the better estimate


@pytest.mark.evidence
def test_gl_column_where_gl_exists(run):
    _, out = run
    if sweep.references.gl_oracle_module() is None:
        pytest.skip("no OpenGL context here")
    gl = [float(r["gl_mean"]) for r in rows(out) if r["model"] == "phong"]
    assert gl and max(gl) < 0.25 / 255


@pytest.mark.parametrize("argv", [["--bogus"], ["--quick", "extra"], ["--shader", "nope"],
                                  ["--out"], ["--no-ao", "--ao-only"]])
def test_bad_arguments_exit_2(argv, capsys):
    assert sweep.main(argv) == 2
    assert capsys.readouterr().err.strip()


def test_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert sweep.main(["--quick", "--out", str(f)]) == 2
    assert "not a directory" in capsys.readouterr().err


@pytest.fixture(scope="module")
def gl():
    oracle = sweep.references.gl_oracle_module()
    if oracle is None:
        pytest.skip("no OpenGL context here")
    return oracle


@pytest.mark.parametrize("model", ["phong", "blinn"])
def test_reference_agrees_with_gl_where_the_mesh_is_exact(gl, seed_scene, model):
    """Cubes, pyramids and the lamp are their own true surfaces: both references must agree."""
    import copy

    import numpy as np

    from termphong.renderer import pipeline

    scene = copy.deepcopy(seed_scene)
    scene.objects = [o for o in scene.objects if o.mesh != "sphere"]
    w, h = 320, 240
    shader = termphong.shading.registry.get_shader(model)
    setup = pipeline.prepare(scene, w, h, shader, 0.7)
    ref = sweep.references.reference_frame(scene, w, h, shader, 0.7)
    rgb, mask = gl.render_gl(setup.items, setup.view, setup.proj, setup.eye, setup.lights,
                             setup.background, w, h, model)
    stats = gl.compare(ref.rgb, ref.covered, rgb, mask)
    assert stats["interior_pixels"] > 1000
    assert stats["mean_abs"] < 0.25 / 255 and stats["max_abs"] < 2 / 255, stats
    assert stats["coverage_mismatch_fraction"] < 0.01
    assert np.isfinite(ref.rgb).all()


def test_a_coarse_sphere_is_the_mesh_not_the_rasterizer(gl):
    """Against GL on the same triangles we are ~1e-6 off; against the true sphere ~1e-3."""
    from termphong.renderer import pipeline

    scene = sweep.bench_scene(16)
    phong = termphong.shading.registry.get_shader("phong")
    setup = pipeline.prepare(scene, 320, 240, phong)
    frame, covered = sweep.references.render_with_coverage(setup, phong)
    ours_vs_gl = sweep.references.gl_difference(gl, setup, phong, frame, covered)
    ref = sweep.references.reference_frame(scene, 320, 240, phong)
    ours_vs_true = sweep.references.measure(frame, covered, ref)
    assert ours_vs_gl["mean_abs"] < 1e-5
    assert ours_vs_true.mean > 100 * ours_vs_gl["mean_abs"]
