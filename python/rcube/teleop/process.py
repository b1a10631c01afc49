"""The slave as its own process on Zenoh (`rcube slave mujoco`): it listens on an endpoint (the
master's service connects to it), takes `rcube/<name>/teleop/master`, steps its world in real
time at the world's rate, and puts `teleop/slave` (under the service's lease, as any
commander), `teleop/contact` and, at 100 Hz, `teleop/slave_state`. The link's impairment is
applied here, both ways, with the seeded link of the lockstep harness: what arrives from the
master waits in it before the slave sees it, what the slave sends waits in it before it goes.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from collections import deque

import numpy as np

from .. import _native
from ..client import _stamp, decode, encode, zenoh_config
from ..extras import require
from ..live import SERVICE
from .record import stamp_of, vec
from .slave import Slave

STATE_HZ = 100.0


class Latency:
    """One-way latencies (s), kept for their quantiles."""

    def __init__(self):
        self.values: list[float] = []

    def add(self, x: float) -> None:
        self.values.append(x)

    def p(self, q: float) -> float | None:
        return float(np.quantile(self.values, q) * 1e3) if self.values else None


def run_slave(slave: Slave, *, name: str, listen: str, connect: list[str] | None = None, duration: float = 10.0,
              delay: float = 0.0, jitter: float = 0.0, loss: float = 0.0, reorder: bool = False, seed: int = 0,
              drop_after: float | None = None, wait_first: float = 30.0, stop: threading.Event | None = None,
              ready=None, principal: str | None = None, config: str | None = None) -> dict:
    """Run `slave` on Zenoh until `duration` (s) after the master's first sample, or `stop`;
    it falls silent `drop_after` s after that first sample; `principal` and `config`: it answers as
    an authenticated sender (a master run with `--senders authenticated`, docs/SERVICE.md).
    Returns the slave's last state with the link's figures."""
    zenoh = require("zenoh", "the teleoperation slave")
    if principal is not None:
        _native.check_principal(principal)
    stop = stop or threading.Event()
    try:
        s = zenoh.open(zenoh_config(connect or [], listen=[listen], base=config))
    except zenoh.ZError as e:
        raise OSError(f"the slave's Zenoh session on {listen}: {e}") from None
    sender = principal or f"slave-{os.getpid()}"
    attach = f"sender={sender}".encode()
    key = f"rcube/{name}/"
    slave_key = key + "teleop/slave" if principal is None else \
        SERVICE["principal_key"].format(name=name, principal=principal, suffix="teleop/slave")
    inbox: deque = deque()
    arrived = threading.Event()

    def on_master(sample):
        inbox.append((time.time(), sample.payload.to_bytes()))
        arrived.set()

    sub = s.declare_subscriber(key + "teleop/master", on_master)
    pub_slave = s.declare_publisher(slave_key, express=True)
    pub_contact = s.declare_publisher(key + "teleop/contact")
    pub_state = s.declare_publisher(key + "teleop/slave_state")
    fwd = _native.Link(delay, jitter, loss, reorder, seed)
    back = _native.Link(delay, jitter, loss, reorder, seed + 1)
    transport, impaired = Latency(), Latency()
    if ready is not None:
        ready()
    t_first = None
    deadline = time.monotonic() + wait_first
    while not arrived.wait(0.05):
        if stop.is_set() or time.monotonic() > deadline:
            sub.undeclare()
            s.close()
            raise OSError(f"no master sample on rcube/{name}/teleop/master within {wait_first} s: "
                          "is `rcube serve --teleop` running?")
    period = slave.dt
    nxt = time.monotonic()
    last_sent = None
    sent = 0
    state_every = max(1, int(round(1.0 / (STATE_HZ * period))))
    err2, n_err = 0.0, 0
    malformed = 0
    k = 0
    while not stop.is_set():
        now = time.time()
        if t_first is None:
            t_first = now
        if now - t_first >= duration:
            break
        while inbox:
            t_rx, payload = inbox.popleft()
            try:
                m = decode("teleop/master", payload)
            except ValueError:
                malformed += 1
                continue
            stamp = stamp_of(m)
            transport.add(t_rx - stamp)
            msg = {"seq": m["seq"], "stamp": stamp, "position": vec(m["position"]), "velocity": vec(m["velocity"]),
                   "wave": vec(m["wave"]), "energy_in": m["energy_in"], "buttons": m["buttons"]}
            fwd.send(t_rx, msg)
        while (msg := fwd.recv(now)) is not None:
            if slave.receive(msg, now) is None:
                impaired.add(now - msg["stamp"])
        out = slave.step(now)
        silent = drop_after is not None and now - t_first >= drop_after
        if not silent:
            back.send(now, out)
        while (o := back.recv(now)) is not None:
            if silent:
                continue
            body = {"header": {"stamp": _stamp(o["stamp"]), "frame_id": "world"}, "seq": o["seq"],
                    "force": dict(zip("xyz", o["force"])), "wave": dict(zip("xyz", o["wave"])),
                    "energy_in": o["energy_in"], "energy_out": o["energy_out"], "dissipated": o["dissipated"],
                    "observed": o["observed"], "contact": dict(zip("xyz", o["contact"])), "clutched": o["clutched"]}
            pub_slave.put(encode("rcube_msgs/msg/TeleopSlave", body), attachment=attach)
            last_sent = time.time()
            sent += 1
        if not silent:
            c = {"header": {"stamp": _stamp(now), "frame_id": "slave"},
                 "wrench": {"force": dict(zip("xyz", slave.contact.tolist())), "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}
            pub_contact.put(encode("geometry_msgs/msg/WrenchStamped", c))
        if not slave.in_contact():
            e = slave.target - slave.probe
            err2 += float(e @ e)
            n_err += 1
        k += 1
        if not silent and k % state_every == 0:
            pub_state.put(json.dumps(_state(slave, transport, impaired, sent, last_sent, err2, n_err, malformed)))
        nxt += period
        wait = nxt - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        elif wait < -0.05:
            nxt = time.monotonic()
    final = _state(slave, transport, impaired, sent, last_sent, err2, n_err, malformed)
    final["final"] = True
    final["steps_late"] = None
    if drop_after is None:
        pub_state.put(json.dumps(final))
    time.sleep(0.05)
    sub.undeclare()
    s.close()
    return final


def _state(slave, transport, impaired, sent, last_sent, err2, n_err, malformed) -> dict:
    st = slave.state()
    st["counts"]["malformed"] += malformed
    st.update({
        "wall_time": time.time(),
        "sent": sent,
        "last_sent": last_sent,
        "latency_ms": {"p50": transport.p(0.5), "p99": transport.p(0.99), "max": transport.p(1.0),
                       "count": len(transport.values)},
        "latency_with_impairment_ms": {"p50": impaired.p(0.5), "p99": impaired.p(0.99), "max": impaired.p(1.0)},
        "tracking_error_rms_mm": math.sqrt(err2 / n_err) * 1e3 if n_err else None,
    })
    return st
