"""Issue 13, items 4-7: a shading plugin must never take termphong down.

Each hostile plugin is a real distribution (a module plus a dist-info folder, as
tests/plugin_files.py fakes them) in a temporary folder on sys.path, or on PYTHONPATH for the
commands run as subprocesses:

- `hang`: its `illuminate` does not return for minutes (it waits in C, through ctypes, so
  the stuck thread costs no CPU); it prints one line to stdout first, to say it is stuck;
- `exits` calls sys.exit(3) at import, `boom` raises a bare BaseException;
- `nan` returns NaN colours; `uncompilable` reads a dict global, which numba cannot type.
"""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import termphong
from plugin_files import make_distribution, uncompilable_plugin
from ptyterm import spawn
from termphong.renderer import kernels, warmup
from termphong.shading.registry import PluginError, ShaderError, discover, get_shader
from termphong.tui.app import TermphongApp
from termphong.tui.options import ViewerOptions

HANG_PLUGIN = '''
"""Never returns (until TP_HANG_UNTIL, a Unix time): a plugin stuck in an endless loop."""

import ctypes
import os
import warnings

from numba import njit

from termphong.shading import ShadingModel, Stage

# numba cannot cache a kernel that calls through ctypes: it says so, and compiles it each run
warnings.filterwarnings("ignore", message=".*Cannot cache compiled function")
_libc = ctypes.CDLL(None)
_time, _usleep = _libc.time, _libc.usleep
_time.restype, _time.argtypes = ctypes.c_long, [ctypes.c_long]
_usleep.restype, _usleep.argtypes = ctypes.c_int, [ctypes.c_uint]
UNTIL = int(os.environ.get("TP_HANG_UNTIL", "0"))


@njit
def illuminate(position, normal, view, material, lights):
    if _time(0) < UNTIL:
        print("tp-hang: stuck")
    while _time(0) < UNTIL:
        _usleep(20000)
    return 0.5, 0.5, 0.5


model = ShadingModel(name="hang", title="Hang", stage=Stage.FACE, illuminate=illuminate,
                     order=95)
vertex = ShadingModel(name="hang-vertex", title="Hang (vertex)", stage=Stage.VERTEX,
                      illuminate=illuminate, order=96)
'''

NAN_PLUGIN = '''
import math

from numba import njit

from termphong.shading import ShadingModel, Stage


@njit
def illuminate(position, normal, view, material, lights):
    return math.nan, 0.0, 0.0


model = ShadingModel(name="nan", title="NaN", stage=Stage.FACE, illuminate=illuminate,
                     order=97)
'''

UNCOMPILABLE_PLUGIN = uncompilable_plugin("FACE", 98)

DISTRIBUTIONS = {  # distribution: ({entry point: target}, {module: source})
    "tp-hang": ({"hang": "tp_hang_plugin:model", "hang-vertex": "tp_hang_plugin:vertex"},
                {"tp_hang_plugin": HANG_PLUGIN}),
    "tp-exits": ({"exits": "tp_exits_plugin:model"},
                 {"tp_exits_plugin": "import sys\n\nsys.exit(3)\n"}),
    "tp-boom": ({"boom": "tp_boom_plugin:model"},
                {"tp_boom_plugin": 'raise BaseException("tp boom at import")\n'}),
    "tp-nan": ({"nan": "tp_nan_plugin:model"}, {"tp_nan_plugin": NAN_PLUGIN}),
    "tp-uncompilable": ({"uncompilable": "tp_uncompilable_face:model"},
                        {"tp_uncompilable_face": UNCOMPILABLE_PLUGIN}),
}
MODULES = [m for _, modules in DISTRIBUTIONS.values() for m in modules]


@pytest.fixture(scope="module")
def plugins(tmp_path_factory: pytest.TempPathFactory):
    """`plugins(dist, ...)`: a folder holding just those hostile distributions (so that one
    test's plugin cannot fail another's test)."""
    made: dict[tuple[str, ...], Path] = {}

    def make(*dists: str) -> Path:
        if dists not in made:
            root = made[dists] = tmp_path_factory.mktemp("plugins-" + "-".join(dists))
            for dist in dists:
                make_distribution(root, dist, "0.1", *DISTRIBUTIONS[dist])
        return made[dists]

    return make


@pytest.fixture
def install(plugins, monkeypatch: pytest.MonkeyPatch) -> Iterator:
    """`install(dist, ...)`: those plugins discovered in this process; the real discovery
    restored afterwards."""
    folders: list[Path] = []

    def add(*dists: str) -> None:
        folder = plugins(*dists)
        folders.append(folder)
        monkeypatch.syspath_prepend(str(folder))
        discover(refresh=True)

    monkeypatch.setenv("TP_HANG_UNTIL", str(int(time.time()) + 300))
    yield add
    sys.path[:] = [p for p in sys.path if p not in map(str, folders)]
    for module in MODULES:
        sys.modules.pop(module, None)
    discover(refresh=True)


def child_env(plugin_dir: Path, **extra: str) -> dict[str, str]:
    path = os.pathsep.join(p for p in (str(plugin_dir), os.environ.get("PYTHONPATH")) if p)
    env = {**os.environ, "PYTHONPATH": path, "PYTHONUNBUFFERED": "1",
           "TP_HANG_UNTIL": str(int(time.time()) + 600)}
    env.pop("TERMPHONG_DEBUG", None)
    return {**env, **extra}


def run(plugin_dir: Path, *args: str, **extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "termphong", *args], capture_output=True,
                          text=True, env=child_env(plugin_dir, **extra), timeout=300)


# --- 5. sys.exit or a BaseException at import ------------------------------------------------


def test_a_plugin_that_exits_at_import_is_reported_and_the_rest_load(install) -> None:
    install("tp-exits", "tp-boom", "tp-nan")
    models, errors = discover()
    by_name = {e.name: e for e in errors}
    assert str(by_name["exits"]) == ("shading plugin 'exits' (tp-exits) failed to load: "
                                     "SystemExit: 3")
    assert "BaseException: tp boom at import" in str(by_name["boom"])
    assert {"flat", "gouraud", "phong", "blinn", "nan"} <= set(models)


def test_shaders_and_render_survive_a_plugin_that_exits(plugins, tmp_path: Path) -> None:
    plugin_dir = plugins("tp-exits", "tp-boom")
    listed = run(plugin_dir, "shaders")
    assert listed.returncode == 0, listed.stderr
    assert [line.split()[0] for line in listed.stdout.splitlines()][:4] == [
        "flat", "gouraud", "phong", "blinn"]
    assert "'exits' (tp-exits) failed to load: SystemExit: 3" in listed.stderr
    assert "'boom' (tp-boom) failed to load: BaseException" in listed.stderr
    out = tmp_path / "phong.png"
    done = run(plugin_dir, "render", "seed", "--shader", "phong", "--size", "32x24",
               "-o", str(out))
    assert done.returncode == 0, done.stderr
    from PIL import Image

    assert Image.open(out).size == (32, 24)


# --- 6. NaN from a plugin in `render` ---------------------------------------------------------


@pytest.mark.parametrize("suffix", [".png", ".npy", ".gif"])
def test_render_refuses_a_plugins_nan(plugins, tmp_path: Path, suffix: str) -> None:
    plugin_dir = plugins("tp-nan")
    out = tmp_path / f"nan{suffix}"
    done = run(plugin_dir, "render", "seed", "--shader", "nan", "--size", "16x12",
               "-o", str(out))
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        "termphong: shading plugin 'nan' (tp-nan) returned NaN or infinite colours "
        "(frame 0: not written)"]
    assert list(tmp_path.iterdir()) == []  # no file, and no temporary one left behind


# --- 7. a plugin numba cannot compile: one line, the rest on request -------------------------


def test_an_uncompilable_plugin_is_one_line(plugins, tmp_path: Path) -> None:
    plugin_dir = plugins("tp-uncompilable")
    out = tmp_path / "x.png"
    done = run(plugin_dir, "render", "seed", "--shader", "uncompilable", "--size", "16x12",
               "-o", str(out))
    assert done.returncode == 2 and not out.exists()
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("termphong: shading plugin 'uncompilable' (tp-uncompilable) "
                               "failed to compile: TypingError: ")
    assert "_TABLE" in lines[0] and "\x1b[" not in lines[0]  # what is wrong, not "Failed in"
    debug = run(plugin_dir, "render", "seed", "--shader", "uncompilable", "--size", "16x12",
                "-o", str(out), TERMPHONG_DEBUG="1")
    assert debug.returncode == 2
    assert debug.stderr.splitlines()[0] == lines[0]
    assert "Failed in nopython mode pipeline" in debug.stderr  # numba's whole report
    assert len(debug.stderr.splitlines()) > 10


def test_a_compile_failure_reads_as_one_line_in_the_viewer(install) -> None:
    """The viewer's notice is the exception's text: one line naming the plugin."""
    install("tp-uncompilable")
    model = get_shader("uncompilable")
    with pytest.raises(ShaderError) as info:
        termphong.render(termphong.load_scene("seed"), 8, 6, shader=model)
    text = str(info.value)
    assert "\n" not in text and text.startswith("shading plugin 'uncompilable'")
    error = info.value.error
    assert isinstance(error, PluginError) and "\n" in error.detail and "_TABLE" in text


# --- 4. a plugin that never returns ------------------------------------------------------------


def test_render_on_a_hung_plugin_stops_on_ctrl_c(plugins, tmp_path: Path) -> None:
    plugin_dir = plugins("tp-hang")
    out = tmp_path / "hang.png"
    proc = subprocess.Popen(
        [sys.executable, "-m", "termphong", "render", "seed", "--shader", "hang", "--size",
         "16x12", "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        env=child_env(plugin_dir))
    try:
        assert proc.stdout.readline() == b"tp-hang: stuck\n"  # inside the plugin's loop now
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 130
        assert proc.stderr.read().decode().splitlines()[-1] == "termphong: interrupted"
        assert not out.exists()
    finally:
        proc.kill()
        proc.wait()


def test_a_frame_never_waits_on_another_plugins_compile(warm_shaders) -> None:
    """numba compiles under one global lock, which a slow (or endless) compile holds: a frame
    of an already compiled shader must not take it."""
    import threading

    from numba.core.compiler_lock import global_compiler_lock

    scene, frames = termphong.load_scene("seed"), []
    with global_compiler_lock:  # as if another plugin were compiling in another thread
        worker = threading.Thread(daemon=True, target=lambda: frames.append(
            termphong.render(scene, 16, 12, shader="phong")))
        worker.start()
        worker.join(timeout=120.0)  # a safety net against a deadlock, not a speed claim
        assert len(frames) == 1 and frames[0].shape == (12, 16, 3)


def _notices(app: TermphongApp) -> list[str]:
    return [f"{n.title}: {n.message}" for n in app._notifications]  # noqa: SLF001


async def _until(pilot, condition, what: str, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, f"waited {timeout:g} s for {what}"
        await pilot.pause(0.05)


def test_the_viewer_gives_up_on_a_hung_shader(install) -> None:
    """The warm-up never waits on a hung check for good (its worker ends, naming the plugin);
    a picked shader whose frame does not come back is reported, and the view goes back to
    the last shader that drew, from a fresh render thread."""
    install("tp-hang")
    flat, warmed, picked = get_shader("flat"), get_shader("hang-vertex"), get_shader("hang")
    app = TermphongApp(termphong.load_scene("seed"), ViewerOptions(
        models=[flat, warmed], shader=flat, paused=True, color_reason="test"))

    async def go() -> None:
        async with app.run_test(size=(60, 20)) as pilot:
            app.view.hang_seconds = 1.0
            await _until(pilot, lambda: app.view.up_to_date, "a flat frame")
            await asyncio.wait_for(app.workers.wait_for_complete(), 120.0)
            assert any("'hang-vertex' (tp-hang) hung: no frame came back within 1 s" in n
                       for n in _notices(app)), _notices(app)
            with pytest.raises(ShaderError, match="hung"):  # it never takes a thread again
                warmup.compile_check(kernels.pass_for(warmed))
            first, thread = app.view.frame, app.view.render_thread
            app.set_shader(picked)
            await _until(pilot, lambda: any("hang: it hung" in n for n in _notices(app)),
                         "the hung frame to be reported")
            await _until(pilot, lambda: app.view.up_to_date and app.view.frame is not first,
                         "a frame after the hung one")
            assert app.shaders[0] == "flat"
            assert [m.name for m in app.view.frame.state.shaders] == ["flat"]
            assert any("Back to flat" in n for n in _notices(app))
            assert app.view.render_thread is not thread and thread.is_alive()
            assert [list(s) for s in app.view.frame.strips] == [list(s) for s in first.strips]
            await pilot.press("q")

    with kernels.fresh_passes():  # flat's pass checked again, with the hung ones
        asyncio.run(go())
    assert app.return_code == 0


def test_the_viewer_on_a_hung_shader_goes_back_and_q_exits(plugins) -> None:
    """In a real terminal: started on the hung shader, the viewer says so, draws with another
    shader, and `q` ends the process (a stuck thread used to keep it alive for good)."""
    env = child_env(plugins("tp-hang"), COLORTERM="truecolor")
    with spawn([sys.executable, "-m", "termphong", "seed", "--shader", "hang"], 100, 30,
               env=env) as s:
        s.wait_for(lambda s: "it hung" in s.text(), timeout=180.0, what="the hung notice")
        s.wait_for(lambda s: any(line.lstrip().startswith("flat │") and "fps" in line
                                 for line in s.screen_text()), timeout=60.0, what="a flat frame")
        s.send("q")
        assert s.wait_exit(30.0) == 0
        assert s.private_modes.get(1049) is False  # the alternate screen is left


STUCK_WORKER_APP = '''
import threading
from pathlib import Path

import termphong
import termphong.tui.app
from termphong.shading.registry import get_shader
from termphong.tui.app import TermphongApp
from termphong.tui.options import ViewerOptions
from termphong.util import hang


class App(TermphongApp):
    CSS_PATH = TermphongApp.CSS_PATH and str(Path(termphong.tui.app.__file__).with_name(
        TermphongApp.CSS_PATH))

    def on_ready(self) -> None:
        self.view.hang_seconds = 0.5
        hang = get_shader("hang")  # as an export would, in a Textual thread worker
        self.run_worker(lambda: termphong.render(self.scene, 8, 6, shader=hang), thread=True)
        self.set_interval(0.05, self.quit_once_stuck)

    def quit_once_stuck(self) -> None:
        watch = hang.Watch(0.5)
        if any(watch.overdue(t) for t in threading.enumerate() if not t.daemon):
            self.lifecycle.stop()  # what q does on a scene without edits


flat = get_shader("flat")
App(termphong.load_scene("seed"), ViewerOptions(models=[flat], shader=flat)).run(headless=True)
print("run() returned")
'''


def test_q_exits_even_with_a_textual_worker_stuck_in_a_plugin(plugins, tmp_path) -> None:
    """Python joins Textual's thread workers at exit: one stuck in a plugin kernel would keep
    the process alive for good once the terminal is restored; the app ends it instead."""
    script = tmp_path / "stuck_worker.py"  # a file: Textual finds an App's CSS beside it
    script.write_text(STUCK_WORKER_APP, encoding="utf-8")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          env=child_env(plugins("tp-hang")), timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "tp-hang: stuck" in done.stdout  # the worker did get stuck
