"""Section 5, actuator sizing: per motor and scenario the peak and RMS torque, peak speed and
peak mechanical power, the torque-speed points against the motor envelope of the device file,
and the ratio of fast-motion torque to gravity torque (the paper: "almost five times")."""

from __future__ import annotations

import numpy as np

from ..device import Device
from .common import is_prototype_section, sinusoid_states
from .dynamics import FIG9


def _stats(name: str, label: str, t, tau, dtheta) -> dict:
    power = tau * dtheta
    return {
        "name": name, "label": label,
        "peak_torque_nm": np.abs(tau).max(axis=0).tolist(),
        "rms_torque_nm": np.sqrt(np.mean(tau**2, axis=0)).tolist(),
        "peak_speed_rad_s": np.abs(dtheta).max(axis=0).tolist(),
        "peak_speed_rpm": (np.abs(dtheta).max(axis=0) * 60 / (2 * np.pi)).tolist(),
        "peak_power_w": np.abs(power).max(axis=0).tolist(),
        "duration_s": float(t[-1] - t[0]),
    }


def scenarios(dev: Device, worst: list[dict], samples: int = 2001) -> list[dict]:
    """The motions to size for: Figure 9's and, per worst-case scenario, the worst motion
    found under 'centred, shifted inside' (one period each, uniform samples)."""
    out = []
    e = dev.to_device(np.asarray(FIG9["direction_W"]))
    out.append({"name": "fig9", "label": "Figure 9: 7 Hz, 4 cm along x(W), centred",
                "center": dev.workspace_center, "direction": e, "amplitude": FIG9["range_m"] / 2,
                "freq_hz": FIG9["freq_hz"]})
    for w in worst:
        if w["definition"] != "centred_shifted" or w["max_torque_nm"] is None:
            continue
        out.append({"name": f"worst_{w['range_cm']:g}cm_{w['freq_hz']:g}Hz",
                    "label": f"worst case {w['range_cm']:g} cm, {w['freq_hz']:g} Hz along U1(R) at "
                             f"({', '.join(f'{x:.0f}' for x in w['at_mm'])}) mm",
                    "center": np.array(w["motion_center_mm"]) * 1e-3,
                    "direction": np.array(w["motion_direction_R"]), "amplitude": w["amplitude_mm"] * 1e-3,
                    "freq_hz": w["freq_hz"]})
    return out


def analyse(dev: Device, worst: list[dict], gravity_max_nm: float, fig9_max_nm: float,
            samples: int = 2001) -> dict:
    rows, points = [], {}
    for sc in scenarios(dev, worst, samples):
        w = 2 * np.pi * sc["freq_hz"]
        t = np.linspace(0.0, 1.0 / sc["freq_hz"], samples)
        s = sinusoid_states(dev, sc["center"][None], sc["direction"][None], sc["amplitude"], w, t)
        th, dth, ddth = (s[k][0] for k in ("theta", "dtheta", "ddtheta"))
        tau = dev.inverse_dynamics(th, dth, ddth)
        r = _stats(sc["name"], sc["label"], t, tau, dth)
        r["freq_hz"] = sc["freq_hz"]
        r["range_cm"] = sc["amplitude"] * 2 * 100
        rows.append(r)
        points[sc["name"]] = {"speed": dth, "torque": tau, "theta": th}
    motors = dev.params.get("motors")
    envelope = None
    if motors:
        envelope = {
            "continuous_torque_nm": motors["continuous_torque"],
            "peak_torque_nm": motors["peak_torque"],
            "max_speed_rad_s": motors["max_speed"],
            "max_speed_rpm": motors["max_speed"] * 60 / (2 * np.pi),
            "torque_constant_nm_per_a": motors["torque_constant"],
            "assumed": is_prototype_section(dev, "motors"),
        }
        for r in rows:
            r["within_peak_torque"] = bool(max(r["peak_torque_nm"]) <= motors["peak_torque"])
            r["within_continuous_rms"] = bool(max(r["rms_torque_nm"]) <= motors["continuous_torque"])
            r["within_max_speed"] = bool(max(r["peak_speed_rad_s"]) <= motors["max_speed"])
            r["peak_current_a"] = (np.array(r["peak_torque_nm"]) / motors["torque_constant"]).tolist()
    results = {
        "scenarios": rows,
        "envelope": envelope,
        "envelope_note": None if motors else "the device file has no [motors] section: no envelope to compare with",
        "fast_to_gravity_ratio": fig9_max_nm / gravity_max_nm,
        "fast_to_gravity_note": "Figure 9's peak |τ| over the workspace's largest gravity torque |τ_g| "
                                "(both over the three motors)",
    }
    # the same ratio against the gravity torque met along the motion itself
    g_along = float(np.abs(dev.gravity_torque(points["fig9"]["theta"])).max())
    results["fast_to_gravity_along_motion"] = float(fig9_max_nm / g_along)
    results["gravity_max_along_fig9_nm"] = g_along
    return {"results": results, "data": {"points": points}}
