"""The page's web server: viser, whose client ships inside its wheel, so the page makes no request
beyond the server it came from. It serves on 127.0.0.1 unless asked otherwise.

The page has the device's controls, and any web page the user has open could try to reach it:
a browser lets a page of another site open a websocket to 127.0.0.1. So every request must name
a loopback host (`Host:`, against DNS rebinding; any host with --allow-remote), and a websocket
must come from the page itself (`Origin:` equal to `Host:`); others get 403. No other site may
frame the page either (its clicks would land on Enable or Scene): every response says
`X-Frame-Options: DENY` and `Content-Security-Policy: frame-ancestors 'none'`."""

from __future__ import annotations

import contextlib
import io
import ipaddress
import sys
import threading
import webbrowser
from urllib.parse import urlsplit

from ..extras import require

LOOPBACK = "127.0.0.1"
#: What every response carries: no site may put the page in a frame.
FRAME_HEADERS = (("X-Frame-Options", "DENY"), ("Content-Security-Policy", "frame-ancestors 'none'"))


def _viser():
    return require("viser", "the 3D view")


def check_host(host: str, allow_remote: bool) -> None:
    """A host that is not loopback only when asked: the page has the device's controls."""
    try:
        loopback = host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError as e:
        raise ValueError(f"--host {host!r}: not an IP address") from e
    if not loopback and not allow_remote:
        raise ValueError(f"--host {host}: the page has the device's controls; serve it beyond loopback "
                         f"only with --allow-remote")


# Ports served with --allow-remote (any Host: then); the others take loopback hosts only.
_REMOTE_PORTS: set[int] = set()
_GUARD = threading.Lock()
_GUARDED = False


def _loopback_host(host: str) -> bool:
    h = urlsplit(f"//{host}").hostname or ""
    if h == "localhost":
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def allowed(host: str | None, origin: str | None, websocket: bool, remote: bool) -> bool:
    """Whether a request with these headers may have the page or its websocket."""
    if not host or not (remote or _loopback_host(host)):
        return False
    if websocket:
        # A browser always sends Origin on a websocket: it must be the page's own.
        return origin is not None and urlsplit(origin).netloc.lower() == host.lower()
    return True


def _guard_websockets() -> None:
    """Wrap the websockets server viser starts with the check of `allowed` (once a process)."""
    global _GUARDED
    with _GUARD:
        if _GUARDED:
            return
        import websockets.asyncio.server as ws

        serve = ws.serve

        def guarded_serve(handler, *args, process_request=None, **kwargs):
            def check(connection, request):
                port = connection.local_address[1]
                h = request.headers
                # One Host and at most one Origin: anything else is not a browser's request.
                hosts, origins = h.get_all("Host"), h.get_all("Origin")
                ok = len(hosts) == 1 and len(origins) <= 1 and allowed(
                    hosts[0], origins[0] if origins else None, h.get("Upgrade", "").lower() == "websocket",
                    port in _REMOTE_PORTS)
                response = (connection.respond(403, "rcube view: not from this page\n") if not ok
                            else process_request(connection, request) if process_request else None)
                if response is not None:
                    for k, v in FRAME_HEADERS:
                        response.headers[k] = v
                return response

            return serve(handler, *args, process_request=check, **kwargs)

        ws.serve = guarded_serve
        _GUARDED = True


def start(title: str, host: str = LOOPBACK, port: int = 0, allow_remote: bool = False):
    """A viser server with rcube's look: z up, no share button (it would reach the internet)."""
    check_host(host, allow_remote)
    if not 0 <= port <= 65535:
        raise ValueError(f"--port {port}: must be 0 (any free port) to 65535")
    viser = _viser()
    _guard_websockets()
    # viser prints a banner on stdout whatever `verbose` says: keep stdout for our own output.
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host=host, port=port, label=title, verbose=False)
    if port and server.get_port() != port:
        # viser moves to the next free port silently: a user who named one must know.
        print(f"rcube view: port {port} is busy, serving on {server.get_port()}", file=sys.stderr)
    if allow_remote:
        _REMOTE_PORTS.add(server.get_port())
        print(f"rcube view: warning: serving on {host}: anyone who can reach it has the device's controls "
              f"(no login, no TLS)", file=sys.stderr)
    server.scene.set_up_direction("+z")
    # No shadows: they double what a software-rendered browser draws a frame, for little here.
    server.scene.configure_default_lights(enabled=True, cast_shadow=False)
    server.gui.configure_theme(show_share_button=False, control_width="medium", dark_mode=False)
    return server


def url(server) -> str:
    host = server.get_host()
    host = LOOPBACK if host in ("0.0.0.0", "") else host
    return f"http://{host}:{server.get_port()}/"


def open_browser(server) -> None:
    with contextlib.suppress(Exception):
        webbrowser.open(url(server))


def stop(server) -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()
