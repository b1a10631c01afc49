"""The lockstep harness: the stepped master (the twin, its servo at its own rate), the MuJoCo
slave and an impaired link in one process, on one simulated clock, deterministic. The stability
tests and the delay sweep run here; `rcube teleop` runs the same parts over Zenoh.

Per link period (1 ms): the master takes what the link delivers, runs its port and sends its
sample; the slave takes what the link delivers, steps its world and sends its sample back; the
master's servo then runs its ticks of the period with the port's force.
"""

from __future__ import annotations

import json
import math

import numpy as np

from .. import _native
from ..device import Device
from . import metrics
from .slave import LINK, Mapping, Slave

LINK_RATE_HZ = 1000.0


def run(device: Device | None = None, *, hand: str = "push", duration: float = 4.0, stabiliser: str = "tdpa",
        delay: float = 0.0, jitter: float = 0.0, loss: float = 0.0, reorder: bool = False, seed: int = 0,
        world: str | None = None, world_name: str = "<default world>", mapping: Mapping | None = None,
        servo_rate: float = 10000.0,
        drop_slave_after: float | None = None, press: list[tuple[float, float, int]] | None = None,
        reserve: float | None = None, slave_options: dict | None = None) -> dict:
    """Run a teleoperation in lockstep; the summary (`metrics.summarise`) and the samples.

    `press`: (from, to, mask) spans in which the twin's buttons are pressed (a clutch)."""
    dev = device or Device.prototype()
    for name, v in (("duration", duration), ("servo_rate", servo_rate)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} {v}: must be a positive number")
    per = servo_rate / LINK_RATE_HZ
    if abs(per - round(per)) > 1e-9:
        raise ValueError(f"servo_rate {servo_rate}: a whole number of ticks per link period ({LINK_RATE_HZ:g} Hz)")
    per = int(round(per))
    cfg = {"scene": "free", "duration": duration + 10.0, "realtime": None, "servo": {"rate_hz": servo_rate},
           "backend": {"twin": {"hand": hand}}}
    master = _native.Stepper(dev._n, json.dumps(cfg))
    fwd = _native.Link(delay, jitter, loss, reorder, seed)
    back = _native.Link(delay, jitter, loss, reorder, seed + 1)
    timeout = fwd.worst_delay + LINK["timeout_margin"]
    link_cfg = {"stabiliser": stabiliser, "rate_hz": LINK_RATE_HZ, "timeout": timeout}
    if reserve is not None:
        link_cfg["reserve"] = reserve
    port = _native.MasterPort(json.dumps(link_cfg))
    centre = dev.to_world(dev.workspace_center)
    slave = Slave(centre, world=world, mapping=mapping, stabiliser=stabiliser, timeout=timeout, reserve=port.reserve,
                  origin_name=world_name,
                  **(slave_options or {}))
    watchdog = port.watchdog()
    n = int(round(duration * LINK_RATE_HZ))
    rec = master.step(1)
    cols = {k: [] for k in ("t", "force_hand", "x_master", "contact", "joint_contact", "in_contact", "target", "probe",
                            "observed_master", "observed_slave", "dissipated_master", "dissipated_slave",
                            "energy_in_master", "energy_in_slave", "coupling")}
    last_slave_msg = None
    dropped_at = None if drop_slave_after is None else float(drop_slave_after)
    slave_sample = None
    for k in range(n):
        t = k / LINK_RATE_HZ
        mask = 0
        for a, b, m in press or ():
            if a <= t < b:
                mask |= m
        master.press(mask)
        while (m := back.recv(t)) is not None:
            port.receive(m, t)
        force, ms = port.step(t, rec["pos_w"], rec["vel_w"], rec["force_w"], int(rec["buttons"]))
        if force is not None:
            master.set_external(force[0], force[1], watchdog)
        fwd.send(t, ms)
        while (m := fwd.recv(t)) is not None:
            slave.receive(m, t)
        if dropped_at is None or t < dropped_at:
            slave_sample = slave.step(t)
            back.send(t, slave_sample)
            last_slave_msg = t
        rec = master.step(per)
        cols["t"].append(t)
        cols["force_hand"].append(rec["force_w"])
        cols["x_master"].append(rec["pos_w"])
        cols["contact"].append(slave.contact.copy())
        cols["joint_contact"].append(slave.joint_contact.copy())
        cols["in_contact"].append(slave.in_contact())
        cols["target"].append(slave.target.copy())
        cols["probe"].append(slave.probe)
        cols["coupling"].append(slave.force.copy())
        cols["observed_master"].append(ms["observed"])
        cols["dissipated_master"].append(ms["dissipated"])
        cols["energy_in_master"].append(ms["energy_in"])
        ss = slave_sample or {"observed": 0.0, "dissipated": 0.0, "energy_in": 0.0}
        cols["observed_slave"].append(ss["observed"])
        cols["dissipated_slave"].append(ss["dissipated"])
        cols["energy_in_slave"].append(ss["energy_in"])
    s = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    summary = metrics.summarise(s, until=last_slave_msg)
    stats = port.stats()
    summary.update({
        "stabiliser": stabiliser,
        "delay_ms": delay * 1e3, "jitter_ms": jitter * 1e3, "loss": loss, "reorder": reorder, "seed": seed,
        "pose_msgs_sent": fwd.sent, "force_msgs_received": stats["taken"],
        "dropped": {"master": stats["dropped"], "slave": {"stale": slave.counts.stale, "out_of_order": slave.counts.out_of_order,
                                                          "malformed": slave.counts.malformed}},
        "watchdog_trips": master.faults().count("watchdog"),
        "faults": sorted(set(master.faults())),
        "force_zero_after_drop_ms": metrics.force_zero_after(s["t"], s["force_hand"],
                                                             last_slave_msg if dropped_at is not None else None),
    })
    return {"summary": summary, "samples": s}


def max_stable_delay(stabiliser: str, *, hand: str = "push", duration: float = 4.0, jitter_share: float = 0.25,
                     hi: float = 0.2, steps: int = 6, **kw) -> dict:
    """The largest one-way delay (s) at which `stabiliser` stays stable on `hand`'s contact, by
    bisection between 0 and `hi` (jitter a share of the delay); stable at `hi` reports `hi`."""
    def ok(d):
        r = run(hand=hand, duration=duration, stabiliser=stabiliser, delay=d, jitter=jitter_share * d, **kw)
        return r["summary"]["stable"]

    if not ok(0.0):
        return {"stabiliser": stabiliser, "max_stable_delay_ms": 0.0, "stable_at_zero": False}
    if ok(hi):
        return {"stabiliser": stabiliser, "max_stable_delay_ms": hi * 1e3, "stable_at_zero": True, "at_least": True}
    lo_d, hi_d = 0.0, hi
    for _ in range(steps):
        mid = (lo_d + hi_d) / 2
        if ok(mid):
            lo_d = mid
        else:
            hi_d = mid
    return {"stabiliser": stabiliser, "max_stable_delay_ms": lo_d * 1e3, "first_unstable_ms": hi_d * 1e3, "stable_at_zero": True}
