"""The device summary that `rcube info` and `make demo` print: workspace, link design, the
largest gravity torque over the workspace, and the torques of a sample motion."""

from __future__ import annotations

import numpy as np

from .device import Device, total_sweep


def workspace_grid(dev: Device, step: float = 0.005) -> np.ndarray:
    """Points of the workspace cube on a regular grid (R frame), (N, 3); the paper's Figure 8
    uses 5 mm."""
    axes = []
    for lo, hi in dev.workspace_bounds:
        n = int(round((hi - lo) / step))
        axes.append(np.linspace(lo, hi, n + 1))
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([x.ravel() for x in g], axis=1)


def sample_motion(dev: Device, freq_hz: float = 7.0, range_m: float = 0.04, periods: float = 2.0,
                  samples: int = 2001) -> dict[str, np.ndarray]:
    """A sinusoid along x(W) of `range_m` total range centred at the workspace centre (the
    paper's Figure 9 motion): wrist position, velocity, acceleration in R and joint states."""
    t = np.linspace(0.0, periods / freq_hz, samples)
    w = 2.0 * np.pi * freq_hz
    amp = range_m / 2.0
    ex = dev.to_device(np.array([1.0, 0.0, 0.0]))
    p = dev.workspace_center + np.outer(amp * np.sin(w * t), ex)
    v = np.outer(amp * w * np.cos(w * t), ex)
    a = np.outer(-amp * w * w * np.sin(w * t), ex)
    theta = dev.inverse_kinematics(p)
    dtheta = dev.joint_velocity(theta, v)
    ddtheta = dev.joint_acceleration(theta, dtheta, a)
    return {"t": t, "p": p, "theta": theta, "dtheta": dtheta, "ddtheta": ddtheta}


def summarize(dev: Device) -> dict:
    legs = dev.params["legs"]
    grid = workspace_grid(dev)
    theta = dev.inverse_kinematics(grid)
    tau_g = dev.gravity_torque(theta)
    k = np.unravel_index(np.argmax(np.abs(tau_g)), tau_g.shape)
    motion = sample_motion(dev)
    tau = dev.inverse_dynamics(motion["theta"], motion["dtheta"], motion["ddtheta"])
    km = np.unravel_index(np.argmax(np.abs(tau)), tau.shape)
    return {
        "name": dev.name,
        "workspace_mm": (dev.workspace_bounds * 1e3).tolist(),
        "workspace_side_mm": [leg["workspace"] * 1e3 for leg in legs],
        "l1_mm": [leg["l1"] * 1e3 for leg in legs],
        "theta_total_deg": [np.degrees(total_sweep(leg["workspace"], leg["l1"])) for leg in legs],
        "gravity_R_m_s2": dev.gravity.tolist(),
        "leg_reach_mm": [[r["min"] * 1e3, r["max"] * 1e3] for r in dev.leg_reach()],
        "singular_radii_mm": [list(np.array(r["singular_radii"]) * 1e3) for r in dev.leg_reach()],
        "gravity_torque_grid_points": int(len(grid)),
        "gravity_max_torque_nm": float(np.abs(tau_g[k])),
        "gravity_max_at_mm": (grid[k[0]] * 1e3).tolist(),
        "gravity_max_motor": int(k[1]) + 1,
        "gravity_torque_center_nm": dev.gravity_torque(np.zeros(3)).tolist(),
        "sample_motion": "7 Hz sinusoid along x(W), 4 cm total range, centred, 2 periods",
        "sample_motion_max_torque_nm": float(np.abs(tau[km])),
        "sample_motion_max_motor": int(km[1]) + 1,
        "sample_motion_peak_torque_nm_per_motor": np.abs(tau).max(axis=0).tolist(),
        "stiffness": stiffness_bounds(dev),
    }


def stiffness_bounds(dev: Device, rate: float = 10_000.0) -> dict:
    """The wall stiffness the device renders at `rate` with no virtual damping (N/m): the analytic
    passivity bound 2 (b − |B| g)/T, and the measured Z-width's bound when `rcube zwidth` has
    cached the device file's map (else None, with the command to run)."""
    from . import zwidth

    z = zwidth.cached(dev)
    return {"rate_hz": rate, "analytic_n_per_m": zwidth.analytic(dev, rate, 0.0),
            "measured_n_per_m": zwidth.bound_at(z, rate, 0.0) if z else None,
            "measured": "the cached Z-width map (rcube zwidth)" if z else "not measured: run rcube zwidth"}


def format_summary(s: dict) -> str:
    f3 = lambda v: ", ".join(f"{x:.2f}" for x in v)  # noqa: E731
    lines = [
        f"device            {s['name']}",
        "workspace (R)     " + "  ".join(f"U{i+1} {lo:.1f}..{hi:.1f} mm" for i, (lo, hi) in enumerate(s["workspace_mm"])),
        f"link design       l1 = {f3(s['l1_mm'])} mm for sides {f3(s['workspace_side_mm'])} mm "
        f"-> theta_T = {f3(s['theta_total_deg'])} deg (eq. 2)",
        f"gravity in R      ({f3(s['gravity_R_m_s2'])}) m/s^2",
        "leg reach         " + "  ".join(
            f"leg {i+1}: {lo:.1f}..{hi:.1f} mm in ({a:.2f}, {b:.2f})"
            for i, ((lo, hi), (a, b)) in enumerate(zip(s["leg_reach_mm"], s["singular_radii_mm"]))),
        f"gravity torque    max {s['gravity_max_torque_nm']:.4f} N·m (motor {s['gravity_max_motor']}) at "
        f"({f3(s['gravity_max_at_mm'])}) mm over {s['gravity_torque_grid_points']} points (5 mm grid); "
        f"at the centre ({', '.join(f'{x:.4f}' for x in s['gravity_torque_center_nm'])}) N·m",
        f"sample motion     {s['sample_motion']}: max {s['sample_motion_max_torque_nm']:.4f} N·m "
        f"(motor {s['sample_motion_max_motor']}); "
        f"per motor ({', '.join(f'{x:.4f}' for x in s['sample_motion_peak_torque_nm_per_motor'])}) N·m",
    ]
    st = s["stiffness"]
    a = "–" if st["analytic_n_per_m"] is None else f"{st['analytic_n_per_m']:.0f} N/m"
    m = st["measured"] if st["measured_n_per_m"] is None else f"{st['measured_n_per_m']:.0f} N/m (measured Z-width)"
    lines.append(f"wall stiffness    at {st['rate_hz'] / 1000:g} kHz, B = 0: passive below {a} (analytic); stable up to {m}")
    return "\n".join(lines)
