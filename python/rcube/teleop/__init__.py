"""Teleoperation: the device as the master of a MuJoCo slave.

- `slave.Slave`: the world, the probe and its coupling, the slave's port;
- `lockstep.run`: master, slave and an impaired link in one process, deterministic;
- `process`: the slave as its own process on Zenoh (`rcube slave mujoco`), and `rcube teleop`;
- `metrics`: the summary's figures and the stability criterion.

The master's port, TDPA, wave variables and the link's impairment are rcube-runtime's
(`rcube_runtime::teleop`), through `rcube._native`.
"""
