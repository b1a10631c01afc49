"""Section 2, quasi-static torques (the paper's Figure 8): τ = τ_g(θ) + J(θ)ᵀ F over the
workspace grid, F = 0.8 N along ±x, ±y, ±z of W (the force the device applies to the hand,
docs/MODEL.md §5), and gravity alone."""

from __future__ import annotations

import numpy as np

from ..device import Device
from . import paper
from .common import PAPER_FORCE_N, argmax_nd
from .figures import argmax_idx, slice_figure, slices
from .html import esc, f, mm, table
from .section import DETAILS, Figure, Key, Section

#: force cases: name → unit direction in W (None: gravity alone)
CASES = {
    "z+": (0.0, 0.0, 1.0),
    "z-": (0.0, 0.0, -1.0),
    "x+": (1.0, 0.0, 0.0),
    "x-": (-1.0, 0.0, 0.0),
    "y+": (0.0, 1.0, 0.0),
    "y-": (0.0, -1.0, 0.0),
    "gravity": None,
}
CASE_LABELS = {
    "z+": "0.8 N along +z(W), opposite gravity (the paper's worst case)",
    "z-": "0.8 N along −z(W)",
    "x+": "0.8 N along +x(W)",
    "x-": "0.8 N along −x(W)",
    "y+": "0.8 N along +y(W)",
    "y-": "0.8 N along −y(W)",
    "gravity": "gravity alone (F = 0)",
}


def force_R(dev: Device, case: str, magnitude: float = PAPER_FORCE_N) -> np.ndarray | None:
    d = CASES[case]
    return None if d is None else dev.to_device(magnitude * np.asarray(d))


def analyse(dev: Device, g: dict, magnitude: float = PAPER_FORCE_N) -> dict:
    theta, pts, shape = g["theta"], g["points"], g["shape"]
    center_theta = dev.inverse_kinematics(dev.workspace_center)
    cases, data = {}, {}
    for case in CASES:
        F = force_R(dev, case, magnitude)
        tau = dev.static_torque(theta, F)  # (N, 3)
        k, motor = argmax_nd(np.abs(tau))
        a1 = tau[:, 0]
        cases[case] = {
            "label": CASE_LABELS[case],
            "force_W_n": None if CASES[case] is None else (magnitude * np.asarray(CASES[case])).tolist(),
            "force_R_n": None if F is None else F.tolist(),
            "max_abs_torque_nm": float(abs(tau[k, motor])),
            "max_at_mm": (pts[k] * 1e3).tolist(),
            "max_motor": motor + 1,
            "max_abs_torque_per_motor_nm": np.abs(tau).max(axis=0).tolist(),
            "actuator1_min_nm": float(a1.min()),
            "actuator1_max_nm": float(a1.max()),
            "actuator1_min_abs_nm": float(np.abs(a1).min()),
            "center_torque_nm": dev.static_torque(center_theta, F).tolist(),
        }
        data[case] = tau.reshape(shape + (3,))
    worst_case = max(cases, key=lambda c: cases[c]["max_abs_torque_nm"])
    results = {
        "force_n": magnitude,
        "cases": cases,
        "static_max_torque_nm": cases["z+"]["max_abs_torque_nm"],
        "gravity_max_torque_nm": cases["gravity"]["max_abs_torque_nm"],
        "largest_case": worst_case,
        "largest_case_torque_nm": cases[worst_case]["max_abs_torque_nm"],
    }
    return {"results": results, "data": {"tau": data, "axes": g["axes"]}}


# -- figures: the paper's Figure 8 -------------------------------------------------------------
def _fig8(S, case, title):
    st = S["statics"]
    tau = st["data"]["tau"][case][..., 0]
    axes_m = st["data"]["axes"]
    fig, axs = slice_figure(1)
    axs = axs[0]
    slices(fig, axs, tau, axes_m, cmap="viridis", label="τ1 (N·m)", mark=argmax_idx(np.abs(tau)))
    r = st["results"]["cases"][case]
    fig.suptitle(f"{title}\nActuator 1 torque over the workspace (5 mm grid). Max |τ| over the three motors "
                 f"{r['max_abs_torque_nm']:.4f} N·m (motor {r['max_motor']}) at "
                 f"({', '.join(f'{x:.0f}' for x in r['max_at_mm'])}) mm; + marks actuator 1's max", fontsize=9)
    return fig


def plot_fig8_zplus(S):
    return _fig8(S, "z+", "Figure 8, " + CASE_LABELS["z+"] + f" (paper: about {paper.STATIC_MAX_NM} N·m)")


def plot_fig8_gravity(S):
    return _fig8(S, "gravity", "Gravity alone")


def plot_fig8_forces(S):
    st = S["statics"]
    cases = ["z-", "x+", "x-", "y+", "y-"]
    axes_m = st["data"]["axes"]
    vals = np.stack([st["data"]["tau"][c][..., 0] for c in cases])
    vmin, vmax = vals.min(), vals.max()
    fig, axs = slice_figure(len(cases), title_in=0.95, gap_in=0.9)
    for row, case in zip(axs, cases):
        slices(fig, row, st["data"]["tau"][case][..., 0], axes_m, vmin=vmin, vmax=vmax, label="τ1 (N·m)",
               xlabels=case == cases[-1])
        r = st["results"]["cases"][case]
        row[0].annotate(f"{CASE_LABELS[case]}: max |τ| over the motors {r['max_abs_torque_nm']:.4f} N·m (motor {r['max_motor']})",
                        (0, 1.2), xycoords="axes fraction", fontsize=9, ha="left", va="bottom")
    fig.suptitle("Actuator 1 torque with 0.8 N along ∓z(W), ±x(W), ±y(W) (common colour scale)", fontsize=10)
    return fig


# -- the page ----------------------------------------------------------------------------------
def fragment(R, fig) -> str:
    st = R["statics"]
    c = st["cases"]
    out = ["<p>τ = τ_g(θ) + J(θ)ᵀ F over the grid, F the force the device applies to the hand (MODEL.md §5), "
           "0.8 N along each world axis; gravity alone for F = 0.</p>"]
    rows = []
    for v in c.values():
        rows.append([esc(v["label"]), f(v["max_abs_torque_nm"]), str(v["max_motor"]), mm(v["max_at_mm"]),
                     f"{v['actuator1_min_nm']:.4f}..{v['actuator1_max_nm']:.4f}",
                     ", ".join(f"{x:.4f}" for x in v["center_torque_nm"])])
    out.append(table(["case", "max |τ| (N·m)", "motor", "at", "actuator 1 range (N·m)", "τ at the centre (N·m)"], rows))
    z = c["z+"]
    ctr = z["center_torque_nm"]
    ctr_txt = (f"{ctr[0]:.4f} N·m each" if max(ctr) - min(ctr) < 1e-9 else ", ".join(f"{x:.4f}" for x in ctr) + " N·m")
    m = z["max_motor"] - 1
    lo, hi = R["workspace"]["workspace_bounds_mm"][m]
    along = z["max_at_mm"][m]
    where = ("near the middle of its own axis" if abs(along - (lo + hi) / 2) <= 0.2 * (hi - lo)
             else "towards a bound of its own axis")
    out.append(
        f"<p>With 0.8 N along +z(W) the largest torque is <b>{z['max_abs_torque_nm']:.4f} N·m</b> (motor {z['max_motor']}) "
        f"at {mm(z['max_at_mm'])}, against the paper's 'about 0.22 N·m near the middle of the workspace' "
        f"(ratio {z['max_abs_torque_nm'] / paper.STATIC_MAX_NM:.3f}). At the workspace centre the motors need {ctr_txt}. "
        f"The maximum lies {where} (U{m + 1} = {along:.0f} mm; the lever l_i1 cos θ_i of the gravity and task forces "
        f"is longest at θ_i = 0, the middle), with the other two coordinates at "
        + ("their lower bounds" if all(abs(z["max_at_mm"][k] - R["workspace"]["workspace_bounds_mm"][k][0]) < 1e-6
                                       for k in range(3) if k != m) else "the values shown")
        + ".</p>")
    if st["largest_case"] != "z+":
        lc = c[st["largest_case"]]
        mm_ = lc["max_motor"] - 1
        out.append(
            f"<p>The paper takes +z(W) as the worst direction; in this model <b>{esc(lc['label'])}</b> needs more, "
            f"{lc['max_abs_torque_nm']:.4f} N·m (motor {lc['max_motor']}). In R that force is "
            f"({', '.join(f'{x:.3f}' for x in lc['force_R_n'])}) N: {abs(lc['force_R_n'][mm_]):.3f} N along U{mm_ + 1} "
            f"against {abs(z['force_R_n'][mm_]):.3f} N for +z(W), and its task torque has the sign of the gravity torque "
            f"on that motor, so the two add.</p>")
    g = c["gravity"]
    zero = "never reaches zero" if g["actuator1_min_nm"] > 0 or g["actuator1_max_nm"] < 0 else "crosses zero"
    zz = "never reaches zero" if z["actuator1_min_nm"] > 0 or z["actuator1_max_nm"] < 0 else "crosses zero"
    out.append(
        f"<p>The paper notes that the quasi-static torques 'even at certain configurations can be zero'. Here actuator 1's "
        f"torque {zz} with 0.8 N along +z(W) ({z['actuator1_min_nm']:.4f}..{z['actuator1_max_nm']:.4f} N·m) and {zero} "
        f"under gravity alone ({g['actuator1_min_nm']:.4f}..{g['actuator1_max_nm']:.4f} N·m); the smallest |τ_1| over the "
        f"grid is {z['actuator1_min_abs_nm']:.4f} N·m (+z) and {g['actuator1_min_abs_nm']:.4f} N·m (gravity). The variation "
        f"across the workspace ({g['actuator1_max_nm'] - g['actuator1_min_nm']:.4f} N·m under gravity) is the paper's "
        f"point; its zeros are not reproduced.</p>")
    out.append(fig("fig8_zplus") + fig("fig8_forces") + fig("fig8_gravity"))
    return "".join(out)


def _results(r) -> dict:
    st = r["statics"]
    return {"static_max_torque_nm": st["static_max_torque_nm"], "gravity_max_torque_nm": st["gravity_max_torque_nm"],
            "statics": st}


SECTION = Section(
    name="statics",
    title="Quasi-static torques (the paper's Figure 8)",
    analyse=analyse,
    needs=("grid",),
    results=_results,
    keys=(Key("static_max_torque_nm", "max over the grid and motors of |τ_g + Jᵀ F|, F = 0.8 N along +z(W)", headline=True),
          Key("gravity_max_torque_nm", "the same with F = 0", headline=True),
          Key("statics", "per force case", group=DETAILS)),
    figures=(Figure("fig8_zplus", "Figure 8: actuator 1 torque, 0.8 N along +z(W).", plot_fig8_zplus),
             Figure("fig8_forces", "Actuator 1 torque, 0.8 N along −z, ±x, ±y of W.", plot_fig8_forces),
             Figure("fig8_gravity", "Actuator 1 torque, gravity alone.", plot_fig8_gravity)),
    html=fragment,
)
