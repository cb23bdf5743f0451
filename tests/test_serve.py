"""`termphong serve` in a real browser: Debian's Chromium, headless, driven by Playwright (the
system browser: nothing downloads one), against a server started here on 127.0.0.1.

xterm.js draws half-block cells as exact rectangles, so the pixel at the centre of each half cell
of a screenshot must equal ``render()`` at the view's cell size, as in the real-xterm test
(test_xterm.py: exact equality at the half-cell centres). Every tab is its own viewer process,
files arrive as downloads, and nothing is written on the server.
"""

from __future__ import annotations

import dataclasses
import difflib
import io
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import numpy as np
import pytest
from PIL import Image

import termphong
from termphong.cli.serve import FULL, is_loopback, viewer_command

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 900, "height": 600}  # 100x31 cells of 9x19 pixels
CHROME_ROWS = 2  # status bar and footer
PANEL_COLUMNS = 42  # app.tcss: #panel width
MAX_SESSIONS = 2
START = 180.0  # seconds for a viewer's first frame (a cold numba cache compiles kernels)
WAIT = 60.0


def _skip_reason() -> str | None:
    if not os.path.exists(CHROMIUM):
        return f"{CHROMIUM} is missing (apt-get install chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is missing (pip install playwright; no browser download needed)"
    try:
        import textual_serve  # noqa: F401
    except ImportError:
        return "textual-serve is missing (pip install textual-serve)"
    return None


pytestmark = pytest.mark.skipif(_skip_reason() is not None, reason=_skip_reason() or "")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def children(pid: int) -> list[int]:
    """The live child processes of `pid` (from /proc; zombies are reaped, so not counted)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            state, ppid = stat.rsplit(")", 1)[1].split()[:2]
            if int(ppid) == pid and state != "Z":
                found.append(int(entry.name))
    return found


def alive(pid: int) -> bool:
    try:
        return (Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]) != "Z"
    except OSError:
        return False


def wait_for(check: Callable[[], object], timeout: float, what: str, poll=None):
    """`check()`'s first true value within `timeout` seconds; `poll(ms)` waits between tries
    (a page's wait_for_timeout lets Playwright deliver its events)."""
    deadline = time.monotonic() + timeout
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        if poll is not None:
            poll(200)
        else:
            time.sleep(0.2)


@dataclasses.dataclass
class Served:
    url: str
    proc: subprocess.Popen
    cwd: Path
    log: Path


@pytest.fixture(scope="module")
def scene(still_seed):
    return still_seed


@pytest.fixture(scope="module")
def server(scene, tmp_path_factory) -> Iterator[Served]:
    """`termphong serve still.toml` on a free loopback port, run in an empty folder (which must
    stay empty: nothing is written on the server)."""
    path, _ = scene
    cwd = tmp_path_factory.mktemp("server-cwd")
    log = tmp_path_factory.mktemp("server-log") / "serve.log"
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "termphong", "serve", str(path), "--port",
                             str(port), "--max-sessions", str(MAX_SESSIONS)], cwd=cwd,
                            stdout=log.open("w"), stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}/"

    def up() -> bool:
        assert proc.poll() is None, log.read_text()
        try:
            return urllib.request.urlopen(url, timeout=5).status == 200
        except OSError:
            return False

    wait_for(up, WAIT, "the server to answer")
    yield Served(url, proc, cwd, log)
    leftover = children(proc.pid)
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    for pid in leftover:
        os.kill(pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


class Tab:
    """One browser tab on the server: its terminal's cell grid, screenshots of the view, keys,
    and the files the viewer delivered to it."""

    def __init__(self, browser, url: str, tmp: Path) -> None:
        self.context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
        self.page = self.context.new_page()
        self.downloads: list = []
        # textual-serve opens each delivery in a popup; Chromium reports it on the opener
        self.page.on("download", self.downloads.append)
        sockets: list[str] = []
        self.page.on("websocket", lambda ws: sockets.append(ws.url))
        self.page.goto(url)
        self.poll = self.page.wait_for_timeout
        wait_for(lambda: sockets, WAIT, "the page's websocket", self.poll)
        query = parse_qs(urlparse(sockets[0]).query)
        self.cols, self.rows = int(query["width"][0]), int(query["height"][0])
        box = self.page.locator(".xterm-screen").bounding_box()
        self.x, self.y = box["x"], box["y"]
        self.cell = (box["width"] / self.cols, box["height"] / self.rows)
        self.view_rows = self.rows - CHROME_ROWS
        self.tmp = tmp

    def close(self) -> None:
        self.context.close()

    def shot(self) -> np.ndarray:
        return np.asarray(Image.open(io.BytesIO(self.page.screenshot())).convert("RGB"))

    def view(self, shot: np.ndarray, cols: int) -> np.ndarray:
        """The half-block pixels of the view's `cols` columns: each half cell's centre."""
        w, h = self.cell
        rows = self.view_rows
        ys = self.y + np.repeat(np.arange(rows) * h, 2) + np.tile([h / 4, 3 * h / 4], rows)
        xs = self.x + np.arange(cols) * w + w / 2
        return shot[ys.astype(int)][:, xs.astype(int)]

    def shows(self, want: np.ndarray) -> bool:
        """The view's pixels equal `want` (its width in half-block columns)."""
        return bool(np.array_equal(self.view(self.shot(), want.shape[1]), want))

    def wait_shows(self, want: np.ndarray, what: str, timeout: float = WAIT) -> None:
        wait_for(lambda: self.shows(want), timeout, what, self.poll)

    def key(self, key: str) -> None:
        self.page.keyboard.press(key)

    def focus(self) -> None:
        """xterm.js reads keys from its hidden textarea (a click on the page focuses it)."""
        self.page.locator(".xterm-helper-textarea").focus()

    def download(self, count: int, timeout: float = WAIT) -> list[Path]:
        """The first `count` files delivered to this tab, saved on the client's side."""
        wait_for(lambda: len(self.downloads) >= count, timeout, f"{count} downloads",
                 self.poll)
        return [Path(d.path()) for d in self.downloads[:count]]


def picture(scene, cols: int, rows: int, shader: str | None = None) -> np.ndarray:
    image = termphong.render(scene, cols, 2 * rows, shader=shader or scene.shader)
    return termphong.to_rgb8(image, scene.gamma)


@pytest.fixture
def tab(browser, server, tmp_path) -> Iterator[Tab]:
    t = Tab(browser, server.url, tmp_path)
    yield t
    t.close()
    wait_for(lambda: not children(server.proc.pid), WAIT, "the tab's viewer to end")


def test_the_page_shows_the_view_and_a_key_switches_the_shader(tab, scene):
    _, still = scene
    tab.wait_shows(picture(still, tab.cols, tab.view_rows), "the view render() draws", START)
    first = termphong.shaders()[0].name
    assert first != still.shader
    want = picture(still, tab.cols, tab.view_rows, first)
    assert not tab.shows(want)  # the shaders differ on this screen
    tab.focus()
    tab.key("1")
    tab.wait_shows(want, f"the view in {first} after the key 1")


def test_a_mouse_drag_orbits_the_camera(tab, scene):
    from termphong.scene.camera import orbit
    from termphong.tui.app import DRAG_DEGREES

    _, still = scene
    tab.wait_shows(picture(still, tab.cols, tab.view_rows), "the view", START)
    cells = 12
    w, h = tab.cell
    x, y = tab.x + 20.5 * w, tab.y + 10.5 * h
    tab.page.mouse.move(x, y)
    tab.page.mouse.down()
    tab.page.mouse.move(x + cells * w, y, steps=1)  # one move: one Orbit of 12 cells
    tab.page.mouse.up()
    turned = dataclasses.replace(still, camera=orbit(still.camera, -cells * DRAG_DEGREES[0], 0))
    tab.wait_shows(picture(turned, tab.cols, tab.view_rows), "the view orbited by the drag")


def test_the_panel_opens_beside_a_narrower_view(tab, scene):
    _, still = scene
    tab.wait_shows(picture(still, tab.cols, tab.view_rows), "the view", START)
    narrow = picture(still, tab.cols - PANEL_COLUMNS, tab.view_rows)
    tab.focus()
    tab.key("F2")
    tab.wait_shows(narrow, "the view beside the panel")
    panel = tab.view(tab.shot(), tab.cols)[:, tab.cols - PANEL_COLUMNS + 1:]
    assert len(np.unique(panel.reshape(-1, 3), axis=0)) > 1  # the panel's text, not a picture


def test_files_arrive_as_downloads_and_nothing_is_written_on_the_server(tab, scene, server):
    path, still = scene
    before = path.read_bytes()
    tab.wait_shows(picture(still, tab.cols, tab.view_rows), "the view", START)
    tab.focus()
    tab.key("e")
    small, large = tab.download(2)
    for png in (small, large):
        got = np.asarray(Image.open(png).convert("RGB"))
        h, w = got.shape[:2]
        want = termphong.render(still, w, h, shader=still.shader)
        assert np.array_equal(got, termphong.to_rgb8(want, still.gamma))
    assert np.asarray(Image.open(small)).shape[:2] == (2 * tab.view_rows, tab.cols)
    assert Image.open(large).size == (1920, 1080)
    names = [d.suggested_filename for d in tab.downloads[:2]]
    assert names[0].startswith("termphong-") and names[1].endswith("-1920x1080.png")

    tab.key("E")
    (gif,) = tab.download(3)[2:]
    animation = Image.open(gif)
    assert animation.format == "GIF" and animation.n_frames == 60
    assert animation.size == (tab.cols, 2 * tab.view_rows)
    frame = np.asarray(animation.convert("RGB")).astype(int)  # frame 0: the camera as shown
    assert np.abs(frame - picture(still, tab.cols, tab.view_rows)).mean() <= 4.0

    tab.key("1")  # an edit to save: the first shader
    tab.key("Control+s")
    (saved,) = tab.download(4)[3:]
    assert tab.downloads[3].suggested_filename == "still.toml"
    client_copy = tab.tmp / "still.toml"
    shutil.copy(saved, client_copy)
    got = termphong.load_scene(client_copy)
    got.path = still.path
    assert got == dataclasses.replace(still, shader=termphong.shaders()[0].name)
    # the scene's own file, edited as a save over it would be: one line more, the shader's
    diff = [d for d in difflib.ndiff(before.decode().splitlines(),
                                     client_copy.read_text().splitlines()) if d[0] in "+-"]
    assert diff == [f'+ shader = "{termphong.shaders()[0].name}"']

    assert path.read_bytes() == before  # the server's scene file is untouched
    assert list(server.cwd.iterdir()) == []  # no export, no scene written where it runs


def test_two_tabs_are_two_viewers_and_a_closed_tab_ends_its_process(browser, server, scene,
                                                                      tmp_path):
    _, still = scene
    a = Tab(browser, server.url, tmp_path)
    b = Tab(browser, server.url, tmp_path)
    try:
        shown = picture(still, a.cols, a.view_rows)
        a.wait_shows(shown, "the first tab's view", START)
        b.wait_shows(shown, "the second tab's view", START)
        assert len(children(server.proc.pid)) == 2
        # a third tab is over --max-sessions 2: a page that says so, and the server lives on
        with pytest.raises(urllib.error.HTTPError) as full:
            urllib.request.urlopen(server.url, timeout=10)
        assert full.value.code == 503
        assert FULL.format(n=MAX_SESSIONS) in full.value.read().decode()

        first = termphong.shaders()[0].name
        a.focus()
        a.key("1")
        a.wait_shows(picture(still, a.cols, a.view_rows, first), "the first tab in flat")
        assert b.shows(shown)  # the other viewer did not change

        b.close()
        wait_for(lambda: len(children(server.proc.pid)) == 1, WAIT,
                 "the closed tab's viewer to end")
        assert a.shows(picture(still, a.cols, a.view_rows, first))  # the other goes on
    finally:
        a.close()
        b.close()
    wait_for(lambda: not children(server.proc.pid), WAIT, "every viewer to end")
    assert urllib.request.urlopen(server.url, timeout=10).status == 200  # room again


def test_bad_input_is_one_line_and_a_public_address_is_warned_about(tmp_path):
    def serve(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "termphong", "serve", *args],
                              capture_output=True, text=True, timeout=120, cwd=tmp_path)

    for args, needle in [(["no-such-scene"], "no such file"), (["--port", "70000"], "port"),
                         (["--max-sessions", "0"], "positive")]:
        proc = serve(*args)
        assert proc.returncode == 2 and needle in proc.stderr and "Traceback" not in proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    with socket.socket() as taken:  # the port is busy: the warning, then one line, exit 2
        taken.bind(("0.0.0.0", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = serve("--host", "0.0.0.0", "--port", str(port))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert "warning: listening on 0.0.0.0: anyone who can reach port" in lines[0]
    assert lines[-1].startswith(f"termphong: cannot listen on 0.0.0.0:{port}")
    assert "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_loopback_and_the_viewer_command():
    assert all(map(is_loopback, ["127.0.0.1", "127.1.2.3", "::1", "[::1]", "localhost"]))
    assert not any(map(is_loopback, ["0.0.0.0", "192.168.1.5", "::", "example.org"]))
    command = viewer_command("/a b/scène's.toml")
    assert command.startswith("exec ") and "'/a b/scène'\"'\"'s.toml'" in command


def test_ctrl_c_ends_the_server_and_its_viewers(browser, scene, tmp_path):
    path, still = scene
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "termphong", "serve", str(path), "--port",
                             str(port)], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/"

    def up() -> bool:
        try:
            return urllib.request.urlopen(url, timeout=5).status == 200
        except OSError:
            return False

    try:
        wait_for(up, WAIT, "the server to answer")
        t = Tab(browser, url, tmp_path)
        try:
            t.wait_shows(picture(still, t.cols, t.view_rows), "the view", START)
            (viewer,) = children(proc.pid)
            proc.send_signal(signal.SIGINT)
            assert proc.wait(WAIT) == 0
            wait_for(lambda: not alive(viewer), WAIT, "the viewer to end with the server")
        finally:
            t.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
