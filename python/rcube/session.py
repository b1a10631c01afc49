"""`rcube.Session`: a haptic session of the runtime, configured here, run in Rust.

The servo loop (read → controller force → τ = Jᵀ F + τ_g → safety → write) drives the digital
twin (the device's closed-chain dynamics with friction, joint stops, motor limits, encoder
quantisation, a scripted hand and injected faults) or a recording played back. It runs in
real time (its own thread on absolute deadlines, SCHED_FIFO when the OS grants it) or stepped
(a simulated clock: the same ticks, deterministic, as fast as the machine goes), with the GIL
released.

>>> s = rcube.Session(scene="spring", hand="push", duration=5)
>>> summary = s.run(realtime=False)           # the summary dict (the CLI's `rcube run --json`)
>>> s.t, s.force_w, s.torque                   # telemetry, numpy arrays, one row per tick

World frame W, positions absolute unless named otherwise (`displacement_w` is relative to the
workspace centre); forces are those the device applies to the hand (after safety); motors are
numbered 1..3. `read_recording(path)` reads an MCAP file written with `record=`.
"""

from __future__ import annotations

import json
import math
import os
import sys
import warnings
from collections.abc import Iterable, Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from . import _native
from .device import Device
from .velocity import parse as velocity_spec

#: The runtime's session schema: its name lists, the telemetry columns, the summary keys.
SCHEMA: dict = json.loads(_native.SCHEMA)
#: The built-in scenes (force fields), and "external": free space with a force set from
#: outside the loop (by the schedule here), supervised by the watchdog.
FIELDS = tuple(SCHEMA["builtin_scenes"])
#: The shipped rendered scenes (`scenes/*.toml`, compiled into the runtime); a path ending
#: .toml loads a scene file (docs/SCENES.md).
SHIPPED_SCENES = tuple(SCHEMA["shipped_scenes"])
SCENES = FIELDS + SHIPPED_SCENES
API_SCENES = SCENES + (SCHEMA["external_scene"],)
#: Hand scripts (world frame, relative to the workspace centre); or the path of a CSV file t,x,y,z.
HANDS = tuple(h for h in SCHEMA["hands"] if h != "FILE.csv")
#: Fault name → bit in the telemetry's `fault_bits`.
FAULT_BITS: dict[str, int] = dict(_native.FAULT_BITS)
#: Injectable twin faults and their parameters (t in s, motor 1..3, counts, count).
INJECTABLE: dict[str, tuple] = {k: tuple(v) for k, v in SCHEMA["faults"].items()}
#: Safety settings that may be overridden, with their meaning (SI units).
SAFETY_KEYS: dict[str, str] = dict(SCHEMA["safety"])
ARM_KEYS = ("mass", "stiffness", "damping")
SCHEDULE_KEYS = tuple(SCHEMA["schedule_keys"])
#: The parameters of the built-in scenes, and which scene takes which (rendered scenes: none);
#: here `force` goes with the "external" scene (the runtime adds an external force to any scene).
SCENE_PARAMS = ("anchor", "stiffness", "damping", "force")
PARAMS_OF = {k: tuple(v) for k, v in SCHEMA["scene_params"].items()}
OVERRUN = tuple(SCHEMA["overrun"])
TICKS_TOPIC, FAULTS_TOPIC, SUMMARY_TOPIC = (SCHEMA["topics"][k] for k in ("ticks", "faults", "summary"))


def _json_float(x):
    """A float as the runtime's JSON takes it: non-finite ones as "NaN", "inf", "-inf"."""
    if not isinstance(x, float) or math.isfinite(x):
        return x
    return "NaN" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def _float_of(v):
    return {"NaN": math.nan, "inf": math.inf, "-inf": -math.inf}.get(v, v) if isinstance(v, str) else v


# -- validation ---------------------------------------------------------------------------------
def _number(name: str, x, *, positive=False, nonneg=False, finite=True) -> float:
    if isinstance(x, bool) or not isinstance(x, Real):
        raise ValueError(f"{name} must be a number, got {x!r}")
    x = float(x)
    if finite and not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if math.isnan(x):
        raise ValueError(f"{name} must be a number, got nan")
    if positive and not x > 0:
        raise ValueError(f"{name} must be positive, got {x}")
    if nonneg and not x >= 0:
        raise ValueError(f"{name} must not be negative, got {x}")
    return x


def _vec3(name: str, x, *, finite=True) -> list[float]:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be three numbers, got {x!r}") from None
    if a.shape != (3,):
        raise ValueError(f"{name} must be three numbers, got shape {a.shape}")
    if finite and not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return [float(v) for v in a]


def _bool(name: str, x) -> bool:
    if not isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {x!r}")
    return bool(x)


def _int(name: str, x, lo=None, hi=None) -> int:
    if isinstance(x, bool) or not isinstance(x, Integral):
        raise ValueError(f"{name} must be an integer, got {x!r}")
    if lo is not None and x < lo:
        raise ValueError(f"{name} must be at least {lo}, got {x}")
    if hi is not None and x > hi:
        raise ValueError(f"{name} must be at most {hi}, got {x}")
    return int(x)


def _path(name: str, p) -> str:
    if not isinstance(p, (str, os.PathLike)) or not os.fspath(p):
        raise ValueError(f"{name} must be a file path, got {p!r}")
    return os.fspath(p)


def _scene(name: str, scene) -> str:
    if isinstance(scene, os.PathLike):
        scene = os.fspath(scene)
    if isinstance(scene, str) and scene.endswith(".toml"):
        return scene
    if scene not in API_SCENES:
        raise ValueError(f"unknown scene {scene!r} ({name}): use one of {', '.join(API_SCENES)}, "
                         "or a scene file (FILE.toml)")
    return scene


def parse_fault(spec: str) -> tuple[str, dict]:
    """'encoder_glitch:t=1,motor=2,counts=500' → ('encoder_glitch', {'t': 1.0, 'motor': 2, 'counts': 500})."""
    name, _, args = spec.partition(":")
    name = name.strip()
    if name not in INJECTABLE:
        raise ValueError(f"unknown fault {name!r} in {spec!r}: use one of {', '.join(INJECTABLE)}")
    params = {}
    for item in filter(None, (s.strip() for s in args.split(","))):
        k, eq, v = item.partition("=")
        if not eq:
            raise ValueError(f"fault {spec!r}: {item!r} is not key=value")
        if k.strip() in params:
            raise ValueError(f"fault {spec!r}: {k.strip()} given twice")
        try:
            params[k.strip()] = float(v) if k.strip() == "t" else int(v)
        except ValueError:
            raise ValueError(f"fault {spec!r}: {k.strip()}={v.strip()} is not a number") from None
    return name, params


def _faults(faults) -> dict:
    """Fault injections as the native options: {'encoder_glitch': (t, motor, counts), ...}."""
    if faults is None:
        return {}
    if isinstance(faults, str):
        faults = [faults]
    if not isinstance(faults, (Mapping, Iterable)):
        raise ValueError(f"faults must be a list of fault specs or a dict, got {faults!r}")
    items = []
    if isinstance(faults, Mapping):
        items = list(faults.items())
    else:
        for f in faults:
            if isinstance(f, str):
                items.append(parse_fault(f))
            elif isinstance(f, (tuple, list)) and len(f) == 2:
                items.append(tuple(f))
            else:
                raise ValueError(f"faults: {f!r} is not a fault spec ('stuck_encoder:t=1,motor=1') or (name, params)")
    out = {}
    for name, params in items:
        if name not in INJECTABLE:
            raise ValueError(f"unknown fault {name!r}: use one of {', '.join(INJECTABLE)}")
        keys = INJECTABLE[name]
        if isinstance(params, Mapping):
            unknown = set(params) - set(keys)
            missing = [k for k in keys if k not in params and k != "t"]
            if unknown:
                raise ValueError(f"fault {name}: unknown parameter {sorted(unknown)[0]!r}: use {', '.join(keys)}")
            if missing:
                raise ValueError(f"fault {name}: missing {missing[0]!r} (parameters {', '.join(keys)})")
            params = tuple(params.get(k, 0.0) for k in keys)
        if len(params) != len(keys):
            raise ValueError(f"fault {name}: give ({', '.join(keys)})")
        if name in out:
            raise ValueError(f"fault {name} given twice: a session injects each kind of fault once")
        vals = dict(zip(keys, params))
        t = _number(f"fault {name}: t", vals["t"], nonneg=True)
        if name == "encoder_glitch":
            out[name] = (t, _motor(name, vals["motor"]), _int(f"fault {name}: counts", vals["counts"], lo=-(2**31), hi=2**31 - 1))
        elif name == "stuck_encoder":
            out[name] = (t, _motor(name, vals["motor"]))
        else:
            out[name] = (t, _int(f"fault {name}: count", vals["count"], lo=1, hi=2**32 - 1))
    return out


def _motor(name, m) -> int:
    m = _int(f"fault {name}: motor", m)
    if m not in (1, 2, 3):
        raise ValueError(f"fault {name}: motor must be 1, 2 or 3, got {m}")
    return m


def _scene_params(prefix: str, d: Mapping, allow_nonfinite_force: bool) -> dict:
    out = {}
    if d.get("anchor") is not None:
        out["anchor"] = _vec3(f"{prefix}anchor", d["anchor"])
    if d.get("stiffness") is not None:
        out["stiffness"] = _number(f"{prefix}stiffness", d["stiffness"], nonneg=True)
    if d.get("damping") is not None:
        out["damping"] = _number(f"{prefix}damping", d["damping"], nonneg=True)
    if d.get("force") is not None:
        # Not checked for finiteness on purpose: a NaN force is how a test reaches the loop's
        # non-finite guard (the safety layer zeroes the torque and latches the fault).
        out["force"] = _vec3(f"{prefix}force", d["force"], finite=not allow_nonfinite_force)
    return out


def _schedule(schedule) -> list[tuple[float, dict]]:
    if schedule is None:
        return []
    if isinstance(schedule, (str, bytes, Mapping)) or not isinstance(schedule, Iterable):
        raise ValueError(f"schedule must be a list of (time, {{changes}}), got {schedule!r}")
    out = []
    for i, entry in enumerate(schedule):
        try:
            t, changes = entry
        except (TypeError, ValueError):
            raise ValueError(f"schedule[{i}] must be (time, {{changes}}), got {entry!r}") from None
        t = _number(f"schedule[{i}] time", t, nonneg=True)
        if not isinstance(changes, Mapping):
            raise ValueError(f"schedule[{i}] changes must be a dict, got {changes!r}")
        unknown = set(changes) - set(SCHEDULE_KEYS)
        if unknown:
            raise ValueError(f"schedule[{i}]: unknown key {sorted(unknown)[0]!r}: use {', '.join(SCHEDULE_KEYS)}")
        c = _scene_params(f"schedule[{i}] ", changes, allow_nonfinite_force=True)
        if "scene" in changes:
            c["scene"] = _scene(f"schedule[{i}]", changes["scene"])
        for k in ("gravity_compensation", "feedforward"):
            if k in changes:
                c[k] = _bool(f"schedule[{i}] {k}", changes[k])
        out.append((t, c))
    return out


def _check_schedule_scenes(scene: str, sched) -> None:
    """Each scheduled scene parameter must apply to the scene in force at its time."""
    current = scene
    for i, (_, c) in sorted(enumerate(sched), key=lambda e: e[1][0]):
        current = c.get("scene", current)
        allowed = PARAMS_OF.get(current, ())
        for k in SCENE_PARAMS:
            if k in c and k not in allowed:
                raise ValueError(f"schedule[{i}]: {k} does not apply to the {current!r} scene in force then")


def _safety(safety) -> dict:
    if safety is None:
        return {}
    if not isinstance(safety, Mapping):
        raise ValueError(f"safety must be a dict of overrides, got {safety!r}")
    out = {}
    for k, v in safety.items():
        if k not in SAFETY_KEYS:
            raise ValueError(f"safety: unknown setting {k!r}: use one of {', '.join(SAFETY_KEYS)}")
        if k == "max_torque":
            if isinstance(v, Real) and not isinstance(v, bool):
                out[k] = _number("safety max_torque", v, positive=True)
            else:
                a = _vec3("safety max_torque", v)
                if min(a) <= 0:
                    raise ValueError(f"safety max_torque must be positive, got {a}")
                out[k] = tuple(a)
        elif k == "max_stale_readings":
            out[k] = _int("safety max_stale_readings", v, lo=0, hi=2**32 - 1)
        elif k in ("max_force", "max_velocity"):
            out[k] = _number(f"safety {k}", v, positive=True, finite=False)
        elif k == "start_force":
            out[k] = _number(f"safety {k}", v, nonneg=True, finite=False)
        elif k in ("max_joint_acceleration", "hall_tolerance"):
            out[k] = _number(f"safety {k}", v, positive=True)
        else:
            out[k] = _number(f"safety {k}", v, nonneg=True)
    return out


def _arm(arm) -> dict:
    if arm is None:
        return {}
    if not isinstance(arm, Mapping):
        raise ValueError(f"arm must be a dict with mass, stiffness, damping, got {arm!r}")
    out = {}
    for k, v in arm.items():
        if k not in ARM_KEYS:
            raise ValueError(f"arm: unknown key {k!r}: use {', '.join(ARM_KEYS)}")
        out[k] = _number(f"arm {k}", v, nonneg=True)
    return out


#: The twin's other settings a session may change, and the ways it can be miswired.
TWIN_KEYS = ("wrist_amplitude", "wrist_freq", "initial_dtheta", "max_step", "gravity", "winding_start_c",
             "unknown_zero_seed", "wiring")
WIRING_KEYS = ("reversed_motor", "swapped_encoder", "dead_pot")


def _twin(twin) -> dict:
    if twin is None:
        return {}
    if not isinstance(twin, Mapping):
        raise ValueError(f"twin must be a dict of settings, got {twin!r}")
    out: dict[str, Any] = {}
    for k, v in twin.items():
        if k not in TWIN_KEYS:
            raise ValueError(f"twin: unknown setting {k!r}: use {', '.join(TWIN_KEYS)}")
        if k == "gravity":
            out[k] = _bool(f"twin {k}", v)
        elif k == "max_step":
            out[k] = _number(f"twin {k}", v, positive=True)
        elif k == "winding_start_c":
            out[k] = _number(f"twin {k}", v)
        elif k == "unknown_zero_seed":
            out[k] = _int(f"twin {k}", v, lo=0, hi=2**64 - 1)
        elif k == "wiring":
            if not isinstance(v, Mapping):
                raise ValueError(f"twin wiring must be a dict of {', '.join(WIRING_KEYS)}, got {v!r}")
            for w, m in v.items():
                if w not in WIRING_KEYS:
                    raise ValueError(f"twin wiring: unknown fault {w!r}: use {', '.join(WIRING_KEYS)}")
                _int(f"twin wiring {w}", m, lo=1, hi=3)
            out[k] = dict(v)
        else:
            out[k] = _vec3(f"twin {k}", v)
    return out


# -- the session ----------------------------------------------------------------------------------
class Session:
    """One haptic session: configure, `run()`, read the summary and the telemetry.

    device: an `rcube.Device` (default the prototype). scene: free, spring, damping, external, a
    shipped scene (`SHIPPED_SCENES`: wall, box, ice, stick-slip, texture, viscous, magnet) or
    the path of a scene file (.toml, docs/SCENES.md), rendered in the loop; each rendered
    scene is checked for passivity at the rate (warnings on stderr and in
    `summary["passivity"]`; refuse_nonpassive=True makes a breach a ValueError);
    its parameters: `anchor` (W, relative to the workspace centre, m), `stiffness` (N/m),
    `damping` (N·s/m), `force` (external, W, N). hand: free, hold, push, stroke, circle, sine with
    `NAME:key=value,...` parameters (e.g. "push:depth=0.015,hold=2", "sine:axis=z,amplitude=0.01,freq=2"),
    or a CSV file of t,x,y,z rows. rate (Hz), duration (s). velocity: the joint velocity estimator,
    "tracker", "tracker:bandwidth_hz=120" or a dict (`rcube.velocity`; default the device file's
    `[velocity]`, else the filtered difference at 300 Hz). gravity_compensation, feedforward
    (the model's M θ̈ + h of the measured motion). friction: the twin's joint friction (on by
    default, the device file's values). arm: the hand's impedance {mass, stiffness, damping}.
    initial_theta (rad). faults: twin fault injections, e.g. ["encoder_glitch:t=1,motor=2,counts=500",
    "stuck_encoder:t=1,motor=1", "dropped_ticks:t=1,count=10"] or a dict of tuples. safety: a
    dict of overrides (see `SAFETY_KEYS`). schedule: parameter changes [(t, {key: value})] with
    keys of `SCHEDULE_KEYS`; every entry with `force` is a new update of the external force.
    record: an MCAP file to write (not over an existing one unless overwrite=True). playback: an
    rcube MCAP file to play back through the loop instead of the twin (`Session.from_recording` also takes the recorded settings).
    keep_telemetry: keep every tick for `.telemetry` (about 300 bytes a tick). fifo: ask for
    SCHED_FIFO in real time; spin_us: spin for the last part of each wait (default: the
    runtime's, 70 µs, at most 70 % of the period); latency_qos: hold a zero CPU wake-up
    latency request (/dev/cpu_dma_latency) while running, when the OS allows it; overrun:
    after a stall past the next release point, "skip" goes on from the latest one (the
    summary's `periods_skipped` counts those passed over), "catch-up" runs every tick late;
    cpu: pin the servo thread to this CPU (refused pinning is reported, and the loop runs).
    twin: other twin settings {wrist_amplitude, wrist_freq, initial_dtheta, max_step, gravity,
    winding_start_c, unknown_zero_seed, wiring}: unknown_zero_seed makes the twin's encoders count
    from an unknown offset drawn from the seed (as incremental encoders do at power-up), so the
    session homes first (home=False leaves it unhomed: no torque at all); wiring miswires it
    ({reversed_motor, swapped_encoder, dead_pot}: 1..3), for `rcube.selftest` to find.
    """

    def __init__(self, device: Device | None = None, *, scene: str = "free", hand: str = "free",
                 rate: float = 10_000.0, duration: float = 10.0, velocity=None,
                 anchor=None, stiffness=None, damping=None, force=None,
                 gravity_compensation: bool = True, feedforward: bool = False,
                 friction: bool = True, arm: Mapping | None = None, initial_theta=None,
                 faults=None, safety: Mapping | None = None, schedule=None,
                 record: str | os.PathLike | None = None, playback: str | os.PathLike | None = None,
                 keep_telemetry: bool = True, fifo: bool = True, spin_us: float | None = None,
                 latency_qos: bool = True, overrun: str = "skip", cpu: int | None = None, twin: Mapping | None = None,
                 refuse_nonpassive: bool = False, overwrite: bool = False, home: bool = True):
        if device is None:
            device = Device.prototype()
        if not isinstance(device, Device):
            raise ValueError(f"device must be an rcube.Device, got {type(device).__name__}")
        self.device = device
        scene = _scene("scene", scene)
        c: dict[str, Any] = {"scene": scene}
        if isinstance(hand, os.PathLike):
            hand = os.fspath(hand)
        if not isinstance(hand, str) or not hand:
            raise ValueError(f"hand must be a hand script name or a CSV path, got {hand!r}")
        c["hand"] = hand
        c["rate"] = _number("rate", rate, positive=True)
        c["duration"] = _number("duration", duration, positive=True)
        if velocity is not None:
            c["velocity"] = velocity_spec(velocity)
        if c["duration"] * c["rate"] > 2e8:
            raise ValueError(f"duration × rate = {c['duration'] * c['rate']:.3g} ticks: too many")
        params = _scene_params("", {"anchor": anchor, "stiffness": stiffness, "damping": damping, "force": force},
                               allow_nonfinite_force=True)
        for k in params:
            if k not in PARAMS_OF.get(scene, ()):
                raise ValueError(f"{k} does not apply to the {scene!r} scene")
        c.update(params)
        c["refuse_nonpassive"] = _bool("refuse_nonpassive", refuse_nonpassive)
        c["gravity_compensation"] = _bool("gravity_compensation", gravity_compensation)
        c["feedforward"] = _bool("feedforward", feedforward)
        c["friction"] = _bool("friction", friction)
        c["arm"] = _arm(arm)
        if initial_theta is not None:
            th = _vec3("initial_theta", initial_theta)
            if np.any(np.abs(th) > device.theta_max):
                raise ValueError(f"initial_theta {th} is outside the joint limits ±{device.theta_max.round(4).tolist()} rad")
            c["initial_theta"] = th
        injected = _faults(faults)
        c["faults"] = {name: dict(zip(INJECTABLE[name], spec)) for name, spec in injected.items()}
        c.update(_safety(safety))
        sched = _schedule(schedule)
        if sched:
            c["schedule"] = sched
        if twin is not None and not isinstance(twin, Mapping):
            raise ValueError(f"twin must be a dict of settings, got {twin!r}")
        c["twin"] = _twin(twin)
        c["home"] = _bool("home", home)
        c["keep_telemetry"] = _bool("keep_telemetry", keep_telemetry)
        c["fifo"] = _bool("fifo", fifo)
        c["latency_qos"] = _bool("latency_qos", latency_qos)
        if overrun not in OVERRUN:
            raise ValueError(f"overrun must be {' or '.join(map(repr, OVERRUN))}, got {overrun!r}")
        c["overrun"] = overrun
        if cpu is not None:
            c["cpu"] = _int("cpu", cpu, lo=0)
        if spin_us is not None:
            c["spin_us"] = _number("spin_us", spin_us, nonneg=True)
        if record is not None:
            c["record"] = _path("record", record)
        c["overwrite"] = _bool("overwrite", overwrite)
        if playback is not None:
            p = _path("playback", playback)
            if not os.path.isfile(p):
                raise OSError(f"{p}: no such recording")
            c["playback"] = p
        end = c["duration"]
        for name, spec in injected.items():
            if spec[0] >= end:
                raise ValueError(f"fault {name} at t={spec[0]} s: after the session's end ({end} s)")
        for i, (t, _) in enumerate(sched):
            if t >= end:
                raise ValueError(f"schedule[{i}] at {t} s: after the session's end ({end} s)")
        _check_schedule_scenes(scene, sched)
        self.config = c
        self.summary: dict | None = None
        self.interrupt: BaseException | None = None
        self.telemetry: dict[str, np.ndarray] = {}
        self.faults: list[dict] = []
        self.truth: dict | None = None
        self.playback_torques: dict[str, np.ndarray] | None = None

    @classmethod
    def from_recording(cls, path: str | os.PathLike, device: Device | None = None, **overrides) -> Session:
        """A session that plays the recording at `path` back through the loop under the settings
        it was recorded with (scene and its parameters, control, safety, rate, schedule; the
        duration covers the recording), with `overrides` of any `Session` argument. The runtime
        reads the settings (`SessionConfig::from_recording`): a recording of an older format is
        read as it was written, one of a newer format is refused, naming its version."""
        p = _path("playback", path)
        if not os.path.isfile(p):
            raise OSError(f"{p}: no such recording")
        played_on = device or Device.prototype()
        rec = read_recording(p, telemetry=False)
        recorded_on = (rec.metadata or {}).get("device")
        if recorded_on is not None and recorded_on != played_on.name:
            warnings.warn(f"{p} was recorded on device {recorded_on!r}; playing it back on {played_on.name!r}",
                          stacklevel=2)
        cfg = json.loads(_native.recording_config(played_on._n, p))
        twin_only = sorted(set(overrides) & {"hand", "faults", "arm", "twin", "initial_theta", "friction"})
        if twin_only:
            raise ValueError(f"{twin_only[0]} is a setting of the twin: a playback replays the recorded sensors")
        kw = api_settings(cfg)
        kw.pop("hand", None)
        kw["safety"] = {k: kw.pop(k) for k in SAFETY_KEYS}
        if not kw["schedule"]:
            del kw["schedule"]
        # The recorded scene's parameters go with it: another scene given here leaves them out.
        if overrides.get("scene", kw["scene"]) != kw["scene"]:
            for k in SCENE_PARAMS:
                kw.pop(k, None)
        kw.update(overrides)
        return cls(played_on, playback=p, **kw)

    def runtime_config(self, realtime: bool = True) -> dict:
        """This session in the runtime's schema (`rcube-runtime`'s `SessionConfig`): the
        settings it changes from the runtime's defaults, as `run` sends them."""
        c = self.config
        out: dict[str, Any] = {"scene": c["scene"], "servo": {"rate_hz": c["rate"]}, "duration": c["duration"]}
        if "velocity" in c:
            out["servo"]["velocity"] = c["velocity"]
        for k in ("anchor", "stiffness", "damping", "gravity_compensation", "feedforward", "keep_telemetry", "record",
                  "overwrite"):
            if k in c:
                out[k] = c[k]
        if "force" in c:
            out["force"] = [_json_float(x) for x in c["force"]]
        out["schedule"] = [{"t": t, **{k: ([_json_float(x) for x in v] if k == "force" else v) for k, v in ch.items()}}
                           for t, ch in c.get("schedule", [])]
        out["passivity"] = "refuse" if c["refuse_nonpassive"] else "warn"
        if realtime:
            rt: dict[str, Any] = {"latency_qos": c["latency_qos"], "overrun": c["overrun"], "cpu": c.get("cpu")}
            if not c["fifo"]:
                rt["fifo_priority"] = None
            if "spin_us" in c:
                rt["spin"] = c["spin_us"] * 1e-6
            out["realtime"] = rt
        else:
            out["realtime"] = None
        safety = {k: ([v] * 3 if k == "max_torque" and not isinstance(v, tuple) else
                      list(v) if isinstance(v, tuple) else _json_float(v)) for k, v in c.items() if k in SAFETY_KEYS}
        if safety:
            out["safety"] = safety
        if not c.get("home", True):
            out["homing"] = None
        if "playback" in c:
            out["backend"] = {"playback": c["playback"]}
        else:
            twin: dict[str, Any] = {"hand": c["hand"], "friction": c["friction"]}
            twin.update(c.get("twin", {}))
            if "initial_theta" in c:
                twin["initial_theta"] = c["initial_theta"]
            if c.get("arm"):
                twin["arm"] = c["arm"]
            if c.get("faults"):
                twin["faults"] = c["faults"]
            out["backend"] = {"twin": twin}
        out["metadata"] = {"rcube_version": _native.__version__}
        return out

    def run(self, realtime: bool = True) -> dict:
        """Run the session to its end (real time, or stepped on a simulated clock) and return
        the summary. A session whose safety layer raised faults still finishes: they are in
        `summary["faults"]` and `.faults`; warnings (a scene that is not passive) go to stderr.
        A Ctrl-C (or a signal whose handler raises) stops it as an operator's stop does: the
        force ramps out in 5 ms, gravity compensation is held `stop_hold` then ramped out, the
        recording is finished, and the summary returned says `interrupted` (the exception is in
        `.interrupt`).
        Raises ValueError for a bad configuration (an unknown hand script, a CSV that does not
        parse; a setting's error carries its name as `.setting`) and OSError-like errors as
        ValueError naming the file."""
        cfg = self.runtime_config(_bool("realtime", realtime))
        out = _native.run_session(self.device._n, json.dumps(cfg, allow_nan=False))
        for line in out["warnings"]:
            print(f"rcube: {line}", file=sys.stderr)
        self.summary = out["summary"]
        #: The exception a signal raised to stop the session (KeyboardInterrupt, ...), or None:
        #: the session then stopped with its ramps and `summary["interrupted"]` is True.
        self.interrupt = out["interrupt"]
        self.telemetry = out["telemetry"] if self.config["keep_telemetry"] else {}
        self.faults = out["faults"]
        output = out["output"]
        self.truth = output if self.summary["backend"] == "twin" else None
        self.playback_torques = output if "recorded" in output else None
        # A playback's comparison with its recording (`summary["playback"]`) is the runtime's.
        return self.summary

    def _startup(self, which: dict, realtime: bool) -> dict:
        (name, settings), = which.items()
        for k, v in settings.items():
            if not isinstance(v, Mapping):     # (the self-test's homing settings are a dict of their own)
                _number(f"{name} {k}", v)
        cfg = self.runtime_config(_bool("realtime", realtime))
        text, interrupt = _native.run_startup(self.device._n, json.dumps(cfg, allow_nan=False), json.dumps(which))
        out = json.loads(text)
        out["interrupted"] = interrupt is not None
        self.interrupt = interrupt
        return out

    def home(self, realtime: bool = False, **settings) -> dict:
        """Home this session's device (the twin as configured): drive each crank against its stops
        at low torque, or to its index pulse where the device file declares one, and set the
        encoders' zero (docs/SAFETY.md, "Homing"). Returns {homed, homing: {method, zero_counts,
        stop_counts, span_deg, hall_transitions, hall_worst_states, duration_s}, true_zero_counts
        and zero_error_counts (what the twin knows and the host does not), disabled}. `settings`
        change rcube-runtime's `HomingConfig` (speed, torque, ...). A fault raises ValueError
        naming the motor; the device is then left at zero torque, disabled."""
        return self._startup({"home": settings}, realtime)

    def selftest(self, realtime: bool = False, **settings) -> dict:
        """The self-test on this session's device: the potentiometers' range and noise, homing if
        the encoders' zero is unknown, each motor against its encoder and halls by small torque
        pulses, gravity compensation holding still (docs/SAFETY.md, "Self-test"). Returns
        {selftest: {passed, checks: [{name, unit, passed, value, message}], homing, duration_s},
        homed, disabled}: a failed check names the motor or sensor, and the device is left disabled."""
        return self._startup({"selftest": settings}, realtime)

    def start(self):
        """Start the session live, in real time: an `rcube.live.LiveSession` to read the latest
        state from and send commands to while it runs (a context manager; `stop()` ends it).
        It runs for at most `duration`, takes no schedule and keeps no telemetry in memory."""
        from .live import start

        return start(self)

    # -- telemetry ----------------------------------------------------------------------------
    def _col(self, name: str) -> np.ndarray:
        if not self.telemetry:
            raise RuntimeError("no telemetry: run() the session first (with keep_telemetry=True)")
        return self.telemetry[name]

    @property
    def t(self) -> np.ndarray:
        """Sensor time of each tick (s), (N,)."""
        return self._col("time")

    @property
    def theta(self) -> np.ndarray:
        """Actuator angles from the encoders (rad), (N, 3)."""
        return self._col("theta")

    @property
    def dtheta(self) -> np.ndarray:
        """Filtered joint velocities (rad/s), (N, 3)."""
        return self._col("dtheta")

    @property
    def position_w(self) -> np.ndarray:
        """Handle (wrist point) position in W, absolute (m), (N, 3)."""
        return self._col("pos_w")

    @property
    def displacement_w(self) -> np.ndarray:
        """Handle position in W relative to the workspace centre (m), (N, 3)."""
        return self._col("pos_w") - self.device.C_WR @ self.device.workspace_center

    @property
    def velocity_w(self) -> np.ndarray:
        return self._col("vel_w")

    @property
    def force_w(self) -> np.ndarray:
        """Force applied to the hand after safety (W, N), (N, 3)."""
        return self._col("force_w")

    @property
    def force_cmd_w(self) -> np.ndarray:
        """The controller's force before safety (W, N), (N, 3)."""
        return self._col("force_cmd_w")

    @property
    def torque(self) -> np.ndarray:
        """Motor torques written (N·m), (N, 3)."""
        return self._col("torque")

    @property
    def fault_bits(self) -> np.ndarray:
        return self._col("fault_bits")

    def fault_names(self) -> list[str]:
        return [f["kind"] for f in self.faults]

    def __repr__(self) -> str:
        c = self.config
        state = "not run" if self.summary is None else f"{self.summary['ticks']} ticks, {len(self.faults)} faults"
        src = f"playback {c['playback']!r}" if "playback" in c else f"hand {c['hand']!r}"
        return f"<rcube.Session scene {c['scene']!r}, {src}, {c['rate']:g} Hz, {c['duration']:g} s: {state}>"


def calibrate_wrist(readings, angles) -> dict:
    """Fit the wrist potentiometers' calibration q = gain · (reading − offset), per joint, by
    least squares from readings (K, 3) taken at known joint angles (K, 3) (rad). Returns
    {"gain": (3,) rad per unit, "offset": (3,) units, "rms_residual": (3,) rad}; ValueError when
    the poses cannot determine a joint's gain."""
    r = np.asarray(readings, dtype=np.float64)
    q = np.asarray(angles, dtype=np.float64)
    for name, a in (("readings", r), ("angles", q)):
        if a.ndim != 2 or a.shape[1] != 3:
            raise ValueError(f"{name} must have shape (K, 3), got {a.shape}")
    c = {k: np.array(v) for k, v in _native.calibrate_wrist(r.tolist(), q.tolist()).items()}
    bad = [j + 1 for j in range(3) if not (np.isfinite(c["gain"][j]) and np.isfinite(c["offset"][j]))]
    if bad:
        raise ValueError(f"wrist joint {bad[0]}: the fit is not finite (readings or angles too large to square)")
    return c


# -- recordings -----------------------------------------------------------------------------------
def api_settings(cfg: Mapping) -> dict:
    """A runtime configuration (`Session.runtime_config`, what a recording stores) as the
    `Session` arguments it stands for, safety settings flat: scene and its parameters, rate,
    duration, control, schedule, hand, safety."""
    servo = cfg["servo"]
    out: dict[str, Any] = {"scene": cfg["scene"], "rate": servo["rate_hz"], "duration": cfg["duration"]}
    if servo.get("velocity_cutoff_hz") is not None:
        out["velocity"] = {"method": "filtered", "cutoff_hz": servo["velocity_cutoff_hz"]}
    elif servo.get("velocity") is not None:
        out["velocity"] = servo["velocity"]
    for k in SCENE_PARAMS + ("gravity_compensation", "feedforward"):
        if cfg.get(k) is not None:
            out[k] = [_float_of(x) for x in cfg[k]] if k == "force" else cfg[k]
    out["schedule"] = [(e["t"], {k: v for k, v in e.items() if k != "t"}) for e in cfg.get("schedule", [])]
    twin = cfg.get("backend", {}).get("twin")
    if twin is not None:
        out["hand"] = twin["hand"]
    out.update({k: (tuple(v) if isinstance(v, list) else _float_of(v)) for k, v in cfg["safety"].items()})
    return out


class Recording:
    """An rcube MCAP recording: `metadata` (the `rcube.session` record), `config` (the
    session's settings), `telemetry` (the Session's arrays, same names and dtypes: the columns
    the file has), `faults`, `summary`, and `message_counts` per topic. `torn` is None for a
    whole file, else what ended it early (a killed process, a full disk): what was written
    before the tear is read, and the summary is then missing."""

    def __init__(self, path, metadata, config, telemetry, faults, summary, message_counts, torn=None):
        self.path, self.metadata, self.config = path, metadata, config
        self.telemetry, self.faults, self.summary = telemetry, faults, summary
        self.message_counts = message_counts
        self.torn = torn


def read_recording(path: str | os.PathLike, telemetry: bool = True) -> Recording:
    """Read an rcube MCAP file with the runtime's reader (the one its playback uses: a hall or
    presence column an older format lacks reads as no sensor), a torn one up to the tear."""
    p = os.fspath(path)
    if os.path.isfile(p) and os.path.getsize(p) < 16:
        raise ValueError(f"{p}: not an MCAP recording ({os.path.getsize(p)} bytes)")
    if not os.path.isfile(p):
        raise OSError(f"{p}: no such recording")
    r = _native.read_recording(p, bool(telemetry))
    meta = dict(r["metadata"])
    if "session_config" in meta:
        config = api_settings(json.loads(meta["session_config"]))
    else:  # format 0: the Python API's settings themselves
        config = json.loads(meta["config"]) if "config" in meta else {}
    return Recording(p, meta, config, dict(r["telemetry"]), list(r["faults"]), r["summary"], dict(r["message_counts"]),
                     r["torn"])
