"""Section 4, worst cases: the paper's 27-point study, a sinusoid along U1(R) at each point for
(4 cm, 7 Hz), (2 cm, 7 Hz), (4 cm, 14 Hz), (4 cm, 21 Hz), under each plausible reading of where
the motion sits relative to the point, and the computations that explain the difference from
the paper's numbers (scaling, the torque's parts, two hypotheses about the paper's terms, and
the sensitivity to the leg geometry the paper does not publish)."""

from __future__ import annotations

import itertools
import re

import numpy as np

from ..device import Device
from . import paper
from .common import refine_peaks, sinusoid_states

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


def _evaluate(dev: Device, mv: dict, omega: float, samples: int):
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
            peak, t_peak, s, tau = _evaluate(dev, mv, w, samples)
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


# -- sensitivity to the leg geometry the paper leaves out ------------------------------------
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
        from .common import grid as _grid

        gv = _grid(d)
        rows = []
        for a_cm, f_hz, p_nm in paper.WORST_CASE:
            mv = motions(d, "centred_shifted", a_cm / 100)
            pk, *_ = _evaluate(d, mv, 2 * np.pi * f_hz, 2001)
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
