"""Section 1, device and workspace: the parameter table, the cube corners (eq. 1), the link
length design curve (eq. 2), each leg's reach band over the workspace against its singular
radii, and the mechanism at a few poses."""

from __future__ import annotations

import numpy as np

from ..device import Device, link_length, total_sweep
from .common import is_prototype_section

# (key in params['legs'][i], label, unit, factor from SI to the table's unit)
LEG_ROWS = [
    ("s", "S_i, shaft position along U_i", "mm", 1e3),
    ("workspace", "W_i, workspace side", "mm", 1e3),
    ("l1", "l_i1, crank", "mm", 1e3),
    ("l2", "l_i2, coupler = ground link", "mm", 1e3),
    ("l3", "l_i3, second crank", "mm", 1e3),
    ("l4", "l_i4, leg link", "mm", 1e3),
    ("l5", "l_i5, leg link", "mm", 1e3),
    ("m1", "m_i1", "g", 1e3),
    ("m2", "m_i2", "g", 1e3),
    ("m3", "m_i3", "g", 1e3),
    ("m4", "m_i4", "g", 1e3),
    ("m5", "m_i5", "g", 1e3),
    ("i1", "I_ci1", "kg·mm²", 1e6),
    ("i3", "I_ci3", "kg·mm²", 1e6),
    ("i4", "I_ci4", "kg·mm²", 1e6),
    ("i5", "I_ci5", "kg·mm²", 1e6),
    ("rotor", "I_ai, rotor", "kg·mm²", 1e6),
    ("lm1", "l_mi1", "mm", 1e3),
    ("lm3", "l_mi3", "mm", 1e3),
    ("lm4", "l_mi4 (along e, n)", "mm", 1e3),
    ("lm5", "l_mi5 (along e, n)", "mm", 1e3),
    ("coupler_joint", "p_i3 from the crank tip (U_a, U_n)", "mm", 1e3),
    ("platform_joint", "p_i5 from W_r (U_a, U_n)", "mm", 1e3),
    ("theta_max", "θ_iT/2, joint limit", "°", 180.0 / np.pi),
]


def _fmt(v, factor):
    v = np.asarray(v, dtype=float) * factor
    if v.ndim == 0:
        return f"{float(v):.6g}"
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"


def parameter_table(dev: Device) -> dict:
    p = dev.params
    general = [
        ("name", p["name"], ""),
        ("GTM, platform with wrist and handle", f"{p['platform_mass'] * 1e3:.6g}", "g"),
        ("base β, γ, α", ", ".join(f"{np.degrees(p[k]):.6g}" for k in ("base_beta", "base_gamma", "base_alpha")), "°"),
        ("g", f"{p['gravity']:.6g}", "m/s²"),
        ("g(R)", "(" + ", ".join(f"{x:.4f}" for x in dev.gravity) + ")", "m/s²"),
        ("singularity margin", f"{p['singularity_margin'] * 1e3:.6g}", "mm"),
    ]
    motors, friction = p.get("motors"), p.get("friction")
    if motors:
        note = " (assumed)" if is_prototype_section(dev, "motors") else ""
        general += [
            ("motor torque constant" + note, f"{motors['torque_constant']:.6g}", "N·m/A"),
            ("motor continuous torque" + note, f"{motors['continuous_torque']:.6g}", "N·m"),
            ("motor peak torque" + note, f"{motors['peak_torque']:.6g}", "N·m"),
            ("motor max speed" + note, f"{motors['max_speed'] * 60 / (2 * np.pi):.6g}", "rpm"),
        ]
    if friction:
        note = " (assumed)" if is_prototype_section(dev, "friction") else ""
        general += [
            ("viscous friction per shaft" + note, f"{friction['viscous']:.6g}", "N·m·s/rad"),
            ("Coulomb friction per shaft" + note, f"{friction['coulomb']:.6g}", "N·m"),
        ]
    legs = [
        {"label": label, "unit": unit, "values": [_fmt(leg[key], f) for leg in p["legs"]]}
        for key, label, unit, f in LEG_ROWS
    ]
    return {"general": [{"label": a, "value": b, "unit": c} for a, b, c in general], "legs": legs}


def link_design(dev: Device, theta_range_deg=(40.0, 180.0), n: int = 281) -> dict:
    """Eq. (2): l_i1 = W_i / (2 sin(θ_iT/2)) against θ_iT for each leg's workspace side, and
    the device's own point (the paper: 65 mm → 134.76°)."""
    th = np.linspace(*theta_range_deg, n)
    legs = []
    for leg in dev.params["legs"]:
        side, l1 = leg["workspace"], leg["l1"]
        legs.append({
            "side_mm": side * 1e3,
            "l1_mm": l1 * 1e3,
            "theta_total_deg": float(np.degrees(total_sweep(side, l1))),
            "curve_l1_mm": [link_length(side, np.radians(x)) * 1e3 for x in th],
        })
    return {"theta_total_deg_axis": th, "legs": legs}


def leg_reach(dev: Device, g: dict) -> dict:
    """|p_i5 − p_i3| per leg: the exact band over the cube (the loader's check,
    `Device.leg_reach`) and its values on the grid (from the model's joint points)."""
    pts = dev.joint_points(g["theta"])
    d = np.linalg.norm(pts["p5"] - pts["p3"], axis=-1)  # (N, 3 legs)
    exact = dev.leg_reach()
    margin = dev.params["singularity_margin"]
    legs = []
    for i, r in enumerate(exact):
        lo, hi = r["singular_radii"]
        legs.append({
            "min_mm": r["min"] * 1e3, "max_mm": r["max"] * 1e3,
            "min_at_mm": (np.array(r["min_at"]) * 1e3).tolist(),
            "max_at_mm": (np.array(r["max_at"]) * 1e3).tolist(),
            "grid_min_mm": float(d[:, i].min() * 1e3), "grid_max_mm": float(d[:, i].max() * 1e3),
            "singular_radii_mm": [lo * 1e3, hi * 1e3],
            "clearance_mm": float(min(r["min"] - lo, hi - r["max"]) * 1e3),
            "margin_mm": margin * 1e3,
        })
    return {"legs": legs, "grid_reach_mm": d * 1e3}


def poses(dev: Device) -> list[dict]:
    """The mechanism in W at the workspace centre, the corner nearest O, the farthest corner
    and a corner in between: joint points and body centres of mass (from `body_poses`)."""
    tm = dev.theta_max
    sets = [
        ("centre", np.zeros(3)),
        ("corner nearest O (θ = −θ_T/2)", -tm),
        ("corner farthest from O (θ = +θ_T/2)", tm),
        ("corner (+, −, −)", tm * np.array([1.0, -1.0, -1.0])),
    ]
    out = []
    for label, th in sets:
        jp = dev.joint_points(th, frame="world")
        bp = dev.body_poses(th, frame="world")
        out.append({
            "label": label,
            "theta_deg": np.degrees(th).tolist(),
            "wrist_W_mm": (dev.forward_kinematics(th, frame="world") * 1e3).tolist(),
            "points": {k: v * 1e3 for k, v in jp.items()},
            "com": {k: v["com"] * 1e3 for k, v in bp.items()},
        })
    return out


def analyse(dev: Device, g: dict) -> dict:
    design = link_design(dev)
    reach = leg_reach(dev, g)
    corners_r = dev.workspace_corners()
    corners_w = dev.workspace_corners(frame="world")
    results = {
        "workspace_bounds_mm": (dev.workspace_bounds * 1e3).tolist(),
        "workspace_center_mm": (dev.workspace_center * 1e3).tolist(),
        "grid_points": int(len(g["points"])),
        "grid_step_mm": [float((a[1] - a[0]) * 1e3) for a in g["axes"]],
        "corners_R_mm": (corners_r * 1e3).tolist(),
        "corners_W_mm": (corners_w * 1e3).tolist(),
        "theta_total_deg_per_leg": [leg["theta_total_deg"] for leg in design["legs"]],
        "l1_mm_per_leg": [leg["l1_mm"] for leg in design["legs"]],
        "leg_reach": reach["legs"],
        "parameters": parameter_table(dev),
    }
    return {
        "results": results,
        "data": {"design": design, "reach": reach, "poses": poses(dev),
                 "corners_W_mm": corners_w * 1e3},
    }
