"""`rcube bench-service` / `make bench`: the service's figures, measured in one run.

- State latency: from the servo tick that wrote the torque (its stamp) to a Python client's
  callback in another process, at the publish rate (1 kHz), on loopback; and command latency:
  from a client's `servo_cf` put (its stamp) to the first torque the loop wrote with it (the
  service measures it). Both on one host clock.
- The servo loop with the service and three clients connected against the same loop without
  the service: interleaved pairs of runs (without, with, without, with, ...), medians printed
  side by side: late release points, skipped ones, lateness p99.
"""

from __future__ import annotations

import json
import os
import socket
import statistics
import subprocess
import sys
import time

import numpy as np

from . import live
from .device import Device
from .session import Session

LOOP = {"scene": "spring", "hand": "circle", "rate": 10_000.0}
# The clients connect after 0.5 s and stay until 5 s before a run's end.
MIN_SECONDS = 10.0
# The servo on the last CPU; the service's threads (the service keeps Zenoh's off the servo's
# CPU) and the clients on the others. Unpinned, the servo's spinning SCHED_FIFO thread and the
# network share both cores of a small machine, and both suffer (the first latency row shows it).
SERVO_CPU = (os.cpu_count() or 1) - 1 if (os.cpu_count() or 1) >= 2 else None


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def client(name: str, endpoint: str, seconds: float, command: bool, avoid: int | None = None) -> dict:
    """A client's side: latencies of measured_cp (callback time − stamp), and servo_cf at 1 kHz
    if `command`; off CPU `avoid` (the servo's) when given."""
    from .client import Client

    if avoid is not None:
        os.sched_setaffinity(0, os.sched_getaffinity(0) - {avoid})

    lat: list[float] = []
    with Client(name, endpoint, timeout=10.0, sender=f"bench-{command}") as c:
        def on(m):
            s = m["header"]["stamp"]
            lat.append(time.time() - (s["sec"] + s["nanosec"] * 1e-9))

        c.on("measured_cp", on)
        t_end = time.monotonic() + seconds
        nxt = time.monotonic()
        while time.monotonic() < t_end:
            if command:
                c.set_force([0.0, 0.0, 0.2])
            nxt += 1e-3
            time.sleep(max(0.0, nxt - time.monotonic()))
        received = c.received
    a = np.array(lat[100:]) * 1e3
    return {"messages": len(lat), "received": received,
            "latency_ms": {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}}


def _clients(name, ep, seconds, n, pinned: bool):
    code = ("import json, sys; from rcube.bench_service import client; "
            "a = None if sys.argv[5] == '-' else int(sys.argv[5]); "
            "print(json.dumps(client(sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4] == '1', a)))")
    avoid = str(SERVO_CPU) if pinned and SERVO_CPU is not None else "-"
    return [subprocess.Popen([sys.executable, "-c", code, name, ep, str(seconds), "1" if i == 0 else "0", avoid],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(n)]


def _loop(pinned: bool) -> dict:
    return {**LOOP, "cpu": SERVO_CPU} if pinned and SERVO_CPU is not None else dict(LOOP)


def _service(dev: Device, seconds: float, name: str, pinned: bool):
    s = Session(dev, duration=seconds, keep_telemetry=False, **_loop(pinned))
    cfg = s.runtime_config(realtime=True)
    cfg.pop("schedule", None)
    ep = f"tcp/127.0.0.1:{_port()}"
    o = {"name": name, "listen": [ep], "publish_hz": 1000.0, "servo_cpu": SERVO_CPU if pinned else None}
    return live.service(dev, cfg, o), ep


def _loop_figures(summary: dict) -> dict:
    return {"late": summary["deadline_misses"], "skipped": summary["periods_skipped"],
            "lateness_p99_us": summary["period_jitter_p99_us"], "ticks": summary["ticks"]}


def latency(dev: Device, seconds: float = 10.0, pinned: bool = True) -> dict:
    svc, ep = _service(dev, seconds + 15, "bench-latency", pinned)
    try:
        p = _clients("bench-latency", ep, seconds, 1, pinned)[0]
        out, err = p.communicate(timeout=seconds + 60)
        if p.returncode != 0:
            raise RuntimeError(f"the bench client failed: {err}")
        c = json.loads(out)
    finally:
        stopped = svc.stop()
    return {"pinned": pinned, "state": c, "command_latency_ms": stopped["service"]["command_latency_ms"],
            "commands": stopped["service"]["commands_applied"], "loop": _loop_figures(stopped["summary"])}


def loop_pairs(dev: Device, seconds: float = 20.0, pairs: int = 3, clients: int = 3) -> dict:
    """Each run `seconds` long on the same schedule; with the service, its clients connect after
    the first 0.5 s and stay until 2 s before the end (every run's figures cover all its ticks)."""
    without, with_service = [], []
    for i in range(pairs):
        s = Session(dev, duration=seconds, keep_telemetry=False, **_loop(True))
        without.append(_loop_figures(s.run()))
        print(f"bench-service: pair {i + 1}: without {without[-1]}", file=sys.stderr, flush=True)
        svc, ep = _service(dev, seconds, "bench-loop", True)
        try:
            time.sleep(0.5)
            procs = _clients("bench-loop", ep, seconds - 5, clients, True)
            for p in procs:
                p.communicate(timeout=seconds + 60)
            while not svc.finished():
                time.sleep(0.05)
        finally:
            stopped = svc.stop()
        with_service.append(_loop_figures(stopped["summary"]))
        print(f"bench-service: pair {i + 1}: with    {with_service[-1]}", file=sys.stderr, flush=True)
    med = lambda runs, k: statistics.median(r[k] for r in runs)  # noqa: E731
    return {"seconds": seconds, "pairs": pairs, "clients": clients, "without": without, "with": with_service,
            "median": {k: {"without": med(without, k), "with": med(with_service, k)}
                       for k in ("late", "skipped", "lateness_p99_us")}}


def format_results(r: dict) -> str:
    lines = ["service on loopback, servo 10 kHz, publish 1 kHz, a client in another process sending servo_cf at 1 kHz:"]
    for run in r["latency"]:
        lat, cmd = run["state"]["latency_ms"], run["command_latency_ms"]
        where = f"servo pinned to CPU {SERVO_CPU}, the rest off it" if run["pinned"] else "nothing pinned"
        lines += [
            f"  {where}:",
            f"    state: servo tick → Python callback (ms)     p50 {lat['p50']:.3f}   p99 {lat['p99']:.3f}   max {lat['max']:.3f}"
            f"   ({run['state']['messages']} messages)",
            f"    command: servo_cf put → torque written (ms)  p50 {cmd['p50']:.3f}   p99 {cmd['p99']:.3f}   max {cmd['max']:.3f}"
            f"   ({cmd['count']} of {run['commands']} commands timed)",
        ]
    lines += [
        f"servo loop 10 kHz pinned, {r['loop']['seconds']:g} s runs, {r['loop']['pairs']} interleaved pairs "
        f"(with: the service and {r['loop']['clients']} clients, one commanding at 1 kHz), medians:",
        f"  {'':<26}{'without':>12}{'with':>12}",
    ]
    for k, label in (("late", "late release points"), ("skipped", "skipped release points"),
                     ("lateness_p99_us", "lateness p99 (µs)")):
        m = r["loop"]["median"][k]
        lines.append(f"  {label:<26}{m['without']:>12.1f}{m['with']:>12.1f}")
    lines.append("  each run: " + "; ".join(
        f"{a['late']}/{a['skipped']}/{a['lateness_p99_us']:.1f} vs {b['late']}/{b['skipped']}/{b['lateness_p99_us']:.1f}"
        for a, b in zip(r["loop"]["without"], r["loop"]["with"])) + "  (late/skipped/p99 µs, without vs with)")
    return "\n".join(lines)


def run(dev: Device, seconds: float = 20.0, pairs: int = 3) -> dict:
    # Unpinned first: keeping the service off the servo's CPU keeps this process off it from then on.
    runs = ([latency(dev, pinned=False)] if SERVO_CPU is not None else []) + [latency(dev, pinned=True)]
    return {"servo_cpu": SERVO_CPU, "latency": runs, "loop": loop_pairs(dev, seconds, pairs)}
