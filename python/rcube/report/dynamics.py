"""Section 3, dynamics (the paper's Figure 9): a 7 Hz sinusoid along x(W) with 4 cm total
range centred at the workspace centre, two periods; the motors' torques split into the
paper's parts of eq. (26) and the peak |τ| refined to well below 1e-5 relative."""

from __future__ import annotations

import numpy as np

from ..device import Device
from .common import refine_peaks, sinusoid_states

FIG9 = {"freq_hz": 7.0, "range_m": 0.04, "periods": 2.0, "samples": 2001, "direction_W": (1.0, 0.0, 0.0)}


def motion_abs_torque(dev: Device, center, direction, amplitude, omega):
    """fn(t (P, m)) → max over motors of |τ| for one motion evaluated at arbitrary times."""
    def fn(tt):
        tt = np.atleast_2d(tt)
        P = tt.shape[0]
        c = np.broadcast_to(center, (P, 3))
        e = np.broadcast_to(direction, (P, 3))
        s = sinusoid_states(dev, c, e, amplitude, omega, tt)
        tau = dev.inverse_dynamics(s["theta"].reshape(-1, 3), s["dtheta"].reshape(-1, 3),
                                   s["ddtheta"].reshape(-1, 3)).reshape(s["theta"].shape)
        return np.abs(tau).max(axis=-1)
    return fn


def analyse(dev: Device, freq_hz: float = FIG9["freq_hz"], range_m: float = FIG9["range_m"],
            periods: float = FIG9["periods"], samples: int = FIG9["samples"]) -> dict:
    w = 2.0 * np.pi * freq_hz
    A = range_m / 2.0
    e = dev.to_device(np.asarray(FIG9["direction_W"]))
    c = dev.workspace_center
    t = np.linspace(0.0, periods / freq_hz, samples)
    s = sinusoid_states(dev, c[None], e[None], A, w, t)
    th, dth, ddth = (s[k][0] for k in ("theta", "dtheta", "ddtheta"))
    parts = dev.inverse_dynamics_parts(th, dth, ddth)
    total = parts["total"]
    coarse = np.abs(total)
    k, motor = np.unravel_index(int(np.argmax(coarse)), coarse.shape)
    fn = motion_abs_torque(dev, c, e, A, w)
    peak, t_peak = refine_peaks(fn, t, coarse.max(axis=1)[None])
    peak, t_peak = float(peak[0]), float(t_peak[0])
    # which motor and the parts at the refined instant
    sp = sinusoid_states(dev, c[None], e[None], A, w, np.array([t_peak]))
    pp = dev.inverse_dynamics_parts(sp["theta"][0], sp["dtheta"][0], sp["ddtheta"][0])
    m = int(np.argmax(np.abs(pp["total"][0])))
    gravity_along = np.abs(parts["gravity"]).max()
    results = {
        "motion": f"{freq_hz:g} Hz sinusoid along x(W), {range_m * 100:g} cm total range, centred at the "
                  f"workspace centre, {periods:g} periods, {samples} samples",
        "fig9_max_torque_nm": peak,
        "fig9_max_motor": m + 1,
        "fig9_max_time_s": t_peak,
        "fig9_max_torque_coarse_nm": float(coarse[k, motor]),
        "fig9_max_parts_nm": {name: float(pp[name][0, m]) for name in ("lagrangian", "newton_euler", "gravity", "total")},
        "peak_per_motor_nm": coarse.max(axis=0).tolist(),
        "parts_peak_abs_nm": {name: np.abs(parts[name]).max(axis=0).tolist()
                              for name in ("lagrangian", "newton_euler", "gravity")},
        "gravity_max_along_motion_nm": float(gravity_along),
        "joint_range_deg": [np.degrees(th.min(axis=0)).tolist(), np.degrees(th.max(axis=0)).tolist()],
        "parts_sum_error_nm": float(np.abs(parts["lagrangian"] + parts["newton_euler"] + parts["gravity"] - total).max()),
    }
    data = {"t": t, "parts": {k: parts[k] for k in ("lagrangian", "newton_euler", "gravity", "total")},
            "theta": th, "dtheta": dth, "ddtheta": ddth, "x_W_mm": (dev.to_world(s["p"][0]) * 1e3)}
    return {"results": results, "data": data}
