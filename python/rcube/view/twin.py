"""`rcube view --twin`: a live session on the digital twin, served in this process exactly as
`rcube serve` serves it (the page's controls then go through the service's commands and lease,
as a remote page's would), on a free loopback port."""

from __future__ import annotations

import os
import socket

from ..device import Device


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(dev: Device, scene: str | None = None, hand: str | None = None, rate: float = 10_000.0,
          duration: float | None = None, publish_hz: float = 1000.0, fifo: bool = True, safety: dict | None = None):
    """(service, name, endpoint): the twin's service, to be stopped with `service.stop()`."""
    from .. import live
    from ..session import Session

    kw = {"keep_telemetry": False, "fifo": fifo, "rate": rate, "safety": safety}
    if scene:
        kw["scene"] = scene
    # (0 is refused by the session, not taken as "not given".)
    s = Session(dev, hand=hand or "free", duration=2e8 / rate if duration is None else duration, **kw)
    cfg = s.runtime_config(realtime=True)
    cfg.pop("schedule", None)
    name = f"view-{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    opts = {"name": name, "listen": [endpoint], "connect": [], "publish_hz": publish_hz, "allow_remote": False,
            "telemetry": False, "start_disabled": False, "servo_cpu": None, "zenoh_config": None}
    svc = live.service(dev, cfg, opts)
    return svc, name, endpoint
