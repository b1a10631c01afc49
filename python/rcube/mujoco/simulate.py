"""The forward-simulation check (like the paper's Simscape run): MuJoCo simulates the closed
chain, loops closed by equality constraints, driven by rcube's inverse-dynamics torques for the
7 Hz motion along x(W) as feed-forward plus a weak PD on the crank angles; the figures are the
tracking error and the PD share of the torque, at several time steps.

What limits it (it is by nature far looser than the projection check of `verify`):
- MuJoCo's equality constraints are soft: a loop carries force only through a small violation
  set by solref/solimp (the time constant cannot be below two time steps), so the simulated
  mechanism is slightly compliant where rcube's is rigid;
- the integrator's error (RK4 here), and the controls held constant over each step (the
  feed-forward is sampled at mid-step);
- the constraint solver's tolerance.
The weak PD only keeps the slow drift of an open-loop feed-forward (any small error integrates)
in check; with correct feed-forward its share of the torque is small, and it falls with the step.
"""

from __future__ import annotations

import numpy as np

from ..extras import require
from .closure import JOINTS, LoopClosure, rotation_wr
from .mjcf import DEFAULT_SOLIMP, build_mjcf

DEFAULT_TIMESTEPS = (1e-3, 2.5e-4, 1e-4)
# What `rcube verify --simulate` requires at every step (the prototype gives about 1/8 of these
# at 1 ms and far less at finer steps): the wrist within 0.05 mm of the reference and the PD
# below 1 % of the torque (RMS).
BOUNDS = {"wrist_max_mm": 0.05, "pd_share": 0.01}


def reference_motion(closure: LoopClosure, t: np.ndarray, freq_hz: float = 7.0, range_m: float = 0.04):
    """The 7 Hz sinusoid along x(W) of `range_m` total range centred at the workspace centre:
    wrist position in W and (θ, θ̇, θ̈) at times t."""
    c_wr = rotation_wr(closure.params)
    ex = c_wr.T @ np.array([1.0, 0.0, 0.0])
    c = closure.workspace_bounds.mean(axis=1)
    w = 2 * np.pi * freq_hz
    amp = range_m / 2
    p = c + np.outer(amp * np.sin(w * t), ex)
    v = np.outer(amp * w * np.cos(w * t), ex)
    a = np.outer(-amp * w * w * np.sin(w * t), ex)
    th, dth, ddth = closure.wrist_motion(p, v, a)
    return p @ c_wr.T, th, dth, ddth


def simulate_tracking(dev, timestep: float = 1e-3, duration: float = 1.0, kp: float = 1.0, kd: float = 0.02,
                      feedforward: bool = True, integrator: str = "RK4", solref=None, solimp=DEFAULT_SOLIMP,
                      freq_hz: float = 7.0, range_m: float = 0.04) -> dict:
    """Simulate the closed-chain MJCF (frame W) tracking the x(W) motion; returns the figures.

    solref defaults to (2 timesteps, damping ratio 1), the stiffest MuJoCo accepts."""
    mujoco = require("mujoco", "the simulation check")

    solref = (2.0 * timestep, 1.0) if solref is None else tuple(solref)
    xml = build_mjcf(dev, frame="world", closed=True, visual=False, timestep=timestep, integrator=integrator,
                     solref=solref, solimp=solimp, ctrl_limit=1e3)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    closure = LoopClosure(dev.params)
    qadr = np.array([m.joint(name).qposadr[0] for name in JOINTS])
    vadr = np.array([m.joint(name).dofadr[0] for name in JOINTS])
    crank_q = np.array([m.joint(f"crank{k}").qposadr[0] for k in (1, 2, 3)])
    crank_v = np.array([m.joint(f"crank{k}").dofadr[0] for k in (1, 2, 3)])
    wrist = m.site("wrist").id
    loops = [(m.site(f"leg{k}_p5").id, m.site(f"platform_p5_{k}").id) for k in (1, 2, 3)]
    loops += [(m.site(f"leg{k}_crank3_tip").id, m.site(f"leg{k}_coupler_back").id) for k in (1, 2, 3)]

    steps = int(round(duration / timestep))
    t = np.arange(steps + 1) * timestep
    p_ref, th_ref, dth_ref, ddth_ref = reference_motion(closure, t, freq_hz, range_m)
    # feed-forward sampled at mid-step (controls are held constant over a step)
    tm = t[:-1] + timestep / 2
    _, th_m, dth_m, ddth_m = reference_motion(closure, tm, freq_hz, range_m)
    tau_ff = dev.inverse_dynamics(th_m, dth_m, ddth_m) if feedforward else np.zeros((steps, 3))

    cs = closure(th_ref[0], dth_ref[0])
    d.qpos[qadr] = cs.q[0]
    d.qvel[vadr] = cs.dq[0]
    mujoco.mj_forward(m, d)

    th_err = np.empty((steps, 3))
    p_err = np.empty(steps)
    loop_err = np.empty(steps)
    tau_pd = np.empty((steps, 3))
    for k in range(steps):
        pd = kp * (th_ref[k] - d.qpos[crank_q]) + kd * (dth_ref[k] - d.qvel[crank_v])
        tau_pd[k] = pd
        d.ctrl[:] = tau_ff[k] + pd
        mujoco.mj_step(m, d)
        th_err[k] = d.qpos[crank_q] - th_ref[k + 1]
        p_err[k] = np.linalg.norm(d.site_xpos[wrist] - p_ref[k + 1])
        loop_err[k] = max(np.linalg.norm(d.site_xpos[a] - d.site_xpos[b]) for a, b in loops)
    tau = tau_ff + tau_pd
    return {
        "timestep_s": timestep,
        "steps": steps,
        "duration_s": steps * timestep,
        "feedforward": feedforward,
        "tracking_rms_rad": float(np.sqrt(np.mean(th_err**2))),
        "tracking_max_rad": float(np.abs(th_err).max()),
        "wrist_rms_mm": float(np.sqrt(np.mean(p_err**2)) * 1e3),
        "wrist_max_mm": float(p_err.max() * 1e3),
        "pd_share": float(np.sqrt(np.mean(tau_pd**2)) / np.sqrt(np.mean(tau**2))),
        "max_abs_torque_nm": float(np.abs(tau).max()),
        "max_abs_pd_torque_nm": float(np.abs(tau_pd).max()),
        "loop_violation_max_mm": float(loop_err.max() * 1e3),
        "settings": {"integrator": integrator, "solref": list(solref), "solimp": list(solimp),
                     "solver": str(mujoco.mjtSolver(m.opt.solver)).split(".")[-1],
                     "tolerance": float(m.opt.tolerance), "iterations": int(m.opt.iterations)},
    }


def simulation_check(dev, timesteps=DEFAULT_TIMESTEPS, duration: float = 1.0, kp: float = 1.0, kd: float = 0.02,
                     integrator: str = "RK4") -> dict:
    """simulate_tracking at each time step with feed-forward + PD, and at the first step with
    the PD alone (to show what the feed-forward does)."""
    runs = [simulate_tracking(dev, dt, duration, kp, kd, True, integrator) for dt in timesteps]
    pd_only = simulate_tracking(dev, timesteps[0], duration, kp, kd, False, integrator)
    # the finest step with the coarsest step's constraint softness: what the constraints alone cost
    soft = simulate_tracking(dev, timesteps[-1], duration, kp, kd, True, integrator, solref=(2.0 * timesteps[0], 1.0))
    failures = [f"step {r['timestep_s'] * 1e3:g} ms: {key} {r[key]:.3e} > {bound}"
                for r in runs for key, bound in BOUNDS.items() if r[key] > bound]
    return {
        "motion": "7 Hz sinusoid along x(W), 4 cm total range, centred at the workspace centre; "
                  "starts on the reference (loop-consistent q, dq)",
        "control": f"ctrl = rcube inverse_dynamics at mid-step + PD on the crank angles, "
                   f"kp = {kp} N·m/rad, kd = {kd} N·m·s/rad",
        "kp": kp, "kd": kd,
        "runs": runs,
        "pd_only": pd_only,
        "constraint_softness_run": soft,
        "limits": "MuJoCo's loop constraints are soft: the solref time constant (at least 2 time steps) sets the "
                  "loop violation and most of the tracking error (at the finest step with the coarsest step's "
                  "solref the error stays at the coarse figure); then the integrator's error and the controls "
                  "held over each step",
        "bounds": BOUNDS,
        "failures": failures,
        "passed": not failures,
    }


def format_simulation(s: dict, indent: str = "") -> str:
    lines = [f"{indent}forward simulation (closed chain in MuJoCo): {s['motion']}",
             f"{indent}  {s['control']}",
             f"{indent}  step ms   tracking RMS / max rad      wrist RMS / max mm      PD share   loop violation mm"]
    for r in s["runs"] + [s["constraint_softness_run"], s["pd_only"]]:
        tag = "" if r["feedforward"] else "   (PD only, no feed-forward)"
        if r is s["constraint_softness_run"]:
            tag = f"   (solref time constant {r['settings']['solref'][0] * 1e3:g} ms)"
        lines.append(f"{indent}  {r['timestep_s'] * 1e3:7.3f}   {r['tracking_rms_rad']:.2e} / {r['tracking_max_rad']:.2e}"
                     f"      {r['wrist_rms_mm']:.2e} / {r['wrist_max_mm']:.2e}     {r['pd_share']:8.2e}   "
                     f"{r['loop_violation_max_mm']:.2e}{tag}")
    st = s["runs"][0]["settings"]
    lines.append(f"{indent}  settings: {st['integrator']}, equality solref = (2 steps, {st['solref'][1]}), "
                 f"solimp = {st['solimp']}, {st['solver']} solver, tolerance {st['tolerance']:.0e}")
    lines.append(f"{indent}  limits: {s['limits']}")
    lines.append(f"{indent}  bounds at every step: wrist max < {s['bounds']['wrist_max_mm']} mm, PD share < "
                 f"{s['bounds']['pd_share']}: {'met' if s['passed'] else 'NOT met'}")
    return "\n".join(lines)
