"""Section 1, device and workspace: the parameter table, the cube corners (eq. 1), the link
length design curve (eq. 2), each leg's reach band over the workspace against its singular
radii, and the mechanism at a few poses."""

from __future__ import annotations

import itertools

import numpy as np

from ..device import Device, link_length, total_sweep
from . import paper
from .common import is_prototype_section
from .figures import figure, subplots
from .html import esc, mm, table
from .section import DETAILS, Figure, Key, Section

# (key in params['legs'][i], label, unit, factor from SI to the table's unit)
LEG_ROWS = [
    ("s", "S_i, shaft position along U_i", "mm", 1e3),
    ("workspace", "W_i, workspace side", "mm", 1e3),
    ("l1", "l_i1, crank", "mm", 1e3),
    ("l2", "l_i2, coupler = ground link", "mm", 1e3),
    ("l3", "l_i3, second crank", "mm", 1e3),
    ("l4", "l_i4, leg link", "mm", 1e3),
    ("l5", "l_i5, leg link", "mm", 1e3),
    ("m1", "m_i1", "g", 1e3),
    ("m2", "m_i2", "g", 1e3),
    ("m3", "m_i3", "g", 1e3),
    ("m4", "m_i4", "g", 1e3),
    ("m5", "m_i5", "g", 1e3),
    ("i1", "I_ci1", "kg·mm²", 1e6),
    ("i3", "I_ci3", "kg·mm²", 1e6),
    ("i4", "I_ci4", "kg·mm²", 1e6),
    ("i5", "I_ci5", "kg·mm²", 1e6),
    ("rotor", "I_ai, rotor", "kg·mm²", 1e6),
    ("lm1", "l_mi1", "mm", 1e3),
    ("lm3", "l_mi3", "mm", 1e3),
    ("lm4", "l_mi4 (along e, n)", "mm", 1e3),
    ("lm5", "l_mi5 (along e, n)", "mm", 1e3),
    ("coupler_joint", "p_i3 from the crank tip (U_a, U_n)", "mm", 1e3),
    ("platform_joint", "p_i5 from W_r (U_a, U_n)", "mm", 1e3),
    ("theta_max", "θ_iT/2, joint limit", "°", 180.0 / np.pi),
]


def _fmt(v, factor):
    v = np.asarray(v, dtype=float) * factor
    if v.ndim == 0:
        return f"{float(v):.6g}"
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"


def parameter_table(dev: Device) -> dict:
    p = dev.params
    general = [
        ("name", p["name"], ""),
        ("GTM, platform with wrist and handle", f"{p['platform_mass'] * 1e3:.6g}", "g"),
        ("base β, γ, α", ", ".join(f"{np.degrees(p[k]):.6g}" for k in ("base_beta", "base_gamma", "base_alpha")), "°"),
        ("g", f"{p['gravity']:.6g}", "m/s²"),
        ("g(R)", "(" + ", ".join(f"{x:.4f}" for x in dev.gravity) + ")", "m/s²"),
        ("singularity margin", f"{p['singularity_margin'] * 1e3:.6g}", "mm"),
    ]
    motors, friction = p.get("motors"), p.get("friction")
    if motors:
        note = " (assumed)" if is_prototype_section(dev, "motors") else ""
        general += [
            ("motor torque constant" + note, f"{motors['torque_constant']:.6g}", "N·m/A"),
            ("motor continuous torque" + note, f"{motors['continuous_torque']:.6g}", "N·m"),
            ("motor peak torque" + note, f"{motors['peak_torque']:.6g}", "N·m"),
            ("motor max speed" + note, f"{motors['max_speed'] * 60 / (2 * np.pi):.6g}", "rpm"),
        ]
    if friction:
        note = " (assumed)" if is_prototype_section(dev, "friction") else ""
        general += [
            ("viscous friction per shaft" + note, f"{friction['viscous']:.6g}", "N·m·s/rad"),
            ("Coulomb friction per shaft" + note, f"{friction['coulomb']:.6g}", "N·m"),
        ]
    legs = [
        {"label": label, "unit": unit, "values": [_fmt(leg[key], f) for leg in p["legs"]]}
        for key, label, unit, f in LEG_ROWS
    ]
    return {"general": [{"label": a, "value": b, "unit": c} for a, b, c in general], "legs": legs}


def link_design(dev: Device, theta_range_deg=(40.0, 180.0), n: int = 281) -> dict:
    """Eq. (2): l_i1 = W_i / (2 sin(θ_iT/2)) against θ_iT for each leg's workspace side, and
    the device's own point (the paper: 65 mm → 134.76°)."""
    th = np.linspace(*theta_range_deg, n)
    legs = []
    for leg in dev.params["legs"]:
        side, l1 = leg["workspace"], leg["l1"]
        legs.append({
            "side_mm": side * 1e3,
            "l1_mm": l1 * 1e3,
            "theta_total_deg": float(np.degrees(total_sweep(side, l1))),
            "curve_l1_mm": [link_length(side, np.radians(x)) * 1e3 for x in th],
        })
    return {"theta_total_deg_axis": th, "legs": legs}


def leg_reach(dev: Device, g: dict) -> dict:
    """|p_i5 − p_i3| per leg: the exact band over the cube (the loader's check,
    `Device.leg_reach`) and its values on the grid (from the model's joint points)."""
    pts = dev.joint_points(g["theta"])
    d = np.linalg.norm(pts["p5"] - pts["p3"], axis=-1)  # (N, 3 legs)
    exact = dev.leg_reach()
    margin = dev.params["singularity_margin"]
    legs = []
    for i, r in enumerate(exact):
        lo, hi = r["singular_radii"]
        legs.append({
            "min_mm": r["min"] * 1e3, "max_mm": r["max"] * 1e3,
            "min_at_mm": (np.array(r["min_at"]) * 1e3).tolist(),
            "max_at_mm": (np.array(r["max_at"]) * 1e3).tolist(),
            "grid_min_mm": float(d[:, i].min() * 1e3), "grid_max_mm": float(d[:, i].max() * 1e3),
            "singular_radii_mm": [lo * 1e3, hi * 1e3],
            "clearance_mm": float(min(r["min"] - lo, hi - r["max"]) * 1e3),
            "margin_mm": margin * 1e3,
        })
    return {"legs": legs, "grid_reach_mm": d * 1e3}


def poses(dev: Device) -> list[dict]:
    """The mechanism in W at the workspace centre, the corner nearest O, the farthest corner
    and a corner in between: joint points and body centres of mass (from `body_poses`)."""
    tm = dev.theta_max
    sets = [
        ("centre", np.zeros(3)),
        ("corner nearest O (θ = −θ_T/2)", -tm),
        ("corner farthest from O (θ = +θ_T/2)", tm),
        ("corner (+, −, −)", tm * np.array([1.0, -1.0, -1.0])),
    ]
    out = []
    for label, th in sets:
        jp = dev.joint_points(th, frame="world")
        bp = dev.body_poses(th, frame="world")
        out.append({
            "label": label,
            "theta_deg": np.degrees(th).tolist(),
            "wrist_W_mm": (dev.forward_kinematics(th, frame="world") * 1e3).tolist(),
            "points": {k: v * 1e3 for k, v in jp.items()},
            "com": {k: v["com"] * 1e3 for k, v in bp.items()},
        })
    return out


def analyse(dev: Device, g: dict) -> dict:
    design = link_design(dev)
    reach = leg_reach(dev, g)
    corners_r = dev.workspace_corners()
    corners_w = dev.workspace_corners(frame="world")
    results = {
        "workspace_bounds_mm": (dev.workspace_bounds * 1e3).tolist(),
        "workspace_center_mm": (dev.workspace_center * 1e3).tolist(),
        "grid_points": int(len(g["points"])),
        "grid_step_mm": [float((a[1] - a[0]) * 1e3) for a in g["axes"]],
        "corners_R_mm": (corners_r * 1e3).tolist(),
        "corners_W_mm": (corners_w * 1e3).tolist(),
        "theta_total_deg_per_leg": [leg["theta_total_deg"] for leg in design["legs"]],
        "l1_mm_per_leg": [leg["l1_mm"] for leg in design["legs"]],
        "leg_reach": reach["legs"],
        "parameters": parameter_table(dev),
    }
    return {
        "results": results,
        "data": {"design": design, "reach": reach, "poses": poses(dev),
                 "corners_W_mm": corners_w * 1e3},
    }


# -- figures -----------------------------------------------------------------------------------
def _cube_edges(corners_R, corners_W):
    edges = []
    for i, j in itertools.combinations(range(8), 2):
        if np.sum(~np.isclose(corners_R[i], corners_R[j])) == 1:
            edges.append((corners_W[i], corners_W[j]))
    return edges


def plot_mechanism(S):
    ws = S["workspace"]
    poses = ws["data"]["poses"]
    cR = np.array(ws["results"]["corners_R_mm"])
    cW = np.array(ws["results"]["corners_W_mm"])
    edges = _cube_edges(cR, cW)
    fig = figure(figsize=(11, 9))
    allp = np.concatenate([np.concatenate([v.reshape(-1, 3) for v in p["points"].values()]) for p in poses]
                          + [cW, np.zeros((1, 3))])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.02
    links = [("pivot", "tip", "crank i1", "C0", "-"), ("crank3_pivot", "crank3_tip", "crank i3", "C1", "-"),
             ("tip", "crank3_tip", "coupler i2", "C2", "-"), ("tip", "p3", "coupler bracket", "C2", ":"),
             ("p3", "p4", "link i4", "C3", "-"), ("p4", "p5", "link i5", "C4", "-")]
    for k, p in enumerate(poses):
        ax = fig.add_subplot(2, 2, k + 1, projection="3d")
        for a, b in edges:
            ax.plot(*np.stack([a, b]).T, color="0.6", lw=0.7)
        wr = np.array(p["wrist_W_mm"])
        for leg in range(3):
            for a, b, name, col, ls in links:
                seg = np.stack([p["points"][a][leg], p["points"][b][leg]])
                ax.plot(*seg.T, color=col, ls=ls, lw=2, label=name if leg == 0 else None)
            ax.plot(*np.stack([p["points"]["p5"][leg], wr]).T, color="k", lw=1.2,
                    label="platform" if leg == 0 else None)
        com = np.array([v for v in p["com"].values()])
        ax.scatter(*com.T, s=6, color="k", depthshade=False, label="centres of mass")
        ax.scatter(*wr, s=30, color="r", depthshade=False, label="wrist point W_r")
        ax.scatter(0, 0, 0, s=15, color="k", marker="x")
        ax.text(0, 0, 0, " O", fontsize=8)
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x(W) mm")
        ax.set_ylabel("y(W) mm")
        ax.set_zlabel("z(W) mm")
        ax.view_init(elev=18, azim=-60)
        ax.set_title(f"{p['label']}\nθ = ({', '.join(f'{x:.1f}' for x in p['theta_deg'])})°")
        if k == 0:
            ax.legend(loc="upper left", fontsize=7, bbox_to_anchor=(-0.15, 1.0))
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.03, top=0.9, wspace=0.05, hspace=0.15)
    fig.suptitle("The mechanism in W at four poses (joint points and body centres of mass from the model); "
                 "grey: the workspace cube (eq. 1)", fontsize=10)
    return fig


def plot_link_design(S):
    d = S["workspace"]["data"]["design"]
    fig, ax = subplots(figsize=(6.5, 4), constrained_layout=True)
    th = d["theta_total_deg_axis"]
    seen = set()
    for i, leg in enumerate(d["legs"]):
        key = round(leg["side_mm"], 6)
        if key not in seen:
            seen.add(key)
            ax.plot(th, leg["curve_l1_mm"], label=f"W = {leg['side_mm']:.0f} mm")
        ax.plot(leg["theta_total_deg"], leg["l1_mm"], "o", color="C3")
        ax.axhline(leg["l1_mm"], color="C3", lw=0.6, ls="--")
        ax.axvline(leg["theta_total_deg"], color="C3", lw=0.6, ls="--")
        if i == 0 or leg["l1_mm"] != d["legs"][0]["l1_mm"]:
            ax.annotate(f"leg {i + 1}: l1 = {leg['l1_mm']:.1f} mm → θ_T = {leg['theta_total_deg']:.2f}°",
                        (leg["theta_total_deg"], leg["l1_mm"]), xytext=(8, 12 + 12 * i), textcoords="offset points",
                        fontsize=8, color="C3")
    ax.set_xlabel("total sweep θ_iT (°)")
    ax.set_ylabel("crank length l_i1 (mm)")
    ax.set_ylim(0, min(200, max(max(leg["curve_l1_mm"]) for leg in d["legs"])))
    ax.set_title(f"Link-length design, eq. (2): l_i1 = W_i / (2 sin(θ_iT/2))   (paper: 65 mm → {paper.THETA_TOTAL_DEG}°)")
    ax.legend()
    ax.grid(alpha=0.3)
    return fig


def plot_leg_reach(S):
    ws = S["workspace"]
    legs = ws["results"]["leg_reach"]
    grid_d = ws["data"]["reach"]["grid_reach_mm"]
    fig, axs = subplots(3, 1, figsize=(7, 5.5), sharex=True, constrained_layout=True)
    for i, (ax, leg) in enumerate(zip(axs, legs)):
        lo, hi = leg["singular_radii_mm"]
        m = leg["margin_mm"]
        ax.hist(grid_d[:, i], bins=45, color="0.6", label="|p_i5 − p_i3| on the 5 mm grid")
        ax.axvspan(0, lo, color="C3", alpha=0.15)
        ax.axvspan(hi, hi + 1e3, color="C3", alpha=0.15)
        for x in (lo, hi):
            ax.axvline(x, color="C3", lw=1.2)
        for x in (lo + m, hi - m):
            ax.axvline(x, color="C3", lw=0.8, ls="--")
        for x in (leg["min_mm"], leg["max_mm"]):
            ax.axvline(x, color="C0", lw=1.2)
        ax.set_ylabel(f"leg {i + 1}\npoints")
        ax.text(0.01, 0.8, f"band {leg['min_mm']:.1f}..{leg['max_mm']:.1f} mm; singular radii {lo:.2f}, {hi:.2f} mm; "
                f"clearance {leg['clearance_mm']:.1f} mm", transform=ax.transAxes, fontsize=8)
    axs[0].legend(loc="upper right", fontsize=7)
    lo_all = min(leg["singular_radii_mm"][0] for leg in legs) - 15
    hi_all = max(leg["singular_radii_mm"][1] for leg in legs) + 15
    axs[-1].set_xlim(lo_all, hi_all)
    axs[-1].set_xlabel("|p_i5 − p_i3| (mm)")
    fig.suptitle("Each leg's reach over the workspace against its singular radii\nblue: the exact band over the cube; "
                 "red: singular radii |l4 − l5| and l4 + l5 (dashed: less the margin)", fontsize=9)
    return fig


# -- the page ----------------------------------------------------------------------------------
def fragment(R, fig) -> str:
    ws = R["workspace"]
    out = ["<h3>Parameters</h3>"]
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


def _results(r) -> dict:
    return {"theta_total_deg": r["workspace"]["theta_total_deg_per_leg"][0], "workspace": r["workspace"]}


SECTION = Section(
    name="workspace",
    title="Device and workspace",
    analyse=analyse,
    needs=("grid",),
    results=_results,
    keys=(Key("theta_total_deg", "θ_iT of leg 1 from eq. (2), degrees (per leg: workspace.theta_total_deg_per_leg)",
              headline=True),
          Key("workspace", "corners, leg reach", group=DETAILS)),
    figures=(Figure("mechanism", "The mechanism at four poses, in W, with the workspace cube.", plot_mechanism),
             Figure("link_design", "Link-length design curve, eq. (2).", plot_link_design),
             Figure("leg_reach", "Leg reach bands against the singular radii.", plot_leg_reach)),
    html=fragment,
)
