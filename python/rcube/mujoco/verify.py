"""`rcube verify`: rcube's analytic inverse dynamics against MuJoCo (docs/MODEL.md §6).

MuJoCo models the mechanism as the open tree of `rcube.mujoco.mjcf` (each leg cut at p_i5, the
second crank its own body, 18 joints, no constraints). For each actuator state (θ, θ̇, θ̈) the
tree gets the loop-consistent q, q̇ = G θ̇, q̈ = G θ̈ + Ġ θ̇ of `rcube.mujoco.closure`, MuJoCo's
`mj_inverse` gives the tree's joint forces τ_tree, and the closed chain's actuator torques are
τ = Gᵀ τ_tree (virtual work: the cut loops' forces do no work on loop-consistent motions). This
is compared with `Device.inverse_dynamics(θ, θ̇, θ̈)` (gravity on, no task force).

The check also measures, in MuJoCo's own kinematics, how well the cut loops close: the distance
between each leg's end p_i5 and the platform's p_i5, and the differences of their velocities and
accelerations (from MuJoCo's cvel and cacc); and how far MuJoCo's body positions, centres of mass
and rotations are from rcube's `Device.body_poses`.
"""

from __future__ import annotations

import sys
import textwrap
import time

import numpy as np

from ..extras import require
from .closure import JOINTS, LoopClosure, gravity_r, rotation_wr
from .mjcf import build_mjcf

# Paper figures for the prototype (docs/MODEL.md §7), shown beside the computed peaks.
PAPER_PEAKS = {
    "x_world_7hz_4cm": 1.0,  # "just above 1 N·m"
    "u1_worst_4cm_7hz": 3.43,
    "u1_worst_2cm_7hz": 1.78,
    "u1_worst_4cm_14hz": 13.32,
    "u1_worst_4cm_21hz": 29.79,
}
TRAJECTORY_DEFINITION = (
    "x_world: wrist sinusoid along x(W), centred at the workspace centre. u1_worst: the 27 points "
    "with each coordinate (R) at its lower bound, midpoint or upper bound; from each, a sinusoid "
    "along U1(R) of the given total range, centred at the point except where that would leave the "
    "workspace, where the centre is moved along U1 just enough to keep the motion inside (so a "
    "motion from a boundary point touches that boundary). One period each, sampled at "
    "{samples} points (the extremes included)."
)
# Loop closure: rounding level of positions of about 0.3 m, velocities up to a few m/s,
# accelerations up to a few hundred m/s² (these bounds are 1e3..1e4 times the rounding seen).
CLOSURE_TOL = {"position_m": 1e-12, "velocity_m_s": 1e-10, "acceleration_m_s2": 1e-8}
POSE_TOL = 1e-12


def _log(msg: str, quiet: bool):
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


class OpenTree:
    """The open-tree MuJoCo model of a device, with the projection of its inverse dynamics."""

    def __init__(self, dev, frame: str = "device", **mjcf_kwargs):
        mujoco = require("mujoco", "the MuJoCo model")

        self.mujoco = mujoco
        self.dev = dev
        self.frame = frame
        self.xml = build_mjcf(dev, frame=frame, closed=False, visual=False, **mjcf_kwargs)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.closure = LoopClosure(dev.params)
        m = self.model
        if m.nq != m.nv or m.nv != len(JOINTS):
            raise RuntimeError(f"open tree: expected {len(JOINTS)} one-dof joints, got nq={m.nq}, nv={m.nv}")
        self.qadr = np.array([m.joint(name).qposadr[0] for name in JOINTS])
        self.vadr = np.array([m.joint(name).dofadr[0] for name in JOINTS])
        self.body_names = [m.body(b).name for b in range(1, m.nbody)]
        self.site = {
            "leg": np.array([m.site(f"leg{k}_p5").id for k in (1, 2, 3)]),
            "platform": np.array([m.site(f"platform_p5_{k}").id for k in (1, 2, 3)]),
        }
        self.problems = self.check_model()

    def check_model(self) -> list[str]:
        """Everything in the model that would add to the rigid-body inverse dynamics."""
        m, mj = self.model, self.mujoco
        p = self.dev.params
        out = []
        arm = np.zeros(m.nv)
        for i, leg in enumerate(p["legs"]):
            arm[self.vadr[3 + 5 * i]] = leg["rotor"]
        checks = {
            "equality constraints": m.neq, "actuators": m.nu, "tendons": m.ntendon,
            "joint limits": int(np.sum(m.jnt_limited)), "damping": float(np.abs(m.dof_damping).sum()),
            "friction loss": float(np.abs(m.dof_frictionloss).sum()), "stiffness": float(np.abs(m.jnt_stiffness).sum()),
            "gravity compensation": float(np.abs(m.body_gravcomp).sum()),
            "fluid forces": float(m.opt.density + m.opt.viscosity + np.abs(m.opt.wind).sum()),
            "armature other than the rotors": float(np.abs(m.dof_armature - arm).max()),
            "discrete-time inverse": int(m.opt.enableflags & mj.mjtEnableBit.mjENBL_INVDISCRETE),
        }
        out += [f"open tree has {k}: {v}" for k, v in checks.items() if v]
        if not m.opt.disableflags & mj.mjtDisableBit.mjDSBL_CONTACT:
            out.append("contacts are not disabled")
        g_want = gravity_r(p) if self.frame == "device" else np.array([0.0, 0.0, -p["gravity"]])
        if np.abs(m.opt.gravity - g_want).max() > 1e-15:
            out.append(f"gravity {m.opt.gravity} != {g_want}")
        # masses and rotor inertias as the device file has them
        want = {"platform": p["platform_mass"]}
        for i, leg in enumerate(p["legs"]):
            k = i + 1
            want.update({f"crank{k}": leg["m1"], f"coupler{k}": leg["m2"], f"crank3_{k}": leg["m3"],
                         f"link4_{k}": leg["m4"], f"link5_{k}": leg["m5"]})
        for name, mass in want.items():
            if abs(m.body(name).mass[0] - mass) > 1e-15 * max(1.0, mass):
                out.append(f"body {name}: mass {m.body(name).mass[0]} != {mass}")
        return out

    def tree_state(self, theta, dtheta, ddtheta):
        """Loop-consistent (q, q̇, q̈) in MuJoCo's qpos/qvel order and the closure state."""
        cs = self.closure(theta, dtheta, ddtheta)
        n = cs.q.shape[0]
        q, dq, ddq = (np.zeros((n, self.model.nq)) for _ in range(3))
        q[:, self.qadr], dq[:, self.vadr], ddq[:, self.vadr] = cs.q, cs.dq, cs.ddq
        return q, dq, ddq, cs

    def evaluate(self, theta, dtheta, ddtheta, kinematics: bool = True) -> dict:
        """MuJoCo's closed-chain torques τ = Gᵀ τ_tree for N states, with the loop-closure and
        body-pose figures if `kinematics`."""
        mj, m, d = self.mujoco, self.model, self.data
        q, dq, ddq, cs = self.tree_state(theta, dtheta, ddtheta)
        n = q.shape[0]
        tau_tree = np.empty((n, m.nv))
        if kinematics:
            sites = np.concatenate([self.site["leg"], self.site["platform"]])
            nb = m.nbody
            site_x = np.empty((n, 6, 3))
            cvel = np.empty((n, nb, 6))
            cacc = np.empty((n, nb, 6))
            sub_com = np.empty((n, nb, 3))
            xpos = np.empty((n, nb, 3))
            xipos = np.empty((n, nb, 3))
            xmat = np.empty((n, nb, 9))
        for k in range(n):
            d.qpos[:] = q[k]
            d.qvel[:] = dq[k]
            d.qacc[:] = ddq[k]
            mj.mj_inverse(m, d)
            tau_tree[k] = d.qfrc_inverse
            if kinematics:
                mj.mj_rnePostConstraint(m, d)  # cacc from qacc (no constraint forces here)
                site_x[k] = d.site_xpos[sites]
                cvel[k] = d.cvel
                cacc[k] = d.cacc
                sub_com[k] = d.subtree_com
                xpos[k], xipos[k], xmat[k] = d.xpos, d.xipos, d.xmat
        tau = np.einsum("nqj,nq->nj", cs.G, tau_tree[:, self.vadr])
        out = {"tau": tau, "tau_tree": tau_tree, "closure": cs}
        if kinematics:
            out.update(self._closure_residuals(site_x, cvel, cacc, sub_com))
            out["body_pose_residual"] = self._pose_residual(theta, xpos, xipos, xmat)
        return out

    def _closure_residuals(self, site_x, cvel, cacc, sub_com) -> dict:
        m = self.model
        bodies = {"leg": m.site_bodyid[self.site["leg"]], "platform": m.site_bodyid[self.site["platform"]]}
        vel, acc = {}, {}
        for j, side in enumerate(("leg", "platform")):
            b = bodies[side]
            p = site_x[:, 3 * j:3 * j + 3]  # (n, 3 legs, 3)
            c = sub_com[:, m.body_rootid[b]]
            r = p - c
            w, v = cvel[:, b, :3], cvel[:, b, 3:]
            al, a = cacc[:, b, :3], cacc[:, b, 3:]
            vp = v + np.cross(w, r)
            vel[side] = vp
            acc[side] = a + np.cross(al, r) + np.cross(w, vp)
        pos_res = np.linalg.norm(site_x[:, :3] - site_x[:, 3:], axis=-1)
        vel_res = np.linalg.norm(vel["leg"] - vel["platform"], axis=-1)
        acc_res = np.linalg.norm(acc["leg"] - acc["platform"], axis=-1)
        return {"closure_position_m": pos_res, "closure_velocity_m_s": vel_res, "closure_acceleration_m_s2": acc_res}

    def _pose_residual(self, theta, xpos, xipos, xmat) -> np.ndarray:
        """Per state: max distance between MuJoCo's and rcube's body origins and centres of mass,
        and the largest difference of their rotations from the home pose (rad, small-angle)."""
        frame = "world" if self.frame == "world" else "device"
        poses = self.dev.body_poses(np.atleast_2d(theta), frame=frame)
        home = self.dev.body_poses(np.zeros(3), frame=frame)
        d = self.mujoco.MjData(self.model)
        self.mujoco.mj_kinematics(self.model, d)
        res = np.zeros(xpos.shape[0])
        for name, pose in poses.items():
            b = self.model.body(name).id
            res = np.maximum(res, np.linalg.norm(xpos[:, b] - pose["position"], axis=-1))
            res = np.maximum(res, np.linalg.norm(xipos[:, b] - pose["com"], axis=-1))
            r_mj = xmat[:, b].reshape(-1, 3, 3) @ d.xmat[b].reshape(3, 3).T
            r_rc = pose["rotation"] @ home[name]["rotation"].T
            res = np.maximum(res, np.abs(r_mj - r_rc).max(axis=(1, 2)))
        return res


# -- states ----------------------------------------------------------------------------------
def random_states(closure: LoopClosure, n: int, seed: int = 0):
    """Wrist points uniform over the workspace cube, |θ̇_i| ≤ 10 rad/s, |θ̈_i| ≤ 1000 rad/s²."""
    rng = np.random.default_rng(seed)
    lo, hi = closure.workspace_bounds.T
    p = rng.uniform(lo, hi, (n, 3))
    theta = closure.theta_of_wrist(p)
    return theta, rng.uniform(-10, 10, (n, 3)), rng.uniform(-1000, 1000, (n, 3))


def _sinusoid(closure, centre, direction, range_m, freq_hz, samples):
    t = np.arange(samples) / (samples * freq_hz)
    w = 2 * np.pi * freq_hz
    amp = range_m / 2
    p = centre + np.outer(amp * np.sin(w * t), direction)
    v = np.outer(amp * w * np.cos(w * t), direction)
    a = np.outer(-amp * w * w * np.sin(w * t), direction)
    return closure.wrist_motion(p, v, a)


def paper_trajectories(closure: LoopClosure, samples: int = 200) -> list[dict]:
    """The paper's motions (docs/MODEL.md §7) as groups of motions (see TRAJECTORY_DEFINITION)."""
    bounds = closure.workspace_bounds
    c = bounds.mean(axis=1)
    groups = []
    ex = rotation_wr(closure.params).T @ np.array([1.0, 0.0, 0.0])
    amp = 0.02
    fits = np.all(np.abs(ex) * amp <= (bounds[:, 1] - bounds[:, 0]) / 2 + 1e-15)
    groups.append({"name": "x_world_7hz_4cm", "range_m": 0.04, "freq_hz": 7.0, "direction": "x(W)",
                   "motions": [_sinusoid(closure, c, ex, 0.04, 7.0, samples)] if fits else [],
                   "centres": [c] if fits else [],
                   "note": "" if fits else "does not fit in this workspace"})
    grid = np.stack(np.meshgrid(*[[lo, (lo + hi) / 2, hi] for lo, hi in bounds], indexing="ij"), -1).reshape(-1, 3)
    for range_m, freq in ((0.04, 7.0), (0.02, 7.0), (0.04, 14.0), (0.04, 21.0)):
        name = f"u1_worst_{round(range_m * 100)}cm_{round(freq)}hz"
        lo, hi = bounds[0]
        amp = range_m / 2
        if hi - lo < range_m:
            groups.append({"name": name, "range_m": range_m, "freq_hz": freq, "direction": "U1(R)",
                           "motions": [], "centres": [], "note": "does not fit in this workspace"})
            continue
        motions, centres = [], []
        for pt in grid:
            centre = pt.copy()
            centre[0] = np.clip(pt[0], lo + amp, hi - amp)
            motions.append(_sinusoid(closure, centre, np.array([1.0, 0.0, 0.0]), range_m, freq, samples))
            centres.append(centre)
        groups.append({"name": name, "range_m": range_m, "freq_hz": freq, "direction": "U1(R)",
                       "motions": motions, "centres": centres, "note": ""})
    return groups


# -- the check -------------------------------------------------------------------------------
def _stats(err: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.abs(err).max(axis=0), np.sqrt(np.mean(err**2, axis=0))


def verify(dev, analytic=None, states: int = 20000, tol: float = 1e-12, rtol: float = 1e-12, seed: int = 0,
           trajectories: bool = True, samples: int = 200, frame: str = "device", quiet: bool = True,
           **mjcf_kwargs) -> dict:
    """Run the check; returns the report (a JSON-ready dict, "passed" among its keys).

    dev: the device MuJoCo models; analytic: the rcube.Device whose inverse dynamics is checked
    (default: dev itself; another one shows that the check can fail)."""
    mujoco = require("mujoco", "the check against MuJoCo")

    if states < 1:
        raise ValueError(f"states must be at least 1, got {states}")
    if not (tol > 0 and rtol > 0):
        raise ValueError("tolerances must be positive")
    analytic = dev if analytic is None else analytic
    t0 = time.perf_counter()
    tree = OpenTree(dev, frame=frame, **mjcf_kwargs)
    _log(f"verify: {dev.name}: open tree with {tree.model.nv} joints, MuJoCo {mujoco.__version__}", quiet)

    th, dth, ddth = random_states(tree.closure, states, seed)
    r = tree.evaluate(th, dth, ddth)
    err = r["tau"] - analytic.inverse_dynamics(th, dth, ddth)
    mx, rms = _stats(err)
    kin = {k: float(r[k].max()) for k in ("closure_position_m", "closure_velocity_m_s", "closure_acceleration_m_s2")}
    pose = float(r["body_pose_residual"].max())
    worst = int(np.argmax(np.abs(err).max(axis=1)))
    _log(f"verify: {states} random states: max error {mx.max():.3e} N·m ({time.perf_counter() - t0:.1f} s)", quiet)

    traj_reports = []
    if trajectories:
        for g in paper_trajectories(tree.closure, samples):
            rep = {k: g[k] for k in ("name", "direction", "range_m", "freq_hz", "note")}
            rep["motions"] = len(g["motions"])
            rep["paper_peak_torque_nm"] = PAPER_PEAKS.get(g["name"])
            if not g["motions"]:
                traj_reports.append(rep)
                continue
            tt = np.concatenate([m[0] for m in g["motions"]])
            dt_ = np.concatenate([m[1] for m in g["motions"]])
            ddt = np.concatenate([m[2] for m in g["motions"]])
            rr = tree.evaluate(tt, dt_, ddt)
            tau_rc = analytic.inverse_dynamics(tt, dt_, ddt)
            e = (rr["tau"] - tau_rc).reshape(len(g["motions"]), samples, 3)
            peak = np.abs(tau_rc).reshape(len(g["motions"]), samples, 3).max(axis=(1, 2))
            emax = np.abs(e).max(axis=(1, 2))
            rel = emax / peak
            k = int(np.argmax(rel))
            kp = int(np.argmax(peak))
            for key in kin:
                kin[key] = max(kin[key], float(rr[key].max()))
            pose = max(pose, float(rr["body_pose_residual"].max()))
            rep.update({
                "samples_per_motion": samples,
                "max_abs_torque_nm": float(peak.max()),
                "peak_motion_centre_mm": (np.asarray(g["centres"][kp]) * 1e3).tolist(),
                "max_abs_error_nm": float(emax.max()),
                "relative_error": float(rel.max()),
                "worst_motion_centre_mm": (np.asarray(g["centres"][k]) * 1e3).tolist(),
                "relative_error_per_motion": rel.tolist(),
            })
            traj_reports.append(rep)
        _log(f"verify: trajectories done ({time.perf_counter() - t0:.1f} s)", quiet)

    failures = list(tree.problems)
    if mx.max() > tol:
        failures.append(f"random states: max error {mx.max():.3e} N·m > {tol:.1e} N·m")
    for rep in traj_reports:
        if rep.get("relative_error", 0.0) > rtol:
            failures.append(f"trajectory {rep['name']}: relative error {rep['relative_error']:.3e} > {rtol:.1e}")
    for key, bound in CLOSURE_TOL.items():
        if kin["closure_" + key] > bound:
            failures.append(f"loop closure ({key}) {kin['closure_' + key]:.3e} > {bound:.0e}")
    if pose > POSE_TOL:
        failures.append(f"MuJoCo's body poses differ from rcube's by {pose:.3e} > {POSE_TOL:.0e}")
    c_err = float(np.abs(rotation_wr(dev.params) - dev.C_WR).max())
    if c_err > 1e-15:
        failures.append(f"C(W,R) from the base angles differs from rcube's by {c_err:.3e}")

    tau_rc_all = analytic.inverse_dynamics(th, dth, ddth)
    return {
        "engine": "MuJoCo",
        "mujoco_version": mujoco.__version__,
        "device": dev.name,
        "analytic_device": analytic.name,
        "method": "open tree (18 joints, each leg cut at p_i5, second crank its own body) + mj_inverse, "
                  "projected tau = G^T tau_tree with loop-consistent q, dq = G dtheta, ddq = G ddtheta + dG dtheta "
                  "(docs/MODEL.md §6), against Device.inverse_dynamics (gravity on, F = 0)",
        "model_frame": frame,
        "states": int(states),
        "seed": int(seed),
        "state_distribution": "wrist uniform over the workspace cube, |dtheta_i| <= 10 rad/s, |ddtheta_i| <= 1000 rad/s^2",
        "tol_nm": tol,
        "rtol": rtol,
        "max_abs_error_nm": float(mx.max()),
        "rms_error_nm": float(np.sqrt(np.mean(err**2))),
        "max_abs_torque_nm": float(np.abs(tau_rc_all).max()),
        "per_motor": {
            "max_abs_error_nm": mx.tolist(),
            "rms_error_nm": rms.tolist(),
            "max_abs_torque_nm": np.abs(tau_rc_all).max(axis=0).tolist(),
        },
        "worst_state": {"theta": th[worst].tolist(), "dtheta": dth[worst].tolist(), "ddtheta": ddth[worst].tolist(),
                        "error_nm": err[worst].tolist()},
        "closure_residual_m": kin["closure_position_m"],
        "closure_velocity_residual_m_s": kin["closure_velocity_m_s"],
        "closure_acceleration_residual_m_s2": kin["closure_acceleration_m_s2"],
        "closure_tolerances": CLOSURE_TOL,
        "body_pose_residual": pose,
        "trajectory_definition": TRAJECTORY_DEFINITION.format(samples=samples),
        "trajectories": traj_reports,
        "model_problems": tree.problems,
        "failures": failures,
        "passed": not failures,
        "seconds": time.perf_counter() - t0,
    }


def format_report(r: dict) -> str:
    lines = [
        f"rcube verify: {r['device']} against {r['engine']} {r['mujoco_version']}"
        + (f" (analytic side: {r['analytic_device']})" if r["analytic_device"] != r["device"] else ""),
        f"  method: {r['method']}",
        f"  {r['states']} random states ({r['state_distribution']}), seed {r['seed']}:",
        "    motor   max |error| N·m   RMS error N·m    max |tau| N·m",
    ]
    pm = r["per_motor"]
    for i in range(3):
        lines.append(f"    {i + 1:5d}   {pm['max_abs_error_nm'][i]:15.3e}   {pm['rms_error_nm'][i]:13.3e}   "
                     f"{pm['max_abs_torque_nm'][i]:12.4f}")
    lines.append(f"    all     {r['max_abs_error_nm']:15.3e}   {r['rms_error_nm']:13.3e}   (tolerance {r['tol_nm']:.0e} N·m)")
    if r["trajectories"]:
        lines.append(f"  trajectories (relative error = max|error| / max|tau| per motion, tolerance {r['rtol']:.0e}):")
        lines.append("    name                 motions   max |tau| N·m  (paper)   max |error| N·m   relative")
        for t in r["trajectories"]:
            if not t["motions"]:
                lines.append(f"    {t['name']:20s}   skipped: {t['note']}")
                continue
            paper = f"{t['paper_peak_torque_nm']:.2f}" if t["paper_peak_torque_nm"] is not None else "  -"
            lines.append(f"    {t['name']:20s} {t['motions']:7d}   {t['max_abs_torque_nm']:13.4f}  ({paper:>5s})   "
                         f"{t['max_abs_error_nm']:15.3e}   {t['relative_error']:.3e}")
        lines.append("    (paper figures are the prototype's, docs/MODEL.md §7; its trajectories are not fully defined)")
        lines += textwrap.wrap(r["trajectory_definition"], 100, initial_indent="    definition: ", subsequent_indent="      ")
    lines += [
        f"  loop closure in MuJoCo's kinematics (|p_i5(leg) - p_i5(platform)|): "
        f"position {r['closure_residual_m']:.2e} m, "
        f"velocity {r['closure_velocity_residual_m_s']:.2e} m/s, "
        f"acceleration {r['closure_acceleration_residual_m_s2']:.2e} m/s^2",
        f"  MuJoCo body poses vs rcube's body_poses: {r['body_pose_residual']:.2e} (m and rad)",
    ]
    if "simulation" in r:
        from .simulate import format_simulation

        lines.append(format_simulation(r["simulation"], indent="  "))
    lines.append(f"  {'PASS' if r['passed'] else 'FAIL'} ({r['seconds']:.1f} s)")
    lines += [f"    - {f}" for f in r["failures"]]
    return "\n".join(lines)
