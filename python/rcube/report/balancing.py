"""Beyond the paper, passive gravity balancing (the paper's future work): counterweights and
torsion springs on the cranks chosen by linear least squares over the workspace grid, the
residual gravity torque, and what the balancing costs in inertia and apparent mass.

Crank i turns about U_a with u_i = sin θ_i U_i + cos θ_i U_n and u⊥ = ∂u_i/∂θ_i. A counterweight
of first moment (c1, c2) = m_c r_c (cos φ, sin φ) at pivot − r_c (cos φ u_i + sin φ u⊥) (φ = 0:
straight opposite the crank) adds to the torque that holds the mechanism still

    c1 g·u⊥ − c2 g·u_i = c1 (g_i cos θ_i − g_n sin θ_i) − c2 (g_i sin θ_i + g_n cos θ_i),

(the general form of eq. 17 with the opposite sign) and a torsion spring of potential
k (θ_i − θ0)²/2 adds k θ_i − k θ0: the residual τ_g + B p is linear in p = (c1, c2, k, kθ0) for
the fixed geometry, so each motor's design is a least-squares fit (k ≥ 0 enforced). The
counterweight's rotating inertia m_c r_c² = c r_c (c = |(c1, c2)|) adds to M_ii."""

from __future__ import annotations

import numpy as np

from ..device import Device
from .figures import slice_figure, slices
from .html import esc, f, table
from .section import Figure, Key, Section
from .transparency import apparent_mass

DESIGNS = {
    "counterweight": "counterweight straight opposite each crank (c1)",
    "counterweight_angled": "counterweight at the best angle on each crank (c1, c2)",
    "spring": "torsion spring on each shaft (k, θ0)",
    "counterweight_angled_spring": "angled counterweight and torsion spring (c1, c2, k, θ0)",
}
COLUMNS = {
    "counterweight": ("c1",),
    "counterweight_angled": ("c1", "c2"),
    "spring": ("k", "k_theta0"),
    "counterweight_angled_spring": ("c1", "c2", "k", "k_theta0"),
}
#: example counterweight radii (m) for the inertia cost
RADII_M = (0.02, 0.04, 0.065)
EXAMPLE_RADIUS_M = 0.04


def basis(dev: Device, theta: np.ndarray) -> dict[str, np.ndarray]:
    """Per basis term, (N, 3): the holding torque added per unit parameter on each motor."""
    g = dev.gravity
    gi = g
    gn = np.roll(g, -2)  # g·U_n for leg i, U_n = U_(i+2)
    c, s = np.cos(theta), np.sin(theta)
    return {
        "c1": gi * c - gn * s,
        "c2": -(gi * s + gn * c),
        "k": theta,
        "k_theta0": -np.ones_like(theta),
    }


def fit(tau_g: np.ndarray, B: dict[str, np.ndarray], columns) -> np.ndarray:
    """Per motor the least-squares parameters (3, len(columns)) minimising |τ_g + Σ p B|²,
    with k ≥ 0 (a negative spring rate is not passive: refit with k = 0)."""
    cols = list(columns)
    out = np.zeros((3, len(cols)))
    for i in range(3):
        A = np.stack([B[c][:, i] for c in cols], axis=1)
        p, *_ = np.linalg.lstsq(A, -tau_g[:, i], rcond=None)
        if "k" in cols and p[cols.index("k")] < 0:
            keep = [j for j, c in enumerate(cols) if c != "k"]
            q, *_ = np.linalg.lstsq(A[:, keep], -tau_g[:, i], rcond=None)
            p = np.zeros(len(cols))
            p[keep] = q
        out[i] = p
    return out


def residual(tau_g, B, columns, params) -> np.ndarray:
    r = tau_g.copy()
    for j, c in enumerate(columns):
        r = r + params[:, j] * B[c]
    return r


def analyse(dev: Device, g: dict, fig9: dict | None = None) -> dict:
    theta = g["theta"]
    tau_g = dev.gravity_torque(theta)
    B = basis(dev, theta)
    lam0 = np.linalg.eigvalsh(apparent_mass(dev, theta))
    before = {"max_nm": float(np.abs(tau_g).max()), "rms_nm": float(np.sqrt(np.mean(tau_g**2)))}
    designs, residuals = {}, {"none": tau_g.reshape(g["shape"] + (3,))}
    for name, cols in COLUMNS.items():
        p = fit(tau_g, B, cols)
        r = residual(tau_g, B, cols, p)
        per = []
        for i in range(3):
            d = dict(zip(cols, p[i]))
            row = {}
            if "c1" in d:
                c1, c2 = d.get("c1", 0.0), d.get("c2", 0.0)
                c = float(np.hypot(c1, c2))
                row.update({"first_moment_kg_mm": c * 1e3, "angle_deg": float(np.degrees(np.arctan2(c2, c1))),
                            "c1_kg_mm": c1 * 1e3, "c2_kg_mm": c2 * 1e3})
                row["by_radius"] = [{"r_mm": rc * 1e3, "mass_g": c / rc * 1e3, "inertia_kg_mm2": c * rc * 1e6}
                                    for rc in RADII_M]
            if "k" in d:
                k, kt0 = d["k"], d["k_theta0"]
                row.update({"k_nm_per_rad": float(k), "preload_nm": float(kt0),
                            "theta0_deg": float(np.degrees(kt0 / k)) if k > 1e-12 else None})
            per.append(row)
        entry = {
            "label": DESIGNS[name],
            "motors": per,
            "residual_max_nm": float(np.abs(r).max()),
            "residual_rms_nm": float(np.sqrt(np.mean(r**2))),
            "residual_max_per_motor_nm": np.abs(r).max(axis=0).tolist(),
        }
        if "c1" in cols:
            cmag = np.array([row["first_moment_kg_mm"] * 1e-3 for row in per])
            extra = cmag * EXAMPLE_RADIUS_M
            lam = np.linalg.eigvalsh(apparent_mass(dev, theta, extra))
            M0 = dev.mass_matrix(np.zeros(3))
            entry["example_radius_mm"] = EXAMPLE_RADIUS_M * 1e3
            entry["example_added_inertia_kg_mm2"] = (extra * 1e6).tolist()
            entry["example_added_inertia_fraction_of_center_M_ii"] = (extra / np.diag(M0)).tolist()
            entry["example_lambda_min_range_kg"] = [float(lam[:, 0].min()), float(lam[:, 0].max())]
            entry["example_lambda_max_range_kg"] = [float(lam[:, 2].min()), float(lam[:, 2].max())]
            entry["example_lambda_max_increase"] = float(lam[:, 2].max() / lam0[:, 2].max() - 1)
            entry["example_lambda_min_increase"] = float(lam[:, 0].min() / lam0[:, 0].min() - 1)
            if fig9 is not None:
                # the Figure 9 motion with the counterweights: + their inertia, + their gravity torque
                th9, ddth9 = fig9["theta"], fig9["ddtheta"]
                B9 = basis(dev, th9)
                tau9 = fig9["parts"]["total"] + extra * ddth9 + sum(p[:, j] * B9[c] for j, c in enumerate(cols))
                entry["example_fig9_max_torque_nm"] = float(np.abs(tau9).max())
        designs[name] = entry
        residuals[name] = r.reshape(g["shape"] + (3,))
    best = min(designs, key=lambda n: designs[n]["residual_rms_nm"])
    # the model's parallelogram part is exactly the c1 form: −(Σ m l) g·u⊥
    parts = dev.gravity_torque_parts(theta)
    results = {
        "before": before,
        "designs": designs,
        "best": best,
        "lambda_without_balancing_kg": [float(lam0[:, 0].min()), float(lam0[:, 2].max())],
        "parallelogram_part_max_nm": float(np.abs(parts["parallelograms"]).max()),
        "in_plane_legs_part_max_nm": float(np.abs(parts["legs_in_plane"]).max()),
    }
    return {"results": results, "data": {"residuals": residuals}}


# -- figure ------------------------------------------------------------------------------------
def plot_balancing_residual(S):
    bl = S["balancing"]
    res = bl["data"]["residuals"]
    r = bl["results"]
    rows = [("none", "no balancing"), ("counterweight", "counterweight opposite the crank"),
            ("counterweight_angled", "angled counterweight"), (r["best"], f"best ({r['best']}), own scale")]
    vmax = np.abs(res["none"][..., 0]).max()
    fig, axs = slice_figure(len(rows), title_in=0.95, gap_in=0.9)
    for i, (row, (key, label)) in enumerate(zip(axs, rows)):
        v = res[key][..., 0]
        lim = vmax if i < len(rows) - 1 else np.abs(v).max()
        slices(fig, row, v, S["grid"]["axes"], cmap="RdBu_r", vmin=-lim, vmax=lim, label="τ1 residual (N·m)",
               xlabels=i == len(rows) - 1)
        mx = r["before"]["max_nm"] if key == "none" else r["designs"][key]["residual_max_nm"]
        rms = r["before"]["rms_nm"] if key == "none" else r["designs"][key]["residual_rms_nm"]
        row[0].annotate(f"{label}: max |τ| {mx:.4f} N·m, RMS {rms:.4f} N·m (three motors)", (0, 1.2),
                        xycoords="axes fraction", fontsize=9)
    fig.suptitle("Passive gravity balancing: actuator 1's residual gravity torque", fontsize=10)
    return fig


# -- the page ----------------------------------------------------------------------------------
def fragment(R, fig) -> str:
    bl = R["balancing"]
    out = [
        "<p>A counterweight on each crank (first moment (c1, c2) = m_c r_c (cos φ, sin φ), φ = 0 straight opposite the "
        "crank) adds c1 (g_i cos θ − g_n sin θ) − c2 (g_i sin θ + g_n cos θ) to the holding torque, a torsion spring "
        "k (θ − θ0); both are linear in their parameters, fitted per motor by least squares over the grid (k ≥ 0).</p>"]
    rows = [["none", f(bl["before"]["max_nm"]), f(bl["before"]["rms_nm"]), "", "", "", ""]]
    for v in bl["designs"].values():
        m = v["motors"][0]
        cw = (f"{m['first_moment_kg_mm']:.2f} kg·mm at {m['angle_deg']:.1f}°" if "first_moment_kg_mm" in m else "")
        sp = (f"k = {m['k_nm_per_rad']:.4f} N·m/rad, preload {m['preload_nm']:.4f} N·m" if "k_nm_per_rad" in m else "")
        cost = (f"+{v['example_added_inertia_kg_mm2'][0]:.0f} kg·mm² "
                f"({v['example_added_inertia_fraction_of_center_M_ii'][0] * 100:.0f} % of M_11)"
                if "example_added_inertia_kg_mm2" in v else "0")
        lam = (f"{v['example_lambda_min_range_kg'][0]:.3f}..{v['example_lambda_max_range_kg'][1]:.3f}"
               if "example_lambda_min_range_kg" in v
               else f"{bl['lambda_without_balancing_kg'][0]:.3f}..{bl['lambda_without_balancing_kg'][1]:.3f}")
        rows.append([esc(v["label"]), f(v["residual_max_nm"]), f(v["residual_rms_nm"]), cw, sp, cost, lam])
    out.append(table(["design", "residual max |τ| (N·m)", "RMS (N·m)", "counterweight (motor 1)", "spring (motor 1)",
                      "added inertia at r_c = 40 mm", "Λ eigenvalues (kg)"], rows, left_cols=(0, 3, 4)))
    cw = bl["designs"]["counterweight_angled"]["motors"][0]
    out.append(
        f"<p>Without balancing, Λ spans "
        f"{bl['lambda_without_balancing_kg'][0]:.3f}..{bl['lambda_without_balancing_kg'][1]:.3f} kg. "
        f"The angled counterweight cuts the residual from {bl['before']['max_nm']:.4f} to "
        f"{bl['designs']['counterweight_angled']['residual_max_nm']:.4f} N·m; what remains is part of the legs' in-plane "
        f"gravity (up to {bl['in_plane_legs_part_max_nm']:.4f} N·m before balancing), which depends on all three joint "
        f"angles, so no device on one shaft can cancel it. Its cost: the first moment "
        f"{cw['first_moment_kg_mm']:.1f} kg·mm per crank is "
        + ", ".join(f"{b['mass_g']:.0f} g at {b['r_mm']:.0f} mm ({b['inertia_kg_mm2']:.0f} kg·mm²)" for b in cw["by_radius"])
        + f": at r_c = 40 mm the largest apparent mass grows by "
        f"{bl['designs']['counterweight_angled']['example_lambda_max_increase'] * 100:.0f} % and the smallest by "
        f"{bl['designs']['counterweight_angled']['example_lambda_min_increase'] * 100:.0f} %, and Figure 9's peak goes from "
        f"{R['fig9_max_torque_nm']:.3f} to "
        f"{bl['designs']['counterweight_angled'].get('example_fig9_max_torque_nm', float('nan')):.3f} "
        f"N·m: passive balancing trades gravity torque for inertia. A spring alone leaves "
        f"{bl['designs']['spring']['residual_max_nm']:.4f} N·m: it cannot follow the cos θ shape of the load.</p>")
    out.append(fig("balancing_residual"))
    return "".join(out)


SECTION = Section(
    name="balancing",
    title="Passive gravity balancing (the paper's future work)",
    part="Beyond the paper",
    analyse=lambda dev, grid, dynamics: analyse(dev, grid, fig9=dynamics["data"]),
    needs=("grid", "dynamics"),
    keys=(Key("balancing", "residual before/after per design, parameters, inertia cost"),),
    figures=(Figure("balancing_residual", "Residual gravity torque after balancing.", plot_balancing_residual),),
    html=fragment,
)
