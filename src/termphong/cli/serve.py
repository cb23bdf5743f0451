"""`termphong serve [SCENE]`: the viewer in web browsers. textual-serve starts one viewer process
per browser connection (its own camera, edits and shaders, all on the scene fixed here) and
draws it with xterm.js; the viewer knows it is in a browser (tui/browser.py), so its files
become downloads. A connection over --max-sessions gets a page saying so, and a closed tab
ends its process.
"""

from __future__ import annotations

import argparse
import asyncio
import html
import ipaddress
import re
import shlex
import sys
from typing import Any
from urllib.parse import urlsplit

from termphong.cli.args import ArgumentParser, UsageError, positive
from termphong.util.text import safe_text

DEFAULT_PORT = 8000
DEFAULT_SESSIONS = 8
QUIT_GRACE = 10.0  # seconds a viewer has to leave after its tab closed, before it is killed
HOST = re.compile(r"[A-Za-z0-9.:\[\]-]{1,255}")  # a Host header fit to go into the page
FULL = ("termphong: all {n} viewers of this server are in use (termphong serve "
        "--max-sessions {n}); try again once another tab is closed.")


def serve_parser() -> ArgumentParser:
    p = ArgumentParser(prog="termphong serve",
                       description="Serve the viewer to web browsers (textual-serve): every "
                       "browser tab that opens the URL gets its own viewer on SCENE, drawn "
                       "in half-blocks; e, shift+e and ctrl+s send their files to the "
                       "browser as downloads, and nothing is written on this machine.")
    p.add_argument("scene", nargs="?", help="a scene (.toml), a mesh file or a bundled "
                   "scene's name (default: seed); fixed for every viewer")
    p.add_argument("--host", default="127.0.0.1",
                   help="the address to listen on (default 127.0.0.1: this machine only; "
                   "0.0.0.0 lets anyone who reaches the port in, with a warning)")
    p.add_argument("--port", type=_port, default=DEFAULT_PORT,
                   help=f"the TCP port (default {DEFAULT_PORT})")
    p.add_argument("--max-sessions", type=positive(int), default=DEFAULT_SESSIONS,
                   metavar="N", help="viewers running at once, each a process of its own "
                   f"(default {DEFAULT_SESSIONS}); a tab over N gets a page saying so")
    return p


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, not {text!r}") from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"a port is 1 to 65535, not {port}")
    return port


def is_loopback(host: str) -> bool:
    """Whether `host` is reachable from this machine only (127.0.0.0/8, ::1, localhost)."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:  # a name: it may resolve anywhere
        return False


def viewer_command(scene: str | None) -> str:
    """The shell command textual-serve runs for each tab: this Python's viewer on the scene
    (exec: the process textual-serve waits for and ends is the viewer itself)."""
    argv = [sys.executable, "-m", "termphong", *([scene] if scene else [])]
    return "exec " + shlex.join(argv)


def cmd_serve(argv: list[str]) -> int:
    args = serve_parser().parse_args(argv)
    try:
        from textual_serve.server import Server  # noqa: F401
    except ImportError as exc:
        raise UsageError(f"termphong serve needs textual-serve: pip install textual-serve "
                         f"({exc})") from None
    from termphong.scene import SceneError, load_scene
    from termphong.tui.shaders import mesh_problem

    try:  # checked once here: a bad scene is one line now, not an error in every tab
        scene = load_scene(args.scene) if args.scene else None
    except SceneError as exc:
        raise UsageError(str(exc)) from None
    problem = mesh_problem(scene) if scene is not None else None
    if problem is not None:
        raise UsageError(problem)
    if not is_loopback(args.host):
        print(f"termphong serve: warning: listening on {safe_text(args.host)}: anyone who "
              f"can reach port {args.port} gets a viewer (a process on this machine, up to "
              f"{args.max_sessions} at once); there is no password", file=sys.stderr)
    path = str(scene.path) if scene is not None and scene.path is not None else None
    server = viewer_server(viewer_command(path), args.host, args.port, args.max_sessions,
                           title=html.escape(f"termphong: {scene.path.stem if path else 'seed'}"))
    try:
        server.serve()
    except OSError as exc:
        raise UsageError(f"cannot listen on {args.host}:{args.port}: "
                         f"{exc.strerror or exc}") from None
    return 0


def viewer_server(command: str, host: str, port: int, max_sessions: int,
                  title: str = "termphong") -> Any:
    """textual-serve's Server for `command`, with at most `max_sessions` viewers at once, URLs
    that follow the address the browser used, and no viewer left behind by a closed tab."""
    from aiohttp import web
    from textual_serve.app_service import AppService
    from textual_serve.server import Server, log, to_int

    class ViewerService(AppService):
        async def end(self) -> None:
            """Stop the viewer (textual-serve's quit message), and kill it if it is still
            there QUIT_GRACE later; then reap it."""
            process = self._process

            async def leave() -> None:
                await self.stop()
                if process is not None:  # its output ended: let it exit, not kill it
                    await process.wait()

            # not wait_for: textual-serve's reader swallows a cancel, and leave() would then
            # wait on for a viewer that never exits
            leaving = asyncio.ensure_future(leave())
            await asyncio.wait({leaving}, timeout=QUIT_GRACE)
            if process is not None and process.returncode is None:
                process.kill()  # its output ends: textual-serve's reader and leave() finish
            await asyncio.gather(leaving, return_exceptions=True)

    class ViewerServer(Server):
        def __init__(self) -> None:
            super().__init__(command, host=host, port=port, title=title)
            self.max_sessions = max_sessions
            self.sessions: set[ViewerService] = set()

        def full(self) -> bool:
            return len(self.sessions) >= self.max_sessions

        async def handle_index(self, request: web.Request) -> Any:  # type: ignore[override]
            if self.full():
                text = safe_text(FULL.format(n=self.max_sessions))
                return web.Response(status=503, content_type="text/html",
                                    text=f"<!DOCTYPE html><title>termphong: full</title>"
                                    f"<p style='font: 18px sans-serif'>{text}</p>")
            if HOST.fullmatch(request.host):  # the address the browser used, not 0.0.0.0
                self.public_url = f"{request.scheme}://{request.host}"
            return await super().handle_index(request)

        async def on_startup(self, app: web.Application) -> None:
            self.console.print(f"termphong serve: {title} on http://{host}:{port} (at most "
                               f"{self.max_sessions} viewers; Ctrl+C stops)", highlight=False,
                               markup=False)

        async def on_shutdown(self, app: web.Application) -> None:
            """Ctrl+C: end every viewer and close its tab's socket now (aiohttp would wait
            for the sockets, a heartbeat or more)."""
            services = list(self.sessions)
            for service in services:
                if service._process is not None and service._process.returncode is None:
                    service._process.kill()
            await asyncio.gather(*(service.remote_close() for service in services),
                                 return_exceptions=True)

        async def handle_websocket(self, request: web.Request) -> web.WebSocketResponse:
            origin = request.headers.get("Origin")
            if origin is not None and urlsplit(origin).netloc != request.host:
                # another site's page (DNS rebinding, say) driving a viewer: refused
                raise web.HTTPForbidden(text="termphong serve: cross-origin websocket refused")
            websocket = web.WebSocketResponse(heartbeat=15)
            await websocket.prepare(request)
            if self.full():  # a tab that got its page before the others took every viewer
                await websocket.send_bytes(FULL.format(n=self.max_sessions).encode())
                await websocket.close()
                return websocket
            width = to_int(request.query.get("width", "80"), 80)
            height = to_int(request.query.get("height", "24"), 24)
            service = ViewerService(command, write_bytes=websocket.send_bytes,
                                    write_str=websocket.send_str, close=websocket.close,
                                    download_manager=self.download_manager, debug=self.debug)
            self.sessions.add(service)
            try:
                await service.start(width, height)
                await self._process_messages(websocket, service)
            except asyncio.CancelledError:
                await websocket.close()
            except Exception as error:  # noqa: BLE001 - textual-serve's own handling
                log.exception(error)
            finally:
                await service.end()
                self.sessions.discard(service)
            return websocket

    return ViewerServer()
