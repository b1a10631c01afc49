"""The client of a running `rcube serve`: `rcube.connect(name)` gives the same `state()` and
commands as a live session, plus `info()`, `model()` and the lease, over Zenoh (the
`eclipse-zenoh` package: `pip install rcube[network]`).

>>> import rcube
>>> with rcube.connect("r-cube-prototype") as dev:      # tcp/127.0.0.1:7447 by default
...     dev.set_force([0, 0, 1.0])                     # servo_cf, world frame
...     print(dev.state()["position_w"], dev.info()["limits"]["max_force_n"])

The key names, types and message layouts are the service's own (`rcube.live.SERVICE`,
docs/SERVICE.md); payloads are ROS 2 messages in CDR, decoded by the package's native codec.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable

import numpy as np

from . import _native
from .extras import require
from .live import SERVICE

DEFAULT_ENDPOINT = SERVICE["default_listen"]
TYPES = {k["suffix"]: k["type"] for k in SERVICE["keys"]}
STATE_KEYS = [k["suffix"] for k in SERVICE["keys"] if k["role"] == "state" and k["type"] != "application/json"]


def _zenoh():
    return require("zenoh", "the rcube client")


def zenoh_config(connect: str | list[str] = DEFAULT_ENDPOINT, listen: list[str] | None = None,
                 base: str | os.PathLike | None = None):
    """A peer configuration with scouting off, connected to the service's endpoint; from the
    Zenoh configuration file `base` (a user and password, certificates) where given."""
    zenoh = _zenoh()
    if base is not None:
        try:
            c = zenoh.Config.from_file(os.fspath(base))
        except Exception as e:  # zenoh raises its own error type
            raise ValueError(f"{os.fspath(base)}: {_native.zenoh_message(str(e))}") from None
    else:
        c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps(listen or []))
    c.insert_json5("connect/endpoints", json.dumps([connect] if isinstance(connect, str) else list(connect)))
    return c


def decode(key_suffix: str, payload: bytes) -> dict:
    """A payload of one of the service's keys, decoded (JSON keys as they are)."""
    ty = TYPES.get(key_suffix)
    if ty is None:
        # (A put on a wildcard, this client's own included, reaches its subscribers as it is.)
        raise ValueError(f"{key_suffix!r}: not one of the service's keys")
    if ty == "application/json":
        try:
            msg = json.loads(payload)
        except RecursionError:
            raise ValueError(f"{key_suffix}: a JSON payload nested too deeply") from None
        if not isinstance(msg, dict):
            raise ValueError(f"{key_suffix}: a JSON {type(msg).__name__}, not an object")
        return msg
    return _native.cdr_decode(ty, bytes(payload))


def encode(ty: str, msg: dict) -> bytes:
    return bytes(_native.cdr_encode(ty, json.dumps(msg, allow_nan=True)))


def _stamp(t: float | None = None) -> dict:
    t = time.time() if t is None else t
    sec = int(t // 1)
    return {"sec": sec, "nanosec": min(int(round((t - sec) * 1e9)), 999_999_999)}


def list_services(connect: str = DEFAULT_ENDPOINT, timeout: float = 2.0,
                  config: str | os.PathLike | None = None) -> list[str]:
    """The names of the services alive at `connect` (their `rcube/<name>/alive` tokens)."""
    zenoh = _zenoh()
    with zenoh.open(zenoh_config(connect, base=config)) as s:
        time.sleep(0.2)
        names = []
        for r in s.liveliness().get("rcube/*/alive", timeout=timeout):
            if r.ok is not None:
                names.append(str(r.ok.key_expr).split("/")[1])
        return sorted(set(names))


class Client:
    """A connection to one service (see the module's doc). Readers need nothing more; the first
    command takes the service's command lease, which lapses 0.5 s after the last one."""

    def __init__(self, name: str, connect: str = DEFAULT_ENDPOINT, timeout: float = 3.0, sender: str | None = None,
                 keys: list[str] | None = None, principal: str | None = None,
                 config: str | os.PathLike | None = None):
        """`keys`: the state keys to subscribe to (default all of them, with `status` and `view`);
        a view needs only ["view", "status"], and each 1 kHz key costs Python a callback a tick.

        `principal`: command as this authenticated principal, on rcube/NAME/from/PRINCIPAL/...
        (a service run with `--senders authenticated`); `config`: the Zenoh configuration file
        that authenticates it (a user and password, or a client certificate)."""
        zenoh = _zenoh()
        self.name = name
        if principal is not None:
            _native.check_principal(principal)
            if sender is not None and sender != principal:
                raise ValueError(f"sender {sender!r} and principal {principal!r}: an authenticated sender is its principal")
        self.principal = principal
        self._session = zenoh.open(zenoh_config(connect, base=config))
        self.zid = str(self._session.zid())
        self.sender = principal or sender or f"py-{os.getpid()}-{self.zid[:8]}"
        self._attachment = f"sender={self.sender}".encode()
        self._lock = threading.Lock()
        self._latest: dict[str, dict] = {}
        self._received: dict[str, int] = {k: 0 for k in STATE_KEYS}
        self._callbacks: dict[str, list[Callable]] = {}
        known = STATE_KEYS + ["status", "view"]
        self.keys = list(known if keys is None else keys)
        bad = [k for k in self.keys if k not in known]
        if bad:
            self._session.close()
            raise ValueError(f"no state key {bad[0]!r}: use some of {', '.join(known)}")
        self._subs = [self._session.declare_subscriber(self.key(k), self._on_sample) for k in self.keys]
        first = "measured_cp" if "measured_cp" in self.keys else next((k for k in self.keys if k != "status"), None)
        self.status: list[dict] = []
        deadline = time.monotonic() + timeout
        while first is not None and not self._latest.get(first):
            if time.monotonic() > deadline:
                self.close()
                raise OSError(f"no rcube service {name!r} answers at {connect} (within {timeout} s): is `rcube serve` running?")
            time.sleep(0.005)

    def key(self, suffix: str) -> str:
        return f"rcube/{self.name}/{suffix}"

    def command_key(self, suffix: str) -> str:
        """Where this client's commands on `suffix` go: under its principal where it has one."""
        if self.principal is None:
            return self.key(suffix)
        return SERVICE["principal_key"].format(name=self.name, principal=self.principal, suffix=suffix)

    def _on_sample(self, sample) -> None:
        # (After rcube/<name>/: a suffix may have a slash of its own, as teleop/master does.)
        suffix = str(sample.key_expr).split("/", 2)[-1]
        try:
            msg = decode(suffix, sample.payload.to_bytes())
        except ValueError:
            return
        with self._lock:
            if suffix == "status":
                self.status.append(msg)
                del self.status[:-100]
            else:
                self._latest[suffix] = msg
                self._received[suffix] = self._received.get(suffix, 0) + 1
            callbacks = list(self._callbacks.get(suffix, ()))
        for cb in callbacks:
            cb(msg)

    def on(self, suffix: str, callback: Callable[[dict], None]) -> None:
        """Call `callback(message)` for each message on a state key (on Zenoh's thread)."""
        if suffix not in self.keys:
            raise ValueError(f"no state key {suffix!r} here: this client subscribes to {', '.join(self.keys)}")
        with self._lock:
            self._callbacks.setdefault(suffix, []).append(callback)

    @property
    def received(self) -> dict[str, int]:
        with self._lock:
            return dict(self._received)

    def latest(self, suffix: str) -> dict | None:
        with self._lock:
            return self._latest.get(suffix)

    def view(self) -> dict | None:
        """The latest `view` message (up to 60 Hz): the tick's whole record under "record" (the
        recording's columns: proxy_w, penetration, contacts, ...), operating_state, faults,
        scene_id and scene_name, gravity_compensation, hold_anchor_w and hold_target_w, late_peak_s."""
        return self.latest("view")

    def state(self) -> dict:
        """The latest of each state key, gathered, under the state's names (`rcube.live.STATE_KEYS`,
        the same as a live session's `state()`: state, faults, is_homed, position_w, velocity_w,
        orientation_wxyz, force_w, theta, dtheta, torque, buttons, presence, winding_temp_c,
        torque_limit_nm), with stamp (the messages' wall-clock stamp, s) and is_busy; None for a
        key whose message has not come."""
        with self._lock:
            m = dict(self._latest)
        cp, cv, cf, js = m.get("measured_cp"), m.get("measured_cv"), m.get("measured_cf"), m.get("measured_js")
        op, joy, th = m.get("operating_state"), m.get("buttons"), m.get("motor_thermal")
        num = lambda xs: np.array([np.nan if x is None else x for x in xs], dtype=float)  # noqa: E731
        v = lambda d: np.array([d["x"], d["y"], d["z"]], dtype=float)  # noqa: E731
        n = self.info_cached().get("buttons", 0) if joy else 0
        return {
            "stamp": cp["header"]["stamp"]["sec"] + cp["header"]["stamp"]["nanosec"] * 1e-9 if cp else None,
            "position_w": v(cp["pose"]["position"]) if cp else None,
            # (geometry_msgs orders a quaternion x, y, z, w: rcube's convention is w first.)
            "orientation_wxyz": np.array([cp["pose"]["orientation"][k] for k in "wxyz"]) if cp else None,
            "velocity_w": v(cv["twist"]["linear"]) if cv else None,
            "force_w": v(cf["wrench"]["force"]) if cf else None,
            "theta": np.array(js["position"]) if js else None,
            "dtheta": np.array(js["velocity"]) if js else None,
            "torque": np.array(js["effort"]) if js else None,
            "state": op["state"] if op else None,
            "is_homed": op["is_homed"] if op else None,
            "is_busy": op["is_busy"] if op else None,
            "faults": op["faults"] if op else None,
            "winding_temp_c": num(th["winding_temperature"]) if th else None,
            "torque_limit_nm": num(th["torque_limit"]) if th else None,
            "buttons": [b == 1 for b in joy["buttons"][:n]] if joy else None,
            "presence": (joy["buttons"][n] == 1 if len(joy["buttons"]) > n else None) if joy else None,
        }

    # -- commands -----------------------------------------------------------------------------
    def _put(self, suffix: str, payload: bytes) -> None:
        self._session.put(self.command_key(suffix), payload, attachment=self._attachment)

    def set_force(self, force, frame: str = "world", stamp: float | None = None) -> None:
        """servo_cf: a force on the hand (N) in "world" or "device", added to the scene's; send it
        again within the watchdog's timeout (50 ms), or it ramps out."""
        f = [float(x) for x in np.asarray(force, dtype=float).reshape(3)]
        msg = {"header": {"stamp": _stamp(stamp), "frame_id": frame},
               "wrench": {"force": dict(zip("xyz", f)), "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}
        self._put("servo_cf", encode(TYPES["servo_cf"], msg))

    def hold(self, target, frame: str = "world", stamp: float | None = None) -> None:
        """servo_cp: hold the handle at a point (m, absolute) through a spring."""
        p = [float(x) for x in np.asarray(target, dtype=float).reshape(3)]
        msg = {"header": {"stamp": _stamp(stamp), "frame_id": frame},
               "pose": {"position": dict(zip("xyz", p)), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}
        self._put("servo_cp", encode(TYPES["servo_cp"], msg))

    def set_scene(self, scene: str) -> None:
        """A shipped scene's name, or a scene file's text (a path is read here and sent as text)."""
        if scene.endswith(".toml") and os.path.isfile(scene):
            with open(scene) as f:
                scene = f.read()
        self._put("scene", encode(TYPES["scene"], {"data": scene}))

    def move_object(self, obj: str | int, position, orientation=None, velocity=None) -> None:
        """scene: move a driven object of the scene rendered (name or index): its pivot to `position`
        (m, world from the workspace centre), turned by `orientation` [w, x, y, z], moving at
        `velocity` (m/s). Send it at the application's rate; the servo interpolates."""
        msg = {"move": obj, "position": [float(x) for x in position]}
        if orientation is not None:
            msg["orientation"] = [float(x) for x in orientation]
        if velocity is not None:
            msg["velocity"] = [float(x) for x in velocity]
        self._put("scene", encode(TYPES["scene"], {"data": json.dumps(msg)}))

    def state_command(self, command: str) -> None:
        if command not in SERVICE["state_commands"]:
            raise ValueError(f"state command {command!r}: one of {', '.join(SERVICE['state_commands'])}")
        self._put("state_command", encode(TYPES["state_command"], {"data": command}))

    def enable(self) -> None:
        self.state_command("enable")

    def disable(self) -> None:
        self.state_command("disable")

    def pause(self) -> None:
        self.state_command("pause")

    def resume(self) -> None:
        self.state_command("resume")

    def clear(self) -> None:
        self.state_command("clear")

    def release(self) -> None:
        self.state_command("release")

    def press(self, buttons) -> None:
        """Press the twin's buttons (one bool per button, in the device file's order) until the
        next press; a device with a hand of its own refuses it (see `status`)."""
        b = [1 if x else 0 for x in buttons]
        self._put("press", encode(TYPES["press"], {"header": {"stamp": _stamp(), "frame_id": ""}, "axes": [], "buttons": b}))

    def set_gravity_compensation(self, on: bool) -> None:
        self.state_command("gravity_compensation_on" if on else "gravity_compensation_off")

    # -- queries ------------------------------------------------------------------------------
    def _query(self, suffix: str, payload: bytes | None = None, timeout: float = 3.0, key: str | None = None) -> dict:
        kw = {"attachment": self._attachment, "timeout": timeout}
        if payload is not None:
            kw["payload"] = payload
        for r in self._session.get(key or self.key(suffix), **kw):
            if r.ok is not None:
                try:
                    answer = json.loads(r.ok.payload.to_bytes())
                except (ValueError, RecursionError):
                    answer = ...
                if isinstance(answer, dict) or (answer is None and suffix == "scene_info"):
                    return answer
                raise OSError(f"rcube service {self.name!r} answered {suffix} with no JSON object")
            if r.err is not None:
                try:
                    why = str(json.loads(r.err.payload.to_bytes())["message"])
                except (ValueError, RecursionError, TypeError, KeyError):
                    why = "refused"
                raise PermissionError(f"rcube service {self.name!r} refused {suffix}: {why}")
        raise OSError(f"rcube service {self.name!r} did not answer {suffix}")

    def info(self) -> dict:
        """The device: limits, workspace, rates, frames, buttons, passive stiffness, keys."""
        self._info = self._query("info")
        return self._info

    def info_cached(self) -> dict:
        if getattr(self, "_info", None) is None:
            self.info()
        return self._info

    def device(self):
        """The service's device as a `rcube.Device` (its device file, from `info`)."""
        from .device import Device

        return Device.from_toml_str(self.info_cached()["device_toml"], f"rcube/{self.name}/info")

    def scene_info(self, timeout: float = 3.0) -> dict | None:
        """The scene last set (the loop renders it from its next tick), for drawing
        (`render::drawing`): id, name, objects, fields; W relative to the workspace centre."""
        return self._query("scene_info", timeout=timeout)

    def model(self) -> dict:
        """At the current pose: θ, the mass matrix, the Jacobian, the apparent mass at the hand."""
        return self._query("model")

    def lease(self) -> dict:
        return self._query("lease")

    def take_lease(self) -> dict:
        """Take the command lease over from whoever holds it."""
        return self._query("lease", b"take", key=self.command_key("lease"))

    def stats(self) -> dict:
        return self._query("stats")

    def close(self) -> None:
        if not self._session.is_closed():
            self._session.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def connect(name: str | None = None, connect: str = DEFAULT_ENDPOINT, timeout: float = 3.0, sender: str | None = None,
            keys: list[str] | None = None, principal: str | None = None,
            config: str | os.PathLike | None = None) -> Client:
    """Connect to the service `name` at the endpoint `connect`; without a name, to the only one
    alive there. `principal` and `config`: an authenticated sender (`Client`)."""
    if name is None:
        names = list_services(connect, timeout=min(timeout, 2.0), config=config)
        if len(names) != 1:
            raise OSError(f"{len(names)} rcube services at {connect} ({', '.join(names) or 'none'}): name one")
        name = names[0]
    return Client(name, connect, timeout, sender, keys, principal, config)
