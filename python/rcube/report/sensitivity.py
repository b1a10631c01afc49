"""Section 4, continued: the worst case's sensitivity to the leg geometry the paper does not
publish. Every leg's platform joint p_i5 is moved over a grid of offsets and the 4 cm, 7 Hz
worst case and the Figure 9 peak recomputed, to show how much of the gap to the paper's
numbers that geometry can explain. Its results are part of results.json "worst_case_study"
and of the worst-case section's page text; it has no heading of its own."""

from __future__ import annotations

import re

import numpy as np

from ..device import Device
from . import paper
from .common import grid, sinusoid_states
from .figures import subplots
from .section import Figure, Section
from .worst_case import evaluate, motions

_PJ = re.compile(r"^(platform_joint_mm\s*=\s*)\[([^\]]*)\]", re.M)


def _shift_platform_joints(toml: str, da_mm: float, dn_mm: float) -> str:
    def sub(m):
        a, n = (float(x) for x in m.group(2).split(","))
        return f"{m.group(1)}[{float(a + da_mm)!r}, {float(n + dn_mm)!r}]"
    return _PJ.sub(sub, toml)


def geometry_sensitivity(dev: Device, da_mm=None, dn_mm=None, range_m: float = 0.04,
                         freq_hz: float = 7.0, samples: int = 501) -> dict:
    """The (range, freq) worst case ('centred, shifted inside', max over the 27 points,
    coarse sampling) and the Figure 9 peak for leg geometries around the device's own: every
    leg's platform joint p_i5 moved by (δa, δn) along (U_a, U_n). Only p_i5 − p_i3 changes
    the model (MODEL.md §3), and the paper gives neither. Variants the loader rejects (a leg
    reaching a singular radius) are NaN."""
    da_mm = np.arange(-20.0, 20.1, 4.0) if da_mm is None else np.asarray(da_mm, dtype=float)
    dn_mm = np.arange(-64.0, 64.1, 16.0) if dn_mm is None else np.asarray(dn_mm, dtype=float)
    base = dev.to_toml()
    if len(_PJ.findall(base)) == 0:
        return {"available": False, "note": "the device file has no platform_joint_mm entries to vary"}
    wc = np.full((len(da_mm), len(dn_mm)), np.nan)
    f9 = np.full_like(wc, np.nan)
    w = 2 * np.pi * freq_hz
    t1 = np.linspace(0.0, 1.0 / freq_hz, samples)
    for i, da in enumerate(da_mm):
        for j, dn in enumerate(dn_mm):
            try:
                d = Device.from_toml_str(_shift_platform_joints(base, da, dn), "variant")
            except ValueError:
                continue
            mv = motions(d, "centred_shifted", range_m)
            s = sinusoid_states(d, mv["center"], mv["direction"], mv["amplitude"], w, t1)
            tau = d.inverse_dynamics(s["theta"].reshape(-1, 3), s["dtheta"].reshape(-1, 3), s["ddtheta"].reshape(-1, 3))
            wc[i, j] = np.abs(tau).max()
            e = d.to_device(np.array([1.0, 0.0, 0.0]))
            s9 = sinusoid_states(d, d.workspace_center[None], e[None], 0.02, 2 * np.pi * 7.0,
                                 np.linspace(0.0, 1.0 / 7.0, samples))
            f9[i, j] = np.abs(d.inverse_dynamics(s9["theta"][0], s9["dtheta"][0], s9["ddtheta"][0])).max()
    pj = dev.params["legs"][0]["platform_joint"]
    cj = dev.params["legs"][0]["coupler_joint"]
    valid = ~np.isnan(wc)
    closest = None
    if valid.any():
        # the variant nearest the paper's (4 cm, 7 Hz) number, evaluated like the device itself
        ref = next(v for a, f, v in paper.WORST_CASE if a == range_m * 100 and f == freq_hz)
        i, j = np.unravel_index(int(np.nanargmin(np.abs(wc - ref))), wc.shape)
        d = Device.from_toml_str(_shift_platform_joints(base, da_mm[i], dn_mm[j]), "variant")
        gv = grid(d)
        rows = []
        for a_cm, f_hz, p_nm in paper.WORST_CASE:
            mv = motions(d, "centred_shifted", a_cm / 100)
            pk, *_ = evaluate(d, mv, 2 * np.pi * f_hz, 2001)
            rows.append({"range_cm": a_cm, "freq_hz": f_hz, "max_torque_nm": float(pk.max()),
                         "paper_nm": p_nm, "ratio": float(pk.max() / p_nm)})
        reach = d.leg_reach()
        closest = {
            "da_mm": float(da_mm[i]), "dn_mm": float(dn_mm[j]),
            "worst_case": rows,
            "fig9_nm": float(f9[i, j]),
            "static_max_torque_nm": float(np.abs(d.static_torque(gv["theta"], d.to_device(np.array([0, 0, 0.8])))).max()),
            "gravity_max_torque_nm": float(np.abs(d.gravity_torque(gv["theta"])).max()),
            "leg_reach_mm": [[r["min"] * 1e3, r["max"] * 1e3] for r in reach],
            "singular_radii_mm": [list(np.array(r["singular_radii"]) * 1e3) for r in reach],
        }
    return {
        "closest_to_paper": closest,
        "available": True,
        "range_cm": range_m * 100, "freq_hz": freq_hz,
        "da_mm": da_mm.tolist(), "dn_mm": dn_mm.tolist(),
        "leg1_offset_mm": [(pj[0] - cj[0]) * 1e3, (pj[1] - cj[1]) * 1e3],
        "worst_case_nm": wc.tolist(), "fig9_nm": f9.tolist(),
        "variants": int(wc.size), "valid": int(valid.sum()),
        "worst_case_min_nm": float(np.nanmin(wc)) if valid.any() else None,
        "worst_case_max_nm": float(np.nanmax(wc)) if valid.any() else None,
        "fig9_min_nm": float(np.nanmin(f9)) if valid.any() else None,
        "fig9_max_nm": float(np.nanmax(f9)) if valid.any() else None,
        "samples_per_period": samples,
    }


# -- figure ------------------------------------------------------------------------------------
def plot_worst_case_sensitivity(S):
    r = S["sensitivity"]["results"]
    fig, axs = subplots(1, 2, figsize=(12, 4.4), constrained_layout=True)
    if not r.get("available"):
        for ax in axs:
            ax.text(0.5, 0.5, r.get("note", "not available"), ha="center", va="center")
            ax.set_axis_off()
        return fig
    da, dn = np.array(r["da_mm"]), np.array(r["dn_mm"])
    off = r["leg1_offset_mm"]
    for ax, key, title, ref in [(axs[0], "worst_case_nm", f"27-point worst case, {r['range_cm']:g} cm, {r['freq_hz']:g} Hz "
                                 "('centred, shifted')", paper.WORST_CASE[0][2]),
                                (axs[1], "fig9_nm", "Figure 9 peak (7 Hz, 4 cm along x(W))", None)]:
        v = np.array(r[key], dtype=float)
        ext = [off[1] + dn[0], off[1] + dn[-1], off[0] + da[0], off[0] + da[-1]]
        ax.set_facecolor("0.85")
        im = ax.imshow(np.ma.masked_invalid(v), extent=ext, aspect="auto", cmap="magma", interpolation="nearest")
        cb = fig.colorbar(im, ax=ax)
        cb.set_label("N·m")
        if ref is not None and np.nanmin(v) < ref < np.nanmax(v):
            ax.contour(off[1] + dn, off[0] + da, np.nan_to_num(v, nan=0.0), levels=[ref], colors="c")
            ax.plot([], [], color="c", label=f"paper {ref} N·m")
            ax.legend(loc="lower right", fontsize=7)
        ax.plot(off[1], off[0], "w+", ms=12, mew=2)
        ax.set_xlabel("p_n − c_n (mm)")
        ax.set_ylabel("p_a − c_a (mm)")
        ax.set_title(title, fontsize=8)
    fig.suptitle("Sensitivity to the leg geometry the paper does not give (+: MODEL.md's reconstruction; "
                 "grey: the loader rejects it, a leg reaches a singular radius)", fontsize=9)
    return fig


SECTION = Section(
    name="sensitivity",
    title="Sensitivity to the unpublished leg geometry",
    analyse=lambda dev: {"results": geometry_sensitivity(dev), "data": None},
    figures=(Figure("worst_case_sensitivity", "Worst case and Figure 9 peak against the unpublished leg geometry.",
                    plot_worst_case_sensitivity),),
)
