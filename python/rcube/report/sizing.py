"""Section 5, actuator sizing: per motor and scenario the peak and RMS torque, peak speed and
peak mechanical power, the torque-speed points against the motor envelope of the device file,
the windings' heating under each motion held (the runtime's own thermal model, where the device
file has one, in place of the bare RMS ≤ continuous check), and the ratio of fast-motion torque
to gravity torque (the paper: "almost five times")."""

from __future__ import annotations

import numpy as np

from ..device import Device
from .common import is_prototype_section, sinusoid_states
from .dynamics import FIG9
from .figures import subplots
from .html import esc, f, table
from .section import Figure, Key, Section


def _stats(name: str, label: str, t, tau, dtheta) -> dict:
    power = tau * dtheta
    return {
        "name": name, "label": label,
        "peak_torque_nm": np.abs(tau).max(axis=0).tolist(),
        "rms_torque_nm": np.sqrt(np.mean(tau**2, axis=0)).tolist(),
        "peak_speed_rad_s": np.abs(dtheta).max(axis=0).tolist(),
        "peak_speed_rpm": (np.abs(dtheta).max(axis=0) * 60 / (2 * np.pi)).tolist(),
        "peak_power_w": np.abs(power).max(axis=0).tolist(),
        "duration_s": float(t[-1] - t[0]),
    }


def scenarios(dev: Device, worst: list[dict], samples: int = 2001) -> list[dict]:
    """The motions to size for: Figure 9's and, per worst-case scenario, the worst motion
    found under 'centred, shifted inside' (one period each, uniform samples)."""
    out = []
    e = dev.to_device(np.asarray(FIG9["direction_W"]))
    out.append({"name": "fig9", "label": "Figure 9: 7 Hz, 4 cm along x(W), centred",
                "center": dev.workspace_center, "direction": e, "amplitude": FIG9["range_m"] / 2,
                "freq_hz": FIG9["freq_hz"]})
    for w in worst:
        if w["definition"] != "centred_shifted" or w["max_torque_nm"] is None:
            continue
        out.append({"name": f"worst_{w['range_cm']:g}cm_{w['freq_hz']:g}Hz",
                    "label": f"worst case {w['range_cm']:g} cm, {w['freq_hz']:g} Hz along U1(R) at "
                             f"({', '.join(f'{x:.0f}' for x in w['at_mm'])}) mm",
                    "center": np.array(w["motion_center_mm"]) * 1e-3,
                    "direction": np.array(w["motion_direction_R"]), "amplitude": w["amplitude_mm"] * 1e-3,
                    "freq_hz": w["freq_hz"]})
    return out


def thermal(dev: Device, t: np.ndarray, tau: np.ndarray) -> dict:
    """A motion held, period after period, through the runtime's winding model: one period from
    two starting temperatures gives the affine map T₀ → T₁ per motor (the model is linear in T),
    whose fixed point is the periodic steady state; its hottest point, and how many seconds from
    the ambient until the derating begins (None: never)."""
    th = dev.params["thermal"]
    dt = float(t[1] - t[0])
    period = float(t[-1] - t[0]) + dt
    ambient = th["ambient"]
    run = lambda start: dev.winding_temperature(tau, dt, start)  # noqa: E731
    end0, end1 = run(ambient)[-1], run(ambient + 1.0)[-1]
    a = end1 - end0                      # dT₁/dT₀ = e^(−period/τ_th), per motor
    b = end0 - a * ambient
    steady = b / (1.0 - a)
    hottest = np.array([run(s)[:, k].max() for k, s in enumerate(steady)])
    derate = th["max_winding"] - th["derate_band"]
    # The period's hottest point rises as the period's start does: T_k − T* = (T_amb − T*) aᵏ.
    times = []
    for k in range(3):
        rise = hottest[k] - steady[k]
        if hottest[k] <= derate:
            times.append(None)
        else:
            n = np.log((derate - rise - steady[k]) / (ambient - steady[k])) / np.log(a[k])
            times.append(float(max(n, 0.0) * period))
    return {"steady_hottest_c": hottest.tolist(), "within_thermal": bool(hottest.max() <= derate),
            "time_to_derate_s": times, "derate_from_c": derate, "max_winding_c": th["max_winding"]}


def analyse(dev: Device, worst: list[dict], gravity_max_nm: float, fig9_max_nm: float,
            samples: int = 2001) -> dict:
    rows, points, series = [], {}, {}
    for sc in scenarios(dev, worst, samples):
        w = 2 * np.pi * sc["freq_hz"]
        t = np.linspace(0.0, 1.0 / sc["freq_hz"], samples)
        s = sinusoid_states(dev, sc["center"][None], sc["direction"][None], sc["amplitude"], w, t)
        th, dth, ddth = (s[k][0] for k in ("theta", "dtheta", "ddtheta"))
        tau = dev.inverse_dynamics(th, dth, ddth)
        series[sc["name"]] = (t[:-1], tau[:-1])   # one period, its last sample the next's first
        r = _stats(sc["name"], sc["label"], t, tau, dth)
        r["freq_hz"] = sc["freq_hz"]
        r["range_cm"] = sc["amplitude"] * 2 * 100
        rows.append(r)
        points[sc["name"]] = {"speed": dth, "torque": tau, "theta": th}
    motors = dev.params.get("motors")
    envelope = None
    if motors:
        envelope = {
            "continuous_torque_nm": motors["continuous_torque"],
            "peak_torque_nm": motors["peak_torque"],
            "max_speed_rad_s": motors["max_speed"],
            "max_speed_rpm": motors["max_speed"] * 60 / (2 * np.pi),
            "torque_constant_nm_per_a": motors["torque_constant"],
            "assumed": is_prototype_section(dev, "motors"),
            "thermal": dev.params.get("thermal"),
        }
        for r in rows:
            r["within_peak_torque"] = bool(max(r["peak_torque_nm"]) <= motors["peak_torque"])
            r["within_continuous_rms"] = bool(max(r["rms_torque_nm"]) <= motors["continuous_torque"])
            r["within_max_speed"] = bool(max(r["peak_speed_rad_s"]) <= motors["max_speed"])
            r["peak_current_a"] = (np.array(r["peak_torque_nm"]) / motors["torque_constant"]).tolist()
            if dev.params.get("thermal"):
                r["thermal"] = thermal(dev, *series[r["name"]])
    results = {
        "scenarios": rows,
        "envelope": envelope,
        "envelope_note": None if motors else "the device file has no [motors] section: no envelope to compare with",
        "fast_to_gravity_ratio": fig9_max_nm / gravity_max_nm,
        "fast_to_gravity_note": "Figure 9's peak |τ| over the workspace's largest gravity torque |τ_g| "
                                "(both over the three motors)",
    }
    # the same ratio against the gravity torque met along the motion itself
    g_along = float(np.abs(dev.gravity_torque(points["fig9"]["theta"])).max())
    results["fast_to_gravity_along_motion"] = float(fig9_max_nm / g_along)
    results["gravity_max_along_fig9_nm"] = g_along
    return {"results": results, "data": {"points": points}}


# -- figure ------------------------------------------------------------------------------------
def plot_sizing(S):
    sz = S["sizing"]
    rows = sz["results"]["scenarios"]
    env = sz["results"]["envelope"]
    pts = sz["data"]["points"]
    fig, axs = subplots(1, 2, figsize=(13, 4.6), constrained_layout=True)
    for ax, log in zip(axs, (False, True)):
        for j, r in enumerate(rows):
            if not log and r.get("freq_hz", 7) > 7:
                continue
            p = pts[r["name"]]
            m = int(np.argmax(r["peak_torque_nm"]))
            ax.plot(np.abs(p["speed"][:, m]) * 60 / (2 * np.pi), np.maximum(np.abs(p["torque"][:, m]), 1e-3), ".",
                    ms=1.5, color=f"C{j}", label=f"{r['label']} (motor {m + 1})", rasterized=True)
        if env:
            note = " (assumed)" if env["assumed"] else ""
            ax.plot([0, env["max_speed_rpm"], env["max_speed_rpm"]], [env["peak_torque_nm"]] * 2 + [1e-3], "k-",
                    lw=1.2, label=f"peak torque / max speed{note}")
            ax.plot([0, env["max_speed_rpm"]], [env["continuous_torque_nm"]] * 2, "k--", lw=1.0,
                    label=f"continuous torque{note}")
        ax.set_xlabel("|θ̇| (rpm)")
        ax.set_ylabel("|τ| (N·m)")
        if log:
            ax.set_yscale("log")
            ax.set_ylim(1e-2, None)
            ax.set_title("all scenarios (log torque)")
        else:
            ax.set_title("7 Hz scenarios")
            ax.set_ylim(0, None)
            ax.set_xlim(0, None)
        ax.grid(alpha=0.3, which="both")
    axs[0].legend(fontsize=7)
    axs[1].legend(fontsize=6)
    fig.suptitle("Torque-speed points of the sizing scenarios against the motor envelope of the device file", fontsize=10)
    return fig


# -- the page ----------------------------------------------------------------------------------
def fragment(R, fig) -> str:
    sz = R["sizing"]
    env = sz["envelope"]
    out = []
    rows = []
    for s in sz["scenarios"]:
        for m in range(3):
            row = [esc(s["label"]) if m == 0 else "", f"motor {m + 1}", f(s["peak_torque_nm"][m]), f(s["rms_torque_nm"][m]),
                   f(s["peak_speed_rpm"][m], 1), f(s["peak_power_w"][m], 2)]
            if env:
                row.append(f(s["peak_current_a"][m], 2))
            rows.append(row)
        if env:
            if "thermal" in s:
                th = s["thermal"]
                hot = ", ".join(f"{x:.0f}" for x in th["steady_hottest_c"])
                lasts = [x for x in th["time_to_derate_s"] if x is not None]
                heat = (f"windings held at this motion: {hot} °C, below the derating at {th['derate_from_c']:g} °C: "
                        f"{f(th['within_thermal'])}" + ("" if th["within_thermal"] else
                                                        f" (full peak torque for {min(lasts):.1f} s from the ambient)"))
            else:
                heat = f"RMS ≤ {env['continuous_torque_nm']:g} N·m: {f(s['within_continuous_rms'])}"
            verdict = (f"peak ≤ {env['peak_torque_nm']:g} N·m: {f(s['within_peak_torque'])}; {heat}; speed ≤ "
                       f"{env['max_speed_rpm']:.0f} rpm: {f(s['within_max_speed'])}")
            rows.append(["", "envelope", f'<span class="l">{verdict}</span>', "", "", "", ""])
    hdr = ["scenario", "", "peak |τ| (N·m)", "RMS τ (N·m)", "peak speed (rpm)", "peak power (W)"]
    if env:
        hdr.append("peak current (A)")
    out.append(table(hdr, rows, left_cols=(0, 1)))
    if env:
        out.append(f"<p>Motor envelope from the device file: continuous {env['continuous_torque_nm']:g} N·m, peak "
                   f"{env['peak_torque_nm']:g} N·m, {env['max_speed_rpm']:.0f} rpm, {env['torque_constant_nm_per_a']:g} N·m/A."
                   + (" <b>These are the prototype file's ASSUMED values</b> (the paper names no motor): an example "
                      "envelope, not the prototype's." if env["assumed"] else "") + "</p>")
        if env["thermal"]:
            th = env["thermal"]
            out.append(f"<p>Heating: the windings' model of the device file (R = {th['winding_resistance']:g} Ω, "
                       f"R_th = {th['thermal_resistance']:g} K/W, τ_th = {th['time_constant']:g} s, limit "
                       f"{th['max_winding']:g} °C" + (", assumed" if env["assumed"] else "") + "), the one the runtime's "
                       "safety layer runs: each motion is held period after period to its periodic steady state. "
                       "Where that stays below the derating band the motion can be rendered indefinitely at full "
                       "torque; above it the runtime derates the torque limit toward the continuous rating after the "
                       "time given.</p>")
    else:
        out.append(f'<p class="note">{esc(sz["envelope_note"])}</p>')
    out.append(
        f"<p>Fast motion against gravity: Figure 9's peak is <b>{sz['fast_to_gravity_ratio']:.2f}×</b> the largest gravity "
        f"torque over the workspace ({sz['fast_to_gravity_along_motion']:.2f}× the largest gravity torque met along the "
        f"motion, {sz['gravity_max_along_fig9_nm']:.4f} N·m); the paper: 'almost five times'.</p>")
    out.append(fig("sizing"))
    return "".join(out)


def _analyse(dev: Device, worst_case: dict, statics: dict, dynamics: dict) -> dict:
    return analyse(dev, worst_case["results"]["worst_case"], statics["results"]["gravity_max_torque_nm"],
                   dynamics["results"]["fig9_max_torque_nm"])


SECTION = Section(
    name="sizing",
    title="Actuator sizing",
    analyse=_analyse,
    needs=("worst_case", "statics", "dynamics"),
    results=lambda r: {"fast_to_gravity_ratio": r["sizing"]["fast_to_gravity_ratio"], "sizing": r["sizing"]},
    keys=(Key("fast_to_gravity_ratio", "fig9_max_torque_nm / gravity_max_torque_nm", headline=True),
          Key("sizing", "per scenario and motor: peak/RMS torque, peak speed, peak power, envelope checks")),
    figures=(Figure("sizing", "Torque-speed points against the motor envelope.", plot_sizing),),
    html=fragment,
)
