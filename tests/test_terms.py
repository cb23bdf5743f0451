"""One term of the equation alone: drawn by each model's own illuminate, the three adding up to
the full frame, lamps and background black, one light's share on its own."""

from __future__ import annotations

import numpy as np
import pytest

import termphong
from conftest import BUILTIN
from termphong.renderer import pipeline
from termphong.renderer.terms import TERMS
from termphong.shading.registry import get_shader

SIZE = (96, 72)


def _objects(scene, shader: str, time: float = 0.0) -> np.ndarray:
    """Pixels that show an object (not a lamp, not the background) at scene time `time`."""
    setup = pipeline.prepare(scene, *SIZE, get_shader(shader), time)
    packed = pipeline.pack(setup.items)
    _, tri_id, _ = pipeline.rasterize(setup, packed)
    lamp = np.array([item.unlit is not None for item in setup.items])
    assert lamp.sum() == sum(light.lamp > 0 for light in scene.lights)
    shown = tri_id >= 0
    on = shown.copy()
    on[shown] = ~lamp[packed.face_obj[tri_id[shown]]]
    return on


@pytest.mark.parametrize("name", ["seed", "lights", "spot", "ao"])
@pytest.mark.parametrize("shader", BUILTIN)
def test_the_three_terms_add_up_to_the_frame(name, shader):
    scene = termphong.load_scene(name)
    full = termphong.render(scene, *SIZE, shader=shader, time=1.7)
    parts = [termphong.render(scene, *SIZE, shader=shader, time=1.7, term=t) for t in TERMS]
    on = _objects(scene, shader, 1.7)
    assert on.any()
    np.testing.assert_allclose(sum(parts)[on], full[on], atol=1e-6, rtol=1e-6)
    for part in parts:
        assert (part[~on] == 0).all()  # background and lamps belong to no term
        assert (part[on] >= 0).all()
    if name != "ao":  # every scene but the AO corner has a specular highlight somewhere
        assert parts[2][on].max() > 0.05


def test_the_ambient_term_is_ka_times_the_lights_ambient_and_occluded():
    """Ambient alone is I_a K_a on every object pixel (the same for every model), and with
    ambient occlusion on, that times the AO term."""
    scene = termphong.load_scene("seed")
    term = termphong.render(scene, *SIZE, shader="phong", term="ambient")
    flat = termphong.render(scene, *SIZE, shader="flat", term="ambient")
    np.testing.assert_allclose(term, flat, atol=1e-6)
    obj = scene.objects[0]
    expected = np.multiply(scene.lights[0].ambient, scene.material_array(obj)[0:3])
    assert any(np.allclose(px, expected, atol=1e-6) for px in term.reshape(-1, 3))
    scene = termphong.load_scene("ao")
    scene.ambient_occlusion.method = "off"
    plain = termphong.render(scene, *SIZE, shader="phong", term="ambient")
    scene.ambient_occlusion.method = "ssao"
    occluded = termphong.render(scene, *SIZE, shader="phong", term="ambient")
    ao = termphong.occlusion_term(scene, *SIZE, shader="phong")
    np.testing.assert_allclose(occluded, plain * ao[..., None], atol=1e-5)
    assert (ao < 0.9).any()


def test_one_lights_share_and_the_shares_add_up():
    scene = termphong.load_scene("lights")
    assert len(scene.lights) >= 2
    full = termphong.render(scene, *SIZE, shader="blinn")
    shares = [termphong.render(scene, *SIZE, shader="blinn", light=i)
              for i in range(len(scene.lights))]
    on = _objects(scene, "blinn")
    np.testing.assert_allclose(sum(shares)[on], full[on], atol=1e-6, rtol=1e-6)
    assert all(not np.allclose(s, shares[0]) for s in shares[1:])


def test_a_plugin_gets_its_terms_without_code_of_its_own():
    """The toon plugin (a third party's) quantizes its diffuse: its terms are its own."""
    scene = termphong.load_scene("seed")
    toon = termphong.render(scene, *SIZE, shader="toon", term="diffuse")
    phong = termphong.render(scene, *SIZE, shader="phong", term="diffuse")
    on = _objects(scene, "phong")
    assert not np.allclose(toon[on], phong[on], atol=1e-3)
    assert (toon[~on] == 0).all()


@pytest.mark.parametrize("term, light, message", [
    ("glow", None, "unknown term 'glow'"), (None, 5, "light 5: the scene has lights 0..0"),
    ("diffuse", -1, "light -1"),
])
def test_bad_terms_and_lights(term, light, message):
    with pytest.raises(ValueError, match=message):
        termphong.render(termphong.load_scene("seed"), 8, 6, term=term, light=light)


@pytest.mark.evidence
@pytest.mark.parametrize("term", TERMS)
@pytest.mark.parametrize("shader", BUILTIN)
def test_each_term_against_opengl(shader, term):
    """A term's frame against Mesa's OpenGL drawing the same triangles with the same zeroed
    coefficients (its shader then outputs only that term): the full frame's bounds."""
    from termphong.bench import gl_oracle
    from termphong.renderer import terms

    ok, why = gl_oracle.available()
    if not ok:
        pytest.skip(f"no OpenGL oracle here: {why}")
    scene = termphong.load_scene("seed")
    w, h = 320, 240
    model = get_shader(shader)
    setup = terms.only(pipeline.prepare(scene, w, h, model, 1.3), term)
    ours = pipeline.render_setup(setup, model)
    _, tri_id, _ = pipeline.rasterize(setup, pipeline.pack(setup.items))
    gl_rgb, gl_mask = gl_oracle.render_gl(setup.items, setup.view, setup.proj, setup.eye,
                                          setup.lights, setup.background, w, h, shader)
    stats = gl_oracle.compare(ours, tri_id >= 0, gl_rgb, gl_mask)
    assert stats["interior_pixels"] > 1000
    assert stats["max_abs"] <= 2 / 255 and stats["mean_abs"] <= 0.25 / 255, stats
    assert stats["coverage_mismatch_fraction"] <= 0.002, stats


def test_render_writes_a_terms_frame(tmp_path):
    import subprocess
    import sys

    from PIL import Image

    out = tmp_path / "diffuse.png"
    done = subprocess.run([sys.executable, "-m", "termphong", "render", "lights", "--term",
                           "diffuse", "--light", "2", "--size", "64x48", "-o", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    scene = termphong.load_scene("lights")
    expected = termphong.to_rgb8(termphong.render(scene, 64, 48, term="diffuse", light=1),
                                 scene.gamma)
    assert np.array_equal(np.asarray(Image.open(out).convert("RGB")), expected)
    bad = subprocess.run([sys.executable, "-m", "termphong", "render", "seed", "--light", "2",
                          "-o", str(out)], capture_output=True, text=True)
    assert bad.returncode == 2 and "--light 2: the scene has lights 1..1" in bad.stderr
    assert bad.stderr.count("\n") == 1
