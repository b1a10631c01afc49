"""A live session: the servo loop running in real time in its own thread while Python reads its
latest state and sends it commands. `Session.start()` returns one; it is a context manager
that stops the session on exit.

>>> import rcube
>>> with rcube.Session(scene="free", hand="hold", rate=1000, duration=60).start() as live:
...     live.set_force([0.0, 0.0, 1.0])       # W, N; send it again within the watchdog's 50 ms
...     st = live.state()                     # the latest tick: pose, force, torques, buttons, ...

Commands reach the loop through its lock-free parameters; a command the runtime refuses (a
force that is not finite or over ten times the limit, a point outside the workspace, a scene
that does not load or is not passive) raises ValueError with `.cause` naming why, and changes
nothing.
"""

from __future__ import annotations

import json
import os

import numpy as np

from . import _native

#: The state's keys and what each is (`state()`, here and on the service's client): one list,
#: the runtime's. Orientations are [w, x, y, z].
STATE_KEYS: dict[str, str] = dict(_native.STATE_KEYS)
VECTORS = ("position_w", "velocity_w", "orientation_wxyz", "wrist_q", "force_w", "force_cmd_w", "torque", "theta", "dtheta",
           "winding_temp_c", "torque_limit_nm")
MODES = ("enabled", "disabled", "paused")


def _state(raw) -> dict:
    st = dict(raw)
    for k in VECTORS:
        st[k] = np.array([float(x) for x in st[k]])  # (a NaN temperature comes as "nan")
    if st.get("hold_anchor_w") is not None:
        st["hold_anchor_w"] = np.asarray(st["hold_anchor_w"], dtype=float)
    return st


class LiveSession:
    """A running session (see the module's doc). `state()` never blocks the loop."""

    def __init__(self, native, device):
        self._n = native
        self.device = device
        self.summary: dict | None = None
        self.faults: list[dict] = []

    def state(self) -> dict:
        """The latest tick: the state's keys (`STATE_KEYS`: state, faults, is_homed, position_w,
        velocity_w, orientation_wxyz, force_w, theta, dtheta, torque, buttons, presence,
        winding_temp_c, torque_limit_nm), and what only the loop's own handle sees: tick, time_s
        (the sensors' time, s), wrist_q (rad), force_cmd_w (the controller's force before safety,
        N), scene, gravity_compensation, hold_anchor_w, hold_moving, external_scale."""
        return _state(self._n.state())

    @property
    def finished(self) -> bool:
        return self._n.finished()

    @property
    def limits(self) -> dict:
        return self._n.limits()

    def set_force(self, force) -> int:
        """An external force on the hand (W, N) under the watchdog; returns its update number."""
        return self._n.set_force([float(x) for x in np.asarray(force, dtype=float).reshape(3)])

    def clear_force(self) -> None:
        self._n.clear_force()

    def set_scene(self, scene: str, *, anchor=None, stiffness=None, damping=None, refuse_nonpassive: bool = True) -> list[str]:
        """Switch to a scene: a built-in one with its parameters, a shipped one, a scene file's path
        or its text. Returns the passivity check's warnings (none when refused: ValueError)."""
        a = None if anchor is None else [float(x) for x in np.asarray(anchor, dtype=float).reshape(3)]
        return self._n.set_scene(str(scene), a, stiffness, damping, bool(refuse_nonpassive))

    def set_gravity_compensation(self, on: bool) -> None:
        self._n.set_gravity_compensation(bool(on))

    def hold(self, target, stiffness: float | None = None, damping: float | None = None) -> None:
        """Hold the handle at `target` (W, absolute, m) through a spring; its anchor moves there from
        the handle at 50 mm/s."""
        self._n.hold([float(x) for x in np.asarray(target, dtype=float).reshape(3)], stiffness, damping)

    def move_object(self, obj: str | int, position, orientation=None, velocity=None) -> None:
        """Move a driven object (`motion = { type = "driven" }` in its scene) of the scene rendered,
        by name or index: its pivot to `position` (m, W from the workspace centre, as the scene's),
        turned by `orientation` (a quaternion [w, x, y, z] from the pose the scene defines), moving
        at `velocity` (m/s). Call it at the application's rate: the servo interpolates between the
        updates at its own (one interval late without a velocity, none with one). ValueError when
        refused."""
        p = [float(x) for x in np.asarray(position, dtype=float).reshape(3)]
        q = None if orientation is None else [float(x) for x in np.asarray(orientation, dtype=float).reshape(4)]
        v = None if velocity is None else [float(x) for x in np.asarray(velocity, dtype=float).reshape(3)]
        self._n.move_object(str(obj), p, q, v)

    def release(self) -> None:
        self._n.release()

    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"mode {mode!r}: one of {', '.join(MODES)}")
        self._n.set_mode(mode)

    def enable(self) -> None:
        self.set_mode("enabled")

    def disable(self) -> None:
        self.set_mode("disabled")

    def pause(self) -> None:
        self.set_mode("paused")

    def resume(self) -> None:
        self.set_mode("enabled")

    def clear(self) -> None:
        """Clear the latched faults (ValueError, cause "refused", for one that may not be)."""
        self._n.clear()

    def stop(self) -> dict:
        """Stop as `rcube run` does (force ramped out, compensation held then ramped out, the device
        disabled) and return the session's summary."""
        if self.summary is None:
            out = self._n.stop()
            self.summary, self.faults = out["summary"], out["faults"]
        return self.summary

    def __enter__(self) -> LiveSession:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def start(session) -> LiveSession:
    """A live session of an `rcube.Session`'s configuration (real time; no schedule; the telemetry
    is not kept in memory: record it to a file)."""
    cfg = session.runtime_config(realtime=True)
    cfg["keep_telemetry"] = False
    if not cfg.get("schedule"):
        cfg.pop("schedule", None)
    return LiveSession(_native.LiveSession(session.device._n, json.dumps(cfg, allow_nan=False)), session.device)


SERVICE: dict = dict(_native.SERVICE)


def service(device, config: dict, options: dict):
    """`_native.Service`: the live session `config` (a runtime configuration) on Zenoh, with
    the service's `options`. Zenoh's runtime is read from `ZENOH_RUNTIME` once, at its first use
    in the process: unless the caller set it, the service's own, smaller one
    (`_native.ZENOH_RUNTIME`: three workers, few blocking threads) is set here, by the program,
    before Zenoh starts."""
    os.environ.setdefault("ZENOH_RUNTIME", _native.ZENOH_RUNTIME)
    return _native.Service(device._n, json.dumps(config, allow_nan=False), json.dumps(options))
