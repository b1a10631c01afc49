"""Beyond the paper, the measured Z-width (`rcube.zwidth`): the largest wall stiffness the twin
renders stably per virtual damping and servo rate, beside the analytic passivity bound on the
same axes. Taken from the cache when the device file's map is there, measured otherwise."""

from __future__ import annotations

import numpy as np

from .. import zwidth as Z
from ..device import Device
from .figures import subplots
from .html import table
from .section import Figure, Key, Section


def analyse(dev: Device) -> dict:
    z = Z.cached(dev)
    from_cache = z is not None
    if z is None:
        z = Z.sweep(dev, progress=False)
    curves = [{k: v for k, v in c.items() if k != "trials"} | {"trials": len(c["trials"])} for c in z["curves"]]
    results = {"available": True, "from_cache": from_cache, "seconds": z["seconds"], "workers": z["workers"],
               "rates_hz": z["rates_hz"], "dampings_n_s_per_m": z["dampings_n_s_per_m"], "criterion": z["criterion"],
               "curves": curves}
    return {"results": results, "data": None}


def plot(S):
    r = S["zwidth"]["results"]
    fig, ax = subplots(1, 1, figsize=(8.5, 5), constrained_layout=True)
    for i, rate in enumerate(r["rates_hz"]):
        cs = sorted((c for c in r["curves"] if c["rate_hz"] == rate), key=lambda c: c["damping_n_s_per_m"])
        b = np.array([c["damping_n_s_per_m"] for c in cs])
        k = np.array([c["k_max_n_per_m"] for c in cs])
        a = np.array([np.nan if c["k_analytic_n_per_m"] is None else c["k_analytic_n_per_m"] for c in cs])
        ax.plot(b, np.maximum(k, 1.0), "o-", color=f"C{i}", label=f"measured, {rate / 1000:g} kHz")
        ax.plot(b, np.maximum(a, 1.0), "--", color=f"C{i}", lw=1, label=f"2 (b − |B| g)/T, {rate / 1000:g} kHz")
        sat = np.array([c["saturated"] for c in cs])
        if sat.any():
            ax.plot(b[sat], np.maximum(k[sat], 1.0), "kx", ms=8)
    ax.set_yscale("log")
    ax.set_xlabel("virtual damping B (N·s/m)")
    ax.set_ylabel("largest stable wall stiffness K (N/m)")
    ax.set_title("Z-width: measured on the twin (solid; x: the safety limits acted) and the analytic bound (dashed)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3, which="both")
    return fig


def fragment(R, fig) -> str:
    z = R["zwidth"]
    c = z["criterion"]
    rows = []
    for b in z["dampings_n_s_per_m"]:
        row = [f"{b:g}"]
        for rate in z["rates_hz"]:
            cv = next(x for x in z["curves"] if x["rate_hz"] == rate and x["damping_n_s_per_m"] == b)
            a = cv["k_analytic_n_per_m"]
            row.append(f"{cv['k_max_n_per_m']:.0f}{' *' if cv['saturated'] else ''} ({'–' if a is None else f'{a:.0f}'})")
        rows.append(row)
    return "".join([
        "<p>Colgate and Brown's Z-width, measured: for each virtual damping B and servo rate, the largest stiffness K of "
        "a wall the twin renders stably, bisected on a log scale to within "
        f"{(c['k_ratio'] - 1) * 100:.0f} %, with the twin's friction, encoder and potentiometer quantisation, the "
        "session's velocity estimator, the hand's impedance and the safety layer as configured. The hand presses the "
        f"handle {c['press_depth_m'] * 1e3:g} mm down over {c['move_s']:g} s onto a wall {c['wall_below_m'] * 1e3:g} mm "
        f"below the workspace centre, holds {c['hold_s']:g} s and comes back. <b>Stable</b>: the handle's speed RMS "
        f"below {c['oscillation_m_s'] * 1e3:g} mm/s while the press is held and in the last 0.1 s after it, the energy "
        f"the device gave the hand over the trial at most {c['energy_j'] * 1e3:g} mJ, and no fault. "
        f"{'From the cache' if z['from_cache'] else 'Measured for this report'}: {z['seconds']:.1f} s on "
        f"{z['workers']} workers.</p>",
        table(["B (N·s/m)"] + [f"{r / 1000:g} kHz: measured (analytic) N/m" for r in z["rates_hz"]], rows),
        "<p>* the safety layer's force or torque limit acted in a stable trial at or below the bound (at the impact, "
        "where the hand's momentum meets the wall). The measured region is far wider than the analytic one, for three "
        "reasons. The analytic bound counts only the device's own damping b (its joint viscous friction) against the "
        "sampling's energy leak K T/2, and asks for passivity against any hand; the twin's hand adds its damping "
        "(4 N·s/m by default, seventeen times b) and mass, and the Coulomb friction dissipates too: with the hand's "
        "damping counted in b the same condition gives about 8.5 kN/m at 1 kHz and 17 kN/m at 2 kHz, of the order "
        "measured (at 1 kHz the energy criterion binds first). Virtual damping, which the analytic bound counts "
        "against the wall (B g takes b away; past b/g the "
        "bound is zero), adds to the hand's at the frequencies the hand rings at, and raises the measured bound. And "
        "at 5 kHz and above the walls stay stable up to the range's top, 200 kN/m: there the force limit (4 N) is "
        "reached within one encoder count (20 µm at 200 kN/m), so the loop renders a bounded force step that the "
        "hand's damping holds. The analytic bound is what holds with no hand; the measured one what this hand "
        "gets.</p>",
        fig("zwidth")])


SECTION = Section(
    name="zwidth",
    title="Measured Z-width",
    part="Beyond the paper",
    analyse=analyse,
    keys=(Key("zwidth", "the measured Z-width per damping and rate, beside the analytic bound"),),
    figures=(Figure("zwidth", "The measured Z-width and the analytic passivity bound.", plot),),
    html=fragment,
)
