"""`rcube bench-teleop` / `make bench`: the teleoperation link's figures, measured in one run.

- Transport latency at 1 kHz, one way, on one host clock: the service's `teleop/master`
  samples (stamped when taken) to a peer's callback in another process, and that peer's
  `teleop/slave` samples (stamped when put) to the service's callback (the service measures
  it). The servo runs at 10 kHz on the last CPU, the rest off it, as `bench-service` does.
- A whole `rcube teleop` over Zenoh (twin, MuJoCo slave, recorder: three processes), its
  latencies as the slave saw them, with and without an impairment.
- The largest delay each stabiliser stays stable at on a stiff contact (the lockstep harness,
  by bisection): the table in docs/TELEOP.md.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

from . import _native, live
from .bench_service import SERVO_CPU, _port
from .device import Device
from .extras import require
from .session import Session

MIN_SECONDS = 5.0


def peer(name: str, endpoint: str, seconds: float, avoid: int | None) -> dict:
    """The bench's peer: times `teleop/master` (callback − stamp) and puts `teleop/slave` at 1 kHz."""
    zenoh = require("zenoh", "the teleoperation bench")
    from .client import _stamp, encode, zenoh_config

    if avoid is not None:
        os.sched_setaffinity(0, os.sched_getaffinity(0) - {avoid})
    lat: list[float] = []
    with zenoh.open(zenoh_config(endpoint)) as s:
        def on(sample):
            m = _native.cdr_decode("rcube_msgs/msg/TeleopMaster", sample.payload.to_bytes())
            st = m["header"]["stamp"]
            lat.append(time.time() - (st["sec"] + st["nanosec"] * 1e-9))

        sub = s.declare_subscriber(f"rcube/{name}/teleop/master", on)
        pub = s.declare_publisher(f"rcube/{name}/teleop/slave", express=True)
        zero = {"x": 0.0, "y": 0.0, "z": 0.0}
        t_end = time.monotonic() + seconds
        nxt = time.monotonic()
        k = 0
        while time.monotonic() < t_end:
            k += 1
            body = {"header": {"stamp": _stamp(), "frame_id": "world"}, "seq": k, "force": zero, "wave": zero,
                    "energy_in": 0.0, "energy_out": 0.0, "dissipated": 0.0, "observed": 0.0, "contact": zero,
                    "clutched": False}
            pub.put(encode("rcube_msgs/msg/TeleopSlave", body), attachment=b"sender=bench-peer")
            nxt += 1e-3
            time.sleep(max(0.0, nxt - time.monotonic()))
        sub.undeclare()
    a = np.array(lat[200:]) * 1e3
    return {"messages": len(lat), "sent": k,
            "latency_ms": {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}}


def transport(dev: Device, seconds: float) -> dict:
    s = Session(dev, scene="free", hand="hold", rate=10_000.0, duration=seconds + 15, keep_telemetry=False,
                **({"cpu": SERVO_CPU} if SERVO_CPU is not None else {}))
    cfg = s.runtime_config(realtime=True)
    cfg.pop("schedule", None)
    ep = f"tcp/127.0.0.1:{_port()}"
    o = {"name": "bench-teleop", "listen": [ep], "publish_hz": 100.0, "servo_cpu": SERVO_CPU, "teleop": {"stabiliser": "tdpa"}}
    svc = live.service(dev, cfg, o)
    try:
        code = ("import json, sys; from rcube.bench_teleop import peer; a = None if sys.argv[3] == '-' else int(sys.argv[3]); "
                "print(json.dumps(peer('bench-teleop', sys.argv[1], float(sys.argv[2]), a)))")
        avoid = "-" if SERVO_CPU is None else str(SERVO_CPU)
        p = subprocess.run([sys.executable, "-c", code, ep, str(seconds), avoid], capture_output=True, text=True,
                           timeout=seconds + 60)
        if p.returncode != 0:
            raise RuntimeError(f"the bench peer failed: {p.stderr}")
        r = json.loads(p.stdout)
        tel = svc.stats()["teleop"]
    finally:
        svc.stop()
    return {"master_to_slave": r, "slave_to_master_ms": tel["latency_ms"], "taken": tel["taken"]}


def whole(seconds: float, delay_ms: float, jitter_ms: float) -> dict:
    p = subprocess.run([sys.executable, "-m", "rcube", "teleop", "--hand", "push", "--duration", str(seconds),
                        "--delay-ms", str(delay_ms), "--jitter-ms", str(jitter_ms), "--json"],
                       capture_output=True, text=True, timeout=seconds + 120)
    if p.returncode != 0:
        raise RuntimeError(f"rcube teleop failed: {p.stderr}")
    s = json.loads(p.stdout)
    keep = ("latency_p50_ms", "latency_p99_ms", "latency_p99_ms_with_impairment", "force_latency_p99_ms", "stable",
            "watchdog_trips", "max_contact_force_n", "pose_msgs_sent", "force_msgs_received")
    return {"delay_ms": delay_ms, "jitter_ms": jitter_ms, **{k: s[k] for k in keep}}


def sweep() -> list[dict]:
    from .teleop import lockstep

    return [lockstep.max_stable_delay(s, hand="push:hold=3", duration=5.0, hi=0.2, steps=7) for s in ("none", "tdpa", "wave")]


def run(dev: Device, seconds: float = 10.0) -> dict:
    return {"servo_cpu": SERVO_CPU, "transport": transport(dev, seconds),
            "whole": [whole(5.0, 0.0, 0.0), whole(5.0, 20.0, 5.0)], "sweep": sweep()}


def format_results(r: dict) -> str:
    t = r["transport"]
    m, s = t["master_to_slave"]["latency_ms"], t["slave_to_master_ms"]
    lines = [f"teleoperation link at 1 kHz on loopback, servo 10 kHz on CPU {r['servo_cpu']}, the rest off it; one way:",
             f"  teleop/master → a peer's callback (ms)     p50 {m['p50']:.3f}   p99 {m['p99']:.3f}   max {m['max']:.3f}"
             f"   ({t['master_to_slave']['messages']} samples)",
             f"  teleop/slave → the service's callback (ms) p50 {s['p50']:.3f}   p99 {s['p99']:.3f}   max {s['max']:.3f}"
             f"   ({t['taken']} samples)",
             "rcube teleop (twin + MuJoCo slave + recorder, three processes; the servo pinned, the rest off it), push, 5 s:"]
    def ms(x):
        return "n/a" if x is None else f"{x:.3f}"

    for w in r["whole"]:
        lines.append(f"  delay {w['delay_ms']:g} ms, jitter {w['jitter_ms']:g} ms: pose latency p50 {ms(w['latency_p50_ms'])} "
                     f"p99 {ms(w['latency_p99_ms'])} ms (with the impairment p99 {ms(w['latency_p99_ms_with_impairment'])}), "
                     f"force latency p99 {ms(w['force_latency_p99_ms'])} ms, stable {w['stable']}, "
                     f"watchdog trips {w['watchdog_trips']}")
    lines.append("largest one-way delay stable on a stiff contact (push held 3 s on the table; jitter a quarter of the delay; "
                 "lockstep, bisection to 200 ms):")
    for x in r["sweep"]:
        if not x["stable_at_zero"]:
            lines.append(f"  {x['stabiliser']:<6} unstable even without delay")
        elif x.get("at_least"):
            lines.append(f"  {x['stabiliser']:<6} ≥ {x['max_stable_delay_ms']:.0f} ms (stable at the bound)")
        else:
            lines.append(f"  {x['stabiliser']:<6} {x['max_stable_delay_ms']:.1f} ms "
                         f"(unstable at {x['first_unstable_ms']:.1f} ms)")
    return "\n".join(lines)
