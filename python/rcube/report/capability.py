"""Beyond the paper, force capability: at each point the largest force the device can apply in
every direction after gravity compensation, within the motors' continuous torque (the
paper's conclusion that gravity "limits the range of forces").

With τ = τ_g + Jᵀ F and |τ_i| ≤ τ_c, the feasible forces form the slab intersection
|τ_g,i + J[:, i]·F| ≤ τ_c; the largest ball about F = 0 inside it has radius
f_iso = min_i (τ_c − |τ_g,i|) / ‖J[:, i]‖ (0 where gravity alone exceeds τ_c), and along a unit
direction d the largest force is min over the faces the ray meets."""

from __future__ import annotations

import numpy as np

from ..device import Device
from .common import PAPER_FORCE_N, is_prototype_section


def isotropic_force(tau_g: np.ndarray, J: np.ndarray, limit: float) -> np.ndarray:
    """f_iso (N,): the force available in every direction (N)."""
    col = np.linalg.norm(J, axis=-2)  # ‖J[:, i]‖, (N, 3)
    return np.clip((limit - np.abs(tau_g)) / col, 0.0, None).min(axis=-1)


def directional_force(tau_g: np.ndarray, J: np.ndarray, limit: float, d) -> np.ndarray:
    """The largest f ≥ 0 with F = f d feasible, d a unit vector in R: (N,)."""
    a = np.einsum("...ji,j->...i", J, np.asarray(d, dtype=float))  # (Jᵀ d)_i
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(a > 1e-15, (limit - tau_g) / a, np.inf)
        dn = np.where(a < -1e-15, (limit + tau_g) / -a, np.inf)
    f = np.minimum(up, dn).min(axis=-1)
    infeasible = (np.abs(tau_g) > limit).any(axis=-1)
    return np.where(infeasible, 0.0, np.clip(f, 0.0, None))


def analyse(dev: Device, g: dict) -> dict:
    motors = dev.params.get("motors")
    if not motors:
        return {"results": {"available": False,
                            "note": "the device file has no [motors] section: no torque limit to compute with"},
                "data": None}
    limit = motors["continuous_torque"]
    theta = g["theta"]
    tau_g = dev.gravity_torque(theta)
    J = dev.jacobian(theta)
    f_iso = isotropic_force(tau_g, J, limit)
    f_free = isotropic_force(np.zeros_like(tau_g), J, limit)
    k = int(np.argmin(f_iso))
    dirs = {"z+": (0, 0, 1.0), "z-": (0, 0, -1.0), "x+": (1.0, 0, 0), "x-": (-1.0, 0, 0), "y+": (0, 1.0, 0), "y-": (0, -1.0, 0)}
    directional = {}
    for name, dW in dirs.items():
        f = directional_force(tau_g, J, limit, dev.to_device(np.asarray(dW)))
        directional[name] = {"min_n": float(f.min()), "max_n": float(f.max()),
                             "min_at_mm": (g["points"][int(np.argmin(f))] * 1e3).tolist()}
    peak = motors["peak_torque"]
    f_iso_peak = isotropic_force(tau_g, J, peak)
    results = {
        "available": True,
        "torque_limit_nm": limit,
        "assumed": is_prototype_section(dev, "motors"),
        "isotropic_min_n": float(f_iso[k]),
        "isotropic_min_at_mm": (g["points"][k] * 1e3).tolist(),
        "isotropic_max_n": float(f_iso.max()),
        "isotropic_without_gravity_min_n": float(f_free.min()),
        "gravity_cost_max_fraction": float((1 - f_iso / f_free).max()),
        "directional": directional,
        "isotropic_peak_torque_min_n": float(f_iso_peak.min()),
        "paper_force_n": PAPER_FORCE_N,
        "paper_force_everywhere": bool(f_iso.min() >= PAPER_FORCE_N),
        "center_isotropic_n": float(isotropic_force(dev.gravity_torque(np.zeros(3))[None],
                                                    dev.jacobian(np.zeros(3))[None], limit)[0]),
    }
    return {"results": results, "data": {"f_iso": f_iso.reshape(g["shape"]),
                                         "f_free": f_free.reshape(g["shape"])}}
