"""`rcube teleop`: the service and the slave, each in its own process on Zenoh over loopback, a
recorder subscribed to both, and one summary from what they sent. The recorder listens first,
then the slave (connected to the recorder), then the service, connected to both (so the slave
is there before the hand moves): each process has a direct link to the two others, as Zenoh's
peers do not forward for each other."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..client import zenoh_config
from ..extras import require
from . import metrics
from .record import Recorder, read, stamp_of, vec
from .slave import LINK

# The master publishes its generic state slowly during a teleoperation: the link has its own
# 1 kHz channel, and the host's two cores are shared by three processes.
PUBLISH_HZ = 100.0
# The servo on the last CPU (the service keeps its Zenoh threads off it), the slave and the
# recorder on the others: unpinned, the servo's SCHED_FIFO thread starves the slave now and then
# (its 1 kHz loop late by 15 ms and more, on two cores).
SERVO_CPU = (os.cpu_count() or 1) - 1 if (os.cpu_count() or 1) >= 2 else None


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _last_json(text: str) -> dict:
    """The JSON object a command printed last on its stdout."""
    start = text.rfind("\n{")
    start = 0 if start < 0 else start + 1
    return json.loads(text[start:])


class Interrupted(Exception):
    """A signal (Ctrl-C, SIGTERM, SIGHUP) asked `rcube teleop` to stop before its end."""


def _interrupt(signum, _frame):
    raise Interrupted(signal.Signals(signum).name)


def run(*, device_file: str | None, hand: str, duration: float, stabiliser: str, imp: dict, drop_slave_after: float | None,
        record: str | None, scene: str | None, scale: float, offset, clutch_button: int, rate: float | None) -> dict:
    zenoh = require("zenoh", "rcube teleop")
    py = [sys.executable, "-m", "rcube"]
    dev_opt = ["--device", device_file] if device_file else []
    ep_slave = f"tcp/127.0.0.1:{free_port()}"
    ep_rec = f"tcp/127.0.0.1:{free_port()}"
    ep_master = f"tcp/127.0.0.1:{free_port()}"
    name = f"teleop-{os.getpid()}"
    timeout = imp["delay"] + imp["jitter"] + LINK["timeout_margin"]
    link = ["--delay-ms", repr(imp["delay"] * 1e3), "--jitter-ms", repr(imp["jitter"] * 1e3), "--loss", repr(imp["loss"]),
            "--seed", str(imp["seed"]), "--stabiliser", stabiliser, "--scale", repr(scale), "--clutch-button", str(clutch_button)]
    if imp["reorder"]:
        link.append("--reorder")
    if offset is not None:
        link += ["--offset", *map(repr, offset)]
    slave_cmd = py + ["slave", "mujoco", *dev_opt, "--name", name, "--listen", ep_slave, "--connect", ep_rec,
                      "--duration", repr(duration),
                      "--json", *link] + (["--scene", scene] if scene else [])
    if drop_slave_after is not None:
        slave_cmd += ["--drop-after", repr(drop_slave_after)]
    serve_cmd = py + ["serve", *dev_opt, "--name", name, "--listen", ep_master, "--connect", ep_slave, "--connect", ep_rec,
                      "--teleop", stabiliser,
                      "--teleop-timeout-ms", repr(timeout * 1e3), "--hand", hand, "--duration", repr(duration + 30.0),
                      "--publish-hz", repr(PUBLISH_HZ), "--json"] + ([] if rate is None else ["--rate", repr(rate)])
    if SERVO_CPU is not None:
        serve_cmd += ["--cpu", str(SERVO_CPU)]
        os.sched_setaffinity(0, os.sched_getaffinity(0) - {SERVO_CPU})
    path = record or os.path.join(tempfile.mkdtemp(prefix="rcube-teleop-"), "teleop.mcap")
    err_slave = tempfile.TemporaryFile()
    err_serve = tempfile.TemporaryFile()
    serve = None
    rec = None
    slave = None
    zs = zenoh.open(zenoh_config([], listen=[ep_rec]))
    # A signal stops the run through the `finally` below (the service then stops as on its own
    # Ctrl-C: the force ramped out, the device disabled), never by leaving the processes behind.
    before = {s: signal.signal(s, _interrupt) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        meta = {"device_file": device_file or "prototype", "hand": hand, "duration_s": duration, "stabiliser": stabiliser,
                "impairment": imp, "drop_slave_after_s": drop_slave_after, "scene": scene or "default", "scale": scale,
                "name": name}
        rec = Recorder(zs, name, path, meta)
        slave = subprocess.Popen(slave_cmd, stdout=subprocess.PIPE, stderr=err_slave, text=True)
        # The slave listens before the service connects.
        _wait_listening(ep_slave, slave, err_slave)
        serve = subprocess.Popen(serve_cmd, stdout=subprocess.PIPE, stderr=err_serve, text=True)
        deadline = time.monotonic() + duration + 60.0
        while slave.poll() is None:
            if serve.poll() is not None:
                # The service ended first: it refused something (a hand script, a rate).
                raise OSError(f"the service failed: {_tail(err_serve)}")
            if time.monotonic() > deadline:
                raise OSError("the slave did not finish in time")
            time.sleep(0.05)
        slave_out = slave.stdout.read()
        if slave.returncode != 0:
            raise OSError(f"the slave failed: {_tail(err_slave)}")
        time.sleep(0.2)  # (the link's watchdog ramps the force out meanwhile)
        serve.send_signal(signal.SIGINT)
        serve_out, _ = serve.communicate(timeout=30.0)
        if serve.returncode != 0:
            raise OSError(f"the service failed: {_tail(err_serve)}")
    except Interrupted as e:
        raise OSError(f"stopped by {e} before the end: the service ramped the force out and disabled the device; "
                      f"the recording so far is {path}") from None
    finally:
        for s, h in before.items():
            signal.signal(s, h)
        # Stopped early (an error, Ctrl-C): each process is asked to stop as a signal would, so that
        # the service ramps the force out and disables the device; killed only if it does not.
        for p in (slave, serve):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in (slave, serve):
            if p is not None:
                try:
                    p.wait(timeout=10.0)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        counts = rec.close() if rec is not None else {}
        zs.close()
    final = _last_json(slave_out)
    served = _last_json(serve_out)
    summary = summarise(read(path)["samples"], final, served, drop_slave_after is not None)
    summary.update({"recording": path, "messages_recorded": counts, "stabiliser": stabiliser,
                    "delay_ms": imp["delay"] * 1e3, "jitter_ms": imp["jitter"] * 1e3, "loss": imp["loss"],
                    "reorder": imp["reorder"], "seed": imp["seed"]})
    return summary


def _tail(f) -> str:
    f.seek(0)
    return f.read().decode(errors="replace").strip()[-2000:]


def _wait_listening(endpoint: str, proc, err, timeout: float = 30.0) -> None:
    host, port = endpoint.split("/", 1)[1].rsplit(":", 1)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise OSError(f"the slave stopped: {_tail(err)}")
        try:
            with socket.create_connection((host, int(port)), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    raise OSError(f"the slave did not listen on {endpoint} within {timeout} s")


def summarise(samples: dict, slave_final: dict, served: dict, dropped: bool) -> dict:
    """The summary from the recorded samples, the slave's final state and the service's summary."""
    ms = [m for _, m in samples["teleop/master"]]
    ss = [m for _, m in samples["teleop/slave"]]
    if not ms or not ss:
        raise OSError(f"nothing exchanged: {len(ms)} master and {len(ss)} slave samples recorded")
    t = np.array([stamp_of(m) for m in ms])
    f = np.array([vec(m["force"]) for m in ms])
    obs_m = np.array([m["observed"] for m in ms])
    obs_s = np.array([m["observed"] for m in ss])
    contact = np.array([vec(m["contact"]) for m in ss])
    last_slave = max(stamp_of(m) for m in ss)
    # Judged while the link was alive: the watchdog's ramp after the slave's end is not the link's.
    alive = t <= last_slave
    st = metrics.stability(t[alive], f[alive], obs_m[alive], obs_s)
    svc = served.get("service", {})
    tel = svc.get("teleop", {})
    lat = slave_final.get("latency_ms", {})
    lat_imp = slave_final.get("latency_with_impairment_ms", {})
    return {
        "pose_msgs_sent": tel.get("sent"),
        "pose_msgs_received": slave_final.get("counts", {}).get("received"),
        "force_msgs_sent": slave_final.get("sent"),
        "force_msgs_received": tel.get("taken"),
        "dropped": {"master": tel.get("dropped"), "slave": {k: slave_final.get("counts", {}).get(k)
                                                            for k in ("malformed", "stale", "out_of_order")}},
        "latency_p99_ms": lat.get("p99"),
        "latency_p50_ms": lat.get("p50"),
        "latency_p99_ms_with_impairment": lat_imp.get("p99"),
        "force_latency_p99_ms": (tel.get("latency_ms") or {}).get("p99"),
        "max_contact_force_n": float(np.linalg.norm(contact, axis=1).max()),
        "max_force_on_hand_n": float(np.linalg.norm(f, axis=1).max()),
        "tracking_error_rms_mm": slave_final.get("tracking_error_rms_mm"),
        "energy_observed_j": {"master": float(obs_m[-1]), "slave": float(obs_s[-1])},
        "energy_observed_min_j": st["energy_observed_min_j"],
        "energy_dissipated_j": {"master": ms[-1]["dissipated"], "slave": ss[-1]["dissipated"]},
        "energy_in_j": {"master": ms[-1]["energy_in"], "slave": ss[-1]["energy_in"]},
        "watchdog_trips": svc.get("watchdog_trips"),
        "force_zero_after_drop_ms": metrics.force_zero_after(t, f, last_slave) if dropped else None,
        "oscillation_rms_n": st["oscillation_rms_n"],
        "stable": st["stable"],
        "criterion": st["criterion"],
        "faults": [x.get("kind") for x in served.get("session", {}).get("faults", [])],
    }
