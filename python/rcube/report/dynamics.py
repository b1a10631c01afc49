"""Section 3, dynamics (the paper's Figure 9): a 7 Hz sinusoid along x(W) with 4 cm total
range centred at the workspace centre, two periods; the motors' torques split into the
paper's parts of eq. (26) and the peak |τ| refined to well below 1e-5 relative."""

from __future__ import annotations

import numpy as np

from ..device import Device
from . import paper
from .common import refine_peaks, sinusoid_states
from .figures import subplots
from .html import esc, f, table
from .section import DETAILS, Figure, Key, Section

FIG9 = {"freq_hz": 7.0, "range_m": 0.04, "periods": 2.0, "samples": 2001, "direction_W": (1.0, 0.0, 0.0)}


def motion_abs_torque(dev: Device, center, direction, amplitude, omega):
    """fn(t (P, m)) → max over motors of |τ| for one motion evaluated at arbitrary times."""
    def fn(tt):
        tt = np.atleast_2d(tt)
        P = tt.shape[0]
        c = np.broadcast_to(center, (P, 3))
        e = np.broadcast_to(direction, (P, 3))
        s = sinusoid_states(dev, c, e, amplitude, omega, tt)
        tau = dev.inverse_dynamics(s["theta"].reshape(-1, 3), s["dtheta"].reshape(-1, 3),
                                   s["ddtheta"].reshape(-1, 3)).reshape(s["theta"].shape)
        return np.abs(tau).max(axis=-1)
    return fn


def analyse(dev: Device, freq_hz: float = FIG9["freq_hz"], range_m: float = FIG9["range_m"],
            periods: float = FIG9["periods"], samples: int = FIG9["samples"]) -> dict:
    w = 2.0 * np.pi * freq_hz
    A = range_m / 2.0
    e = dev.to_device(np.asarray(FIG9["direction_W"]))
    c = dev.workspace_center
    t = np.linspace(0.0, periods / freq_hz, samples)
    s = sinusoid_states(dev, c[None], e[None], A, w, t)
    th, dth, ddth = (s[k][0] for k in ("theta", "dtheta", "ddtheta"))
    parts = dev.inverse_dynamics_parts(th, dth, ddth)
    total = parts["total"]
    coarse = np.abs(total)
    k, motor = np.unravel_index(int(np.argmax(coarse)), coarse.shape)
    fn = motion_abs_torque(dev, c, e, A, w)
    peak, t_peak = refine_peaks(fn, t, coarse.max(axis=1)[None])
    peak, t_peak = float(peak[0]), float(t_peak[0])
    # which motor and the parts at the refined instant
    sp = sinusoid_states(dev, c[None], e[None], A, w, np.array([t_peak]))
    pp = dev.inverse_dynamics_parts(sp["theta"][0], sp["dtheta"][0], sp["ddtheta"][0])
    m = int(np.argmax(np.abs(pp["total"][0])))
    gravity_along = np.abs(parts["gravity"]).max()
    results = {
        "motion": f"{freq_hz:g} Hz sinusoid along x(W), {range_m * 100:g} cm total range, centred at the "
                  f"workspace centre, {periods:g} periods, {samples} samples",
        "fig9_max_torque_nm": peak,
        "fig9_max_motor": m + 1,
        "fig9_max_time_s": t_peak,
        "fig9_max_torque_coarse_nm": float(coarse[k, motor]),
        "fig9_max_parts_nm": {name: float(pp[name][0, m]) for name in ("lagrangian", "newton_euler", "gravity", "total")},
        "peak_per_motor_nm": coarse.max(axis=0).tolist(),
        "parts_peak_abs_nm": {name: np.abs(parts[name]).max(axis=0).tolist()
                              for name in ("lagrangian", "newton_euler", "gravity")},
        "gravity_max_along_motion_nm": float(gravity_along),
        "joint_range_deg": [np.degrees(th.min(axis=0)).tolist(), np.degrees(th.max(axis=0)).tolist()],
        "parts_sum_error_nm": float(np.abs(parts["lagrangian"] + parts["newton_euler"] + parts["gravity"] - total).max()),
    }
    data = {"t": t, "parts": {k: parts[k] for k in ("lagrangian", "newton_euler", "gravity", "total")},
            "theta": th, "dtheta": dth, "ddtheta": ddth, "x_W_mm": (dev.to_world(s["p"][0]) * 1e3)}
    return {"results": results, "data": data}


# -- figures: the paper's Figure 9 -------------------------------------------------------------
def plot_fig9(S):
    dy = S["dynamics"]
    d, r = dy["data"], dy["results"]
    t = d["t"] * 1e3
    fig, axs = subplots(4, 1, figsize=(8, 9), sharex=True, constrained_layout=True)
    axs[0].plot(t, d["x_W_mm"][:, 0], color="k")
    axs[0].set_ylabel("x(W) of W_r (mm)")
    axs[0].set_title(r["motion"])
    names = [("gravity", "gravity (eqs. 8-18)", "C2"), ("lagrangian", "Lagrangian part (eq. 22)", "C0"),
             ("newton_euler", "legs' Newton-Euler part (eqs. 23-25)", "C1")]
    for m in range(3):
        ax = axs[m + 1]
        base = np.zeros_like(t)
        for key, label, col in names:
            top = base + d["parts"][key][:, m]
            ax.fill_between(t, base, top, color=col, alpha=0.45, lw=0, label=label, rasterized=True)
            base = top
        ax.plot(t, d["parts"]["total"][:, m], color="k", lw=1.2, label="total τ (eq. 26)")
        ax.axhline(0, color="0.5", lw=0.5)
        ax.set_ylabel(f"τ{m + 1} (N·m)")
        if m + 1 == r["fig9_max_motor"]:
            tp = r["fig9_max_time_s"] * 1e3
            ax.plot(tp, r["fig9_max_parts_nm"]["total"], "r*", ms=10)
            ax.annotate(f"max |τ| = {r['fig9_max_torque_nm']:.5f} N·m", (tp, r["fig9_max_parts_nm"]["total"]),
                        xytext=(10, -12), textcoords="offset points", color="r", fontsize=8)
    handles, labels = axs[1].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, ncol=4, loc="outside lower center")
    axs[-1].set_xlabel("t (ms)")
    fig.suptitle(f"Figure 9: the motors' torques stacked by the paper's parts (paper: max 'just above "
                 f"{paper.FIG9_MAX_NM:g} N·m')", fontsize=10)
    return fig


# -- the page ----------------------------------------------------------------------------------
def fragment(R, fig) -> str:
    d = R["dynamics"]
    p = d["fig9_max_parts_nm"]
    out = [f"<p>{esc(d['motion'])}. Joint states from the inverse kinematics (eqs. 3-4 and their derivative), torques "
           f"τ = M θ̈ + h + τ_g split as the paper's eq. (26).</p>",
           f"<p>Max |τ| over the motors and time: <b>{d['fig9_max_torque_nm']:.6f} N·m</b> (motor {d['fig9_max_motor']}, "
           f"t = {d['fig9_max_time_s'] * 1e3:.3f} ms), refined around the largest of the {d['motion'].split(', ')[-1]} "
           f"(coarse {d['fig9_max_torque_coarse_nm']:.6f} N·m); the paper: 'just above 1 N·m'. At the peak: Lagrangian "
           f"part {p['lagrangian']:.4f}, legs' Newton-Euler part {p['newton_euler']:.4f}, gravity {p['gravity']:.4f} N·m. "
           f"Largest gravity torque along the motion {d['gravity_max_along_motion_nm']:.4f} N·m. The parts add up to the "
           f"total within {d['parts_sum_error_nm']:.1e} N·m.</p>"]
    rows = [[f"motor {m + 1}", f(d["peak_per_motor_nm"][m]), f(d["parts_peak_abs_nm"]["lagrangian"][m]),
             f(d["parts_peak_abs_nm"]["newton_euler"][m]), f(d["parts_peak_abs_nm"]["gravity"][m]),
             f"{d['joint_range_deg'][0][m]:.2f}..{d['joint_range_deg'][1][m]:.2f}°"] for m in range(3)]
    out.append(table(["", "peak |τ| (N·m)", "peak |Lagrangian|", "peak |Newton-Euler|", "peak |gravity|", "θ range"], rows))
    out.append(fig("fig9"))
    return "".join(out)


SECTION = Section(
    name="dynamics",
    title="Dynamics (the paper's Figure 9)",
    analyse=analyse,
    results=lambda r: {"fig9_max_torque_nm": r["dynamics"]["fig9_max_torque_nm"], "dynamics": r["dynamics"]},
    keys=(Key("fig9_max_torque_nm", "Figure 9 motion: max over motors and time of |τ|, refined", headline=True),
          Key("dynamics", "parts", group=DETAILS)),
    figures=(Figure("fig9", "Figure 9: torques of the 7 Hz x(W) motion by part.", plot_fig9),),
    html=fragment,
)
