"""MJCF (MuJoCo's XML) of a device, from its device description (`Device.params`, SI units).

The mechanism is modelled as the open tree of docs/MODEL.md §6, with the joint conventions of
`rcube.mujoco.closure` (joint values measured from the home pose θ = 0, the workspace centre,
where the bodies are placed):

- platform: three slide joints along U1, U2, U3 (R frame), mass GTM (wrist and handle
  included) at the wrist point W_r; sites "wrist" at W_r and "platform_p5_{i}" at p_i5;
- per leg i: crank{i} (hinge about U_a through S_i U_i, rotor inertia as armature) →
  coupler{i} (hinge about U_a at the crank tip; its value is −θ_i, so it translates; mass m_i2
  at the tip) → link4_{i} (hinge about U_i at p_i3) → link5_{i} (hinge about U_i at p_i4), site
  "leg{i}_p5" at its end; and crank3_{i}, the second crank, its own body (hinge about U_a
  through (S_i − l_i2) U_i).

Masses, centres of mass and the inertias of docs/MODEL.md §4 come from the device file: each
given inertia is about the axis the body rotates about (U_a for the cranks, U_i for the leg
links), about the body's centre of mass. MuJoCo needs a full inertia: the two other principal
moments are set to `off_axis` times the given one (a valid, positive choice that the device
file does not define). They cannot change the torques of the mechanism: every body rotates
only about its own axis, which is a principal axis, so neither I·ω̇ nor ω × I·ω has a component
from them. The coupler and the platform only translate (ω = 0): their rotational inertia is a
small positive value of no effect (`point_radius` sets it as m r²).

`frame="device"` builds the model in R with gravity g(R) (what `rcube verify` uses);
`frame="world"` puts the mechanism in a fixed body "base" rotated by C(W,R), upright in W with
gravity (0, 0, −g) (what `rcube export-mjcf` writes). `closed=True` closes the loops with
equality constraints (each leg at p_i5 and each parallelogram at the second crank's tip) and adds
motors on the three crank hinges; the open tree (`closed=False`) is what the projection check
needs: no constraints, contacts disabled, no damping, friction, springs or armature other than
the rotors'.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np

from ..extras import require
from .closure import LoopClosure, rotation_wr, triad

EYE = np.eye(3)
DEFAULT_SOLREF = (0.002, 1.0)
DEFAULT_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)


def _params(dev) -> dict:
    return dev.params if hasattr(dev, "params") else dev


def _v(x) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(x))


def mat_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w ≥ 0, of a rotation matrix."""
    r = np.asarray(r, dtype=np.float64)
    t = np.trace(r)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = np.array([s / 4, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s])
    else:
        k = int(np.argmax(np.diag(r)))
        i, j, m = k, (k + 1) % 3, (k + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[m, m])
        q = np.empty(4)
        q[0] = (r[m, j] - r[j, m]) / s
        q[1 + i] = s / 4
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + m] = (r[m, i] + r[i, m]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def axis_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * np.asarray(axis, dtype=np.float64)])


def _diag(axis_index: int, value: float, off_axis: float) -> np.ndarray:
    d = np.full(3, off_axis * value)
    d[axis_index] = value
    return d


class _Xml:
    def __init__(self):
        self.lines: list[str] = []
        self.depth = 0

    def add(self, text: str):
        self.lines.append("  " * self.depth + text)

    def open(self, text: str):
        self.add(text)
        self.depth += 1

    def close(self, tag: str):
        self.depth -= 1
        self.add(f"</{tag}>")


def build_mjcf(dev, *, frame: str = "world", closed: bool = True, visual: bool = True,
               timestep: float = 1e-3, integrator: str = "RK4",
               solref=DEFAULT_SOLREF, solimp=DEFAULT_SOLIMP,
               off_axis: float = 0.6, point_radius: float = 0.005,
               ctrl_limit: float = 100.0, hold_torque=None) -> str:
    """The MJCF text of a device (an rcube.Device or its `params` dict); see the module doc.

    hold_torque: optional (3,) crank torques stored as the keyframe "home" (θ = 0) controls,
    e.g. the gravity-compensation torque, so that the home keyframe holds still."""
    if frame not in ("world", "device"):
        raise ValueError(f"frame must be 'world' or 'device', got {frame!r}")
    p = _params(dev)
    legs = p["legs"]
    home = LoopClosure(p).alpha_home  # (3, 2) leg angles at θ = 0
    c_wr = rotation_wr(p)
    gravity = np.array([0.0, 0.0, -p["gravity"]]) if frame == "world" else c_wr.T @ np.array([0.0, 0.0, -p["gravity"]])
    s = np.array([leg["s"] for leg in legs])
    rgba_link, rgba_crank, rgba_plat = "0.55 0.6 0.7 1", "0.8 0.45 0.2 1", "0.2 0.5 0.8 1"

    x = _Xml()
    x.add(f"<mujoco model={quoteattr('rcube: ' + p['name'])}>")
    x.depth += 1
    x.add("<!-- Generated by rcube (rcube export-mjcf) from a device file: the R-CUBE mechanism of")
    x.add("     docs/MODEL.md, built in the device frame R"
          + (" inside the fixed body 'base', rotated by C(W,R)," if frame == "world" else ",")
          + " SI units.")
    x.add("     Joint values are measured from the home pose theta = 0 (the workspace centre).")
    x.add("     Inertias about axes other than each body's rotation axis are not in the device file:")
    x.add(f"     they are set to {off_axis} x the given one and do not enter the mechanism's dynamics. -->")
    x.add('<compiler angle="radian" inertiafromgeom="false" autolimits="true"/>')
    x.open(f'<option timestep="{timestep!r}" integrator="{integrator}" gravity="{_v(gravity)}">')
    x.add('<flag contact="disable"/>')
    x.close("option")
    center_w = c_wr @ s if frame == "world" else s
    x.add(f'<statistic center="{_v(center_w)}" extent="0.35"/>')
    x.open("<worldbody>")
    if visual and frame == "world":
        x.add('<light pos="0 0 1.5" dir="0 0 -1" directional="true"/>')
        x.add('<geom name="floor" type="plane" size="0.6 0.6 0.01" rgba="0.9 0.9 0.9 1" contype="0" conaffinity="0"/>')
    if frame == "world":
        x.open(f'<body name="base" quat="{_v(mat_to_quat(c_wr))}">')
    vis = 'contype="0" conaffinity="0" group="1"'

    def cap(a, b, rgba, r=0.004):
        if visual:
            x.add(f'<geom type="capsule" fromto="{_v(a)} {_v(b)}" size="{r!r}" rgba="{rgba}" {vis}/>')

    # platform: translates, slides along U1, U2, U3
    m_p = p["platform_mass"]
    x.open(f'<body name="platform" pos="{_v(s)}">')
    for k in range(3):
        x.add(f'<joint name="platform_u{k + 1}" type="slide" axis="{_v(EYE[k])}"/>')
    x.add(f'<inertial pos="0 0 0" mass="{m_p!r}" diaginertia="{_v(np.full(3, m_p * point_radius**2))}"/>')
    x.add('<site name="wrist" size="0.006" rgba="1 0.2 0.2 1"/>')
    for i, leg in enumerate(legs):
        _, a, n = triad(i)
        pa, pn = leg["platform_joint"]
        p5 = pa * EYE[a] + pn * EYE[n]
        x.add(f'<site name="platform_p5_{i + 1}" pos="{_v(p5)}" size="0.003"/>')
        cap(np.zeros(3), p5, rgba_plat, 0.005)
    if visual:
        x.add(f'<geom type="sphere" size="0.012" rgba="{rgba_plat}" {vis}/>')
    x.close("body")

    for i, leg in enumerate(legs):
        k = i + 1
        ii, a, n = triad(i)
        ui, ua, un = EYE[ii], EYE[a], EYE[n]
        pivot = leg["s"] * ui
        # crank i1 and the rotor
        x.open(f'<body name="crank{k}" pos="{_v(pivot)}">')
        rng = f' range="{-leg["theta_max"]!r} {leg["theta_max"]!r}"' if closed else ""
        x.add(f'<joint name="crank{k}" type="hinge" axis="{_v(ua)}" armature="{leg["rotor"]!r}"{rng}/>')
        x.add(f'<inertial pos="{_v(leg["lm1"] * un)}" mass="{leg["m1"]!r}" '
              f'diaginertia="{_v(_diag(a, leg["i1"], off_axis))}"/>')
        x.add(f'<site name="leg{k}_pivot" size="0.003"/>')
        cap(np.zeros(3), leg["l1"] * un, rgba_crank)
        if visual:
            x.add(f'<geom type="cylinder" fromto="{_v(-0.02 * ua)} {_v(0.02 * ua)}" size="0.01" rgba="0.3 0.3 0.3 1" {vis}/>')
        # coupler i2: translates with the crank tip
        x.open(f'<body name="coupler{k}" pos="{_v(leg["l1"] * un)}">')
        x.add(f'<joint name="coupler{k}" type="hinge" axis="{_v(ua)}"/>')
        x.add(f'<inertial pos="0 0 0" mass="{leg["m2"]!r}" diaginertia="{_v(np.full(3, leg["m2"] * point_radius**2))}"/>')
        x.add(f'<site name="leg{k}_tip" size="0.003"/>')
        x.add(f'<site name="leg{k}_coupler_back" pos="{_v(-leg["l2"] * ui)}" size="0.003"/>')
        ca, cn = leg["coupler_joint"]
        p3 = ca * ua + cn * un
        cap(-leg["l2"] * ui, np.zeros(3), rgba_crank)
        cap(np.zeros(3), p3, rgba_crank)
        # link i4 about U_i at p_i3, placed at its home angle
        x.open(f'<body name="link4_{k}" pos="{_v(p3)}" quat="{_v(axis_quat(ui, home[i, 0]))}">')
        x.add(f'<joint name="link4_{k}" type="hinge" axis="{_v(ui)}"/>')
        x.add(f'<inertial pos="{_v(leg["lm4"][0] * ua + leg["lm4"][1] * un)}" mass="{leg["m4"]!r}" '
              f'diaginertia="{_v(_diag(ii, leg["i4"], off_axis))}"/>')
        x.add(f'<site name="leg{k}_p3" size="0.003"/>')
        cap(np.zeros(3), leg["l4"] * ua, rgba_link)
        # link i5 about U_i at p_i4
        x.open(f'<body name="link5_{k}" pos="{_v(leg["l4"] * ua)}" quat="{_v(axis_quat(ui, home[i, 1]))}">')
        x.add(f'<joint name="link5_{k}" type="hinge" axis="{_v(ui)}"/>')
        x.add(f'<inertial pos="{_v(leg["lm5"][0] * ua + leg["lm5"][1] * un)}" mass="{leg["m5"]!r}" '
              f'diaginertia="{_v(_diag(ii, leg["i5"], off_axis))}"/>')
        x.add(f'<site name="leg{k}_p4" size="0.003"/>')
        x.add(f'<site name="leg{k}_p5" pos="{_v(leg["l5"] * ua)}" size="0.003"/>')
        cap(np.zeros(3), leg["l5"] * ua, rgba_link)
        x.close("body")
        x.close("body")
        x.close("body")
        x.close("body")
        # crank i3: the parallelogram's second crank, its own body
        x.open(f'<body name="crank3_{k}" pos="{_v((leg["s"] - leg["l2"]) * ui)}">')
        x.add(f'<joint name="crank3_{k}" type="hinge" axis="{_v(ua)}"/>')
        x.add(f'<inertial pos="{_v(leg["lm3"] * un)}" mass="{leg["m3"]!r}" '
              f'diaginertia="{_v(_diag(a, leg["i3"], off_axis))}"/>')
        x.add(f'<site name="leg{k}_crank3_tip" pos="{_v(leg["l3"] * un)}" size="0.003"/>')
        cap(np.zeros(3), leg["l3"] * un, rgba_crank)
        x.close("body")
    if frame == "world":
        x.close("body")
    x.close("worldbody")

    if closed:
        sr, si = _v(solref), _v(solimp)
        x.open("<equality>")
        for k in (1, 2, 3):
            x.add(f'<connect name="leg{k}_loop" site1="leg{k}_p5" site2="platform_p5_{k}" solref="{sr}" solimp="{si}"/>')
            x.add(f'<connect name="leg{k}_parallelogram" site1="leg{k}_crank3_tip" site2="leg{k}_coupler_back" '
                  f'solref="{sr}" solimp="{si}"/>')
        x.close("equality")
        x.open("<actuator>")
        for k in (1, 2, 3):
            x.add(f'<motor name="motor{k}" joint="crank{k}" gear="1" ctrlrange="{-ctrl_limit!r} {ctrl_limit!r}"/>')
        x.close("actuator")
        if hold_torque is not None:
            x.open("<keyframe>")
            x.add(f'<key name="home" qpos="{_v(np.zeros(18))}" ctrl="{_v(hold_torque)}"/>')
            x.close("keyframe")
    x.depth -= 1
    x.add("</mujoco>")
    return "\n".join(x.lines) + "\n"


def load_model(dev, **kwargs):
    """Compile build_mjcf(dev, **kwargs) into a mujoco.MjModel."""
    mujoco = require("mujoco", "compiling the MJCF")

    return mujoco.MjModel.from_xml_string(build_mjcf(dev, **kwargs))
