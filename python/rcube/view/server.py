"""The page's web server: viser, whose client ships inside its wheel, so the page makes no request
beyond the server it came from. It serves on 127.0.0.1 unless asked otherwise."""

from __future__ import annotations

import contextlib
import io
import ipaddress
import sys
import webbrowser

LOOPBACK = "127.0.0.1"


def _viser():
    try:
        import viser
    except ImportError as e:  # pragma: no cover - installed by make
        raise ImportError("the 3D view needs viser: pip install 'rcube[view]'") from e
    return viser


def check_host(host: str, allow_remote: bool) -> None:
    """A host that is not loopback only when asked: the page has the device's controls."""
    try:
        loopback = host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError as e:
        raise ValueError(f"--host {host!r}: not an IP address") from e
    if not loopback and not allow_remote:
        raise ValueError(f"--host {host}: the page has the device's controls; serve it beyond loopback "
                         f"only with --allow-remote")


def start(title: str, host: str = LOOPBACK, port: int = 0, allow_remote: bool = False):
    """A viser server with rcube's look: z up, no share button (it would reach the internet)."""
    check_host(host, allow_remote)
    if not 0 <= port <= 65535:
        raise ValueError(f"--port {port}: must be 0 (any free port) to 65535")
    viser = _viser()
    # viser prints a banner on stdout whatever `verbose` says: keep stdout for our own output.
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host=host, port=port, label=title, verbose=False)
    if port and server.get_port() != port:
        # viser moves to the next free port silently: a user who named one must know.
        print(f"rcube view: port {port} is busy, serving on {server.get_port()}", file=sys.stderr)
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
