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
from .figures import slice_figure, slices
from .html import esc, f, mm, table
from .section import Figure, Key, Section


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


# -- figure ------------------------------------------------------------------------------------
def plot_capability_maps(S):
    cp = S["capability"]
    fig, axs = slice_figure(1)
    axs = axs[0]
    if cp["data"] is None:
        for ax in axs:
            ax.set_axis_off()
        axs[2].text(0.5, 0.5, cp["results"]["note"], ha="center")
        return fig
    f = cp["data"]["f_iso"]
    r = cp["results"]
    k = np.unravel_index(int(np.argmin(f)), f.shape)
    slices(fig, axs, f, S["grid"]["axes"], cmap="plasma", label="force in every direction (N)", mark=k,
           contour=r["paper_force_n"])
    note = " (assumed value)" if r["assumed"] else ""
    fig.suptitle(f"Force capability after gravity compensation with the continuous torque {r['torque_limit_nm']:g} N·m"
                 f"{note}: min {r['isotropic_min_n']:.2f} N (+), {r['isotropic_without_gravity_min_n']:.2f} N without "
                 f"gravity", fontsize=9)
    return fig


# -- the page ----------------------------------------------------------------------------------
def fragment(R, fig) -> str:
    cp = R["capability"]
    out = []
    if cp.get("available"):
        d = cp["directional"]
        out.append(
            f"<p>The largest force the device can apply in <i>every</i> direction after gravity compensation, within the "
            f"continuous torque {cp['torque_limit_nm']:g} N·m" + (" (assumed)" if cp["assumed"] else "") +
            f": minimum over the workspace <b>{cp['isotropic_min_n']:.2f} N</b> at {mm(cp['isotropic_min_at_mm'])} "
            f"(at the centre {cp['center_isotropic_n']:.2f} N, maximum {cp['isotropic_max_n']:.2f} N); without gravity it "
            f"would be {cp['isotropic_without_gravity_min_n']:.2f} N, so gravity costs up to "
            f"{cp['gravity_cost_max_fraction'] * 100:.0f} % of the force range, the paper's 'limits the range of forces'. "
            f"Along +z(W) at least {d['z+']['min_n']:.2f} N, along −z(W) {d['z-']['min_n']:.2f} N. The design force of "
            f"{cp['paper_force_n']} N is available everywhere: {f(cp['paper_force_everywhere'])}. With the peak torque the "
            f"isotropic minimum is {cp['isotropic_peak_torque_min_n']:.1f} N.</p>")
        out.append(table(["direction (W)", "min over the workspace (N)", "max (N)", "min at"],
                         [[k, f(v["min_n"], 3), f(v["max_n"], 3), mm(v["min_at_mm"])] for k, v in d.items()]))
    else:
        out.append(f'<p class="note">{esc(cp["note"])}</p>')
    out.append(fig("capability_maps"))
    return "".join(out)


SECTION = Section(
    name="capability",
    title="Force capability",
    part="Beyond the paper",
    analyse=analyse,
    needs=("grid",),
    keys=(Key("capability", "force available in every direction: isotropic_min_n, per world direction"),),
    figures=(Figure("capability_maps", "Force capability maps.", plot_capability_maps),),
    html=fragment,
)
