"""The report's figures, drawn from the computed sections (matplotlib, Agg backend), each saved
as PNG and SVG. `FIGURES` lists (name, caption, function); `draw_all` saves them."""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import paper  # noqa: E402
from .common import slice_indices  # noqa: E402
from .statics import CASE_LABELS  # noqa: E402
from .worst_case import DEFINITIONS  # noqa: E402

plt.rcParams.update({
    "figure.dpi": 100, "savefig.dpi": 110, "font.size": 9, "axes.titlesize": 9,
    "axes.grid": False, "svg.fonttype": "none", "image.origin": "lower",
})
MOTOR_COLORS = ("C0", "C1", "C2")


def save(fig, out_dir: Path, name: str) -> list[str]:
    """`name`.png and `name`.svg; the layout is computed once, on the first write."""
    files = []
    for k, ext in enumerate(("png", "svg")):
        p = Path(out_dir) / f"{name}.{ext}"
        fig.savefig(p)
        if k == 0 and fig.get_layout_engine() is not None:
            fig.set_layout_engine("none")
        files.append(p.name)
    plt.close(fig)
    return files


# -- helpers ---------------------------------------------------------------------------------
def slice_figure(nrows: int, ncols: int = 5, title_in: float = 0.75, gap_in: float = 0.75):
    """A figure of nrows × ncols square panels with room on the right for a colour bar per
    row, laid out by hand (a layout engine costs seconds on this many panels)."""
    W, panel, left, right, bottom = 15.0, 2.35, 0.75, 1.35, 0.55
    H = title_in + nrows * panel + (nrows - 1) * gap_in + bottom
    fig, axs = plt.subplots(nrows, ncols, figsize=(W, H), squeeze=False, gridspec_kw=dict(
        left=left / W, right=1 - right / W, top=1 - title_in / H, bottom=bottom / H,
        wspace=0.14, hspace=gap_in / panel))
    return fig, axs


def _slices(fig, axs, values, axes_m, *, cmap="viridis", vmin=None, vmax=None, label="", mark=None,
            contour=None, xlabels=True):
    """Slices of values (n1, n2, n3) on U2–U3 planes at a few U1 values, one per axes in axs,
    with a colour bar right of the row."""
    n1 = values.shape[0]
    idx = slice_indices(n1, len(axs))
    if mark is not None and mark[0] not in idx:  # show the marked point's own slice instead of the nearest
        k = int(np.argmin([abs(i - mark[0]) for i in idx]))
        idx[k] = int(mark[0])
    a2, a3 = axes_m[1] * 1e3, axes_m[2] * 1e3
    ext = [a2[0], a2[-1], a3[0], a3[-1]]
    vmin = np.nanmin(values) if vmin is None else vmin
    vmax = np.nanmax(values) if vmax is None else vmax
    im = None
    for k, (ax, i) in enumerate(zip(axs, idx)):
        im = ax.imshow(values[i].T, extent=ext, cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto",
                       interpolation="nearest")
        if contour is not None and np.nanmin(values[i]) < contour < np.nanmax(values[i]):
            ax.contour(a2, a3, values[i].T, levels=[contour], colors="w", linewidths=0.8)
        ax.set_title(f"U1 = {axes_m[0][i] * 1e3:.0f} mm")
        if xlabels:
            ax.set_xlabel("U2 (mm)")
        if k > 0:
            ax.set_yticklabels([])
        if mark is not None and i == mark[0]:
            ax.plot(a2[mark[1]], a3[mark[2]], "r+", ms=12, mew=2, clip_on=False)
    axs[0].set_ylabel("U3 (mm)")
    pos = axs[-1].get_position()
    cax = fig.add_axes([pos.x1 + 0.008, pos.y0, 0.010, pos.height])
    cb = fig.colorbar(im, cax=cax)
    cb.set_label(label)
    return im


def _argmax_idx(a):
    return np.unravel_index(int(np.nanargmax(a)), a.shape)


# -- section 1 -------------------------------------------------------------------------------
def _cube_edges(corners_R, corners_W):
    edges = []
    for i, j in itertools.combinations(range(8), 2):
        if np.sum(~np.isclose(corners_R[i], corners_R[j])) == 1:
            edges.append((corners_W[i], corners_W[j]))
    return edges


def mechanism(S):
    ws = S["workspace"]
    poses = ws["data"]["poses"]
    cR = np.array(ws["results"]["corners_R_mm"])
    cW = np.array(ws["results"]["corners_W_mm"])
    edges = _cube_edges(cR, cW)
    fig = plt.figure(figsize=(11, 9))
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


def link_design(S):
    d = S["workspace"]["data"]["design"]
    fig, ax = plt.subplots(figsize=(6.5, 4), constrained_layout=True)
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


def leg_reach(S):
    ws = S["workspace"]
    legs = ws["results"]["leg_reach"]
    grid_d = ws["data"]["reach"]["grid_reach_mm"]
    fig, axs = plt.subplots(3, 1, figsize=(7, 5.5), sharex=True, constrained_layout=True)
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


# -- section 2: Figure 8 ------------------------------------------------------------------------
def _fig8(S, case, title):
    st = S["statics"]
    tau = st["data"]["tau"][case][..., 0]
    axes_m = st["data"]["axes"]
    fig, axs = slice_figure(1)
    axs = axs[0]
    _slices(fig, axs, tau, axes_m, cmap="viridis", label="τ1 (N·m)", mark=_argmax_idx(np.abs(tau)))
    r = st["results"]["cases"][case]
    fig.suptitle(f"{title}\nActuator 1 torque over the workspace (5 mm grid). Max |τ| over the three motors "
                 f"{r['max_abs_torque_nm']:.4f} N·m (motor {r['max_motor']}) at "
                 f"({', '.join(f'{x:.0f}' for x in r['max_at_mm'])}) mm; + marks actuator 1's max", fontsize=9)
    return fig


def fig8_zplus(S):
    return _fig8(S, "z+", "Figure 8, " + CASE_LABELS["z+"] + f" (paper: about {paper.STATIC_MAX_NM} N·m)")


def fig8_gravity(S):
    return _fig8(S, "gravity", "Gravity alone")


def fig8_forces(S):
    st = S["statics"]
    cases = ["z-", "x+", "x-", "y+", "y-"]
    axes_m = st["data"]["axes"]
    vals = np.stack([st["data"]["tau"][c][..., 0] for c in cases])
    vmin, vmax = vals.min(), vals.max()
    fig, axs = slice_figure(len(cases), title_in=0.95, gap_in=0.9)
    for row, case in zip(axs, cases):
        _slices(fig, row, st["data"]["tau"][case][..., 0], axes_m, vmin=vmin, vmax=vmax, label="τ1 (N·m)",
                xlabels=case == cases[-1])
        r = st["results"]["cases"][case]
        row[0].annotate(f"{CASE_LABELS[case]}: max |τ| over the motors {r['max_abs_torque_nm']:.4f} N·m (motor {r['max_motor']})",
                        (0, 1.2), xycoords="axes fraction", fontsize=9, ha="left", va="bottom")
    fig.suptitle("Actuator 1 torque with 0.8 N along ∓z(W), ±x(W), ±y(W) (common colour scale)", fontsize=10)
    return fig


# -- section 3: Figure 9 ------------------------------------------------------------------------
def fig9(S):
    dy = S["dynamics"]
    d, r = dy["data"], dy["results"]
    t = d["t"] * 1e3
    fig, axs = plt.subplots(4, 1, figsize=(8, 9), sharex=True, constrained_layout=True)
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


# -- section 4: worst cases -----------------------------------------------------------------------
def worst_case(S):
    wc = S["worst_case"]["results"]["worst_case"]
    defs = list(DEFINITIONS)
    scen = [(a, f, p) for a, f, p in paper.WORST_CASE]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 4.5), constrained_layout=True)
    w = 0.8 / (len(defs) + 1)
    for j, dname in enumerate(defs):
        vals = []
        for a, f, _ in scen:
            e = next(e for e in wc if e["definition"] == dname and e["range_cm"] == a and e["freq_hz"] == f)
            vals.append(np.nan if e["max_torque_nm"] is None else e["max_torque_nm"])
        ax.bar(np.arange(len(scen)) + j * w, vals, w, label=DEFINITIONS[dname][0])
    ax.bar(np.arange(len(scen)) + len(defs) * w, [p for *_, p in scen], w, color="k", label="paper")
    ax.set_xticks(np.arange(len(scen)) + w * len(defs) / 2)
    ax.set_xticklabels([f"{a:g} cm, {f:g} Hz" for a, f, _ in scen])
    ax.set_yscale("log")
    ax.set_ylabel("max |τ| over motors, time and the 27 points (N·m)")
    ax.legend(fontsize=7)
    ax.set_title("27-point worst case along U1(R)")
    ax.grid(alpha=0.3, axis="y")
    # scaling with amplitude × frequency²
    scen = sorted(scen, key=lambda x: (x[0] / 4) * (x[1] / 7) ** 2)
    xs = np.array([(a / 4) * (f / 7) ** 2 for a, f, _ in scen])
    for dname in defs:
        ys = []
        for a, f, _ in scen:
            e = next(e for e in wc if e["definition"] == dname and e["range_cm"] == a and e["freq_hz"] == f)
            ys.append(np.nan if e["max_torque_nm"] is None else e["max_torque_nm"])
        ax2.plot(xs, ys, "o-", label=DEFINITIONS[dname][0])
    ax2.plot(xs, [p for *_, p in scen], "ks--", label="paper")
    base = next(e for e in wc if e["definition"] == "centred_shifted" and e["range_cm"] == 4 and e["freq_hz"] == 7)
    if base["max_torque_nm"]:
        k = S["worst_case"]["results"]["explanation"]["ratio_mean"]
        ax2.plot(xs, [e_ for e_ in [next(e for e in wc if e["definition"] == "centred_shifted" and e["range_cm"] == a
                                      and e["freq_hz"] == f)["max_torque_nm"] / k for a, f, _ in scen]], "x:", color="0.4",
                 label=f"'centred, shifted' / {k:.3f}")
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.set_xlabel("(range / 4 cm) · (f / 7 Hz)²  — the inertial scaling")
    ax2.set_ylabel("max |τ| (N·m)")
    ax2.legend(fontsize=7)
    ax2.grid(alpha=0.3, which="both")
    ax2.set_title("Scaling: the paper's numbers are a constant multiple of ours")
    return fig


def worst_case_points(S):
    pts = S["worst_case"]["data"]["points"]
    pp = S["worst_case"]["data"]["per_point"]
    fig, ax = plt.subplots(figsize=(13, 3.8), constrained_layout=True)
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


def worst_case_sensitivity(S):
    r = S["sensitivity"]["results"]
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.4), constrained_layout=True)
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


# -- section 5: sizing --------------------------------------------------------------------------
def sizing(S):
    sz = S["sizing"]
    rows = sz["results"]["scenarios"]
    env = sz["results"]["envelope"]
    pts = sz["data"]["points"]
    fig, axs = plt.subplots(1, 2, figsize=(13, 4.6), constrained_layout=True)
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


# -- section 6: beyond the paper ------------------------------------------------------------------
def transparency_maps(S):
    tr = S["transparency"]
    eig = tr["data"]["eig"]
    axes_m = S["grid"]["axes"]
    fig, axs = slice_figure(2, gap_in=0.75)
    _slices(fig, axs[0], eig[..., 0], axes_m, cmap="cividis", label="λ_min(Λ) (kg)", xlabels=False)
    _slices(fig, axs[1], eig[..., 2], axes_m, cmap="cividis", label="λ_max(Λ) (kg)")
    r = tr["results"]
    fig.suptitle(f"Apparent mass at the handle Λ = J⁻ᵀ M J⁻¹: smallest and largest eigenvalue "
                 f"(over the workspace {r['lambda_min_kg']:.3f}..{r['lambda_max_kg']:.3f} kg)", fontsize=10)
    return fig


def transparency_line(S):
    tr = S["transparency"]
    ln = tr["data"]["line"]
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for k in range(3):
        ax.plot(ln["s_mm"], ln["eig"][:, k], color="0.5", lw=1, ls=["--", ":", "-."][k], label=f"eigenvalue {k + 1}")
    ax.plot(ln["s_mm"], ln["along_x"], "C0", lw=2, label="along x(W): e_xᵀ Λ e_x")
    ax.plot(ln["s_mm"], ln["along_z"], "C3", lw=2, label="along z(W): e_zᵀ Λ e_z")
    ax.set_xlabel("position along x(W) from the workspace centre (mm)")
    ax.set_ylabel("apparent mass (kg)")
    ax.set_title("Apparent mass along the x(W) chord through the centre")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def capability_maps(S):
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
    _slices(fig, axs, f, S["grid"]["axes"], cmap="plasma", label="force in every direction (N)", mark=k,
            contour=r["paper_force_n"])
    note = " (assumed value)" if r["assumed"] else ""
    fig.suptitle(f"Force capability after gravity compensation with the continuous torque {r['torque_limit_nm']:g} N·m"
                 f"{note}: min {r['isotropic_min_n']:.2f} N (+), {r['isotropic_without_gravity_min_n']:.2f} N without "
                 f"gravity", fontsize=9)
    return fig


def balancing_residual(S):
    bl = S["balancing"]
    res = bl["data"]["residuals"]
    r = bl["results"]
    rows = [("none", "no balancing"), ("counterweight", "counterweight opposite the crank"),
            ("counterweight_angled", "angled counterweight"), (r["best"], f"best ({r['best']}), own scale")]
    vmax = np.abs(res["none"][..., 0]).max()
    fig, axs = slice_figure(len(rows), title_in=0.95, gap_in=0.9)
    for i, (row, (key, label)) in enumerate(zip(axs, rows)):
        v = res[key][..., 0]
        lim = vmax if i < len(rows) - 1 else np.abs(v).max()
        _slices(fig, row, v, S["grid"]["axes"], cmap="RdBu_r", vmin=-lim, vmax=lim, label="τ1 residual (N·m)",
                xlabels=i == len(rows) - 1)
        mx = r["before"]["max_nm"] if key == "none" else r["designs"][key]["residual_max_nm"]
        rms = r["before"]["rms_nm"] if key == "none" else r["designs"][key]["residual_rms_nm"]
        row[0].annotate(f"{label}: max |τ| {mx:.4f} N·m, RMS {rms:.4f} N·m (three motors)", (0, 1.2),
                        xycoords="axes fraction", fontsize=9)
    fig.suptitle("Passive gravity balancing: actuator 1's residual gravity torque", fontsize=10)
    return fig


def stiffness(S):
    sf = S["stiffness"]
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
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


FIGURES = [
    ("mechanism", "The mechanism at four poses, in W, with the workspace cube.", mechanism),
    ("link_design", "Link-length design curve, eq. (2).", link_design),
    ("leg_reach", "Leg reach bands against the singular radii.", leg_reach),
    ("fig8_zplus", "Figure 8: actuator 1 torque, 0.8 N along +z(W).", fig8_zplus),
    ("fig8_forces", "Actuator 1 torque, 0.8 N along −z, ±x, ±y of W.", fig8_forces),
    ("fig8_gravity", "Actuator 1 torque, gravity alone.", fig8_gravity),
    ("fig9", "Figure 9: torques of the 7 Hz x(W) motion by part.", fig9),
    ("worst_case", "Worst cases per definition beside the paper, and their scaling.", worst_case),
    ("worst_case_points", "Peak torque at each of the 27 points (4 cm, 7 Hz).", worst_case_points),
    ("worst_case_sensitivity", "Worst case and Figure 9 peak against the unpublished leg geometry.", worst_case_sensitivity),
    ("sizing", "Torque-speed points against the motor envelope.", sizing),
    ("transparency_maps", "Apparent mass eigenvalue maps.", transparency_maps),
    ("transparency_line", "Apparent mass along x(W).", transparency_line),
    ("capability_maps", "Force capability maps.", capability_maps),
    ("balancing_residual", "Residual gravity torque after balancing.", balancing_residual),
    ("stiffness", "Renderable stiffness.", stiffness),
]


def draw_all(S: dict, out_dir: Path, progress=None) -> list[str]:
    files = []
    for name, _, fn in FIGURES:
        files += save(fn(S), out_dir, name)
        if progress is not None:
            progress.step(f"figure {name}", stage="drawing figures")
    return files
