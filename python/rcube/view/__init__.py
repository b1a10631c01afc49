"""The 3D views in the browser (viser): `LiveView` on a running service, `StaticView` of a device
file, `ReplayView` of a recording; `serve_page` runs one until interrupted (`rcube view`,
`rcube replay --view`). docs/VIEW.md."""

from __future__ import annotations

import signal
import sys
import threading

from . import server as pages
from . import twin  # noqa: F401  (rcube view --twin)
from .live import LiveView
from .replay import ReplayView
from .static import StaticView

__all__ = ["LiveView", "ReplayView", "StaticView", "pages", "serve_page"]


def serve_page(server, what: str, open_browser: bool, until=None) -> None:
    """Print the page's address, open it if asked, and wait for Ctrl-C, SIGTERM or `until()`."""
    print(f"rcube view: {what} at {pages.url(server)}", file=sys.stderr, flush=True)
    if open_browser:
        pages.open_browser(server)
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: done.set())
    while not done.wait(0.1):
        if until is not None and until():
            break
