"""Section 2, quasi-static torques (the paper's Figure 8): τ = τ_g(θ) + J(θ)ᵀ F over the
workspace grid, F = 0.8 N along ±x, ±y, ±z of W (the force the device applies to the hand,
docs/MODEL.md §5), and gravity alone."""

from __future__ import annotations

import numpy as np

from ..device import Device
from .common import PAPER_FORCE_N, argmax_nd

#: force cases: name → unit direction in W (None: gravity alone)
CASES = {
    "z+": (0.0, 0.0, 1.0),
    "z-": (0.0, 0.0, -1.0),
    "x+": (1.0, 0.0, 0.0),
    "x-": (-1.0, 0.0, 0.0),
    "y+": (0.0, 1.0, 0.0),
    "y-": (0.0, -1.0, 0.0),
    "gravity": None,
}
CASE_LABELS = {
    "z+": "0.8 N along +z(W), opposite gravity (the paper's worst case)",
    "z-": "0.8 N along −z(W)",
    "x+": "0.8 N along +x(W)",
    "x-": "0.8 N along −x(W)",
    "y+": "0.8 N along +y(W)",
    "y-": "0.8 N along −y(W)",
    "gravity": "gravity alone (F = 0)",
}


def force_R(dev: Device, case: str, magnitude: float = PAPER_FORCE_N) -> np.ndarray | None:
    d = CASES[case]
    return None if d is None else dev.to_device(magnitude * np.asarray(d))


def analyse(dev: Device, g: dict, magnitude: float = PAPER_FORCE_N) -> dict:
    theta, pts, shape = g["theta"], g["points"], g["shape"]
    center_theta = dev.inverse_kinematics(dev.workspace_center)
    cases, data = {}, {}
    for case in CASES:
        F = force_R(dev, case, magnitude)
        tau = dev.static_torque(theta, F)  # (N, 3)
        k, motor = argmax_nd(np.abs(tau))
        a1 = tau[:, 0]
        cases[case] = {
            "label": CASE_LABELS[case],
            "force_W_n": None if CASES[case] is None else (magnitude * np.asarray(CASES[case])).tolist(),
            "force_R_n": None if F is None else F.tolist(),
            "max_abs_torque_nm": float(abs(tau[k, motor])),
            "max_at_mm": (pts[k] * 1e3).tolist(),
            "max_motor": motor + 1,
            "max_abs_torque_per_motor_nm": np.abs(tau).max(axis=0).tolist(),
            "actuator1_min_nm": float(a1.min()),
            "actuator1_max_nm": float(a1.max()),
            "actuator1_min_abs_nm": float(np.abs(a1).min()),
            "center_torque_nm": dev.static_torque(center_theta, F).tolist(),
        }
        data[case] = tau.reshape(shape + (3,))
    worst_case = max(cases, key=lambda c: cases[c]["max_abs_torque_nm"])
    results = {
        "force_n": magnitude,
        "cases": cases,
        "static_max_torque_nm": cases["z+"]["max_abs_torque_nm"],
        "gravity_max_torque_nm": cases["gravity"]["max_abs_torque_nm"],
        "largest_case": worst_case,
        "largest_case_torque_nm": cases[worst_case]["max_abs_torque_nm"],
    }
    return {"results": results, "data": {"tau": data, "axes": g["axes"]}}
