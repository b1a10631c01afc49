"""The report page: one self-contained HTML file (no network; figures by relative path),
built from results.json alone so that the page and the file cannot disagree."""

from __future__ import annotations

import html as _html

from . import paper
from .figures import FIGURES

CSS = """
body { font-family: system-ui, sans-serif; max-width: 1180px; margin: 1.5em auto; padding: 0 1em; color: #222;
       line-height: 1.45; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
h3 { margin-top: 1.4em; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.55em; text-align: right; vertical-align: top; }
th { background: #f3f3f3; } td.l, th.l { text-align: left; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.85em; color: #555; }
.note { background: #fff8e0; border-left: 4px solid #e0b000; padding: 0.4em 0.8em; }
.ok { color: #070; } .bad { color: #a00; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""


def esc(x) -> str:
    return _html.escape(str(x))


def f(x, d: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        return f"{x:.{d}g}" if abs(x) >= 1e4 or (x != 0 and abs(x) < 1e-3) else f"{x:.{d}f}"
    return esc(x)


def mm(v, d: int = 0) -> str:
    return "(" + ", ".join(f"{x:.{d}f}" for x in v) + ") mm" if v is not None else "–"


def table(headers, rows, left_cols=(0,)) -> str:
    h = "".join(f'<th class="{"l" if i in left_cols else ""}">{c}</th>' for i, c in enumerate(headers))
    body = "".join(
        "<tr>" + "".join(f'<td class="{"l" if i in left_cols else ""}">{c}</td>' for i, c in enumerate(r)) + "</tr>"
        for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"


CAPTIONS = {name: cap for name, cap, _ in FIGURES}


def fig(name: str, extra: str = "") -> str:
    return (f'<figure><img src="{name}.png" alt="{esc(CAPTIONS[name])}">'
            f'<figcaption>{esc(CAPTIONS[name])} {extra} (<a href="{name}.svg">SVG</a>)</figcaption></figure>')


def ratio(a, b) -> str:
    return "–" if a is None or not b else f"{a / b:.3f}"


# -- sections ------------------------------------------------------------------------------------
def summary(R) -> str:
    wc = [e for e in R["worst_case"] if e["definition"] == "centred_shifted"]
    rows = [
        ["θ_iT from eq. (2)", f(R["theta_total_deg"], 2) + "°", f"{paper.THETA_TOTAL_DEG}°",
         ratio(R["theta_total_deg"], paper.THETA_TOTAL_DEG)],
        ["static max |τ|, 0.8 N along +z(W) (<code>static_max_torque_nm</code>)", f(R["static_max_torque_nm"]) + " N·m",
         f"about {paper.STATIC_MAX_NM} N·m", ratio(R["static_max_torque_nm"], paper.STATIC_MAX_NM)],
        ["gravity max |τ_g| (<code>gravity_max_torque_nm</code>)", f(R["gravity_max_torque_nm"]) + " N·m", "–", "–"],
        ["Figure 9 max |τ| (<code>fig9_max_torque_nm</code>)", f(R["fig9_max_torque_nm"], 6) + " N·m",
         f"'just above {paper.FIG9_MAX_NM:g} N·m'", ratio(R["fig9_max_torque_nm"], paper.FIG9_MAX_NM)],
    ]
    for e in wc:
        rows.append([f"worst case {e['range_cm']:g} cm, {e['freq_hz']:g} Hz ('centred, shifted inside')",
                     f(e["max_torque_nm"]) + " N·m", f"{e['paper_nm']} N·m", ratio(e["max_torque_nm"], e["paper_nm"])])
    rows.append(["fast-motion / gravity torque", f(R["fast_to_gravity_ratio"], 2) + "×", "'almost five times'",
                 ratio(R["fast_to_gravity_ratio"], paper.FAST_TO_GRAVITY)])
    return "<h2>Summary: the paper's numbers beside the model's</h2>" + table(
        ["quantity", "this model", "paper", "ratio"], rows)


def section_workspace(R) -> str:
    ws = R["workspace"]
    out = ["<h2>1. Device and workspace</h2>"]
    out.append("<h3>Parameters</h3>")
    tbl = ws["parameters"]
    out.append(table(["parameter", "value", "unit"], [[esc(r["label"]), esc(r["value"]), esc(r["unit"])]
                                                        for r in tbl["general"]], left_cols=(0,)))
    out.append(table(["leg parameter", "unit", "leg 1", "leg 2", "leg 3"],
                     [[esc(r["label"]), esc(r["unit"])] + [esc(v) for v in r["values"]] for r in tbl["legs"]],
                     left_cols=(0, 1)))
    env, sf = R["sizing"]["envelope"], R["stiffness"]
    if (env and env["assumed"]) or (sf.get("available") and sf["assumed"]):
        out.append('<p class="note">Values marked (assumed) are the prototype file\'s ASSUMED motor and friction data: '
                   'the paper names no motor, friction or encoder. The sizing, capability and stiffness results that use '
                   'them are examples of the method.</p>')
    out.append("<h3>Workspace cube (eq. 1)</h3>")
    b = ws["workspace_bounds_mm"]
    out.append("<p>Bounds in R: " + ", ".join(f"U{i + 1} {lo:.1f}..{hi:.1f} mm" for i, (lo, hi) in enumerate(b))
               + f"; centre {mm(ws['workspace_center_mm'], 1)}; grid {ws['grid_points']} points, step "
               + ", ".join(f"{s:.2f}" for s in ws["grid_step_mm"]) + " mm.</p>")
    out.append(table(["corner k", "W_ck in R (mm)", "W_ck in W (mm)"],
                     [[str(k + 1), mm(r, 1), mm(w, 1)] for k, (r, w) in enumerate(zip(ws["corners_R_mm"], ws["corners_W_mm"]))]))
    out.append("<h3>Link-length design (eq. 2)</h3>")
    out.append("<p>" + "; ".join(f"leg {i + 1}: l_i1 = {l1:.2f} mm → θ_iT = {t:.2f}°" for i, (l1, t) in
                                 enumerate(zip(ws["l1_mm_per_leg"], ws["theta_total_deg_per_leg"])))
               + f" (paper: 65 mm → {paper.THETA_TOTAL_DEG}°).</p>")
    out.append(fig("link_design"))
    out.append("<h3>Leg reach</h3>")
    out.append(table(["leg", "band over the cube (exact)", "on the grid", "singular radii", "clearance", "margin"],
                     [[str(i + 1), f"{r['min_mm']:.2f}..{r['max_mm']:.2f} mm",
                       f"{r['grid_min_mm']:.2f}..{r['grid_max_mm']:.2f} mm",
                       f"{r['singular_radii_mm'][0]:.2f}, {r['singular_radii_mm'][1]:.2f} mm", f"{r['clearance_mm']:.2f} mm",
                       f"{r['margin_mm']:.1f} mm"] for i, r in enumerate(ws["leg_reach"])]))
    out.append(fig("leg_reach"))
    out.append(fig("mechanism"))
    return "".join(out)


def section_statics(R) -> str:
    st = R["statics"]
    c = st["cases"]
    out = ["<h2>2. Quasi-static torques (the paper's Figure 8)</h2>",
           "<p>τ = τ_g(θ) + J(θ)ᵀ F over the grid, F the force the device applies to the hand (MODEL.md §5), "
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


def section_dynamics(R) -> str:
    d = R["dynamics"]
    p = d["fig9_max_parts_nm"]
    out = ["<h2>3. Dynamics (the paper's Figure 9)</h2>",
           f"<p>{esc(d['motion'])}. Joint states from the inverse kinematics (eqs. 3-4 and their derivative), torques "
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


def section_worst(R) -> str:
    W = R["worst_case_study"]
    ex = W["explanation"]
    defs = W["definitions"]
    out = ["<h2>4. Worst cases: the 27-point study</h2>",
           "<p>The paper: <i>" + esc(paper.QUOTES["worst_points"]) + "</i>; <i>" + esc(paper.QUOTES["worst_axis"])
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


def section_sizing(R) -> str:
    sz = R["sizing"]
    env = sz["envelope"]
    out = ["<h2>5. Actuator sizing</h2>"]
    rows = []
    for s in sz["scenarios"]:
        for m in range(3):
            row = [esc(s["label"]) if m == 0 else "", f"motor {m + 1}", f(s["peak_torque_nm"][m]), f(s["rms_torque_nm"][m]),
                   f(s["peak_speed_rpm"][m], 1), f(s["peak_power_w"][m], 2)]
            if env:
                row.append(f(s["peak_current_a"][m], 2))
            rows.append(row)
        if env:
            verdict = (f"peak ≤ {env['peak_torque_nm']:g} N·m: {f(s['within_peak_torque'])}; RMS ≤ "
                       f"{env['continuous_torque_nm']:g} N·m: {f(s['within_continuous_rms'])}; speed ≤ "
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
    else:
        out.append(f'<p class="note">{esc(sz["envelope_note"])}</p>')
    out.append(
        f"<p>Fast motion against gravity: Figure 9's peak is <b>{sz['fast_to_gravity_ratio']:.2f}×</b> the largest gravity "
        f"torque over the workspace ({sz['fast_to_gravity_along_motion']:.2f}× the largest gravity torque met along the "
        f"motion, {sz['gravity_max_along_fig9_nm']:.4f} N·m); the paper: 'almost five times'.</p>")
    out.append(fig("sizing"))
    return "".join(out)


def section_beyond(R) -> str:
    tr, cp, bl, sf = R["transparency"], R["capability"], R["balancing"], R["stiffness"]
    out = ["<h2>6. Beyond the paper</h2>", "<h3>Transparency: the apparent mass at the handle</h3>"]
    ax = tr["along_x_W"]
    out.append(
        f"<p>Λ = J⁻ᵀ M J⁻¹ is the mass the user feels of the mechanism (rotors included) when the controller does not "
        f"compensate inertia. Over the workspace its smallest eigenvalue ranges {tr['lambda_min_range_kg'][0]:.3f}.."
        f"{tr['lambda_min_range_kg'][1]:.3f} kg and its largest {tr['lambda_max_range_kg'][0]:.3f}.."
        f"{tr['lambda_max_range_kg'][1]:.3f} kg (max at {mm(tr['lambda_max_at_mm'])}; condition number up to "
        f"{tr['condition_max']:.2f}). At the centre the eigenvalues are "
        + ", ".join(f"{x:.3f}" for x in tr["center_eigenvalues_kg"]) +
        f" kg. Of the {tr['center_diagonal_kg'][0]:.3f} kg felt along U1 there, {tr['center_shaft_reflected_kg'][0]:.3f} kg "
        f"is the rotor, cranks and coupler reflected through l_11 (I/l_11², growing as 1/cos²θ_1 towards the bounds), "
        f"{tr['normal_mass_kg'][0]:.3f} kg the platform and leg 1's links translating with it (GTM + m_14 + m_15), and "
        f"the rest the other legs' in-plane links. Along the x(W) chord through the "
        f"centre the mass felt along x(W) is {ax['mass_along_x_kg'][0]:.3f}..{ax['mass_along_x_kg'][1]:.3f} kg and along "
        f"z(W) {ax['mass_along_z_kg'][0]:.3f}..{ax['mass_along_z_kg'][1]:.3f} kg.</p>")
    out.append(fig("transparency_maps") + fig("transparency_line"))
    out.append("<h3>Force capability</h3>")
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
    out.append("<h3>Passive gravity balancing (the paper's future work)</h3>")
    out.append(
        "<p>A counterweight on each crank (first moment (c1, c2) = m_c r_c (cos φ, sin φ), φ = 0 straight opposite the "
        "crank) adds c1 (g_i cos θ − g_n sin θ) − c2 (g_i sin θ + g_n cos θ) to the holding torque, a torsion spring "
        "k (θ − θ0); both are linear in their parameters, fitted per motor by least squares over the grid (k ≥ 0).</p>")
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
    out.append("<h3>Renderable stiffness</h3>")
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


KEYS = [
    ("theta_total_deg", "θ_iT of leg 1 from eq. (2), degrees (per leg: workspace.theta_total_deg_per_leg)"),
    ("static_max_torque_nm", "max over the grid and motors of |τ_g + Jᵀ F|, F = 0.8 N along +z(W)"),
    ("gravity_max_torque_nm", "the same with F = 0"),
    ("fig9_max_torque_nm", "Figure 9 motion: max over motors and time of |τ|, refined"),
    ("worst_case", "list of {range_cm, freq_hz, definition, max_torque_nm, at_mm, paper_nm, ratio, motor, ...}"),
    ("fast_to_gravity_ratio", "fig9_max_torque_nm / gravity_max_torque_nm"),
    ("paper", "the paper's numbers"),
    ("workspace, statics, dynamics", "section details (corners, leg reach, per force case, parts)"),
    ("worst_case_study", "definitions, explanation (scaling, parts, hypotheses), geometry_sensitivity"),
    ("sizing", "per scenario and motor: peak/RMS torque, peak speed, peak power, envelope checks"),
    ("transparency", "apparent mass Λ: eigenvalue ranges, centre, along x(W)"),
    ("capability", "force available in every direction: isotropic_min_n, per world direction"),
    ("balancing", "residual before/after per design, parameters, inertia cost"),
    ("stiffness", "handle damping b, K_max per rate and virtual damping"),
    ("compute_s, total_s, timing_s", "seconds: all computations; the whole report up to writing the page; per part"),
    ("figures", "the figure files"),
    ("session", "with --session only: the recording's file, metadata, summary, faults and tick count"),
]


def section_session(R) -> str:
    """The haptic session given with --session: its summary figures and plots (absent otherwise)."""
    S = R.get("session")
    if not S:
        return ""
    from .session import SESSION_CAPTION, SESSION_FIGURE, summary_rows

    rows = [[esc(label), esc(value)] for label, value in summary_rows(S["summary"] or {})]
    meta = S.get("metadata") or {}
    return ("<h2>Haptic session</h2>"
            f"<p>Recording <code>{esc(S['file'])}</code> (device {esc(meta.get('device', '–'))}, backend "
            f"{esc(meta.get('backend', '–'))}, {esc(meta.get('mode', '–'))}): the servo loop on "
            f"{'the digital twin' if meta.get('backend') == 'twin' else 'a recording played back'}, "
            f"{S['ticks']} ticks. Timing figures are those of the machine that ran it; the force is the one "
            "the device applied to the hand after the safety layer.</p>"
            + table(["", "value"], rows, left_cols=(0, 1))
            + f'<figure><img src="{SESSION_FIGURE}.png" alt="{esc(SESSION_CAPTION)}"><figcaption>{esc(SESSION_CAPTION)} '
            f'(<a href="{SESSION_FIGURE}.svg">SVG</a>)</figcaption></figure>')


def page(R: dict) -> str:
    t = R["timing_s"]
    head = (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>rcube report: {esc(R['device']['name'])}"
            f"</title><style>{CSS}</style></head><body>")
    intro = (f"<h1>R-CUBE analysis report: {esc(R['device']['name'])}</h1>"
             f"<p>Device file: <code>{esc(R['device']['file'])}</code>. The model of docs/MODEL.md (M.İ.C. Dede et al., "
             f"<i>Analytical Dynamic Analysis of a Kinesthetic Haptic Device</i>), evaluated in closed form. Computations "
             f"{t['compute_s']:.2f} s, figures {t.get('figures_s', 0):.2f} s, the whole report "
             f"{t.get('total_s', 0):.2f} s (device loading to the last figure); "
             f"numbers in <a href=\"results.json\">results.json</a>.</p>")
    timing = "<h3>Timing</h3>" + table(["part", "s"], [[esc(k), f"{v:.3f}"] for k, v in t.items()])
    keys = "<h2>results.json</h2>" + table(["key", "meaning"], [[f"<code>{esc(k)}</code>", esc(v)] for k, v in KEYS],
                                           left_cols=(0, 1))
    body = (summary(R) + section_workspace(R) + section_statics(R) + section_dynamics(R) + section_worst(R)
            + section_sizing(R) + section_beyond(R) + section_session(R) + keys + timing)
    return head + intro + body + "</body></html>\n"
