"""The core pipeline end to end: frames, determinism, the report's colours, files."""

from __future__ import annotations

import copy
import gc
import threading
import weakref

import numpy as np
import pytest
from PIL import Image

import termphong
from termphong.renderer import pipeline
from termphong.scene import Light
from termphong.shading.registry import get_shader
from termphong.util.limits import MAX_FRAME_SIDE


def test_frame_shape_dtype_and_background(seed_scene, warm_shaders):
    frame = termphong.render(seed_scene, 64, 48, shader="phong")
    assert frame.shape == (48, 64, 3) and frame.dtype == np.float32
    assert np.allclose(frame[0, 0], seed_scene.background)


@pytest.mark.parametrize("model", ["flat", "gouraud", "phong", "blinn"])
def test_same_inputs_give_bit_identical_frames(seed_scene, warm_shaders, model):
    a = termphong.render(seed_scene, 200, 120, shader=model, time=2.5)
    b = termphong.render(copy.deepcopy(seed_scene), 200, 120, shader=model, time=2.5)
    assert a.tobytes() == b.tobytes()


def test_time_spins_the_objects(seed_scene, warm_shaders):
    a = termphong.render(seed_scene, 200, 120, time=0.0)
    b = termphong.render(seed_scene, 200, 120, time=0.5)
    assert np.abs(a - b).max() > 0.1


def test_unlit_faces_show_exactly_the_ambient_term(seed_scene, warm_shaders):
    """The report's screenshots: faces turned from the light sit at ambient*255, gold
    (63, 51, 19) and cyan plastic (0, 25, 14). Ours rounds cyan's 25.5 and 15.3 to (0, 26, 15):
    within one step of the screenshot, whose encoder truncated."""
    rgb = termphong.to_rgb8(termphong.render(seed_scene, 640, 480, shader="blinn", time=0.0))
    colours = {tuple(int(v) for v in c) for c in rgb.reshape(-1, 3)}
    assert (63, 51, 19) in colours
    assert (0, 26, 15) in colours


def test_the_lamp_is_drawn_unlit_in_the_lights_colour(seed_scene, warm_shaders):
    scene = copy.deepcopy(seed_scene)
    scene.lights[0].diffuse = (1.0, 0.5, 0.25)
    phong = get_shader("phong")
    setup = pipeline.prepare(scene, 320, 240, phong)
    j, lamp = next((j, i) for j, i in enumerate(setup.items) if i.unlit is not None)
    assert lamp.unlit == (1.0, 0.5, 0.25)
    frame = pipeline.render_setup(setup, phong)
    packed = pipeline.pack(setup.items)
    _, tri_id, _ = pipeline.rasterize(setup, packed)
    on_lamp = (tri_id >= 0) & (packed.face_obj[tri_id] == j)
    assert on_lamp.sum() > 20, "the lamp is not in view"
    assert (frame[on_lamp] == np.float32([1.0, 0.5, 0.25])).all()  # no light, no shade on it
    scene.lights[0].lamp = 0.0
    assert all(i.unlit is None for i in pipeline.prepare(scene, 320, 240, phong).items)


def test_below_render_only_a_shading_model_travels(seed_scene, warm_shaders):
    """render() resolves a name once; prepare and render_setup refuse one."""
    phong = get_shader("phong")
    with pytest.raises(TypeError, match="ShadingModel"):
        pipeline.prepare(seed_scene, 32, 24, "phong")
    with pytest.raises(TypeError, match="ShadingModel"):
        pipeline.render_setup(pipeline.prepare(seed_scene, 32, 24, phong), "phong")
    by_name = termphong.render(seed_scene, 32, 24, shader="phong")
    by_model = termphong.render(seed_scene, 32, 24, shader=phong)
    by_scene = termphong.render(seed_scene, 32, 24, shader=get_shader(seed_scene.shader))
    assert by_name.tobytes() == by_model.tobytes()
    assert termphong.render(seed_scene, 32, 24).tobytes() == by_scene.tobytes()


def test_several_lights_add_up(seed_scene, warm_shaders):
    one = copy.deepcopy(seed_scene)
    two = copy.deepcopy(seed_scene)
    for s in (one, two):
        s.lights[0].lamp = 0.0
    two.lights.append(Light(position=(0.0, 0.0, 0.0), lamp=0.0))
    a = termphong.render(one, 160, 120, shader="phong")
    b = termphong.render(two, 160, 120, shader="phong")
    covered = np.any(a != np.float32(seed_scene.background), axis=2)
    assert np.allclose(b[covered], 2 * a[covered], rtol=1e-5, atol=1e-6)


def test_no_lights_and_no_objects(seed_scene, warm_shaders):
    scene = copy.deepcopy(seed_scene)
    scene.lights = []
    frame = termphong.render(scene, 80, 60, shader="phong")
    assert np.isfinite(frame).all()
    scene.objects = []
    frame = termphong.render(scene, 80, 60, shader="phong")
    assert np.allclose(frame, scene.background)


def test_to_rgb8_clamps_rounds_and_encodes_srgb():
    frame = np.array([[[-1.0, 0.5, 2.0], [np.nan, 0.0031308, 1.0]]], dtype=np.float32)
    assert termphong.to_rgb8(frame).tolist() == [[[0, 128, 255], [0, 1, 255]]]
    srgb = termphong.to_rgb8(np.full((1, 1, 3), 0.5, np.float32), gamma="srgb")
    assert srgb[0, 0, 0] == 188  # 1.055 * 0.5 ** (1 / 2.4) - 0.055 = 0.7354


def test_png_and_npy_read_back(tmp_path, seed_scene, warm_shaders):
    frame = termphong.render(seed_scene, 64, 48)
    termphong.save_image(frame, tmp_path / "f.png")
    termphong.save_image(frame, tmp_path / "f.npy")
    assert np.array_equal(np.asarray(Image.open(tmp_path / "f.png")), termphong.to_rgb8(frame))
    assert np.array_equal(np.load(tmp_path / "f.npy"), frame)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.npy", "f.png"]
    assert (tmp_path / "f.png").stat().st_mode & 0o777 == 0o644  # not mkstemp's private 0600


def test_failed_write_leaves_no_partial_file(tmp_path, monkeypatch):
    frame = np.zeros((4, 4, 3), np.float32)

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "save", boom)
    with pytest.raises(OSError):
        termphong.save_image(frame, tmp_path / "f.npy")
    assert list(tmp_path.iterdir()) == []


def test_a_frame_side_beyond_the_fixed_point_range_is_refused(seed_scene, warm_shaders):
    """Records keep fixed-point corners in 32 bits: a side past limits.MAX_FRAME_SIDE would wrap."""
    with pytest.raises(ValueError, match="at most"):
        termphong.render(seed_scene, MAX_FRAME_SIDE + 1, 1)


def test_a_still_object_is_placed_once_and_a_moved_one_again(seed_scene, warm_shaders):
    """World-space vertices and the packed geometry are kept from one frame to the next
    (pipeline._FrameMemo) only while the objects' meshes and model matrices are the same: an
    edit or a spin is drawn."""
    scene = copy.deepcopy(seed_scene)
    phong = get_shader("phong")
    first = pipeline.prepare(scene, 200, 120, phong, time=0.0)
    still = pipeline.prepare(scene, 200, 120, phong, time=0.0)
    assert all(a.positions is b.positions for a, b in zip(first.items, still.items, strict=True))
    assert pipeline.pack(still.items).face_normals is pipeline.pack(first.items).face_normals
    before = termphong.render(scene, 200, 120, shader="phong")
    scene.objects[0].position = tuple(v + 0.25 for v in scene.objects[0].position)
    moved = pipeline.prepare(scene, 200, 120, phong, time=0.0)
    assert moved.items[0].positions is not first.items[0].positions
    assert np.allclose(moved.items[0].positions, first.items[0].positions + 0.25)
    after = termphong.render(scene, 200, 120, shader="phong")
    assert np.abs(after - before).max() > 0.1
    fresh = []  # a thread keeps its own memo: on a new one, the same frame from scratch
    worker = threading.Thread(target=lambda: fresh.append(termphong.render(scene, 200, 120,
                                                                           shader="phong")))
    worker.start()
    worker.join()
    assert fresh[0].tobytes() == after.tobytes()


def test_packing_items_made_without_prepare_keeps_two_frames_at_most(seed_scene, warm_shaders):
    """A caller may pack draw items of its own, frame after frame, with no `prepare` to turn
    the memo over: each `pack` does, so nothing piles up."""
    setup = pipeline.prepare(seed_scene, 64, 48, get_shader("phong"))
    packed_normals = []
    for _ in range(5):
        fresh = [pipeline.DrawItem(i.positions.copy(), i.normals.copy(), i.faces, i.material)
                 for i in setup.items]
        packed = pipeline.pack(fresh)
        assert packed.positions.shape[0] == sum(len(i.positions) for i in fresh)
        packed_normals.append(weakref.ref(packed.face_normals))  # made by pack, kept by the memo
        del fresh, packed
    gc.collect()
    assert [r() is not None for r in packed_normals] == [False, False, False, True, True]
