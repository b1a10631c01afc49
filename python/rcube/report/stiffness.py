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
from .figures import subplots
from .html import esc, table
from .section import Figure, Key, Section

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


# -- figure ------------------------------------------------------------------------------------
def plot_stiffness(S):
    sf = S["stiffness"]
    fig, axs = subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    r = sf["results"]
    if not r.get("available"):
        for ax in axs:
            ax.set_axis_off()
        axs[0].text(0.5, 0.5, r["note"], ha="center")
        return fig
    rates = np.logspace(2.5, 4.5, 50)
    b = r["b_min_n_s_per_m"]
    for row in r["table"]:
        B = row["B_n_s_per_m"]
        axs[0].plot(rates / 1e3, np.maximum(2 * (b - B) * rates, 1e-3), label=f"B = {B:.3f} N·s/m")
    for rate in r["rates_hz"]:
        axs[0].plot(rate / 1e3, 2 * b * rate, "ko", ms=4)
        axs[0].annotate(f"{2 * b * rate:.0f} N/m", (rate / 1e3, 2 * b * rate), xytext=(5, -12),
                        textcoords="offset points", fontsize=8)
    axs[0].set_xscale("log")
    axs[0].set_yscale("log")
    axs[0].set_xlabel("servo rate 1/T (kHz)")
    axs[0].set_ylabel("K_max = 2 (b − |B|) / T (N/m)")
    note = " (assumed B_j)" if r["assumed"] else ""
    axs[0].set_title(f"Passive wall stiffness, b = {b:.3f} N·s/m (the workspace minimum){note}")
    axs[0].legend(fontsize=7)
    axs[0].grid(alpha=0.3, which="both")
    ax = axs[1]
    for i, a in enumerate(sf["data"]["along_axis"]):
        ax.plot(a["u_mm"], 2 * a["b"] * 1000.0, lw=2, ls=["-", "--", ":"][i], label=f"wall normal to U{i + 1}, against U{i + 1}")
    ax.axhline(2 * b * 1000.0, color="k", lw=0.8, label="any wall normal (the workspace minimum)")
    ax.set_yscale("log")
    ax.set_xlabel("position along the wall normal U_i (mm)")
    ax.set_ylabel("K_max at 1 kHz, B = 0 (N/m)")
    ax.set_title("Handle damping B_j / (l_i1 cos θ_i)² grows towards the bounds")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    return fig


# -- the page ----------------------------------------------------------------------------------
def fragment(R, fig) -> str:
    sf = R["stiffness"]
    out = []
    if sf.get("available"):
        out.append(
            f"<p>Colgate and Schenkel's passivity condition for a sampled virtual wall, b &gt; K T/2 + |B|, i.e. "
            f"K &lt; 2 (b − |B|)/T, with b the device's physical damping at the handle: the joint viscous friction "
            f"{sf['joint_viscous_nm_s_per_rad']:g} N·m·s/rad" + (" (assumed, as the paper gives none)" if sf["assumed"] else "")
            + f" maps to b = B_j/(l_i1 cos θ_i)² along U_i, {sf['b_min_n_s_per_m']:.4f} N·s/m at the least damped points "
            f"(the centre of each axis, {sf['b_center_n_s_per_m']:.4f} N·s/m at the workspace centre) up to "
            f"{sf['b_max_n_s_per_m']:.3f} N·s/m at the bounds. The Coulomb friction ({sf['coulomb_nm']:g} N·m) does not "
            f"enter this linear condition.</p>")
        rows = []
        for r in sf["table"]:
            rows.append([f"{r['B_n_s_per_m']:.4f} ({r['B_fraction_of_b_min'] * 100:.0f} % of b)"]
                        + [f"{v:.0f}" for v in r["k_max_n_per_m"].values()]
                        + [("–" if v is None else f"{v:.2f}") for v in r["penetration_at_paper_force_mm"].values()])
        keys = list(sf["k_max_n_per_m"])
        out.append(table(["virtual damping B (N·s/m)"] + [f"K_max at {k} (N/m)" for k in keys]
                         + [f"0.8 N penetration at {k} (mm)" for k in keys], rows))
        need = sf["damping_needed"]
        out.append(
            "<p>What it means for walls: at 1 kHz the device can passively render only about "
            f"{sf['k_max_n_per_m'][keys[0]]:.0f} N/m everywhere in the workspace, a soft wall that a 0.8 N push enters by "
            f"{sf['table'][0]['penetration_at_paper_force_mm'][keys[0]]:.1f} mm; a stiffer wall needs "
            f"the faster loop ({sf['k_max_n_per_m'][keys[-1]]:.0f} N/m at {keys[-1]}) or more physical damping: "
            + "; ".join(f"{n['k_n_per_m']:.0f} N/m at {n['rate_hz'] / 1000:g} kHz needs b ≥ {n['b_needed_n_s_per_m']:.3f} "
                        f"N·s/m, B_j ≥ {n['joint_viscous_needed_nm_s_per_rad'] * 1e3:.2f} mN·m·s/rad"
                        for n in need if n["rate_hz"] in (1000.0, 4000.0))
            + ". Virtual damping B makes it worse: the passive budget is the physical damping.</p>")
    else:
        out.append(f'<p class="note">{esc(sf["note"])}</p>')
    out.append(fig("stiffness"))
    return "".join(out)


SECTION = Section(
    name="stiffness",
    title="Renderable stiffness",
    part="Beyond the paper",
    analyse=analyse,
    needs=("grid",),
    keys=(Key("stiffness", "handle damping b, K_max per rate and virtual damping"),),
    figures=(Figure("stiffness", "Renderable stiffness.", plot_stiffness),),
    html=fragment,
)
