"""Shading plugins: entry-point discovery, error reporting, and the example toon distribution.

Third-party distributions are faked without installing anything (tests/plugin_files.py): a
module plus a `NAME-VERSION.dist-info/` folder in a temporary directory on sys.path.
"""

from __future__ import annotations

import asyncio
import importlib
import importlib.metadata
import importlib.util
import sys
import threading
import tomllib
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import termphong
from plugin_files import make_distribution, uncompilable_plugin
from termphong.renderer import kernels, pipeline, warmup
from termphong.renderer.frame import ShadingFrame
from termphong.scene import Camera, Light, Scene, SceneObject
from termphong.shading import ShadingModel, Stage
from termphong.shading.registry import (
    GROUP,
    ShaderCompileError,
    ShaderError,
    UnknownShader,
    discover,
    get_shader,
)

ROOT = Path(__file__).resolve().parents[1]
TOON_DIR = ROOT / "plugins" / "termphong-toon"
BUILTIN = ("flat", "gouraud", "phong", "blinn")

CONSTANT = (0.25, 0.5, 0.75)  # exact in float32, so rendered pixels can be compared with ==

EXTRA_PLUGIN = f'''
"""A third-party plugin: constant colour at every stage, and the view vector as a colour."""

from numba import njit

from termphong.shading import ShadingModel, Stage


@njit
def illuminate(position, normal, view, material, lights):
    return {CONSTANT[0]}, {CONSTANT[1]}, {CONSTANT[2]}


@njit
def show_view(position, normal, view, material, lights):
    return 0.5 * view[0] + 0.5, 0.5 * view[1] + 0.5, 0.5 * view[2] + 0.5


model = ShadingModel(name="extra", title="Extra", stage=Stage.PIXEL, illuminate=illuminate,
                     description="constant colour", order=70)
extra_face = ShadingModel(name="extra-face", title="Extra (face)", stage=Stage.FACE,
                          illuminate=illuminate, order=71)
extra_vertex = ShadingModel(name="extra-vertex", title="Extra (vertex)", stage=Stage.VERTEX,
                            illuminate=illuminate, order=72)
view_model = ShadingModel(name="view", title="View", stage=Stage.PIXEL, illuminate=show_view,
                          order=73)
not_a_model = {{"name": "not a ShadingModel"}}
'''

BROKEN_PLUGIN = '''
raise RuntimeError("tp_broken_plugin exploded on import")
'''

UNCOMPILABLE_PLUGIN = uncompilable_plugin("PIXEL", 90)

PLUGIN_MODULES = ("tp_extra_plugin", "tp_broken_plugin", "tp_uncompilable_plugin")


@pytest.fixture
def fresh_passes() -> Iterator[None]:
    """No shading pass made before this test is found in it (numba's cache stays: quick)."""
    with kernels.fresh_passes():
        yield


@pytest.fixture
def fake_plugins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """Three fake distributions on sys.path; discovery restored to the real one afterwards."""
    make_distribution(tmp_path, "tp-extra", "0.1", {
        "extra": "tp_extra_plugin:model",
        "extra-face": "tp_extra_plugin:extra_face",
        "extra-vertex": "tp_extra_plugin:extra_vertex",
        "view": "tp_extra_plugin:view_model",
        "notamodel": "tp_extra_plugin:not_a_model",
    }, {"tp_extra_plugin": EXTRA_PLUGIN})
    make_distribution(tmp_path, "tp-broken", "0.2", {"broken": "tp_broken_plugin:model"},
                      {"tp_broken_plugin": BROKEN_PLUGIN})
    make_distribution(tmp_path, "tp-uncompilable", "0.3",
                      {"uncompilable": "tp_uncompilable_plugin:model"},
                      {"tp_uncompilable_plugin": UNCOMPILABLE_PLUGIN})
    monkeypatch.syspath_prepend(str(tmp_path))
    discover(refresh=True)
    yield tmp_path
    # monkeypatch restores sys.path only after this teardown: take the folder off first.
    sys.path[:] = [p for p in sys.path if p != str(tmp_path)]
    for module in PLUGIN_MODULES:
        sys.modules.pop(module, None)
    importlib.invalidate_caches()
    discover(refresh=True)


def lampless_scene(mesh: str = "sphere") -> Scene:
    """One object in front of the default camera, no lamp cube (lamps are drawn unlit)."""
    obj = SceneObject(name=mesh, mesh=mesh, scale=(3.0, 3.0, 3.0), axis=(1.0, 1.0, 0.0),
                      angle=30.0, segments=(16, 24))
    return Scene(background=(0.2, 0.3, 0.3), camera=Camera(), lights=[Light(lamp=0.0)],
                 objects=[obj])


def coverage(scene: Scene, width: int, height: int) -> np.ndarray:
    """Which pixels a triangle covers, from the pipeline's own visibility buffer."""
    setup = pipeline.prepare(scene, width, height, get_shader("phong"))
    _, tri_id, _ = pipeline.rasterize(setup, pipeline.pack(setup.items))
    return tri_id >= 0


# --- (a) discovery of another distribution's plugin ----------------------------------------


def test_plugin_from_another_distribution_is_discovered(fake_plugins: Path) -> None:
    models, _ = discover()
    assert models["extra"].distribution == "tp-extra"
    assert models["extra"].stage is Stage.PIXEL
    assert [m.name for m in termphong.shaders()][:4] == list(BUILTIN)
    assert "extra" in [m.name for m in termphong.shaders()]


@pytest.mark.parametrize("name", ["extra", "extra-face", "extra-vertex"])
def test_plugin_colours_every_covered_pixel(fake_plugins: Path, name: str) -> None:
    scene = lampless_scene()
    frame = termphong.render(scene, 64, 48, shader=name)
    covered = coverage(scene, 64, 48)
    assert 200 < covered.sum() < covered.size  # the sphere is on screen, with a margin
    np.testing.assert_array_equal(frame[covered], np.broadcast_to(
        np.float32(CONSTANT), (int(covered.sum()), 3)))
    np.testing.assert_array_equal(frame[~covered], np.broadcast_to(
        np.float32(scene.background), (int((~covered).sum()), 3)))


def test_discovery_is_restored_after_the_fake_distributions(fake_plugins: Path) -> None:
    assert "extra" in discover()[0]
    sys.path.remove(str(fake_plugins))
    try:
        models, errors = discover(refresh=True)
        assert "extra" not in models and not any(e.name == "broken" for e in errors)
        assert set(BUILTIN) <= set(models)
    finally:
        sys.path.insert(0, str(fake_plugins))


# --- what the pipeline guarantees a plugin: unit normal and view vectors -------------------


@pytest.mark.parametrize("shader", ["view", "normals"])
def test_pipeline_passes_unit_vectors(fake_plugins: Path, toon_package, shader: str) -> None:
    if shader == "normals":  # the toon distribution's debug view, even when not installed
        shader = toon_package.normals.model
    scene = lampless_scene()
    frame = termphong.render(scene, 64, 48, shader=shader)
    covered = coverage(scene, 64, 48)
    vectors = 2.0 * frame[covered].astype(np.float64) - 1.0
    np.testing.assert_allclose(np.linalg.norm(vectors, axis=1), 1.0, atol=1e-5)


# --- (b) plugins that fail to load ---------------------------------------------------------


def test_broken_plugins_are_reported_by_name_and_the_others_load(fake_plugins: Path) -> None:
    models, errors = discover()
    by_name = {e.name: e for e in errors}
    assert by_name["broken"].distribution == "tp-broken"
    assert "RuntimeError: tp_broken_plugin exploded on import" in by_name["broken"].error
    assert by_name["notamodel"].distribution == "tp-extra"
    assert "TypeError" in by_name["notamodel"].error
    assert "not a ShadingModel" in by_name["notamodel"].error
    assert "broken" not in models and "notamodel" not in models
    assert {"extra", "extra-face", "extra-vertex", "view", *BUILTIN} <= set(models)


def test_get_shader_of_a_broken_plugin_raises_its_error(fake_plugins: Path) -> None:
    with pytest.raises(UnknownShader, match="exploded on import") as info:
        get_shader("broken")
    assert "'broken'" in str(info.value) and "tp-broken" in str(info.value)
    with pytest.raises(UnknownShader, match="not a ShadingModel"):
        termphong.render(lampless_scene(), 8, 6, shader="notamodel")
    with pytest.raises(UnknownShader, match='did you mean "extra"'):
        get_shader("extr")


# --- (c) plugins that import but fail to compile -------------------------------------------


def test_uncompilable_plugin_is_reported_by_name(fake_plugins: Path, fresh_passes) -> None:
    """The wanted behaviour (plugins/README.md): "a plugin that fails to compile is reported by name
    with its error; the others still load": `warmup.compile_check` of its pass raises a
    ShaderCompileError naming the plugin and moves it from `discover()[0]` to `discover()[1]`."""
    model = get_shader("uncompilable")
    with pytest.raises(ShaderCompileError, match="uncompilable") as info:
        warmup.compile_check(kernels.pass_for(model))
    assert "_TABLE" in str(info.value) and "\x1b[" not in str(info.value)
    models, errors = discover()
    assert "uncompilable" not in models
    assert [e.name for e in errors].count("uncompilable") == 1
    assert any(e.name == "uncompilable" and "_TABLE" in e.error for e in errors)
    with pytest.raises(UnknownShader, match="_TABLE"):
        get_shader("uncompilable")
    with pytest.raises(ShaderCompileError, match="uncompilable"):  # the failure is kept
        termphong.render(lampless_scene(), 8, 6, shader=model)
    assert [e.name for e in discover()[1]].count("uncompilable") == 1
    # Rendering straight away (no compile_check first, a fresh pass) reports it the same way.
    discover(refresh=True)
    with kernels.fresh_passes(), pytest.raises(ShaderCompileError, match="uncompilable"):
        termphong.render(lampless_scene(), 8, 6, shader="uncompilable")
    assert "uncompilable" not in discover()[0]
    warmup.compile_check(kernels.pass_for(get_shader("extra")))  # a good plugin passes
    assert "extra" in discover()[0]


def test_shader_error_is_the_base_of_unknown_and_broken(fake_plugins: Path) -> None:
    caught = []
    for name in ("no-such-shader", "broken", "uncompilable"):
        with pytest.raises(ShaderError) as info:
            termphong.render(lampless_scene(), 8, 6, shader=name)
        caught.append(type(info.value))
    assert caught == [UnknownShader, UnknownShader, ShaderCompileError]


# --- one shading seam: a pass per (illuminate, stage), names resolved only at the edges ------


def test_one_pass_per_illuminate_and_stage(fresh_passes) -> None:
    flat, gouraud, phong, blinn = (get_shader(n) for n in BUILTIN)
    assert flat.illuminate is gouraud.illuminate is phong.illuminate  # one function, three stages
    found = {kernels.pass_for(m) for m in (flat, gouraud, phong, blinn)}
    assert len(found) == 4 and kernels.pass_for(phong) is kernels.pass_for(get_shader("phong"))
    # ... that share one generated module, a cached copy of the template
    assert kernels.pass_for(flat).module is kernels.pass_for(phong).module
    assert Path(kernels.pass_for(flat).module.__file__).parent == kernels.kernel_dir()
    with pytest.raises(TypeError, match="ShadingModel"):
        kernels.pass_for("phong")


def test_a_frame_of_new_array_layouts_is_compiled_before_it_is_timed(seed_scene) -> None:
    """The kernels take one frame.ShadingFrame: a frame whose arrays numba types differently
    (read-only positions here) gets its own specialisation at `begin`, outside the timed run
    where a compile would look like a hung plugin, and shades the same pixels."""
    model = get_shader("phong")
    setup = pipeline.prepare(seed_scene, 12, 8, model)
    packed = pipeline.pack(setup.items)
    _, tri_id, bary = pipeline.rasterize(setup, packed)
    shading = kernels.pass_for(model)
    expected = shading.shade(setup, packed, tri_id, bary)
    kernel = shading.module.shade_pixels
    before = set(kernel.overloads)
    packed.positions = packed.positions.copy()
    packed.positions.flags.writeable = False
    shading.begin(setup, packed)
    added = set(kernel.overloads) - before
    (signature,) = added
    assert not signature[0].types[ShadingFrame._fields.index("positions")].mutable
    np.testing.assert_array_equal(shading.shade(setup, packed, tri_id, bary), expected)


@pytest.mark.parametrize("numba_fingerprint", [True, False], ids=["numba's", "layouts"])
def test_argument_keys_tell_array_layouts_apart(monkeypatch, numba_fingerprint) -> None:
    """`_compile` skips numba's typing for arguments it has seen: its key must differ wherever
    numba's type does, with numba's fingerprint and with the layouts it falls back to."""
    if not numba_fingerprint:
        monkeypatch.setattr(kernels, "_numba_fingerprint", None)
    a = np.zeros((4, 3))
    read_only = a.copy()
    read_only.flags.writeable = False
    variants = (a, read_only, np.asfortranarray(a), a.astype(np.float32), a[:, :2], a[0])

    def key(positions: np.ndarray) -> object:
        frame = ShadingFrame(positions, *(a,) * (len(ShadingFrame._fields) - 1))
        return kernels._fingerprint((frame, 0, a))

    assert len({key(v) for v in variants}) == len(variants)
    assert key(a) == key(np.ones((9, 3)))  # sizes and values do not matter


def test_the_viewer_warm_up_checks_every_models_own_pass(seed_scene, fresh_passes) -> None:
    """flat, Gouraud and Phong share `phong_lighting` but compile three different passes:
    the warm-up must check all three, not one per illuminate function."""
    from termphong.tui.app import TermphongApp
    from termphong.tui.options import ViewerOptions

    models = [get_shader(n) for n in ("flat", "gouraud", "phong")]

    async def run() -> None:
        app = TermphongApp(seed_scene, ViewerOptions(models=models, paused=True,
                                                      color_reason="test"))
        async with app.run_test(size=(60, 20)):
            await app.workers.wait_for_complete()

    asyncio.run(run())
    checked = {(p.illuminate, p.stage) for p in kernels.passes() if p.checked}
    assert checked == {(m.illuminate, m.stage) for m in models}
    assert len(checked) == 3


def test_a_pass_being_checked_blocks_no_frame(seed_scene, warm_shaders) -> None:
    """A check holds its own pass's lock only: frames (of that shader or another) go on."""
    busy = kernels.pass_for(get_shader("phong"))
    frames = []

    def render() -> None:
        for name in ("blinn", "phong"):
            frames.append(termphong.render(seed_scene, 16, 12, shader=name))

    with busy._lock:  # as if phong's check were compiling (or hung) in another thread
        worker = threading.Thread(target=render, daemon=True)
        worker.start()
        worker.join(timeout=120.0)  # a safety net against a deadlock, not a speed claim
        assert not worker.is_alive() and len(frames) == 2


def test_the_template_marker_is_required(tmp_path: Path, monkeypatch) -> None:
    template = kernels.TEMPLATE.read_text(encoding="utf-8")
    assert template.count(kernels.MARKER) == 1
    changed = template.replace(kernels.MARKER, "from termphong.shading import phong_lighting "
                               "as illuminate")
    with pytest.raises(kernels.TemplateError, match="plugin-import"):
        kernels.kernel_source(changed, "from x import y as illuminate")
    # Generation reads the template: without its marker, a new plugin fails loudly.
    (tmp_path / "shade_kernels.py").write_text(changed, encoding="utf-8")
    monkeypatch.setattr(kernels, "TEMPLATE", tmp_path / "shade_kernels.py")
    with kernels.fresh_passes(), pytest.raises(kernels.TemplateError):
        warmup.compile_check(kernels.pass_for(get_shader("blinn")))


# --- (d) the built-ins are ordinary entry points of the termphong distribution -------------


def test_builtins_are_entry_points_of_termphong() -> None:
    eps = importlib.metadata.distribution("termphong").entry_points.select(group=GROUP)
    assert {ep.name: ep.value for ep in eps} == {
        name: f"termphong_builtin.{name}:model" for name in BUILTIN
    }
    ours = [m for m in termphong.shaders() if m.distribution == "termphong"]
    assert [m.name for m in ours] == list(BUILTIN)
    assert [m.stage for m in ours] == [Stage.FACE, Stage.VERTEX, Stage.PIXEL, Stage.PIXEL]
    assert [m.name for m in termphong.shaders()][:4] == list(BUILTIN)


# --- (e) the example toon distribution -----------------------------------------------------


@pytest.fixture(scope="module")
def toon_package():
    """termphong_toon as installed, or straight from plugins/termphong-toon if it is not.

    The source folder is not put on sys.path: a build leaves a termphong_toon.egg-info there,
    which discovery would then take for an installed distribution.
    """
    if importlib.util.find_spec("termphong_toon") is not None:
        importlib.import_module("termphong_toon.toon")
        importlib.import_module("termphong_toon.normals")
        yield sys.modules["termphong_toon"]
        return
    init = TOON_DIR / "termphong_toon" / "__init__.py"
    spec = importlib.util.spec_from_file_location(
        "termphong_toon", init, submodule_search_locations=[str(init.parent)])
    package = importlib.util.module_from_spec(spec)
    sys.modules["termphong_toon"] = package
    try:
        spec.loader.exec_module(package)
        importlib.import_module("termphong_toon.toon")
        importlib.import_module("termphong_toon.normals")
        yield package  # with .toon and .normals
    finally:
        for name in ("termphong_toon", "termphong_toon.toon", "termphong_toon.normals"):
            sys.modules.pop(name, None)


def _lights_at(position: tuple[float, float, float]) -> np.ndarray:
    """One white light: [x, y, z, ambient rgb, diffuse rgb, specular rgb]."""
    return np.array([[*position, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]])


def test_toon_has_exactly_three_diffuse_levels(toon_package) -> None:
    toon = toon_package.toon
    diffuse_only = np.array([0.0, 0.0, 0.0, 1.0, 0.5, 0.25, 0.0, 0.0, 0.0, 32.0])
    lights = _lights_at((0.0, 0.0, 10.0))
    seen = set()
    for angle in np.linspace(0.0, np.pi, 721):  # N from facing the light to facing away
        normal = (float(np.sin(angle)), 0.0, float(np.cos(angle)))
        r, g, b = toon.illuminate((0.0, 0.0, 0.0), normal, (0.0, 0.0, 1.0), diffuse_only, lights)
        assert (g, b) == (0.5 * r, 0.25 * r)  # one scalar level times kd
        seen.add(r)
    assert sorted(seen) == sorted(toon.BAND_LEVELS)
    assert len(seen) == 3


def test_toon_specular_is_a_hard_spot(toon_package) -> None:
    toon = toon_package.toon
    specular_only = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 64.0])
    lights = _lights_at((0.0, 0.0, 10.0))
    levels = set()
    for angle in np.linspace(0.0, np.pi / 2, 361):
        normal = (float(np.sin(angle)), 0.0, float(np.cos(angle)))
        levels.add(toon.illuminate((0.0, 0.0, 0.0), normal, (0.0, 0.0, 1.0), specular_only,
                                   lights)[0])
    assert levels == {0.0, 1.0}


def test_normals_view_is_half_n_plus_half(toon_package) -> None:
    normals = toon_package.normals
    lights = _lights_at((0.0, 0.0, 10.0))
    colour = normals.illuminate((1.0, 2.0, 3.0), (0.0, -0.6, 0.8), (0.0, 0.0, 1.0),
                                np.zeros(10), lights)
    assert colour == pytest.approx((0.5, 0.2, 0.9), abs=1e-15)


def test_toon_distribution_declares_its_entry_points(toon_package) -> None:
    meta = tomllib.loads((TOON_DIR / "pyproject.toml").read_text(encoding="utf-8"))
    assert meta["project"]["name"] == "termphong-toon"
    assert any(dep.startswith("termphong") for dep in meta["project"]["dependencies"])
    declared = meta["project"]["entry-points"][GROUP]
    assert set(declared) == {"toon", "normals"}
    for name, target in declared.items():
        module, attr = target.split(":")
        model = getattr(importlib.import_module(module), attr)
        assert isinstance(model, ShadingModel)
        assert model.name == name and model.stage is Stage.PIXEL and model.order > 40


def test_toon_renders_through_a_cached_kernel(toon_package, seed_scene) -> None:
    model = toon_package.toon.model
    frame = termphong.render(seed_scene, 40, 30, shader=model)
    assert frame.shape == (30, 40, 3) and np.isfinite(frame).all()
    # Importable as module.attr, so its shading pass is a generated module in the cache folder.
    assert Path(kernels.pass_for(model).module.__file__).parent == kernels.kernel_dir()


def test_installed_toon_is_listed_after_the_builtins() -> None:
    try:
        importlib.metadata.distribution("termphong-toon")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("termphong-toon is not installed (pip install -e plugins/termphong-toon)")
    names = [m.name for m in termphong.shaders()]
    assert names[:4] == list(BUILTIN)
    assert names.index("toon") > 3 and names.index("normals") > 3
    assert get_shader("toon").distribution == "termphong-toon"
    frame = termphong.render(lampless_scene(), 40, 30, shader="toon")
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) >= 3


# --- the plugins plugins/README.md shows, written against its import paths ----------------

README = Path(__file__).resolve().parents[1] / "plugins" / "README.md"


def readme_blocks() -> list[str]:
    """The README's fenced python blocks, in order."""
    text = README.read_text(encoding="utf-8")
    return [b.split("\n", 1)[1] for b in text.split("```")[1::2] if b.startswith("python\n")]


@pytest.fixture
def readme_plugins(tmp_path: Path) -> Iterator[None]:
    """The README's Half-Lambert model and its occlusion method, installed as two distributions
    with the entry points the README gives; discovery restored afterwards."""
    blocks = readme_blocks()
    wrap = next(b for b in blocks if "# termphong_wrap.py" in b)
    ao = next(b for b in blocks if "OcclusionMethod(" in b)
    make_distribution(tmp_path, "termphong-wrap", "0.1", {"wrap": "termphong_wrap:model"},
                      {"termphong_wrap": wrap})
    make_distribution(tmp_path, "readme-ao", "0.1", {"mine": "readme_ao:method"},
                      {"readme_ao": ao}, group=termphong.occlusion.GROUP)
    sys.path.insert(0, str(tmp_path))
    try:
        discover(refresh=True)
        termphong.occlusion.discover(refresh=True)
        yield
    finally:
        sys.path.remove(str(tmp_path))
        for module in ("termphong_wrap", "readme_ao"):
            sys.modules.pop(module, None)
        importlib.invalidate_caches()
        discover(refresh=True)
        termphong.occlusion.discover(refresh=True)


def test_the_readme_plugins_load_and_draw(readme_plugins, fresh_passes) -> None:
    from termphong.scene.model import AmbientOcclusion

    models, errors = discover()
    assert models["wrap"].distribution == "termphong-wrap" and errors == []
    methods, ao_errors = termphong.occlusion.discover()
    assert methods["mine"].distribution == "readme-ao" and ao_errors == []
    scene = lampless_scene()
    covered = coverage(scene, 48, 36)
    wrapped = termphong.render(scene, 48, 36, shader="wrap")
    blinn = termphong.render(scene, 48, 36, shader="blinn")
    assert np.isfinite(wrapped).all()
    # Half-Lambert lights the side Blinn leaves dark: the frames differ on the object only.
    assert (wrapped[covered] != blinn[covered]).any()
    assert (wrapped[~covered] == blinn[~covered]).all()
    # The README's method answers 1 everywhere (open): the frame is the one without AO.
    scene.ambient_occlusion = AmbientOcclusion("mine")
    assert (termphong.render(scene, 48, 36, shader="wrap") == wrapped).all()
