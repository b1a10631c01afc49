"""The slave: a MuJoCo world with a probe that tracks the master's handle through a coupling.

Each step (the world's time step, 1 ms by default) it takes the latest master sample, maps the
handle's position into the world (scale and offset; a clutch re-anchors the offset), moves the
coupling's reference through the stabiliser's slave port, applies the coupling's force
F_c = K (x_ref − x_p) + B (v_ref − v_p) to the probe, steps the world, and answers with the
force for the hand, −s F_c (the scale s keeps power the same on both sides), and the port's
energies. The probe's contact force is read from MuJoCo's contacts (`mj_contactForce`, turned
to the world frame and summed); the step also gives the independent figure the tests compare
it with, the constraint force on the probe's three slide joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _native
from ..extras import require
from .world import DEFAULT_ORIGIN, DEFAULT_WORLD

# The link's defaults, defined once in rcube-runtime (`teleop::TeleopConfig`).
LINK = dict(_native.TELEOP)

# The coupling's stiffness (N/m) and damping (N·s/m): stiff enough that an object of 300 N/m
# feels within 20 % of its stiffness through it (in series: 1/(1/K + 1/k)), damped near
# critically on the probe's 50 g.
COUPLING_STIFFNESS = 2000.0
COUPLING_DAMPING = 12.0
# The reference takes the mapped master's increments; what the passivity controller held back
# (the drift) it makes up at this share per step (a time constant of 50 ms), within the same
# controller: the drift closes while the link has energy to spare.
DRIFT_GAIN = 0.02
# The mapped master position is smoothed before the coupling (first order, Hz): the encoder's
# quantum (about 30 µm at the handle) would otherwise reach the probe as steps, and through
# the coupling's damper the hand as chatter. The coupling's damper acts on the reference's own
# velocity, so that the coupling stays a passive spring-damper.
SMOOTHING_HZ = 40.0


@dataclass
class Mapping:
    """Master (W, m) to slave (its world frame, m): x_s = scale (x_m − centre) + origin."""

    scale: float = 1.0
    origin: tuple = DEFAULT_ORIGIN
    # The handle button that clutches (1-based; 0: no clutch).
    clutch_button: int = 1

    def check(self) -> None:
        if not (math.isfinite(self.scale) and 0.05 <= self.scale <= 20.0):
            raise ValueError(f"mapping scale {self.scale}: must be a number from 0.05 to 20")
        if len(self.origin) != 3 or not all(math.isfinite(float(x)) for x in self.origin):
            raise ValueError(f"mapping origin {self.origin}: three finite numbers (m)")
        if not (isinstance(self.clutch_button, int) and 0 <= self.clutch_button <= 32):
            raise ValueError(f"clutch button {self.clutch_button}: 0 (none) to 32")


@dataclass
class SlaveCounts:
    received: int = 0
    taken: int = 0
    stale: int = 0
    out_of_order: int = 0
    malformed: int = 0
    steps: int = 0


def _vec(m, k) -> np.ndarray:
    v = np.asarray(m[k], dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(k)
    return v


class Slave:
    """A MuJoCo world with a probe, as a teleoperation slave (see the module's note)."""

    def __init__(self, centre, *, world: str | None = None, mapping: Mapping | None = None, stabiliser: str = "tdpa",
                 timeout: float = LINK["timeout_margin"], wave_b: float = LINK["wave_b"], stiffness: float = COUPLING_STIFFNESS,
                 damping: float = COUPLING_DAMPING, smoothing_hz: float = SMOOTHING_HZ, reserve: float = LINK["reserve"],
                 origin_name: str = "<default world>"):
        mujoco = require("mujoco", "the MuJoCo slave")

        if stabiliser not in ("tdpa", "wave", "none"):
            raise ValueError(f"stabiliser {stabiliser!r}: one of tdpa, wave, none")
        for name, v in (("timeout", timeout), ("wave_b", wave_b), ("stiffness", stiffness), ("damping", damping),
                        ("smoothing_hz", smoothing_hz)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"slave {name} {v}: must be a positive number")
        self.mj = mujoco
        try:
            self.model = mujoco.MjModel.from_xml_string(world or DEFAULT_WORLD)
        except ValueError as e:
            raise ValueError(f"{origin_name}: not a MuJoCo world MuJoCo loads: {e}") from None
        m = self.model
        self.probe_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "probe")
        self.probe_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "probe")
        if self.probe_body < 0 or self.probe_geom < 0:
            raise ValueError(f"{origin_name}: the world needs a body and a geom named \"probe\"")
        joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"probe_{a}") for a in "xyz"]
        if min(joints) < 0:
            raise ValueError(f"{origin_name}: the probe needs slide joints probe_x, probe_y, probe_z")
        for j, axis in zip(joints, np.eye(3), strict=True):
            if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_SLIDE or not np.allclose(m.jnt_axis[j], axis):
                a = "xyz"[int(np.argmax(axis))]
                raise ValueError(f"{origin_name}: joint {m.joint(j).name} must slide along the world's {a}")
        self.qadr = np.array([m.jnt_qposadr[j] for j in joints])
        self.dadr = np.array([m.jnt_dofadr[j] for j in joints])
        self.data = mujoco.MjData(m)
        self.dt = float(m.opt.timestep)
        self.centre = np.asarray(centre, dtype=float)
        self.mapping = mapping or Mapping()
        self.mapping.check()
        self.stabiliser = stabiliser
        self.timeout = timeout
        self.wave_b = wave_b
        self.k, self.c = stiffness, damping
        self.reserve = reserve
        self.smooth = 1.0 - math.exp(-2 * math.pi * smoothing_hz * self.dt)
        self.port = _native.TdpaPort()
        self.counts = SlaveCounts()
        self.shift = np.zeros(3)  # the clutch's re-anchoring of the origin
        self.data.qpos[self.qadr] = self.mapping.origin
        mujoco.mj_forward(m, self.data)
        self.ref = np.array(self.mapping.origin, dtype=float)  # the coupling's reference
        self.v_ref = np.zeros(3)
        self.target = self.ref.copy()  # the mapped master
        self.smoothed = self.ref.copy()
        self.last = None  # the latest master sample taken
        self.last_seq = -1
        self.last_arrival = -math.inf
        self.clutched = False
        self.seq = 0
        self.force = np.zeros(3)  # the coupling's force on the probe (N)
        self.contact = np.zeros(3)
        self.joint_contact = np.zeros(3)
        self.remote_in = 0.0

    # --- the link ---------------------------------------------------------------------------

    def receive(self, m, now: float) -> str | None:
        """Take a master sample (a dict of `TeleopMaster`'s fields) received at `now`; None, or why
        it was dropped (malformed, stale, out_of_order), counted."""
        self.counts.received += 1
        try:
            seq, stamp = int(m["seq"]), float(m["stamp"])
            x, v, w = _vec(m, "position"), _vec(m, "velocity"), _vec(m, "wave")
            e_in = float(m["energy_in"])
            buttons = int(m["buttons"])
            if not (math.isfinite(stamp) and math.isfinite(e_in) and e_in >= 0):
                raise ValueError("stamp")
        except (KeyError, TypeError, ValueError):
            self.counts.malformed += 1
            return "malformed"
        if now - stamp > self.timeout or stamp - now > LINK["future_slack"]:
            self.counts.stale += 1
            return "stale"
        if seq <= self.last_seq and now - self.last_arrival <= self.timeout:
            self.counts.out_of_order += 1
            return "out_of_order"
        self.last_seq = seq
        self.last = {"x": x, "v": v, "wave": w, "energy_in": e_in, "buttons": buttons, "stamp": stamp}
        self.last_arrival = now
        self.counts.taken += 1
        return None

    def _mapped(self, x) -> np.ndarray:
        mp = self.mapping
        return mp.scale * (np.asarray(x) - self.centre) + np.asarray(mp.origin) + self.shift

    # --- a step -----------------------------------------------------------------------------

    def step(self, now: float) -> dict:
        """One step of the world at `now`; the sample to send the master."""
        mj, m, d = self.mj, self.model, self.data
        s = self.mapping.scale
        xp = d.qpos[self.qadr].copy()
        vp = d.qvel[self.dadr].copy()
        fresh = self.last is not None and now - self.last_arrival <= self.timeout
        wave_back = np.zeros(3)
        clutch = self.mapping.clutch_button
        pressed = fresh and clutch > 0 and bool(self.last["buttons"] >> (clutch - 1) & 1)
        if pressed != self.clutched:
            if not pressed and fresh:
                # Released: the master's handle maps to where the reference is held, no jump.
                self.shift += self.ref - self._mapped(self.last["x"])
                self.smoothed = self.ref.copy()
            self.clutched = pressed
        if fresh:
            self.remote_in = self.last["energy_in"]
        if self.stabiliser == "wave":
            if fresh and not self.clutched:
                u = self.last["wave"]
                # The coupling in the master's units (x/s, F·s: k s², c s²).
                f_m, xd, wave_back = _native.wave_slave(list(u), list(self.ref / s), list(xp / s), list(vp / s),
                                                        self.k * s * s, self.c * s * s, self.dt, self.wave_b)
                f_m, xd, wave_back = np.array(f_m), np.array(xd), np.array(wave_back)
                self.port.observe(-float(f_m @ xd) * self.dt)
                self.v_ref = xd * s
                self.ref = self.ref + self.v_ref * self.dt
                self.target = self._mapped(self.last["x"])
                self.force = f_m / s
            else:
                self.v_ref = np.zeros(3)
                self.force = self.k * (self.ref - xp) - self.c * vp
        else:
            before = self.smoothed.copy()
            if fresh and not self.clutched:
                self.target = self._mapped(self.last["x"])
                self.smoothed += self.smooth * (self.target - self.smoothed)
            dx = self.smoothed - before if not self.clutched else np.zeros(3)
            # The slave port on the reference's displacement, in the master's units (F s, Δx / s):
            # the coupling's force over the step is F₀ + G Δx, G = k + c/T.
            f0 = self.k * (self.ref - xp) - self.c * vp
            g = self.k + self.c / self.dt
            control = self.stabiliser == "tdpa"
            dx_m = np.array(self.port.slave(list(f0 * s), g * s * s, list(dx / s), self.remote_in, self.reserve, control))
            if control and not self.clutched:
                # The drift the controller left, made up with the energy to spare.
                drift = DRIFT_GAIN * (self.smoothed - self.ref - dx_m * s)
                # (So that the two parts' energies add up to the whole step's: F₀·Δ + G |Δ|².)
                f1 = f0 + 2 * g * dx_m * s
                dx_m = dx_m + np.array(self.port.slave_spare(list(f1 * s), g * s * s, list(drift / s), self.remote_in,
                                                             self.reserve))
            self.ref = self.ref + dx_m * s
            self.v_ref = dx_m * s / self.dt
            self.force = self.k * (self.ref - xp) + self.c * (self.v_ref - vp)
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[self.dadr] = self.force
        mj.mj_step(m, d)
        self.contact = self.contact_force()
        self.joint_contact = d.qfrc_constraint[self.dadr].copy()
        self.counts.steps += 1
        self.seq += 1
        silent = self.clutched or (self.last is None)
        hand = np.zeros(3) if silent or self.stabiliser == "wave" else -s * self.force
        return {
            "seq": self.seq,
            "stamp": now,
            "force": hand.tolist(),
            "wave": wave_back.tolist(),
            "energy_in": self.port.e_in,
            "energy_out": self.port.e_out,
            "dissipated": self.port.dissipated,
            "observed": self.port.observed(self.remote_in),
            "contact": self.contact.tolist(),
            "clutched": self.clutched,
        }

    def contact_force(self) -> np.ndarray:
        """The world's force on the probe from its contacts (N, world frame): each contact's
        force from `mj_contactForce`, in the contact's frame (normal first), turned to the world
        and signed for the probe."""
        mj, m, d = self.mj, self.model, self.data
        total = np.zeros(3)
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if self.probe_geom not in (c.geom1, c.geom2):
                continue
            mj.mj_contactForce(m, d, i, f6)
            frame = np.asarray(c.frame).reshape(3, 3)  # rows: the normal and two tangents
            f_world = frame.T @ f6[:3]
            # The force acts on geom2 along the normal (from geom1 to geom2); on geom1 opposite.
            total += f_world if c.geom2 == self.probe_geom else -f_world
        return total

    def in_contact(self) -> bool:
        d = self.data
        return any(self.probe_geom in (d.contact[i].geom1, d.contact[i].geom2) for i in range(d.ncon))

    @property
    def probe(self) -> np.ndarray:
        return self.data.qpos[self.qadr].copy()

    def state(self) -> dict:
        """What `teleop/slave_state` carries."""
        c = self.counts
        return {
            "time": float(self.data.time),
            "probe": self.probe.tolist(),
            "reference": self.ref.tolist(),
            "target": self.target.tolist(),
            "force": self.force.tolist(),
            "contact": self.contact.tolist(),
            "in_contact": self.in_contact(),
            "clutched": self.clutched,
            "stabiliser": self.stabiliser,
            "scale": self.mapping.scale,
            "origin": list(self.mapping.origin),
            "shift": self.shift.tolist(),
            "energy_in_j": self.port.e_in,
            "energy_out_j": self.port.e_out,
            "dissipated_j": self.port.dissipated,
            "observed_j": self.port.observed(self.remote_in),
            "counts": c.__dict__.copy(),
        }


def load_world(path: str | None) -> tuple[str | None, str]:
    """The MJCF text of `--scene FILE.xml` (None: the default world) and its name for messages."""
    if path is None:
        return None, "<default world>"
    try:
        with open(path, encoding="utf-8") as f:
            return f.read(), path
    except OSError as e:
        raise ValueError(f"{path}: {e.strerror or e}") from None


