"""Shared fixtures. Compiled kernels are shared across the whole session (numba's first
compile is slow), so tests warm each shading model once through `shaders`."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import termphong
from termphong.mesh import Mesh, load_file, store
from termphong.mesh.load import MESH_STORE
from termphong.mesh.textures import Texture

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / "tests" / "meshes"  # shipped copies; tests/meshes/README.md says whose
DOCS = ROOT / "docs"
SCENES = termphong.scene.scenes_dir()
BUILTIN = ("flat", "gouraud", "phong", "blinn")


def mesh_file(name: str) -> Path:
    """A test mesh shipped in tests/meshes: a missing one is an error, never a skip."""
    path = MESHES / name
    if not path.is_file():
        raise FileNotFoundError(f"{path}: test mesh missing (tests/meshes/README.md lists them)")
    return path


def without_mipmaps(texture: Texture) -> Texture:
    """Level 0 alone: sampling is then bilinear at every size (for comparisons)."""
    return Texture(texture.name, texture.levels[:1])


def from_the_store(path: Path, smooth: bool = True) -> Mesh:
    """`load_file(path, smooth)` again, shown to come from the content store: the stored
    positions are moved by one first, and the file is touched (same bytes, so the same entry)
    so that the loader's memory misses. The mesh returned has the moved positions."""
    entry = MESH_STORE.entry(path, smooth)
    with np.load(entry) as data:
        arrays = dict(data)
    arrays["positions"] = arrays["positions"] + 1.0
    store.write(entry, arrays)
    info = path.stat()
    os.utime(path, ns=(info.st_atime_ns, info.st_mtime_ns + 1_000_000))
    mesh = load_file(path, smooth)
    np.testing.assert_array_equal(mesh.positions, arrays["positions"])  # not parsed again
    return mesh


@pytest.fixture(scope="session")
def seed_scene():
    return termphong.load_scene(SCENES / "seed.toml")


@pytest.fixture(scope="session")
def still_seed(tmp_path_factory):
    """(path, scene): the seed with nothing moving (test_ssh_viewer.still_scene), saved and
    loaded back, for the pixel tests in a pty (every frame is the same `render`)."""
    from test_ssh_viewer import require_viewer, still_scene, warm_kernels

    require_viewer()
    warm_kernels()
    path = still_scene(tmp_path_factory.mktemp("still"))
    return path, termphong.load_scene(path)


@pytest.fixture(scope="session")
def warm_shaders():
    """Render a tiny frame with every built-in model once, so later tests time nothing cold."""
    scene = termphong.load_scene(SCENES / "seed.toml")
    for name in BUILTIN:
        termphong.render(scene, 8, 6, shader=name)
    return BUILTIN


@pytest.fixture(autouse=True)
def plugin_discovery_kept():
    """What a test does to the discovered plugins (a model it broke on purpose moves to the
    broken list; fake distributions come and go) is undone after it: a later test's viewer
    would otherwise open with a warning about a plugin it never installed."""
    from termphong.shading.registry import SHADERS

    with SHADERS.kept():
        yield


# -- TERMPHONG_STRICT=1 (.ci/run sets it): the accuracy evidence may not skip -------------------

STRICT = os.environ.get("TERMPHONG_STRICT") == "1"
# The fixtures that skip when a tool of the accuracy evidence is missing: the OpenGL oracle
# (need_gl; test_bench's gl), a real terminal under Xvfb (xdisplay), OpenSSH's server. A test
# that skips by itself (tmux, a browser) is evidence by @pytest.mark.evidence.
EVIDENCE_FIXTURES = frozenset({"need_gl", "gl", "xdisplay", "ssh_server"})


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "evidence: accuracy evidence (a real GL, terminal, sshd, "
                            "tmux or browser); its skip fails the run under TERMPHONG_STRICT=1")


def is_evidence(item: pytest.Item) -> bool:
    return (item.get_closest_marker("evidence") is not None
            or not EVIDENCE_FIXTURES.isdisjoint(getattr(item, "fixturenames", ())))


def _skip_reason(report: pytest.TestReport | pytest.CollectReport) -> str:
    longrepr = report.longrepr
    reason = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
    return reason.removeprefix("Skipped: ")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """Under TERMPHONG_STRICT=1 a skipped piece of evidence is reported failed, with the
    reason it gave: in CI a missing tool must not pass as a green run."""
    report = yield
    if STRICT and report.skipped and not hasattr(report, "wasxfail") and is_evidence(item):
        report.outcome = "failed"
        report.longrepr = f"TERMPHONG_STRICT=1: evidence may not skip: {_skip_reason(report)}"
    return report


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(collector: pytest.Collector):
    """Under TERMPHONG_STRICT=1 a test file that skips whole (importorskip at its top) is a
    collection error: a file of tests must not vanish quietly either."""
    report = yield
    if STRICT and report.skipped and isinstance(collector, pytest.Module):
        report.outcome = "failed"
        report.longrepr = (f"TERMPHONG_STRICT=1: {collector.path.name} may not skip whole: "
                           f"{_skip_reason(report)}")
    return report
