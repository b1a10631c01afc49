"""The slave's default world: the paper's list of things to feel, in MuJoCo (MJCF). The slave's
frame has z up and the table's top at z = 0; the probe is a sphere on three slide joints (a
point contact, as the master renders), its weight compensated, driven only by the coupling.

- `table`: a stiff surface (solref 2 ms), friction 0.5;
- `stiff`: a block stiffer still, and `soft`: a pad with a slow contact (solref 50 ms);
- `spring`: a plate on a 300 N/m spring, a compliant object of known stiffness;
- `ice`: a patch of friction 0.01; `rough`: ridges 1 mm high every 5 mm;
- `box`: a 0.4 kg box with friction 0.4 that slides when pushed (about 1.6 N).
"""

from __future__ import annotations

# The probe's radius (m) and mass (kg).
PROBE_RADIUS = 0.006
PROBE_MASS = 0.05
# Where the master's workspace centre maps to by default: a gap of 4 mm above the table, so a
# `push` (15 mm down) presses into it.
DEFAULT_ORIGIN = (0.0, 0.0, PROBE_RADIUS + 0.004)
# The spring plate's stiffness (N/m) and its top at rest (m), and where it stands.
SPRING_STIFFNESS = 300.0
SPRING_AT = (-0.04, 0.0)
SPRING_TOP = 0.02


def _ridges() -> str:
    out = []
    for k in range(8):
        x = -0.015 + 0.005 * k
        out.append(
            f'<geom name="ridge{k}" type="capsule" fromto="{x:.4f} -0.055 0.001 {x:.4f} -0.025 0.001" size="0.001" '
            'friction="0.3" solref="0.002 1" rgba="0.55 0.4 0.3 1"/>'
        )
    return "\n      ".join(out)


DEFAULT_WORLD = f"""<mujoco model="rcube-teleop-world">
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
  <default>
    <geom condim="3" solref="0.02 1"/>
  </default>
  <worldbody>
    <light pos="0 0 1" dir="0 0 -1"/>
    <geom name="table" type="box" pos="0 0 -0.02" size="0.2 0.2 0.02" friction="0.5" solref="0.002 1" rgba="0.6 0.6 0.6 1"/>
    <geom name="stiff" type="box" pos="0.035 0.04 0.01" size="0.01 0.01 0.01" solref="0.002 1" rgba="0.3 0.3 0.8 1"/>
    <geom name="soft" type="box" pos="-0.035 -0.04 0.006" size="0.012 0.012 0.006" solref="0.05 1" solimp="0.5 0.9 0.01"
          rgba="0.8 0.5 0.5 1"/>
    <geom name="ice" type="box" pos="0.0 0.04 0.0005" size="0.015 0.015 0.0005" friction="0.01 0.005 0.0001"
          solref="0.002 1" rgba="0.7 0.9 1 1"/>
    <body name="rough" pos="0 0 0">
      {_ridges()}
    </body>
    <body name="spring" pos="{SPRING_AT[0]} {SPRING_AT[1]} {SPRING_TOP - 0.002}" gravcomp="1">
      <joint name="spring" type="slide" axis="0 0 1" stiffness="{SPRING_STIFFNESS}" damping="1" range="-0.015 0.005"
             limited="true"/>
      <geom name="plate" type="box" size="0.012 0.012 0.002" mass="0.02" solref="0.002 1" rgba="0.4 0.8 0.4 1"/>
    </body>
    <body name="box" pos="0.045 0.0 0.012">
      <freejoint name="box"/>
      <geom name="box" type="box" size="0.012 0.012 0.012" mass="0.4" friction="0.4" solref="0.002 1" rgba="0.8 0.7 0.3 1"/>
    </body>
    <body name="probe" pos="0 0 0" gravcomp="1">
      <joint name="probe_x" type="slide" axis="1 0 0"/>
      <joint name="probe_y" type="slide" axis="0 1 0"/>
      <joint name="probe_z" type="slide" axis="0 0 1"/>
      <geom name="probe" type="sphere" size="{PROBE_RADIUS}" mass="{PROBE_MASS}" friction="0.01 0.005 0.0001"
            rgba="0.9 0.2 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
"""
