"""Beyond the paper, renderable stiffness: Colgate and Schenkel's passivity condition for a
sampled virtual wall, b > K T / 2 + |B| (b the device's physical damping at the handle, B the
virtual damping, T the sample period), i.e. K < 2 (b − |B|) / T.

The joint viscous friction B_j of the device file maps to the handle as D = J⁻ᵀ diag(B_j) J⁻¹;
J is diagonal, so along U_i the damping is b_i = B_j / (l_i1 cos θ_i)², and the damping the
wall can count on in every direction is the smallest eigenvalue of D."""

from __future__ import annotations

import numpy as np

from ..device import Device
from .common import PAPER_FORCE_N, is_prototype_section

RATES_HZ = (1000.0, 4000.0, 10000.0)
B_FRACTIONS = (0.0, 0.25, 0.5, 0.75)
#: stiffness targets to state the damping they would need
TARGETS_N_PER_M = (1000.0, 3000.0)


def handle_damping(dev: Device, theta: np.ndarray, viscous: float) -> np.ndarray:
    """D (..., 3, 3) in R (N·s/m)."""
    Jinv = np.linalg.inv(dev.jacobian(theta))
    return viscous * np.swapaxes(Jinv, -1, -2) @ Jinv


def k_max(b: float, B: float, rate_hz: float) -> float:
    """The largest passive wall stiffness (N/m): 2 (b − |B|) / T, 0 if |B| ≥ b."""
    return max(0.0, 2.0 * (b - abs(B)) * rate_hz)


def analyse(dev: Device, g: dict) -> dict:
    friction = dev.params.get("friction")
    if not friction:
        return {"results": {"available": False,
                            "note": "the device file has no [friction] section: no physical damping to compute with"},
                "data": None}
    Bj = friction["viscous"]
    D = handle_damping(dev, g["theta"], Bj)
    b = np.linalg.eigvalsh(D)[:, 0]  # smallest damping over directions, per point
    k = int(np.argmin(b))
    b_min = float(b[k])
    b_center = float(np.linalg.eigvalsh(handle_damping(dev, np.zeros(3), Bj))[0])
    table = []
    for frac in B_FRACTIONS:
        B = frac * b_min
        row = {"B_fraction_of_b_min": frac, "B_n_s_per_m": B,
               "k_max_n_per_m": {f"{r / 1000:g}kHz": k_max(b_min, B, r) for r in RATES_HZ}}
        row["penetration_at_paper_force_mm"] = {
            key: (PAPER_FORCE_N / v * 1e3 if v > 0 else None) for key, v in row["k_max_n_per_m"].items()}
        table.append(row)
    l1 = np.array([leg["l1"] for leg in dev.params["legs"]])
    needed = [{"k_n_per_m": K, "rate_hz": r, "b_needed_n_s_per_m": K / (2 * r),
               "joint_viscous_needed_nm_s_per_rad": float((K / (2 * r)) * (l1**2).max())}
              for K in TARGETS_N_PER_M for r in RATES_HZ]
    # a wall normal to n feels the damping nᵀ D n along its normal
    nz = dev.to_device(np.array([0.0, 0.0, 1.0]))
    b_z = np.einsum("i,nij,j->n", nz, D, nz)
    along = []
    for i, leg in enumerate(dev.params["legs"]):
        lo, hi = dev.workspace_bounds[i]
        u = np.linspace(lo, hi, 121)
        th = np.arcsin((u - leg["s"]) / leg["l1"])
        along.append({"u_mm": u * 1e3, "b": Bj / (leg["l1"] * np.cos(th)) ** 2})
    results = {
        "available": True,
        "b_wall_normal_z_W_range_n_s_per_m": [float(b_z.min()), float(b_z.max())],
        "assumed": is_prototype_section(dev, "friction"),
        "joint_viscous_nm_s_per_rad": Bj,
        "coulomb_nm": friction["coulomb"],
        "b_min_n_s_per_m": b_min,
        "b_min_at_mm": (g["points"][k] * 1e3).tolist(),
        "b_center_n_s_per_m": b_center,
        "b_max_n_s_per_m": float(b.max()),
        "rates_hz": list(RATES_HZ),
        "k_max_n_per_m": {f"{r / 1000:g}kHz": k_max(b_min, 0.0, r) for r in RATES_HZ},
        "k_max_center_n_per_m": {f"{r / 1000:g}kHz": k_max(b_center, 0.0, r) for r in RATES_HZ},
        "table": table,
        "damping_needed": needed,
    }
    return {"results": results, "data": {"b": b.reshape(g["shape"]), "along_axis": along}}
