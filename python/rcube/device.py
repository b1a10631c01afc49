"""`rcube.Device`: the model of one device, numpy in and out.

Every call takes one state, shape (3,), or a batch of N, shape (N, 3) (any float dtype, any
memory layout), and returns the same leading shape. Batches run in Rust with the GIL released.
A (3,) argument next to (N, 3) ones is broadcast. Positions, velocities and forces are in the
device frame R unless ``frame="world"``; SI units throughout (m, rad, N, N·m). ``force`` is the
force the device applies to the hand (docs/MODEL.md §5).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import _native

_FRAMES = ("device", "world")

GRAVITY_PART_NAMES = ("platform_and_legs_normal", "legs_in_plane", "parallelograms", "total")
TORQUE_PART_NAMES = (
    "lagrangian",
    "newton_euler",
    "gravity_platform_and_legs_normal",
    "gravity_legs_in_plane",
    "gravity_parallelograms",
    "gravity",
    "task",
    "total",
)
BODY_NAMES = tuple(
    f"{body}{i}" for i in (1, 2, 3) for body in ("crank", "coupler", "crank3_", "link4_", "link5_")
) + ("platform",)
POINT_NAMES = ("pivot", "tip", "crank3_pivot", "crank3_tip", "p3", "p4", "p5")


def _frame(frame: str) -> bool:
    if frame not in _FRAMES:
        raise ValueError(f"frame must be 'device' (R) or 'world' (W), got {frame!r}")
    return frame == "world"


def _real_array(name: str, x) -> np.ndarray:
    """x as float64, refusing what would lose information on the way (complex numbers, text)."""
    try:
        raw = np.asarray(x)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{name} must be an array of numbers: {e}") from None
    if np.iscomplexobj(raw):
        raise ValueError(f"{name} must be real numbers, got complex {raw.tolist()}")
    try:
        return raw.astype(np.float64, copy=False)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{name} must be an array of numbers: {e}") from None


def _vectors(name: str, v) -> np.ndarray:
    a = _real_array(name, v)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got {a.shape}")
    return a


def _positive(name: str, x) -> float:
    if isinstance(x, bool) or np.iscomplexobj(x):
        raise ValueError(f"{name} must be a real number, got {x!r}")
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {x!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive finite number, got {v}")
    return v


class _Batch:
    """Inputs brought to (N, 3) C-contiguous float64, remembering whether the call was single."""

    def __init__(self, **inputs: Any):
        arrays = {}
        batch = None
        for name, x in inputs.items():
            if x is None:
                continue
            a = _real_array(name, x)
            if a.ndim == 2 and a.shape[1] == 3:
                if batch is not None and a.shape[0] != batch:
                    shapes = ", ".join(f"{k} {np.shape(v)}" for k, v in inputs.items() if v is not None)
                    raise ValueError(f"batch inputs must have the same length: {shapes}")
                batch = a.shape[0]
            elif a.shape != (3,):
                raise ValueError(f"{name} must have shape (3,) or (N, 3), got {a.shape}")
            arrays[name] = a
        self.single = batch is None
        n = 1 if batch is None else batch
        for k, v in arrays.items():
            if v.ndim == 1:
                # one state: a (1, 3) view, broadcast (copied) only next to a batch
                v = v.reshape(1, 3) if n == 1 else np.broadcast_to(v, (n, 3))
            if not v.flags.c_contiguous:
                v = np.ascontiguousarray(v)
            arrays[k] = v
        self.arrays = arrays

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.arrays:
            # A required input given as None (an optional one is read with `get`).
            raise ValueError(f"{name} must be an array of shape (3,) or (N, 3), got None")
        return self.arrays[name]

    def get(self, name: str) -> np.ndarray | None:
        return self.arrays.get(name)

    def call(self, fn, *args, **kwargs) -> np.ndarray:
        try:
            out = fn(*args, **kwargs)
        except ValueError as e:
            if not hasattr(e, "row"):
                raise
            err = ValueError(self._message(e))
            err.row = None if self.single else e.row
            raise err from None
        return out[0] if self.single else out

    def _message(self, e: ValueError) -> str:
        """The native error's place (its `row`, `input`, `col` attributes) in the caller's shape."""
        if hasattr(e, "input"):
            at = f"{e.input}[{e.col}]" if self.single else f"{e.input}[{e.row}, {e.col}]"
            return f"{at} is {e.reason}"
        return e.reason if self.single else f"state {e.row}: {e.reason}"


class Device:
    """A validated device description (constant) with the model's algorithms over it."""

    def __init__(self, native: _native.Device):
        self._n = native
        self.params: dict = native.params()
        self.C_WR = np.array(native.c_wr())
        self.gravity = np.array(native.gravity_r())
        self.theta_max = np.array(native.theta_max())

    # -- construction -------------------------------------------------------------------
    @classmethod
    def prototype(cls) -> Device:
        """The paper's prototype (devices/prototype.toml, compiled into the package)."""
        return cls(_native.Device.prototype())

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> Device:
        """Load and validate a device file; ValueError (OSError if unreadable) names the problem."""
        return cls(_native.Device.from_toml(os.fspath(path)))

    @classmethod
    def from_toml_str(cls, text: str, origin: str = "<string>") -> Device:
        return cls(_native.Device.from_toml_str(text, origin))

    @classmethod
    def load(cls, path: str | os.PathLike | None) -> Device:
        """`path` or, if None, the prototype."""
        return cls.prototype() if path is None else cls.from_toml(path)

    @staticmethod
    def prototype_toml() -> str:
        return _native.Device.prototype_toml()

    def to_toml(self) -> str:
        return self._n.to_toml()

    @property
    def name(self) -> str:
        return self.params["name"]

    def __repr__(self) -> str:
        return f"rcube.Device({self.name!r})"

    # -- frames and workspace ------------------------------------------------------------
    def to_world(self, v) -> np.ndarray:
        """v(W) = C(W,R) v(R), for (..., 3) arrays."""
        return _vectors("v", v) @ self.C_WR.T

    def to_device(self, v) -> np.ndarray:
        """v(R) = C(W,R)ᵀ v(W), for (..., 3) arrays."""
        return _vectors("v", v) @ self.C_WR

    @property
    def workspace_center(self) -> np.ndarray:
        return np.array([leg["s"] for leg in self.params["legs"]])

    @property
    def workspace_half_sides(self) -> np.ndarray:
        return np.array([leg["l1"] * np.sin(t) for leg, t in zip(self.params["legs"], self.theta_max)])

    @property
    def workspace_bounds(self) -> np.ndarray:
        """(3, 2): [min, max] of the workspace cube along U1, U2, U3 (m)."""
        c, h = self.workspace_center, self.workspace_half_sides
        return np.stack([c - h, c + h], axis=1)

    def workspace_corners(self, frame: str = "device") -> np.ndarray:
        """(8, 3), eq. (1)."""
        c = np.array(self._n.workspace_corners())
        return self.to_world(c) if _frame(frame) else c

    def leg_reach(self) -> list[dict]:
        """Per leg: min/max of |p_i5 − p_i3| over the whole workspace, where, and the singular radii."""
        return self._n.leg_reach()

    # -- kinematics (eqs. 1-4) -------------------------------------------------------------
    def forward_kinematics(self, theta, frame: str = "device") -> np.ndarray:
        b = _Batch(theta=theta)
        p = b.call(self._n.forward_kinematics, b["theta"])
        return self.to_world(p) if _frame(frame) else p

    def inverse_kinematics(self, p, frame: str = "device") -> np.ndarray:
        """Joint angles for wrist points; ValueError naming the point outside the workspace."""
        b = _Batch(p=self.to_device(p) if _frame(frame) else p)
        return b.call(self._n.inverse_kinematics, b["p"])

    def jacobian(self, theta, frame: str = "device") -> np.ndarray:
        """J = ∂W_r/∂θ, (..., 3, 3); in W: C(W,R) J."""
        b = _Batch(theta=theta)
        j = b.call(self._n.jacobian, b["theta"])
        return self.C_WR @ j if _frame(frame) else j

    def cartesian_velocity(self, theta, dtheta, frame: str = "device") -> np.ndarray:
        b = _Batch(theta=theta, dtheta=dtheta)
        v = b.call(self._n.cartesian_velocity, b["theta"], b["dtheta"])
        return self.to_world(v) if _frame(frame) else v

    def joint_velocity(self, theta, v, frame: str = "device") -> np.ndarray:
        b = _Batch(theta=theta, v=self.to_device(v) if _frame(frame) else v)
        return b.call(self._n.joint_velocity, b["theta"], b["v"])

    def cartesian_acceleration(self, theta, dtheta, ddtheta, frame: str = "device") -> np.ndarray:
        b = _Batch(theta=theta, dtheta=dtheta, ddtheta=ddtheta)
        a = b.call(self._n.cartesian_acceleration, b["theta"], b["dtheta"], b["ddtheta"])
        return self.to_world(a) if _frame(frame) else a

    def joint_acceleration(self, theta, dtheta, a, frame: str = "device") -> np.ndarray:
        b = _Batch(theta=theta, dtheta=dtheta, a=self.to_device(a) if _frame(frame) else a)
        return b.call(self._n.joint_acceleration, b["theta"], b["dtheta"], b["a"])

    def leg_angles(self, theta) -> np.ndarray:
        """(..., 3, 2): (α_i1, α_i2) of each leg (rad)."""
        b = _Batch(theta=theta)
        return b.call(self._n.leg_angles, b["theta"])

    def joint_points(self, theta, frame: str = "device") -> dict[str, np.ndarray]:
        """Joint centres, each (..., 3 legs, 3): pivot, tip, crank3_pivot, crank3_tip, p3, p4, p5."""
        b = _Batch(theta=theta)
        pts = b.call(self._n.joint_points, b["theta"])
        if _frame(frame):
            pts = self.to_world(pts)
        return {name: pts[..., k, :] for k, name in enumerate(POINT_NAMES)}

    def body_poses(self, theta, frame: str = "device") -> dict[str, dict[str, np.ndarray]]:
        """Per body (crank1, coupler1, crank3_1, link4_1, link5_1, ..., platform): rotation
        (..., 3, 3) with the body axes as columns, frame origin and centre of mass (..., 3)."""
        b = _Batch(theta=theta)
        raw = b.call(self._n.body_poses, b["theta"])
        out = {}
        for k, name in enumerate(BODY_NAMES):
            rot = raw[..., k, :9].reshape(raw.shape[:-2] + (3, 3))
            pos, com = raw[..., k, 9:12], raw[..., k, 12:15]
            if _frame(frame):
                rot, pos, com = self.C_WR @ rot, self.to_world(pos), self.to_world(com)
            out[name] = {"rotation": rot, "position": pos, "com": com}
        return out

    # -- statics (eqs. 5-18) ---------------------------------------------------------------
    def task_torque(self, theta, force, frame: str = "device") -> np.ndarray:
        """Eq. (7): Jᵀ F."""
        b = _Batch(theta=theta, force=self.to_device(force) if _frame(frame) else force)
        return b.call(self._n.task_torque, b["theta"], b["force"])

    def gravity_torque(self, theta) -> np.ndarray:
        """τ_g(θ): the torque that holds the mechanism still against gravity (eq. 18, F = 0)."""
        b = _Batch(theta=theta)
        return b.call(self._n.gravity_torque, b["theta"])

    def winding_temperature(self, torque, dt: float, start: float | None = None) -> np.ndarray:
        """The motors' winding temperatures (°C) after each row of `torque` (N·m, shape (N, 3)),
        each held for `dt` s, from `start` °C (the device file's ambient by default): the
        runtime's thermal model (`[thermal]`, docs/SAFETY.md), as its safety layer steps it."""
        t = np.ascontiguousarray(np.asarray(torque, dtype=np.float64).reshape(-1, 3))
        return self._n.winding_temperature(t, float(dt), None if start is None else float(start))

    def thermal_torque_limit(self, temp) -> np.ndarray:
        """The torque limit (N·m) the thermal derating allows at winding temperature `temp` (°C):
        the peak torque up to the derating band, the continuous rating at the winding's limit."""
        t = np.asarray(temp, dtype=float)
        return np.array(self._n.thermal_torque_limit([float(x) for x in t.ravel()])).reshape(t.shape)

    def gravity_torque_parts(self, theta) -> dict[str, np.ndarray]:
        """τ_g by source: platform_and_legs_normal (eq. 8), legs_in_plane (eqs. 10-14),
        parallelograms (eq. 17), total (eq. 18)."""
        b = _Batch(theta=theta)
        raw = b.call(self._n.gravity_parts, b["theta"])
        return {name: raw[..., k, :] for k, name in enumerate(GRAVITY_PART_NAMES)}

    def static_torque(self, theta, force=None, frame: str = "device") -> np.ndarray:
        """Quasi-static τ = τ_g(θ) + J(θ)ᵀ F (eq. 18 with the convention of MODEL.md §5)."""
        tau = self.gravity_torque(theta)
        if force is not None:
            tau = tau + self.task_torque(theta, force, frame=frame)
        return tau

    # -- dynamics (eqs. 19-26) -------------------------------------------------------------
    def mass_matrix(self, theta) -> np.ndarray:
        """M(θ), (..., 3, 3), rotors included (kg·m²)."""
        b = _Batch(theta=theta)
        return b.call(self._n.mass_matrix, b["theta"])

    def bias(self, theta, dtheta) -> np.ndarray:
        """h(θ, θ̇): Coriolis and centrifugal torques."""
        b = _Batch(theta=theta, dtheta=dtheta)
        return b.call(self._n.bias, b["theta"], b["dtheta"])

    def inverse_dynamics(self, theta, dtheta, ddtheta, force=None, gravity: bool = True,
                         frame: str = "device") -> np.ndarray:
        """τ = M θ̈ + h + τ_g + Jᵀ F (N·m)."""
        b = _Batch(theta=theta, dtheta=dtheta, ddtheta=ddtheta,
                   force=self.to_device(force) if force is not None and _frame(frame) else force)
        return b.call(self._n.inverse_dynamics, b["theta"], b["dtheta"], b["ddtheta"], b.get("force"), bool(gravity))

    def inverse_dynamics_parts(self, theta, dtheta, ddtheta, force=None, gravity: bool = True,
                               frame: str = "device") -> dict[str, np.ndarray]:
        """The paper's split (eq. 26): lagrangian (eq. 22), newton_euler (eqs. 23-25), gravity
        and its three sources, task (eq. 7), total."""
        b = _Batch(theta=theta, dtheta=dtheta, ddtheta=ddtheta,
                   force=self.to_device(force) if force is not None and _frame(frame) else force)
        raw = b.call(self._n.inverse_dynamics_parts, b["theta"], b["dtheta"], b["ddtheta"], b.get("force"), bool(gravity))
        return {name: raw[..., k, :] for k, name in enumerate(TORQUE_PART_NAMES)}

    def forward_dynamics(self, theta, dtheta, tau, force=None, gravity: bool = True,
                         frame: str = "device") -> np.ndarray:
        """θ̈ = M⁻¹ (τ − h − τ_g − Jᵀ F): F the force the device applies to the hand."""
        b = _Batch(theta=theta, dtheta=dtheta, tau=tau,
                   force=self.to_device(force) if force is not None and _frame(frame) else force)
        return b.call(self._n.forward_dynamics, b["theta"], b["dtheta"], b["tau"], b.get("force"), bool(gravity))

    def kinetic_energy(self, theta, dtheta) -> np.ndarray | float:
        b = _Batch(theta=theta, dtheta=dtheta)
        return b.call(self._n.kinetic_energy, b["theta"], b["dtheta"])

    def potential_energy(self, theta) -> np.ndarray | float:
        """V = −Σ m g·x over every body, zero at the origin O (J)."""
        b = _Batch(theta=theta)
        return b.call(self._n.potential_energy, b["theta"])

    # -- the passive wrist (§3b) -----------------------------------------------------------
    def wrist_angles(self, readings) -> np.ndarray:
        """Potentiometer readings → joint angles q = gain · (reading − offset) (rad)."""
        b = _Batch(readings=readings)
        return b.call(self._n.wrist_angles, b["readings"])

    def wrist_readings(self, q) -> np.ndarray:
        b = _Batch(q=q)
        return b.call(self._n.wrist_readings, b["q"])

    def handle_rotation(self, q, frame: str = "world") -> np.ndarray:
        """Handle orientation (..., 3, 3) from the wrist angles; in W by default (identity at q = 0)."""
        b = _Batch(q=q)
        r = b.call(self._n.handle_rotation, b["q"])
        return r if _frame(frame) else self.C_WR.T @ r

    def handle_quaternion(self, q) -> np.ndarray:
        """Handle orientation in W as a unit quaternion (w, x, y, z), w ≥ 0."""
        b = _Batch(q=q)
        return b.call(self._n.handle_quaternion, b["q"])

    def handle_pose(self, theta, readings, frame: str = "world") -> tuple[np.ndarray, np.ndarray]:
        """6-DoF handle pose: wrist point and orientation from encoders and potentiometers (one
        state, or batches of the same length)."""
        p = self.forward_kinematics(theta, frame=frame)
        r = self.handle_rotation(self.wrist_angles(readings), frame=frame)
        if p.shape[:-1] != r.shape[:-2]:
            raise ValueError(f"theta and readings must be one state each or batches of one length, "
                             f"got {np.shape(theta)} and {np.shape(readings)}")
        return p, r


def link_length(side: float, theta_total: float) -> float:
    """Eq. (2): crank length for a workspace side (m) and a total sweep θ_T (rad)."""
    return _native.link_length(_positive("side", side), _positive("theta_total", theta_total))


def total_sweep(side: float, l1: float) -> float:
    """Eq. (2) inverted: θ_T (rad) for a workspace side and a crank length (m)."""
    return _native.total_sweep(_positive("side", side), _positive("l1", l1))
