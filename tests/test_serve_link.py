"""The browser's receipt paces a served viewer (tui/browser.InFlight): past the limit of screen
writes xterm.js has not answered, the link meter holds frames, as an SSH link's waiting writes
do; a front end that never answers is never held. A fake clock: no browser, no timing."""

from __future__ import annotations

from termphong.terminal.link import LinkMeter
from termphong.tui.browser import InFlight, fps, served


def test_unanswered_writes_hold_frames_until_the_browser_answers():
    meter = LinkMeter(30.0, clock=lambda: 100.0)
    flight = InFlight(meter, limit=2)
    for _ in range(5):  # no answer yet: this front end may never answer, so nothing is held
        flight.sent()
    assert meter.ready() and meter.pending == 0
    for _ in range(3):  # xterm.js answers: 2 left in flight
        flight.answered()
    assert meter.ready()
    flight.sent()  # 3 in flight, past the limit: frames wait
    assert not meter.ready() and meter.pending == 1
    assert "link behind" in meter.status()
    flight.sent()  # still one held character, not one per write
    assert meter.pending == 1
    flight.answered()
    assert not meter.ready()  # 3 in flight: still past the limit
    flight.answered()
    assert meter.ready() and meter.pending == 0


def test_a_browser_is_told_by_the_driver_textual_serve_names():
    assert served({"TEXTUAL_DRIVER": "textual.drivers.web_driver:WebDriver"})
    assert not served({}) and not served({"TEXTUAL_DRIVER": "x.linux_driver:LinuxDriver"})
    assert fps(None) == (30.0, "30 fps cap: browser")
    assert fps(12) == (12.0, "12 fps cap: --fps")


def test_a_viewer_that_ignores_the_closed_tab_is_killed(tmp_path):
    """textual-serve asks a viewer to quit when its tab closes; one that never does (here a
    `sleep` that reads nothing) is killed QUIT_GRACE later and reaped: no process is left.
    A websocket from another site's page is refused before any process starts."""
    import asyncio
    import subprocess
    import sys

    import pytest

    pytest.importorskip("textual_serve")
    import aiohttp

    from test_serve import alive, children, free_port, wait_for

    port = free_port()
    code = ("from termphong.cli.serve import viewer_server; "
            f"viewer_server('exec sleep 600', '127.0.0.1', {port}, 2).serve()")
    server = subprocess.Popen([sys.executable, "-c", code], cwd=tmp_path,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    async def open_and_close() -> int:
        async with aiohttp.ClientSession() as session:
            for _ in range(300):  # the server starting
                try:
                    ws = await session.ws_connect(f"http://127.0.0.1:{port}/ws")
                    break
                except aiohttp.ClientError:
                    await asyncio.sleep(0.1)
            else:
                raise AssertionError("the server did not start")
            # another site's page may not drive a viewer (DNS rebinding): no process started
            with pytest.raises(aiohttp.WSServerHandshakeError) as refused:
                await session.ws_connect(f"http://127.0.0.1:{port}/ws",
                                         origin="http://evil.example")
            assert refused.value.status == 403
            (pid,) = await asyncio.to_thread(
                wait_for, lambda: children(server.pid), 30, "the viewer process")
            await ws.close()
            return pid

    try:
        pid = asyncio.run(open_and_close())
        wait_for(lambda: not alive(pid), 60, "the ignoring viewer to be killed")
        assert children(server.pid) == []
    finally:
        server.kill()
        server.wait()
