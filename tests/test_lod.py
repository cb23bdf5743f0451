"""Level of detail for mesh files: the chain, its errors, its cache, and what a frame draws.

The accuracy claim is measured: a frame drawn with `lod = "auto"` is compared with the same
frame drawn from the file's own mesh (silhouette and shading), at 200x120 and 640x480.
"""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import numpy as np
import pytest
import trimesh

import termphong
from conftest import BUILTIN, mesh_file
from termphong.mesh import load_file, lod
from termphong.mesh.lod import jobs
from termphong.renderer import pipeline
from termphong.scene import SceneError
from termphong.shading.registry import get_shader
from termphong.tui.view import Stats

SIZES = ((200, 120), (640, 480))


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    """Every test writes its chains under a fresh cache folder, never the user's."""
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))


@pytest.fixture(scope="module")
def sphere_file(tmp_path_factory) -> Path:
    """A smooth 81,920-triangle mesh: detail no small view can show."""
    path = tmp_path_factory.mktemp("meshes") / "icosphere.ply"
    trimesh.creation.icosphere(subdivisions=6).export(path)
    return path


def draw(scene, level, w: int, h: int, name: str):
    """(frame, covered mask, triangles drawn) with the object's lod set to `level`."""
    scene.objects[0].lod = level
    model = get_shader(name)
    setup = pipeline.prepare(scene, w, h, model)
    packed = pipeline.pack(setup.items)
    _, tri_id, bary = pipeline.rasterize(setup, packed)
    return pipeline.shade(setup, packed, tri_id, bary, model), tri_id >= 0, setup.triangles


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("name", BUILTIN)
@pytest.mark.parametrize("which", ("bunny", "sphere"))
def test_auto_matches_the_full_mesh(which, name, size, sphere_file):
    """Silhouette mismatch <= 1% of the covered pixels, mean shading difference <= 1/255."""
    path = mesh_file("stanford-bunny.obj") if which == "bunny" else sphere_file
    scene = termphong.load_scene(path)
    w, h = size
    auto, auto_cover, drawn = draw(scene, "auto", w, h, name)
    full, full_cover, in_file = draw(scene, "full", w, h, name)
    assert np.count_nonzero(auto_cover ^ full_cover) <= 0.01 * np.count_nonzero(full_cover)
    both = auto_cover & full_cover
    diff = np.abs(np.clip(auto, 0, 1) - np.clip(full, 0, 1))[both]
    assert diff.mean() <= 1 / 255
    if which == "sphere" and name != "flat":  # flat shows every facet: it keeps them all
        assert drawn <= in_file // 2


def test_a_far_bunny_draws_fewer_triangles():
    """The bunny's bumps keep it whole when it fills the view, not when it is a few pixels."""
    scene = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    _, _, near = draw(scene, "auto", 200, 120, "blinn")
    cam = scene.camera
    eye, target = np.array(cam.position), np.array(cam.target)
    cam.position = tuple(target + 12.0 * (eye - target))
    _, _, far = draw(scene, "auto", 200, 120, "blinn")
    assert far < near == 69451


def test_a_spinning_bunny_is_drawn_coarser_while_playing():
    """Spinning and playing: about one front-facing triangle per covered pixel, the outline
    within the silhouette bound; paused (or still), the accurate level of the still rule."""
    scene = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    obj = scene.objects[0]
    obj.spin = 30.0
    model = get_shader("blinn")
    for w, h in SIZES:
        still = pipeline.prepare(scene, w, h, model)
        assert still.triangles == 69451  # its bumps keep it whole (the still rule)
        playing = pipeline.prepare(scene, w, h, model, playing=True)
        _, full_cover, _ = draw(scene, "auto", w, h, "blinn")
        packed = pipeline.pack(playing.items)
        _, tri_id, _ = pipeline.rasterize(playing, packed)
        covered = np.count_nonzero(tri_id >= 0)
        assert np.count_nonzero((tri_id >= 0) ^ full_cover) <= 0.01 * covered
        seen = len(np.unique(tri_id[tri_id >= 0]))
        if (w, h) == (200, 120):  # nearly every pixel shows a triangle of its own
            assert playing.triangles <= 69451 // 4 and seen >= 0.6 * covered
        else:  # at 640x480 the file's triangles are no finer than the pixels
            assert playing.triangles == 69451
    obj.spin = 0.0
    assert pipeline.prepare(scene, 200, 120, model, playing=True).triangles == 69451


def test_spinning_never_draws_more_than_still(sphere_file):
    """A smooth mesh is already coarser than one triangle per pixel when still."""
    scene = termphong.load_scene(sphere_file)
    scene.objects[0].spin = 30.0
    model = get_shader("blinn")
    for w, h in SIZES:
        still = pipeline.prepare(scene, w, h, model).triangles
        assert pipeline.prepare(scene, w, h, model, playing=True).triangles == still < 81920


def test_the_viewer_draws_the_spinning_level_only_while_playing():
    from termphong.renderer.compose import render_composition
    from termphong.tui.live_occlusion import LiveOcclusion
    from termphong.tui.view import Clock, ViewState

    scene = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    scene.objects[0].spin = 30.0
    lod.chain(scene.objects[0].mesh_path)  # ready, as the viewer's background build makes it
    shaders = (get_shader("blinn"),)
    _, playing = render_composition(ViewState(scene, shaders, Clock(), (200, 60)).composition,
                                    0.0, [LiveOcclusion()])
    _, paused = render_composition(ViewState(scene, shaders, Clock(playing=False),
                                             (200, 60)).composition, 0.0, [LiveOcclusion()])
    assert playing < paused == 69451


def test_the_chain_halves_and_its_errors_grow():
    mesh = load_file(mesh_file("stanford-bunny.obj"))
    chain = lod.chain(mesh_file("stanford-bunny.obj"))
    counts = [lv.mesh.triangles for lv in chain.levels]
    # level 0 is the file's own mesh (the same object unless load_file's cache let it go:
    # other tests' meshes and limits key it too)
    first = chain.levels[0].mesh
    assert np.array_equal(first.positions, mesh.positions)
    assert np.array_equal(first.faces, mesh.faces) and chain.file_triangles == 69451
    assert counts[-1] < 2 * lod.MIN_TRIANGLES
    for fine, coarse in zip(chain.levels, chain.levels[1:], strict=False):
        assert 0.4 < coarse.mesh.triangles / fine.mesh.triangles < 0.6
        assert coarse.error >= fine.error and coarse.normal_error >= fine.normal_error
        assert coarse.facet_error >= fine.facet_error
        assert np.allclose(np.linalg.norm(coarse.mesh.normals, axis=1), 1.0)
    # the geometric error is small against the bunny's size at first, and grows
    assert chain.levels[1].error < 0.005 * chain.radius < chain.levels[-1].error


def test_normals_are_carried_through():
    """A coarse vertex's normal is its file vertices' mean, not one from the coarse faces."""
    chain = lod.chain(mesh_file("stanford-bunny.obj"))
    coarse = chain.levels[3].mesh
    recomputed = trimesh.Trimesh(coarse.positions, coarse.faces, process=False).vertex_normals
    angle = np.degrees(np.arccos(np.clip((coarse.normals * recomputed).sum(axis=1), -1, 1)))
    assert 1.0 < np.median(angle) < 20.0  # related, but not the coarse geometry's own


def test_a_triangle_count_picks_the_coarsest_level_with_at_least_that_many():
    scene = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    counts = [lv.mesh.triangles for lv in lod.chain(scene.objects[0].mesh_path).levels]
    for asked, want in ((counts[2], counts[2]), (counts[2] + 1, counts[1]),
                        (1, counts[-1]), (10**6, counts[0])):
        assert draw(scene, asked, 64, 48, "blinn")[2] == want


def test_smooth_false_levels_are_faceted(tmp_path):
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=4).export(path)
    chain = lod.chain(path, smooth=False)
    assert len(chain.levels) > 2
    for level in chain.levels[1:]:
        m = level.mesh
        assert m.positions.shape[0] == 3 * m.triangles  # one vertex per corner
        tri = m.positions[m.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        assert np.allclose(m.normals[m.faces[:, 0]], n, atol=1e-9)


def test_the_disk_cache_gives_the_same_chain(tmp_path, monkeypatch):
    """A build reports each level's fraction; a chain read back from the store only 1.0."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("TERMPHONG_CACHE_DIR", str(cache))
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=4).export(path)
    fractions: list[float] = []
    built = lod.load_or_build(path, True, fractions.append)
    assert len(fractions) == len(built.levels) > 2 and fractions[-1] == 1.0
    files = list((cache / "lod").glob("*.npz"))
    assert files == [lod.CHAIN_STORE.entry(path, True)]
    fractions.clear()
    read = lod.load_or_build(path, True, fractions.append)
    assert fractions == [1.0]  # read back, not rebuilt
    assert len(read.levels) == len(built.levels)
    for a, b in zip(built.levels, read.levels, strict=True):
        assert (a.error, a.normal_error, a.facet_error) == (b.error, b.normal_error,
                                                            b.facet_error)
        for x, y in zip((a.mesh.positions, a.mesh.normals, a.mesh.faces),
                        (b.mesh.positions, b.mesh.normals, b.mesh.faces), strict=True):
            np.testing.assert_array_equal(x, y)
    files[0].write_bytes(b"not an npz")  # a damaged cache file is built again
    fractions.clear()
    again = lod.load_or_build(path, True, fractions.append)
    assert len(fractions) == len(built.levels)
    assert [lv.mesh.triangles for lv in again.levels] == [lv.mesh.triangles
                                                          for lv in built.levels]
    fractions.clear()
    lod.load_or_build(path, True, fractions.append)
    assert fractions == [1.0]  # and stored again


def test_the_cache_key_is_the_content_not_the_name(tmp_path):
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=3).export(path)
    copy = tmp_path / "copy.ply"
    shutil.copy(path, copy)
    entry = lod.CHAIN_STORE.entry
    assert entry(path, True) == entry(copy, True)
    assert entry(path, True) != entry(path, False)


def test_in_the_background_the_file_mesh_is_drawn_until_the_chain_is_ready(tmp_path,
                                                                            monkeypatch):
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=5).export(path)
    scene = termphong.load_scene(path)
    release = threading.Event()

    def held(*args):
        release.wait(30)
        return jobs.build_chain(*args)

    monkeypatch.setattr(jobs, "CHAINS", jobs.Chains(held))  # this process's chains, held back
    model = get_shader("blinn")
    waiting = pipeline.prepare(scene, 200, 120, model, lod_wait=False)
    assert waiting.triangles == 20480  # the file's own mesh meanwhile
    assert [name for name, _ in lod.progress()] == ["ball.ply"]
    release.set()
    ready = pipeline.prepare(scene, 200, 120, model)  # waits for the same build
    assert ready.triangles < 20480
    assert lod.progress() == []
    assert pipeline.prepare(scene, 200, 120, model, lod_wait=False).triangles == ready.triangles


def test_a_file_triangle_count_for_the_status_bar():
    scene = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    assert pipeline.file_triangles(scene) == 69451
    assert pipeline.file_triangles(termphong.load_scene("seed")) == 0


def test_the_render_thread_hands_the_file_count_to_the_status_bar(warm_shaders, monkeypatch):
    """The frame carries "in the file", counted once per scene: the status bar (repainted
    twice a second) never loads a mesh file to know it."""
    import time

    from termphong.tui.status import triangles_text
    from termphong.tui.view import Clock, RenderThread, ViewState

    scene = termphong.load_scene(mesh_file("stanford-bunny.obj"))
    counted = []
    real = pipeline.file_triangles
    monkeypatch.setattr(pipeline, "file_triangles", lambda s: counted.append(s) or real(s))
    ready = threading.Event()
    thread = RenderThread(ready.set, "truecolor", 8, fps=1000.0)
    thread.start()
    try:
        frames = []
        for version in (1, 2):  # the same scene, drawn twice
            ready.clear()
            thread.submit(ViewState(scene, (get_shader("blinn"),), Clock(0.0, time.monotonic(),
                                    False), (40, 12), version=version))
            assert ready.wait(60)
            frames.append(thread.take())
    finally:
        thread.stop()
    assert [f.file_triangles for f in frames] == [69451, 69451] and counted == [scene]

    def no_loading(*args, **kwargs):
        raise AssertionError("the status bar loaded a mesh file")

    monkeypatch.setattr(termphong.mesh, "load_file", no_loading)
    monkeypatch.setattr(pipeline, "file_triangles", no_loading)
    assert triangles_text(frames[-1]).startswith(f"{frames[-1].triangles:,}/69,451 triangles")


def test_the_stats_line_reports_triangles():
    from termphong.tui.view import Clock, Frame, ViewState

    state = ViewState(termphong.load_scene("seed"), (), Clock(), (40, 12))
    stats = Stats()
    for n in (100, 200, 300):
        stats.add(Frame(state=state, time=0.0, triangles=n))
    assert stats.summary(0)["triangles"] == 200  # the median
    assert stats.summary(0)["triangles_last"] == 300 and Stats().summary(0)["triangles_last"] == 0


@pytest.mark.parametrize("text, found", [
    ('lod = "half"', 'unknown value "half"'),
    ("lod = 0", "found 0"),
    ("lod = true", "found true"),
    ("lod = 1.5", "found 1.5"),
])
def test_bad_lod_values(tmp_path, text, found):
    shutil.copy(mesh_file("suzanne.obj"), tmp_path / "suzanne.obj")
    scene = tmp_path / "s.toml"
    scene.write_text(f'[[objects]]\nmesh = "suzanne.obj"\n{text}\n')
    with pytest.raises(SceneError) as info:
        termphong.load_scene(scene)
    assert "objects[0].lod" in str(info.value) and found in str(info.value)
    assert '"auto", "full" or a triangle count' in str(info.value)


def test_lod_only_for_mesh_files_and_it_round_trips(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text('[[objects]]\nmesh = "sphere"\nlod = "full"\n')
    with pytest.raises(SceneError, match=r"objects\[0\]\.lod: only mesh files have lod"):
        termphong.load_scene(scene)
    shutil.copy(mesh_file("suzanne.obj"), tmp_path / "suzanne.obj")
    for value, text in ((500, "lod = 500"), ("full", 'lod = "full"')):
        scene.write_text(f'[[objects]]\nmesh = "suzanne.obj"\n{text}\n')
        loaded = termphong.load_scene(scene)
        assert loaded.objects[0].lod == value
        out = tmp_path / "out.toml"
        termphong.save_scene(loaded, out)
        assert text in out.read_text()
        assert termphong.load_scene(out) == loaded
    scene.write_text('[[objects]]\nmesh = "suzanne.obj"\n')
    assert termphong.load_scene(scene).objects[0].lod == "auto"


def test_the_viewer_builds_the_chain_in_the_background_and_then_draws_a_level(tmp_path,
                                                                             monkeypatch):
    """The status bar reads "drawn/in the file" and the build's progress; a still view is
    drawn again once the chain is ready, with fewer triangles."""
    import asyncio
    import time

    from termphong.tui.app import TermphongApp
    from termphong.tui.options import ViewerOptions

    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=5).export(path)
    scene = termphong.load_scene(path)
    release = threading.Event()

    def held(*args):
        release.wait(60)
        return jobs.build_chain(*args)

    monkeypatch.setattr(jobs, "CHAINS", jobs.Chains(held))  # this process's chains, held back

    async def run() -> tuple[str, str]:
        app = TermphongApp(scene, ViewerOptions(paused=True, color_reason="truecolor: test"))
        async with app.run_test(size=(100, 30)) as pilot:
            end = time.monotonic() + 120
            first = ""
            while time.monotonic() < end:
                frame = app.view.frame
                if frame is not None and not first:
                    app.update_status()
                    first = app.status.text
                    release.set()
                if first and frame.triangles < 20480 and not lod.progress():
                    app.update_status()
                    return first, app.status.text
                await pilot.pause(0.05)
        return first, ""

    first, last = asyncio.run(run())
    assert "20,480/20,480 triangles (detail ball.ply 0%)" in first
    drawn = next(part for part in last.split(" │ ") if part.endswith("/20,480 triangles"))
    assert not drawn.startswith("20,480/")  # a coarser level, once the chain is built


def test_a_chain_on_disk_is_read_at_once_even_without_waiting(tmp_path):
    """A later start (nothing in memory, the chain on disk) draws a level from the first frame."""
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=4).export(path)
    built = lod.chain(path)
    read = lod.Chains().get(path, wait=False)  # nothing in memory, as in a new process
    assert read is not None and read is not built
    assert [lv.mesh.triangles for lv in read.levels] == [lv.mesh.triangles for lv in built.levels]
