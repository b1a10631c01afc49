"""Section 4, worst cases: the paper's 27-point study, a sinusoid along U1(R) at each point for
(4 cm, 7 Hz), (2 cm, 7 Hz), (4 cm, 14 Hz), (4 cm, 21 Hz), under each plausible reading of where
the motion sits relative to the point, and the computations that explain the difference from
the paper's numbers (scaling, the torque's parts, two hypotheses about the paper's terms; the
sensitivity to the leg geometry the paper does not publish is `sensitivity`, shown here)."""

from __future__ import annotations

import itertools

import numpy as np

from ..device import Device
from . import paper
from .common import refine_peaks, sinusoid_states
from .figures import subplots
from .html import esc, f, mm, table
from .section import Figure, Key, Section

DEFINITIONS = {
    "centred_shifted": (
        "centred, shifted inside",
        "The point is the mean of the sinusoid x₁(t) = c₁ + A sin ωt (A = half the total range). Where the "
        "motion would leave the cube (the 18 points on the U1 bounds) the mean is shifted inwards to "
        "bound ± A, so the motion reaches the boundary point at one extreme of the stroke."),
    "from_point_inward": (
        "from the point, inwards",
        "The point is one extreme of the sinusoid: x₁(t) = p₁ + s A (1 − cos ωt), starting at rest at the "
        "point and moving inwards (s = +1 on the lower U1 bound, −1 on the upper). At the U1 midpoint both "
        "directions are evaluated and the worse is kept. On the bounds this is the same motion as "
        "'centred, shifted inside' (a phase shift)."),
    "centred_skip": (
        "centred, skipping",
        "The point is the mean of the sinusoid; points where the motion would leave the cube are skipped "
        "(only the 9 points at the U1 midpoint remain)."),
    "amplitude_reading": (
        "'4 cm' as amplitude",
        "The paper's 'total displacement' read as the amplitude (twice the range peak to peak), the mean "
        "shifted inside as in 'centred, shifted inside'; points skipped if the stroke does not fit the cube."),
}


def measurement_points(dev: Device) -> np.ndarray:
    """The 27 points (R, m): each axis at its lower bound, midpoint and upper bound; index
    9 i + 3 j + k for levels (i, j, k) of (U1, U2, U3), so index 0 is the corner nearest O."""
    b = dev.workspace_bounds
    levels = np.stack([b[:, 0], b.mean(axis=1), b[:, 1]])  # (3 levels, 3 axes)
    return np.array([[levels[i, 0], levels[j, 1], levels[k, 2]]
                     for i, j, k in itertools.product(range(3), repeat=3)])


def motions(dev: Device, definition: str, range_m: float) -> dict:
    """The motions a definition gives over the 27 points: per motion the measurement point
    index, the mean c (R), the direction ±U1 and the amplitude; plus the points skipped and
    shifted."""
    pts = measurement_points(dev)
    lo, hi = dev.workspace_bounds[0]
    tol = 1e-12
    A = range_m if definition == "amplitude_reading" else range_m / 2.0
    e1 = np.array([1.0, 0.0, 0.0])
    idx, cen, dirs = [], [], []
    skipped, shifted = [], []
    for n, p in enumerate(pts):
        if definition in ("centred_shifted", "amplitude_reading"):
            if 2 * A > hi - lo + tol:
                skipped.append(n)
                continue
            c = p.copy()
            c[0] = min(max(p[0], lo + A), hi - A)
            if abs(c[0] - p[0]) > tol:
                shifted.append(n)
            idx.append(n), cen.append(c), dirs.append(e1)
        elif definition == "centred_skip":
            if p[0] - A < lo - tol or p[0] + A > hi + tol:
                skipped.append(n)
                continue
            idx.append(n), cen.append(p.copy()), dirs.append(e1)
        elif definition == "from_point_inward":
            signs = [s for s in (1.0, -1.0) if lo - tol <= p[0] + 2 * s * A <= hi + tol]
            if not signs:
                skipped.append(n)
            for s in signs:
                c = p.copy()
                c[0] += s * A
                # x = c − sA cos ωt is the sinusoid c + sA sin(ωt − π/2): one period covers it
                idx.append(n), cen.append(c), dirs.append(s * e1)
        else:
            raise ValueError(f"unknown worst-case definition {definition!r}")
    return {"point": np.array(idx, dtype=int), "center": np.array(cen).reshape(-1, 3),
            "direction": np.array(dirs).reshape(-1, 3), "amplitude": A,
            "skipped": skipped, "shifted": shifted, "points": pts}


def evaluate(dev: Device, mv: dict, omega: float, samples: int):
    """Peak |τ| of each motion over one period, refined; the coarse joint states too."""
    P = len(mv["point"])
    T = 2 * np.pi / omega
    t = np.linspace(0.0, T, samples)
    s = sinusoid_states(dev, mv["center"], mv["direction"], mv["amplitude"], omega, t)
    flat = {k: s[k].reshape(-1, 3) for k in ("theta", "dtheta", "ddtheta")}
    tau = dev.inverse_dynamics(flat["theta"], flat["dtheta"], flat["ddtheta"]).reshape(P, samples, 3)

    def fn(tt):
        st = sinusoid_states(dev, mv["center"], mv["direction"], mv["amplitude"], omega, tt)
        tq = dev.inverse_dynamics(st["theta"].reshape(-1, 3), st["dtheta"].reshape(-1, 3),
                                  st["ddtheta"].reshape(-1, 3)).reshape(st["theta"].shape)
        return np.abs(tq).max(axis=-1)

    peak, t_peak = refine_peaks(fn, t, np.abs(tau).max(axis=-1))
    return peak, t_peak, s, tau


def _hypotheses(dev: Device, s: dict, tau: np.ndarray) -> dict:
    """Two readings of the paper's eq. (21)-(22) evaluated on the same joint states, as torque
    added to the model's (no parameter is fitted):

    - coupler_mass_typo: eq. (21)'s text has K_i2 with m_i3; the extra shaft inertia is
      (m_i3 − m_i2) l_i1², adding (m_i3 − m_i2) l_i1² θ̈_i;
    - normal_mass_without_cos2: the translating mass GTM + m_i4 + m_i5 of eq. (22) taken as a
      point on the crank tip (inertia m l_i1², no cos² θ_i), adding
      m l_i1² (θ̈_i sin² θ_i + θ̇_i² sin θ_i cos θ_i)."""
    legs = dev.params["legs"]
    l1 = np.array([leg["l1"] for leg in legs])
    dm = np.array([leg["m3"] - leg["m2"] for leg in legs])
    mn = np.array([leg["normal_mass"] for leg in legs])
    th, dth, ddth = s["theta"], s["dtheta"], s["ddtheta"]
    h1 = tau + dm * l1**2 * ddth
    h2 = tau + mn * l1**2 * (ddth * np.sin(th) ** 2 + dth**2 * np.sin(th) * np.cos(th))
    return {"coupler_mass_typo": h1, "normal_mass_without_cos2": h2}


HYPOTHESES = {
    "coupler_mass_typo": "eq. (21)'s K_i2 with m_i3 instead of m_i2 (the typo MODEL.md §5 settles)",
    "normal_mass_without_cos2": "eq. (22)'s translating mass GTM + m_i4 + m_i5 as a point on the crank tip "
                                "(inertia m l_i1², without the cos² θ_i of eq. (21))",
}


def analyse(dev: Device, samples: int = 2001, fig9: dict | None = None) -> dict:
    pts = measurement_points(dev)
    entries, per_point, hyps, parts_at = [], {}, {}, {}
    for range_cm, freq_hz, paper_nm in paper.WORST_CASE:
        R = range_cm / 100.0
        w = 2 * np.pi * freq_hz
        for name, (_, _) in DEFINITIONS.items():
            mv = motions(dev, name, R)
            key = f"{range_cm:g}cm_{freq_hz:g}Hz"
            if len(mv["point"]) == 0:
                entries.append({"range_cm": range_cm, "freq_hz": freq_hz, "definition": name,
                                "max_torque_nm": None, "at_mm": None, "paper_nm": paper_nm, "ratio": None,
                                "points_evaluated": 0, "points_skipped": len(mv["skipped"]),
                                "points_shifted": 0, "note": "no point admits this motion"})
                continue
            peak, t_peak, s, tau = evaluate(dev, mv, w, samples)
            # per measurement point: the worst of its motions
            pp = np.full(len(pts), np.nan)
            for n, v in zip(mv["point"], peak):
                pp[n] = v if np.isnan(pp[n]) else max(pp[n], v)
            per_point[(key, name)] = pp
            j = int(np.argmax(peak))
            st = sinusoid_states(dev, mv["center"][j:j + 1], mv["direction"][j:j + 1], mv["amplitude"], w,
                                 np.array([t_peak[j]]))
            parts = dev.inverse_dynamics_parts(st["theta"][0], st["dtheta"][0], st["ddtheta"][0])
            motor = int(np.argmax(np.abs(parts["total"][0])))
            n0 = int(mv["point"][j])
            entry = {
                "range_cm": range_cm, "freq_hz": freq_hz, "definition": name,
                "max_torque_nm": float(peak[j]),
                "at_mm": (pts[n0] * 1e3).tolist(),
                "paper_nm": paper_nm,
                "ratio": float(peak[j] / paper_nm),
                "motor": motor + 1,
                "motion_center_mm": (mv["center"][j] * 1e3).tolist(),
                "motion_direction_R": mv["direction"][j].tolist(),
                "amplitude_mm": mv["amplitude"] * 1e3,
                "peak_time_s": float(t_peak[j]),
                "peak_position_mm": (st["p"][0, 0] * 1e3).tolist(),
                "points_evaluated": int(len(set(mv["point"].tolist()))),
                "points_skipped": len(mv["skipped"]),
                "points_shifted": len(mv["shifted"]),
                "at_nearest_corner_nm": None if np.isnan(pp[0]) else float(pp[0]),
                "parts_at_peak_nm": {k: float(parts[k][0, motor]) for k in ("lagrangian", "newton_euler", "gravity")},
            }
            if mv["skipped"]:
                entry["note"] = f"{len(mv['skipped'])} of 27 points skipped (the motion would leave the cube)"
            elif mv["shifted"]:
                entry["note"] = f"{len(mv['shifted'])} of 27 points shifted inside (mean moved to bound ± amplitude)"
            entries.append(entry)
            parts_at[(key, name)] = entry["parts_at_peak_nm"]
            if name == "centred_shifted":
                h = _hypotheses(dev, s, tau)
                hyps[key] = {k: float(np.abs(v).max()) for k, v in h.items()}
    explanation = explain(entries, hyps, dev, fig9)
    results = {
        "definitions": {k: {"label": v[0], "text": v[1]} for k, v in DEFINITIONS.items()},
        "worst_case": entries,
        "explanation": explanation,
        "samples_per_period": samples,
    }
    return {"results": results, "data": {"points": pts, "per_point": per_point}}


def explain(entries: list[dict], hyps: dict, dev: Device, fig9: dict | None) -> dict:
    """The evidence: our values against the paper's, the scaling of each with amplitude and
    frequency, the share of the legs' Newton-Euler part at the peak, and the hypotheses."""
    main = [e for e in entries if e["definition"] == "centred_shifted" and e["max_torque_nm"] is not None]
    base = next((e for e in main if e["range_cm"] == 4.0 and e["freq_hz"] == 7.0), None)
    out = {"scaling": [], "hypotheses": {},
           "coupler_joint_accel_ratio_at_bound": float(np.tan(dev.theta_max[0]))}
    pbase = paper.WORST_CASE[0][2]
    for e in main:
        out["scaling"].append({
            "range_cm": e["range_cm"], "freq_hz": e["freq_hz"],
            "ours_over_base": e["max_torque_nm"] / base["max_torque_nm"] if base else None,
            "paper_over_base": e["paper_nm"] / pbase,
            "inertial_scaling": (e["range_cm"] / 4.0) * (e["freq_hz"] / 7.0) ** 2,
            "ratio_to_paper": e["ratio"],
        })
    ratios = [e["ratio"] for e in main]
    out["ratio_mean"] = float(np.mean(ratios)) if ratios else None
    out["ratio_spread"] = float(np.ptp(ratios)) if ratios else None
    if base:
        p = base["parts_at_peak_nm"]
        out["base_parts_at_peak_nm"] = p
        out["base_newton_euler_share"] = p["newton_euler"] / base["max_torque_nm"] if base["max_torque_nm"] else None
    for hname, label in HYPOTHESES.items():
        rows = []
        for e in main:
            key = f"{e['range_cm']:g}cm_{e['freq_hz']:g}Hz"
            v = hyps.get(key, {}).get(hname)
            rows.append({"range_cm": e["range_cm"], "freq_hz": e["freq_hz"], "max_torque_nm": v,
                         "ratio_to_paper": None if v is None else v / e["paper_nm"]})
        out["hypotheses"][hname] = {"label": label, "rows": rows}
    if fig9 is not None:
        s = {k: fig9[k][None] for k in ("theta", "dtheta", "ddtheta")}
        tau = fig9["parts"]["total"][None]
        for hname, h in _hypotheses(dev, s, tau).items():
            out["hypotheses"][hname]["fig9_max_torque_nm"] = float(np.abs(h).max())
            out["hypotheses"][hname]["fig9_max_deviation_nm"] = float(np.abs(h - tau).max())
    return out


# -- figures -----------------------------------------------------------------------------------
def plot_worst_case(S):
    wc = S["worst_case"]["results"]["worst_case"]
    defs = list(DEFINITIONS)
    scen = [(a, hz, p) for a, hz, p in paper.WORST_CASE]
    fig, (ax, ax2) = subplots(1, 2, figsize=(13, 4.5), constrained_layout=True)
    w = 0.8 / (len(defs) + 1)
    for j, dname in enumerate(defs):
        vals = []
        for a, hz, _ in scen:
            e = next(e for e in wc if e["definition"] == dname and e["range_cm"] == a and e["freq_hz"] == hz)
            vals.append(np.nan if e["max_torque_nm"] is None else e["max_torque_nm"])
        ax.bar(np.arange(len(scen)) + j * w, vals, w, label=DEFINITIONS[dname][0])
    ax.bar(np.arange(len(scen)) + len(defs) * w, [p for *_, p in scen], w, color="k", label="paper")
    ax.set_xticks(np.arange(len(scen)) + w * len(defs) / 2)
    ax.set_xticklabels([f"{a:g} cm, {hz:g} Hz" for a, hz, _ in scen])
    ax.set_yscale("log")
    ax.set_ylabel("max |τ| over motors, time and the 27 points (N·m)")
    ax.legend(fontsize=7)
    ax.set_title("27-point worst case along U1(R)")
    ax.grid(alpha=0.3, axis="y")
    # scaling with amplitude × frequency²
    scen = sorted(scen, key=lambda x: (x[0] / 4) * (x[1] / 7) ** 2)
    xs = np.array([(a / 4) * (hz / 7) ** 2 for a, hz, _ in scen])
    for dname in defs:
        ys = []
        for a, hz, _ in scen:
            e = next(e for e in wc if e["definition"] == dname and e["range_cm"] == a and e["freq_hz"] == hz)
            ys.append(np.nan if e["max_torque_nm"] is None else e["max_torque_nm"])
        ax2.plot(xs, ys, "o-", label=DEFINITIONS[dname][0])
    ax2.plot(xs, [p for *_, p in scen], "ks--", label="paper")
    base = next(e for e in wc if e["definition"] == "centred_shifted" and e["range_cm"] == 4 and e["freq_hz"] == 7)
    if base["max_torque_nm"]:
        k = S["worst_case"]["results"]["explanation"]["ratio_mean"]
        ax2.plot(xs, [e_ for e_ in [next(e for e in wc if e["definition"] == "centred_shifted" and e["range_cm"] == a
                                      and e["freq_hz"] == hz)["max_torque_nm"] / k for a, hz, _ in scen]], "x:", color="0.4",
                 label=f"'centred, shifted' / {k:.3f}")
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.set_xlabel("(range / 4 cm) · (f / 7 Hz)²  — the inertial scaling")
    ax2.set_ylabel("max |τ| (N·m)")
    ax2.legend(fontsize=7)
    ax2.grid(alpha=0.3, which="both")
    ax2.set_title("Scaling: the paper's numbers are a constant multiple of ours")
    return fig


def plot_worst_case_points(S):
    pts = S["worst_case"]["data"]["points"]
    pp = S["worst_case"]["data"]["per_point"]
    fig, ax = subplots(figsize=(13, 3.8), constrained_layout=True)
    defs = ["centred_shifted", "from_point_inward", "centred_skip"]
    w = 0.8 / len(defs)
    for j, dname in enumerate(defs):
        v = pp.get(("4cm_7Hz", dname))
        if v is not None:
            ax.bar(np.arange(len(pts)) + j * w, v, w, label=DEFINITIONS[dname][0])
    ax.axhline(paper.WORST_CASE[0][2], color="k", ls="--", lw=1, label="paper, 3.43 N·m")
    ax.set_xticks(np.arange(len(pts)) + w)
    ax.set_xticklabels([f"{p[0] * 1e3:.0f}\n{p[1] * 1e3:.0f}\n{p[2] * 1e3:.0f}" for p in pts], fontsize=7)
    ax.set_xlabel("measurement point (U1, U2, U3) in R (mm)")
    ax.set_ylabel("max |τ| (N·m)")
    ax.set_title("4 cm, 7 Hz along U1(R): the peak torque at each of the 27 points")
    top = max([paper.WORST_CASE[0][2]] + [np.nanmax(pp[("4cm_7Hz", d)]) for d in defs if ("4cm_7Hz", d) in pp])
    ax.set_ylim(0, 1.3 * top)
    ax.legend(fontsize=7, ncol=4, loc="upper left")
    return fig


# -- the page, with the geometry sensitivity's results and figure ------------------------------
def fragment(R, fig) -> str:
    W = R["worst_case_study"]
    ex = W["explanation"]
    defs = W["definitions"]
    out = ["<p>The paper: <i>" + esc(paper.QUOTES["worst_points"]) + "</i>; <i>" + esc(paper.QUOTES["worst_axis"])
           + "</i>; <i>" + esc(paper.QUOTES["worst_where"]) + "</i> It does not say where the sinusoid sits relative to a "
           "boundary point, so each plausible reading is evaluated (max |τ| over the three motors and one period, "
           f"{W['samples_per_period']} samples refined around each motion's peak):</p><ul>"]
    for k, v in defs.items():
        out.append(f"<li><b>{esc(v['label'])}</b> (<code>{k}</code>): {esc(v['text'])}</li>")
    out.append("</ul><p>The headline numbers use <b>centred, shifted inside</b>; on the bounds, where the worst case lies, "
               "it is the same motion as <b>from the point, inwards</b>.</p>")
    rows = []
    for e in R["worst_case"]:
        rows.append([f"{e['range_cm']:g} cm, {e['freq_hz']:g} Hz", esc(defs[e["definition"]]["label"]),
                     f(e["max_torque_nm"]), f"{e['paper_nm']}", f(e.get("ratio"), 3), mm(e["at_mm"]),
                     str(e.get("motor", "–")), f(e.get("at_nearest_corner_nm")), esc(e.get("note", ""))])
    out.append(table(["scenario", "definition", "max |τ| (N·m)", "paper (N·m)", "ratio", "worst point (R)", "motor",
                      "at the corner nearest O", "points"], rows, left_cols=(0, 1, 8)))
    out.append(fig("worst_case") + fig("worst_case_points"))
    # the explanation
    sc = ex["scaling"]
    out.append("<h3>Why the numbers differ from the paper's</h3>")
    out.append(table(["scenario", "ours / ours(4 cm, 7 Hz)", "paper / paper(4 cm, 7 Hz)", "A·ω² scaling", "ours / paper"],
                     [[f"{s['range_cm']:g} cm, {s['freq_hz']:g} Hz", f(s["ours_over_base"]), f(s["paper_over_base"]),
                       f(s["inertial_scaling"], 2), f(s["ratio_to_paper"])] for s in sc]))
    bp = ex.get("base_parts_at_peak_nm", {})
    sens = W["geometry_sensitivity"]
    hy = ex["hypotheses"]
    items = []
    if ex.get("ratio_mean") is not None:
        items.append(
            f"<li><b>Scaling.</b> The paper's four numbers scale with amplitude and frequency as this model's do, to within "
            f"{max(abs(s['ours_over_base'] - s['paper_over_base']) / s['paper_over_base'] for s in sc) * 100:.1f} %: the "
            f"ratio ours/paper is {ex['ratio_mean']:.3f} in all four scenarios (spread {ex['ratio_spread']:.4f}). Both depart "
            f"the same way from the pure inertial scaling A·ω² (gravity adds a constant), e.g. 29.79/3.43 = "
            f"{29.79 / 3.43:.2f} against 9 and 13.32/3.43 = {13.32 / 3.43:.2f} against 4. So the paper evaluated the same "
            f"kind of motion at the same kind of point, and its torque there is about {1 / ex['ratio_mean']:.2f} times this "
            f"model's: a difference in the mechanism's inertia as seen at that point, not in the trajectory.</li>")
    items.append(
        "<li><b>Definitions.</b> 'Centred, skipping' only keeps the U1 midpoints and gives ratios that vary by scenario; "
        "reading '4 cm' as the amplitude doubles the stroke and overshoots the paper by "
        + ", ".join(f"{(e['ratio'] - 1) * 100:+.0f} %" for e in R["worst_case"] if e["definition"] == "amplitude_reading"
                    and e["ratio"]) + ", also not uniformly. Neither reproduces a constant ratio, so no reading of the "
        "trajectory closes the gap.</li>")
    if bp:
        out_share = ex.get("base_newton_euler_share") or 0
        items.append(
            f"<li><b>Where the torque comes from.</b> At the 4 cm, 7 Hz peak: Lagrangian part {bp['lagrangian']:.3f} N·m, "
            f"legs' Newton-Euler part {bp['newton_euler']:.3f} N·m ({out_share * 100:.0f} % of the total), gravity "
            f"{bp['gravity']:.3f} N·m. On the U1 bound the crank stands at θ_T/2 from its null position, and the coupler "
            f"joint p_13 = … + l_11 cos θ_1 U_3 moves in leg 1's plane with an acceleration tan(θ_T/2) = "
            f"{ex['coupler_joint_accel_ratio_at_bound']:.2f} times the platform's, so the legs' in-plane dynamics carry a "
            f"large share, and they depend on the leg geometry MODEL.md §3 reconstructs (c_a, c_n, p_a, p_n are not in "
            f"the paper).</li>")
    if sens.get("available") and sens.get("valid"):
        inside = sens["worst_case_min_nm"] <= paper.WORST_CASE[0][2] <= sens["worst_case_max_nm"]
        items.append(
            f"<li><b>Sensitivity to the unpublished leg geometry.</b> Moving every platform joint by up to ±"
            f"{max(abs(x) for x in sens['da_mm']):.0f} mm along U_a and ±{max(abs(x) for x in sens['dn_mm']):.0f} mm along "
            f"U_n ({sens['valid']} of {sens['variants']} variants pass the loader's singularity check) moves the 4 cm, 7 Hz "
            f"worst case over {sens['worst_case_min_nm']:.2f}..{sens['worst_case_max_nm']:.2f} N·m"
            + (" — the range holds the paper's 3.43 N·m" if inside else " — the paper's 3.43 N·m lies outside it")
            + f", while Figure 9's peak (the motion the paper verified in Simscape) stays within "
            f"{sens['fig9_min_nm']:.3f}..{sens['fig9_max_nm']:.3f} N·m. The worst case is a property of the legs' "
            f"geometry at the bounds that the paper does not give; Figure 9 is not.")
        cl = sens.get("closest_to_paper")
        if cl:
            r0 = cl["leg_reach_mm"][0]
            items[-1] += (
                f" The variant nearest 3.43 N·m (platform joints moved by ({cl['da_mm']:+.0f}, {cl['dn_mm']:+.0f}) mm) gives "
                + ", ".join(f"{r['max_torque_nm']:.2f}" for r in cl["worst_case"]) + " N·m for the four scenarios (ratios "
                + ", ".join(f"{r['ratio']:.3f}" for r in cl["worst_case"])
                + f"), Figure 9 {cl['fig9_nm']:.3f} N·m and a static maximum of {cl['static_max_torque_nm']:.3f} N·m; its "
                f"leg 1 spans {r0[0]:.1f}..{r0[1]:.1f} mm, close to the fold at {cl['singular_radii_mm'][0][0]:.2f} mm. "
                "It is evidence of how much the unpublished geometry matters, not a proposal for the prototype's.")
        items[-1] += "</li>"
    h1, h2 = hy.get("coupler_mass_typo"), hy.get("normal_mass_without_cos2")
    if h1 and h2:
        items.append(
            "<li><b>Two readings of the paper's eqs. (21)-(22)</b>, evaluated on the same joint states (no parameter fitted): "
            f"{esc(h1['label'])} gives ratios "
            + ", ".join(f"{r['ratio_to_paper']:.3f}" for r in h1["rows"] if r["ratio_to_paper"])
            + f" — not enough on its own; {esc(h2['label'])} gives "
            + ", ".join(f"{r['ratio_to_paper']:.3f}" for r in h2["rows"] if r["ratio_to_paper"])
            + f", i.e. it reproduces all four numbers within about 2 %. But it would also change Figure 9 by up to "
            f"{h2.get('fig9_max_deviation_nm', 0):.3f} N·m, far beyond the paper's ±{paper.SIMSCAPE_BOUND_NM:.1e} N·m "
            f"agreement between its equations and Simscape, and it contradicts eq. (21) as printed. It is recorded as a "
            f"coincidence worth checking against the authors' code, not adopted.</li>")
    out.append("<ul>" + "".join(items) + "</ul>")
    concl = ["Conclusion: the model is not tuned; its worst cases are the numbers above."]
    if ex.get("ratio_spread") is not None and ex["ratio_spread"] < 0.02:
        concl.append(f"The paper's are a constant factor {1 / ex['ratio_mean']:.2f} higher, which no reading of the "
                     "trajectory explains")
        if sens.get("available") and sens.get("valid") and \
                sens["worst_case_min_nm"] <= paper.WORST_CASE[0][2] <= sens["worst_case_max_nm"]:
            concl[-1] += " and the leg geometry the paper does not publish can."
        else:
            concl[-1] += "."
    if not R["device"]["is_prototype"]:
        concl.append("(The paper's numbers are for its prototype; for this device the ratios only show how far it "
                     "departs from it.)")
    out.append("<p>" + " ".join(concl) + "</p>")
    out.append(fig("worst_case_sensitivity"))
    return "".join(out)


def _results(r) -> dict:
    wc = r["worst_case"]
    return {"worst_case": wc["worst_case"],
            "worst_case_study": {"definitions": wc["definitions"], "explanation": wc["explanation"],
                                 "samples_per_period": wc["samples_per_period"],
                                 "geometry_sensitivity": r["sensitivity"]}}


SECTION = Section(
    name="worst_case",
    title="Worst cases: the 27-point study",
    analyse=lambda dev, dynamics: analyse(dev, fig9=dynamics["data"]),
    needs=("dynamics",),
    results=_results,
    keys=(Key("worst_case", "list of {range_cm, freq_hz, definition, max_torque_nm, at_mm, paper_nm, ratio, motor, ...}",
              headline=True),
          Key("worst_case_study", "definitions, explanation (scaling, parts, hypotheses), geometry_sensitivity")),
    figures=(Figure("worst_case", "Worst cases per definition beside the paper, and their scaling.", plot_worst_case),
             Figure("worst_case_points", "Peak torque at each of the 27 points (4 cm, 7 Hz).", plot_worst_case_points)),
    html=fragment,
)
