"""Issue 13, items 8-11: signals end the viewer and `render` cleanly, unsaved edits survive a
lost session, a broken mesh is blamed on its file, and exports are unique and all or nothing.

The viewer runs in a real pty (tests/ptyterm.py) where the terminal's state is what is tested;
everything else runs headless or as a `render` subprocess.
"""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import termphong
from ptyterm import TermSession, spawn
from termphong.renderer.image import save_image
from termphong.tui.recovery import Recovery
from test_app import make_app, run_async, seed, settle
from test_ssh_viewer import (
    START_TIMEOUT,
    require_viewer,
    status_line,
    viewer_argv,
    wait_view,
    warm_kernels,
)

COLS, ROWS = 100, 30
TETRAHEDRON = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
NAN_MESH = "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n"


@pytest.fixture(scope="module")
def viewer():
    require_viewer()
    warm_kernels()


def _viewer(cache: Path, *args: str, scene: Path | str | None = None) -> TermSession:
    argv = viewer_argv(*args) if scene is None else viewer_argv(*args, scene=scene)
    return spawn(argv, COLS, ROWS, env={"COLORTERM": "truecolor", "XDG_CACHE_HOME": str(cache)})


def _edit_in_panel(s: TermSession) -> None:
    """Open the panel and click its "custom" material button: an edit, as a user makes one."""
    s.send_key("f2")
    s.wait_for_text("custom")
    y = next(i for i, line in enumerate(s.screen_text()) if "custom" in line)
    x = s.screen_text()[y].index("custom")
    s.send(f"\x1b[<0;{x + 1};{y + 1}M\x1b[<0;{x + 1};{y + 1}m")  # SGR mouse press, release
    s.wait_for(lambda ss: "edited" in status_line(ss), 20, what="the scene marked edited")


def _recovery_files(cache: Path) -> list[Path]:
    return sorted((cache / "termphong" / "recovery").glob("*.toml"))


# ------------------------------------------------------------------------------------------
# 8. Signals to the viewer.


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT, signal.SIGINT],
                         ids=lambda s: s.name)
def test_a_signal_restores_the_terminal_and_saves_nothing(viewer, tmp_path, sig):
    with _viewer(tmp_path / "cache", "--export-dir", str(tmp_path)) as s:
        wait_view(s, START_TIMEOUT)
        before = s.bytes_received
        s.proc.send_signal(sig)
        assert s.wait_exit(30) == 128 + sig
        after = s.raw_since(before)
        for restore in (b"\x1b[?1049l", b"\x1b[?25h", b"\x1b[?1000l", b"\x1b[?1006l"):
            assert restore in after, after[-300:]
        assert s.terminal_restored(), s.mode_events[-12:]
        assert f"stopped by {signal.Signals(sig).name}".encode() in after
        assert b"Traceback" not in s.raw()
    assert _recovery_files(tmp_path / "cache") == []  # nothing was edited: nothing kept
    assert list(tmp_path.glob("*.toml")) == []  # and nothing saved


def test_a_hangup_keeps_edits_and_the_next_start_restores_them(viewer, tmp_path):
    """The SSH case: the terminal goes away with an edit unsaved. The edit is kept in the
    recovery file (the scene itself untouched); the next start offers it; r restores it and
    ctrl+s then saves it."""
    cache = tmp_path / "cache"
    with _viewer(cache, "--export-dir", str(tmp_path)) as s:
        wait_view(s, START_TIMEOUT)
        _edit_in_panel(s)
        os.close(s.master_fd)  # the terminal hangs up: the kernel sends SIGHUP
        s.master_fd = -1
        assert s.proc.wait(30) == 128 + signal.SIGHUP
    [kept] = _recovery_files(cache)
    kept_copy = tmp_path / "kept.toml"
    kept_copy.write_bytes(kept.read_bytes())
    recovered = termphong.load_scene(kept)
    original = seed()
    assert recovered != original
    assert recovered.objects[0].material != original.objects[0].material  # now custom
    np.testing.assert_allclose(recovered.objects[0].material.resolve().as_array(1.0),
                               original.objects[0].material.resolve().as_array(1.0),
                               atol=1e-7)  # the same colours, spelled out
    recovered.objects[0].material = original.objects[0].material
    assert recovered == original  # that click was the only change

    with _viewer(cache, "--export-dir", str(tmp_path)) as s:
        s.wait_for_text("Unsaved edits", START_TIMEOUT)
        s.send("r")
        s.wait_for(lambda ss: "edited" in status_line(ss), 20, what="the edits restored")
        assert not kept.exists()  # restored: the kept copy is gone
        s.send_key("ctrl+s")
        s.wait_for(lambda ss: (tmp_path / "seed.toml").exists(), 20, what="the saved scene")
        s.send("q")
        assert s.wait_exit(20) == 0
        assert s.terminal_restored()
    assert termphong.load_scene(tmp_path / "seed.toml") == termphong.load_scene(kept_copy)


# The viewer with a render thread that never stops (as one stuck in a plugin would not).
STUCK_VIEWER = textwrap.dedent("""
    import sys, threading
    import termphong.tui.lifecycle as lifecycle
    import termphong.tui.view as view

    lifecycle.SIGNAL_GRACE = 1.0
    view.RenderThread.stop = lambda self: threading.Event().wait()
    from termphong.cli.main import main
    sys.exit(main(sys.argv[1:]))
""")


def test_a_signalled_viewer_that_cannot_finish_is_ended_with_the_terminal_restored(viewer,
                                                                                  tmp_path):
    env = {"COLORTERM": "truecolor", "XDG_CACHE_HOME": str(tmp_path / "cache")}
    with spawn([sys.executable, "-c", STUCK_VIEWER], COLS, ROWS, env=env) as s:
        wait_view(s, START_TIMEOUT)
        s.proc.send_signal(signal.SIGTERM)
        assert s.wait_exit(30) == 128 + signal.SIGTERM
        assert s.terminal_restored(), s.mode_events[-12:]
        assert b"stopped by SIGTERM (forced after 1 s)" in s.raw()


@pytest.mark.parametrize("kind", ["toml", "mesh"])
def test_a_signal_keeps_unsaved_edits_equal_to_the_scene(tmp_path, warm_shaders, kind):
    _keeps_edits(tmp_path, kind)


@run_async
async def _keeps_edits(tmp_path: Path, kind: str) -> None:
    """A scene file, or a mesh opened directly (its recovery file names the mesh)."""
    if kind == "mesh":
        source = tmp_path / "tetra.obj"
        source.write_text(TETRAHEDRON)
    else:
        source = tmp_path / "mine.toml"
        termphong.save_scene(seed(), source)
    before = source.read_bytes()
    scene = termphong.load_scene(source)
    recovery = Recovery.of(scene, tmp_path / "recovery")
    app = make_app(scene, recovery)
    async with app.run_test(size=(64, 20)) as pilot:
        await settle(pilot, app)
        await pilot.press("3")  # phong: the kept scene names the shader in use
        app.scene.objects[0].spin = 12.5
        app.scene.lights[0].position = (1.0, 2.0, 3.0)
        app.scene_edited()
        os.kill(os.getpid(), signal.SIGTERM)
        end = time.monotonic() + 20
        while app.lifecycle.ended_by is None and time.monotonic() < end:
            await pilot.pause(0.02)
    assert app.return_code == 128 + signal.SIGTERM
    assert str(recovery.path) in app.lifecycle.exit_note
    assert source.read_bytes() == before  # nothing saved over the scene
    kept = recovery.load()
    want = termphong.load_scene(source)
    want.objects[0].spin = 12.5
    want.lights[0].position = (1.0, 2.0, 3.0)
    want.shader = "phong"
    assert kept == want and kept.path == source.resolve()


@run_async
async def test_the_start_offers_kept_edits_restore_or_discard(tmp_path, warm_shaders):
    source = tmp_path / "mine.toml"
    termphong.save_scene(seed(), source)
    edited = termphong.load_scene(source)
    edited.objects[1].spin = -7.0
    for choice in ("d", "r"):
        scene = termphong.load_scene(source)
        recovery = Recovery.of(scene, tmp_path / "recovery")
        recovery.keep(edited)
        app = make_app(scene, recovery)
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause(0.1)
            assert type(app.screen).__name__ == "RecoverScreen"
            await pilot.press(choice)
            await pilot.pause(0.1)
            assert not recovery.exists()
            if choice == "r":
                assert app.scene == edited and app.dirty and app.scene.path == source.resolve()
            else:
                assert app.scene == termphong.load_scene(source) and not app.dirty


# ------------------------------------------------------------------------------------------
# 9. Signals to `render --frames`: no temporary file left.

# Runs `termphong render` with Pillow's save held (after writing) until a signal arrives, so
# the signal lands inside an atomic write, when the temporary file exists, every time.
HELD_RENDER = textwrap.dedent("""
    import signal, sys
    from pathlib import Path
    from PIL import Image

    real_save, calls = Image.Image.save, []

    def save(self, fp, *args, **kwargs):
        real_save(self, fp, *args, **kwargs)
        calls.append(1)
        if len(calls) == int(sys.argv[2]):
            Path(sys.argv[1]).write_text("writing")
            signal.pause()

    Image.Image.save = save
    from termphong.cli.main import main
    sys.exit(main(sys.argv[3:]))
""")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
@pytest.mark.parametrize("output", ["frame.png", "turn.gif"])
def test_a_signal_during_render_frames_leaves_no_temporary_file(tmp_path, sig, output,
                                                                warm_shaders):
    out = tmp_path / "out"
    out.mkdir()
    marker = tmp_path / "marker"
    hold_at = 2 if output.endswith(".png") else 1  # the second PNG; the one animation
    proc = subprocess.Popen(
        [sys.executable, "-c", HELD_RENDER, str(marker), str(hold_at), "render", "seed",
         "-o", str(out / output), "--frames", "4", "--size", "32x24"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 120
        while not marker.exists() and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.02)
        assert marker.exists(), proc.communicate()
        assert [p.name for p in out.iterdir() if p.name.endswith(".tmp")]  # mid-write
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 128 + sig, err
    assert f"stopped by {signal.Signals(sig).name}" in err and "Traceback" not in err
    left = sorted(p.name for p in out.iterdir())
    assert left == (["frame_0000.png"] if output.endswith(".png") else []), left
    for name in left:  # what is there is whole
        assert Image.open(out / name).size == (32, 24)


# ------------------------------------------------------------------------------------------
# 10. A broken mesh is the file's fault, not the shaders'.


def test_the_viewer_on_a_broken_mesh_exits_2_before_it_starts(viewer, tmp_path):
    bad = tmp_path / "broken.obj"
    bad.write_text(NAN_MESH)
    scene = tmp_path / "uses-it.toml"
    scene.write_text('[[objects]]\nmesh = "broken.obj"\n')
    for path in (bad, scene):
        with _viewer(tmp_path / "cache", scene=path) as s:
            assert s.wait_exit(START_TIMEOUT) == 2
            text = s.raw().decode("utf-8", "replace")
            assert "broken.obj" in text and "NaN" in text and "shader" not in text, text
            assert not s.entered_alt_screen


@run_async
async def test_a_mesh_broken_while_viewing_is_reported_not_the_shaders(tmp_path,
                                                                       warm_shaders):
    mesh = tmp_path / "tetra.obj"
    mesh.write_text(TETRAHEDRON)
    app = make_app(termphong.load_scene(mesh))
    async with app.run_test(size=(64, 20)) as pilot:
        await settle(pilot, app)
        shader = app.shaders[0]
        mesh.write_text(NAN_MESH + "# edited elsewhere, now broken\n")
        await pilot.press("left")  # any change draws again, from the file as it is now
        end = time.monotonic() + 30

        def shown() -> list:
            # a switch of shader comes with its notice; start-up warnings about plugins that
            # earlier tests in this process broke are not this test's business
            return [n for n in app._notifications if n.title != "shading plugin"]

        while not shown() and time.monotonic() < end:
            await pilot.pause(0.05)
        notices = shown()
        assert [n.title for n in notices] == ["mesh failed"], [n.message for n in notices]
        assert "tetra.obj" in notices[0].message and "NaN" in notices[0].message
        assert app.shaders[0] == shader and app.is_running


# ------------------------------------------------------------------------------------------
# 11. Exports: unique names, all or nothing.


async def _exports_done(pilot, app) -> None:
    await app.workers.wait_for_complete()
    await pilot.pause(0.05)


@run_async
async def test_five_quick_exports_write_five_pairs(tmp_path, warm_shaders):
    """Five presses of `e` while the first export is still being written (each export's
    first file waits until all five have started, as a 1920x1080 export is slow enough to)."""
    started = threading.Barrier(5, timeout=60)

    def slow_disk(image, path, gamma):
        if not path.stem.endswith("-48x27"):
            started.wait()
        return save_image(image, path, gamma)

    app = make_app(export_dir=tmp_path, export_size=(48, 27))
    app.exports.write_image = slow_disk
    async with app.run_test(size=(64, 20)) as pilot:
        await settle(pilot, app)
        await pilot.press(*"eeeee")
        await _exports_done(pilot, app)
        files = sorted(tmp_path.glob("termphong-*.png"))
        assert len(files) == 10, [f.name for f in files]
        large = [f for f in files if f.stem.endswith("-48x27")]
        assert len(large) == 5
        for f in files:
            assert Image.open(f).size == ((48, 27) if f in large else (64, 2 * app.view.size[1]))
        exported = [n.message for n in app._notifications if n.title == "exported"]
        assert len(exported) == 5 and len(set(exported)) == 5


@run_async
async def test_a_disk_full_between_the_two_files_leaves_neither(tmp_path, warm_shaders):
    calls = []

    def fills_up(image, path, gamma):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return save_image(image, path, gamma)

    app = make_app(export_dir=tmp_path, export_size=(48, 27))
    app.exports.write_image = fills_up
    async with app.run_test(size=(64, 20)) as pilot:
        await settle(pilot, app)
        await pilot.press("e")
        await _exports_done(pilot, app)
        assert len(calls) == 2 and calls[0].exists() is False
        assert list(tmp_path.iterdir()) == []
        [notice] = list(app._notifications)
        assert "export failed" in notice.message and "No space left" in notice.message
