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
from collections.abc import Mapping
from numbers import Real
from typing import Any

import numpy as np

from . import _native
from .device import Device
from .schema import check as check_settings
from .schema import nest, plain, refusal
from .velocity import parse as velocity_spec

#: The runtime's session schema: its name lists, the telemetry columns, the summary keys.
SCHEMA: dict = _native.SCHEMA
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
#: Safety settings that may be overridden, with their meaning (SI units; the schema has their
#: units, ranges and defaults: `rcube.schema`).
SAFETY_KEYS: dict[str, str] = dict(SCHEMA["safety"])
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


def parse_fault(spec: str) -> tuple[str, dict]:
    """'encoder_glitch:t=1,motor=2,counts=500' → ('encoder_glitch', {'t': 1.0, 'motor': 2, 'counts': 500}):
    the spec's syntax only; the runtime checks the fault and its parameters."""
    name, _, args = spec.partition(":")
    name = name.strip()
    params: dict[str, Any] = {}
    for item in filter(None, (s.strip() for s in args.split(","))):
        k, eq, v = item.partition("=")
        k = k.strip()
        if not eq:
            raise ValueError(f"fault {spec!r}: {item!r} is not key=value")
        if k in params:
            raise refusal(f"backend.twin.faults.{name}.{k}", json.dumps(spec), "given twice")
        try:
            params[k] = float(v) if k == "t" else int(v)
        except ValueError:
            raise ValueError(f"fault {spec!r}: {k}={v.strip()} is not a number") from None
    return name, params


def _faults(faults) -> Any:
    """Fault injections as the schema's `backend.twin.faults` table: from specs
    ('stuck_encoder:t=1,motor=1'), (name, params) pairs, or a dict of params (a table, or a
    tuple in `INJECTABLE`'s order). Anything else goes to the runtime as it is, to be refused."""
    if isinstance(faults, str):
        faults = [faults]
    if isinstance(faults, Mapping):
        items = list(faults.items())
    elif isinstance(faults, (list, tuple)):
        items = []
        for f in faults:
            if isinstance(f, str):
                items.append(parse_fault(f))
            elif isinstance(f, (tuple, list)) and len(f) == 2:
                items.append(tuple(f))
            else:
                raise ValueError(f"faults: {f!r} is not a fault spec ('stuck_encoder:t=1,motor=1') or (name, params)")
    else:
        return faults
    out: dict[str, Any] = {}
    for name, params in items:
        if name in out:
            raise refusal(f"backend.twin.faults.{name}", json.dumps(params),
                          "given twice: a session injects each kind of fault once")
        if isinstance(params, (tuple, list)) and name in INJECTABLE:
            params = dict(zip(INJECTABLE[name], params))
        out[name] = params
    return out


#: Each keyword argument of `Session` and the key path of the session schema it sets. The
#: values go to the runtime as they are (`_CONVERT` reshapes the few whose Python form differs),
#: and the runtime refuses a bad one naming that key path.
KEYWORDS = {
    "scene": "scene", "anchor": "anchor", "stiffness": "stiffness", "damping": "damping", "force": "force",
    "gravity_compensation": "gravity_compensation", "feedforward": "feedforward", "schedule": "schedule",
    "rate": "servo.rate_hz", "velocity": "servo.velocity", "duration": "duration",
    "hand": "backend.twin.hand", "friction": "backend.twin.friction", "arm": "backend.twin.arm",
    "initial_theta": "backend.twin.initial_theta", "faults": "backend.twin.faults", "twin": "backend.twin",
    "playback": "backend.playback", "safety": "safety", "refuse_nonpassive": "passivity", "zwidth": "zwidth",
    "record": "record", "overwrite": "overwrite", "keep_telemetry": "keep_telemetry", "home": "homing",
    "startup_checks": "startup_checks",
    "fifo": "realtime.fifo_priority", "spin_us": "realtime.spin", "latency_qos": "realtime.latency_qos",
    "overrun": "realtime.overrun", "cpu": "realtime.cpu",
}
#: The keywords whose None means "the runtime's default".
_OPTIONAL = ("velocity", "anchor", "stiffness", "damping", "force", "arm", "initial_theta", "faults", "safety",
             "schedule", "record", "playback", "spin_us", "cpu", "twin", "settings", "zwidth", "startup_checks")
#: The keywords that set the real-time loop (left out of a stepped run).
_REALTIME = ("fifo", "spin_us", "latency_qos", "overrun", "cpu")


def _schedule(schedule) -> Any:
    """[(t, {changes})] as the schema's entries [{t, ...changes}]; anything else as it is."""
    if not isinstance(schedule, (list, tuple)):
        return schedule
    out = []
    for i, entry in enumerate(schedule):
        if isinstance(entry, Mapping):
            out.append(dict(entry))
            continue
        try:
            t, changes = entry
        except (TypeError, ValueError):
            raise ValueError(f"schedule[{i}] must be (time, {{changes}}), got {entry!r}") from None
        out.append({"t": t, **changes} if isinstance(changes, Mapping) else {"t": t, "changes": changes})
    return out


def _safety(safety) -> Any:
    """One torque limit for all three motors as three."""
    if isinstance(safety, Mapping) and isinstance(safety.get("max_torque"), Real) \
            and not isinstance(safety.get("max_torque"), bool):
        return {**safety, "max_torque": [safety["max_torque"]] * 3}
    return safety


_DEFAULT = object()

#: Keyword values whose Python form is not the schema's.
_CONVERT = {
    "velocity": lambda v: velocity_spec(v) if isinstance(v, str) else v,
    "faults": _faults,
    "schedule": _schedule,
    "safety": _safety,
    "refuse_nonpassive": lambda v: ("refuse" if v else "warn") if isinstance(v, bool) else v,
    # True keeps the runtime's default (homing where needed, SCHED_FIFO at its priority).
    "home": lambda v: (None if v is False else _DEFAULT) if isinstance(v, bool) else v,
    "fifo": lambda v: (None if v is False else _DEFAULT) if isinstance(v, bool) else v,
    "spin_us": lambda v: v * 1e-6 if isinstance(v, Real) and not isinstance(v, bool) else v,
}


def _merge(into: dict, changes: Mapping) -> dict:
    for k, v in changes.items():
        if isinstance(v, Mapping) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = v
    return into


def settings_of(config: Mapping, realtime: bool = True) -> dict:
    """Session keyword arguments (`Session.config`) as the runtime's settings, nested as the
    session schema is (`KEYWORDS`)."""
    out: dict[str, Any] = {}
    for k, v in config.items():
        if k not in KEYWORDS or (k in _REALTIME and not realtime):
            continue
        v = _CONVERT.get(k, lambda x: x)(v)
        if v is _DEFAULT:
            continue
        if k == "twin" and isinstance(v, Mapping):
            v = dict(v)
        _merge(out, nest(KEYWORDS[k], v))
    if isinstance(config.get("settings"), Mapping):
        _merge(out, plain(config["settings"]))
    elif config.get("settings") is not None:
        out["settings"] = config["settings"]    # refused by the runtime, by that name
    if "safety" in out:
        out["safety"] = _safety(out["safety"])
    if not realtime:
        out["realtime"] = None
    if "playback" in config:           # the recording's sensors replace the twin whole
        out["backend"] = {"playback": out["backend"]["playback"]}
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
    startup_checks: on a device that has not passed homing and the self-test since power-up (a
    twin built miswired or with an unknown zero, any real one): "required" (the default: a
    simulated device runs them first, a real one is refused), "run" (run them first) or "waived"
    (go on, warned: a wiring fault is left to the run-time checks, docs/SAFETY.md).
    settings: any other settings of the session schema, nested as it is ({"safety": {"wall_margin":
    0.002}, "backend": {"twin": {"arm": {"mass": 0.3}}}}), applied last.
    zwidth: a measured Z-width curve at the rate ({"rate_hz", "points": [[B, K_max], ...]};
    `rcube.zwidth.measured(device, rate)` gives the cached one), which the passivity check reports
    beside its own bound.

    Each keyword sets a key path of the session schema (`KEYWORDS`: rate → servo.rate_hz, hand →
    backend.twin.hand, safety={...} → safety.*, twin={...} → backend.twin.*); the runtime checks
    every value and refuses a bad one with `rcube.SettingError` (a ValueError) whose `key`,
    `value` and `rule` name it: `safety.max_force = 1e9: at most what the motors' peak torque
    gives at the handle, 55.4 N`. `rcube.schema` has each setting's default, unit, range and help.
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
                 refuse_nonpassive: bool = False, overwrite: bool = False, home: bool = True,
                 settings: Mapping | None = None, zwidth: Mapping | None = None, startup_checks: str | None = None):
        if device is None:
            device = Device.prototype()
        if not isinstance(device, Device):
            raise ValueError(f"device must be an rcube.Device, got {type(device).__name__}")
        self.device = device
        given = dict(scene=scene, hand=hand, rate=rate, duration=duration, velocity=velocity, anchor=anchor,
                     stiffness=stiffness, damping=damping, force=force, gravity_compensation=gravity_compensation,
                     feedforward=feedforward, friction=friction, arm=arm, initial_theta=initial_theta, faults=faults,
                     safety=safety, schedule=schedule, record=record, playback=playback, keep_telemetry=keep_telemetry,
                     fifo=fifo, spin_us=spin_us, latency_qos=latency_qos, overrun=overrun, cpu=cpu, twin=twin,
                     refuse_nonpassive=refuse_nonpassive, overwrite=overwrite, home=home, settings=settings,
                     zwidth=zwidth, startup_checks=startup_checks)
        # None leaves an optional setting at the runtime's default (any other None goes to the
        # runtime, which refuses it by name); paths are strings.
        c: dict[str, Any] = {k: (os.fspath(v) if isinstance(v, os.PathLike) else v) for k, v in given.items()
                             if v is not None or k not in _OPTIONAL}
        if "playback" in c:
            if not isinstance(c["playback"], str) or not c["playback"]:
                raise refusal("backend.playback", c["playback"], "must be a file path")
            if not os.path.isfile(c["playback"]):
                raise OSError(f"{c['playback']}: no such recording")
        if isinstance(safety, Mapping):      # (read back flat too, as a recording's settings are)
            c.update({k: v for k, v in safety.items() if k not in KEYWORDS})
        self.config = c
        # Every value checked by the runtime, against the session schema and the device.
        check_settings(device, self.runtime_config(True))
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
        if not isinstance(path, (str, os.PathLike)) or not os.fspath(path):
            raise ValueError(f"playback must be a file path, got {path!r}")
        p = os.fspath(path)
        if not os.path.isfile(p):
            raise OSError(f"{p}: no such recording")
        played_on = device or Device.prototype()
        rec = read_recording(p, telemetry=False)
        recorded_on = (rec.metadata or {}).get("device")
        if recorded_on is not None and recorded_on != played_on.name:
            warnings.warn(f"{p} was recorded on device {recorded_on!r}; playing it back on {played_on.name!r}",
                          stacklevel=2)
        cfg = _native.recording_config(played_on._n, p)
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
        settings it changes from the runtime's defaults, as `run` sends them (`KEYWORDS`)."""
        out = settings_of(self.config, realtime)
        out["metadata"] = {"rcube_version": _native.__version__}
        return plain(out)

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
        if not isinstance(realtime, bool):
            raise refusal("realtime", realtime, "must be True or False")
        cfg = self.runtime_config(realtime)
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
        if not isinstance(realtime, bool):
            raise refusal("realtime", realtime, "must be True or False")
        cfg = self.runtime_config(realtime)
        out, interrupt = _native.run_startup(self.device._n, json.dumps(cfg, allow_nan=False),
                                             json.dumps(plain(which), allow_nan=False))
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
    try:
        if "session_config" in meta:
            config = api_settings(json.loads(meta["session_config"]))
        else:  # format 0: the Python API's settings themselves
            config = json.loads(meta["config"]) if "config" in meta else {}
        if not isinstance(config, dict):
            raise ValueError(f"a {type(config).__name__}, not a table")
    except (ValueError, TypeError, AttributeError, KeyError) as e:
        raise ValueError(f"{p}: the session's settings in its metadata do not read ({e}): the file is damaged") from None
    return Recording(p, meta, config, dict(r["telemetry"]), list(r["faults"]), r["summary"], dict(r["message_counts"]),
                     r["torn"])
