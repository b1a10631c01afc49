"""`rcube bench` / `make bench`: throughput of the batched model from Python, measured in one
run, printed as ns per state and states per second; and, side by side in the same run, what the
same closed-chain torques cost with MuJoCo (and Pinocchio, if installed): `mj_inverse` alone on
the open tree, and the whole job (loop closure + `mj_inverse` + projection τ = Gᵀ τ_tree, as in
`rcube verify`)."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from .device import Device


def _best(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run(dev: Device, n: int = 200_000, repeats: int = 7, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    th = rng.uniform(-1, 1, (n, 3)) * dev.theta_max
    dth = rng.uniform(-10, 10, (n, 3))
    ddth = rng.uniform(-1000, 1000, (n, 3))
    f = rng.uniform(-1, 1, (n, 3))
    results = {"states": n, "repeats": repeats, "timing": "best of repeats, one call per repeat"}
    cases = {
        "inverse_dynamics": lambda: dev.inverse_dynamics(th, dth, ddth),
        "inverse_dynamics_with_force": lambda: dev.inverse_dynamics(th, dth, ddth, force=f),
        "gravity_torque": lambda: dev.gravity_torque(th),
        "mass_matrix": lambda: dev.mass_matrix(th),
        "forward_dynamics": lambda: dev.forward_dynamics(th, dth, ddth * 1e-3),
        "forward_kinematics": lambda: dev.forward_kinematics(th),
    }
    for name, fn in cases.items():
        fn()  # warm up
        dt = _best(fn, repeats)
        results[name] = {"ns_per_state": dt / n * 1e9, "states_per_s": n / dt}
    one = (th[0], dth[0], ddth[0])
    dt = _best(lambda: [dev.inverse_dynamics(*one) for _ in range(2000)], repeats) / 2000
    results["inverse_dynamics_single_call_us"] = dt * 1e6
    results["kernels"] = kernels_run(lambda: dev.inverse_dynamics(th, dth, ddth), n, repeats)
    return results


def kernels_run(fn, n: int, repeats: int) -> dict:
    """Batched inverse dynamics on each copy of the four-lane kernels this CPU runs (the x86-64
    baseline's, and the AVX2 copy chosen at run time where the CPU has AVX2), in turn in this
    run; whether they gave the same bits, and the ratio."""
    from . import _native

    info = _native.kernels()
    out = {"selected": info["selected"], "compiled_for": info["compiled_for"], "ns_per_state_by_copy": {}}
    results = {}
    try:
        for name in info["available"]:
            _native.select_kernel(name)
            results[name] = fn()
            out["ns_per_state_by_copy"][name] = _best(fn, repeats) / n * 1e9
    finally:
        _native.select_kernel(info["selected"])
    first = next(iter(results.values()))
    out["bit_identical"] = all(np.array_equal(first.view(np.uint64), r.view(np.uint64)) for r in results.values())
    ns = out["ns_per_state_by_copy"]
    if "avx2" in ns:
        out["baseline / avx2"] = ns["baseline"] / ns["avx2"]
    return out


# -- side by side with MuJoCo and Pinocchio ---------------------------------------------------
MJ_GOAL = 50.0  # rcube batched must be at least this many times faster per state than mj_inverse alone


def criterion_estimate(name: str = "inverse_dynamics") -> dict | None:
    """The Rust single-state figure of the last `cargo bench` (criterion's estimates.json), if any:
    in $CARGO_TARGET_DIR (`make bench` sets it), or beside an in-place package's sources."""
    roots = [Path(os.environ["CARGO_TARGET_DIR"])] if os.environ.get("CARGO_TARGET_DIR") else []
    roots.append(Path(__file__).resolve().parents[2] / "target")
    for root in roots:
        f = root / "criterion" / name / "new" / "estimates.json"
        if f.is_file():
            try:
                est = json.loads(f.read_text())
                return {"ns_per_state": float(est["mean"]["point_estimate"]), "source": f"criterion ({name}), last cargo bench",
                        "measured_at": time.strftime("%Y-%m-%d %H:%M", time.localtime(f.stat().st_mtime))}
            except (OSError, ValueError, KeyError):
                return None
    return None


def _pinocchio_tree(mj_model):
    """The same open tree in Pinocchio, built from MuJoCo's compiled model (device frame: no
    fixed bodies); returns (model, index map MuJoCo dof → Pinocchio v index)."""
    import pinocchio as pin

    m = mj_model
    model = pin.Model()
    g = np.array(m.opt.gravity)
    model.gravity = pin.Motion(g, np.zeros(3))
    joint_of_body = {0: 0}
    vidx = np.zeros(m.nv, dtype=int)
    names = []
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        quat = np.array(m.body_quat[b])
        placement = pin.SE3(pin.Quaternion(quat[0], quat[1], quat[2], quat[3]).toRotationMatrix(), np.array(m.body_pos[b]))
        jid = joint_of_body[parent]
        for k in range(m.body_jntnum[b]):
            j = m.body_jntadr[b] + k
            axis = np.array(m.jnt_axis[j])
            if m.jnt_type[j] == 3:  # hinge
                jm = pin.JointModelRevoluteUnaligned(axis)
            elif m.jnt_type[j] == 2:  # slide
                jm = pin.JointModelPrismaticUnaligned(axis)
            else:
                raise ValueError("only hinge and slide joints")
            name = m.joint(j).name
            jid = model.addJoint(jid, jm, placement if k == 0 else pin.SE3.Identity(), name)
            names.append(name)
            vidx[m.jnt_dofadr[j]] = model.joints[jid].idx_v
        iq = np.array(m.body_iquat[b])
        r = pin.Quaternion(iq[0], iq[1], iq[2], iq[3]).toRotationMatrix()
        inertia = pin.Inertia(float(m.body_mass[b]), np.array(m.body_ipos[b]), r @ np.diag(m.body_inertia[b]) @ r.T)
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        joint_of_body[b] = jid
    return model, vidx


def mujoco_run(dev: Device, n: int = 20_000, repeats: int = 3, seed: int = 0) -> dict:
    """ns per state of MuJoCo's mj_inverse alone on the open tree (Python loop, the call only),
    of MuJoCo's whole closed-chain torque (closure in numpy, batched + per state set q, q̇, q̈,
    mj_inverse, read τ_tree + projection τ = Gᵀ τ_tree), and of Pinocchio's rnea + projection
    if `pinocchio` (PyPI: pin) is installed; each checked against rcube's torques."""
    try:
        import mujoco
    except ImportError:
        return {"installed": False}
    from .mujoco.verify import OpenTree, random_states

    tree = OpenTree(dev)
    m, d = tree.model, tree.data
    th, dth, ddth = random_states(tree.closure, n, seed)
    tau_rc = dev.inverse_dynamics(th, dth, ddth)
    q, dq, ddq, _ = tree.tree_state(th[:1], dth[:1], ddth[:1])
    d.qpos[:], d.qvel[:], d.qacc[:] = q[0], dq[0], ddq[0]
    inv = mujoco.mj_inverse

    def alone():
        for _ in range(n):
            inv(m, d)

    qs, dqs, ddqs, _ = tree.tree_state(th, dth, ddth)

    def with_state():
        for k in range(n):
            d.qpos[:] = qs[k]
            d.qvel[:] = dqs[k]
            d.qacc[:] = ddqs[k]
            inv(m, d)

    def closed_chain():
        q, dq, ddq, cs = tree.tree_state(th, dth, ddth)
        out = np.empty((n, m.nv))
        for k in range(n):
            d.qpos[:] = q[k]
            d.qvel[:] = dq[k]
            d.qacc[:] = ddq[k]
            inv(m, d)
            out[k] = d.qfrc_inverse
        return np.einsum("nqj,nq->nj", cs.G, out[:, tree.vadr])

    tau_mj = closed_chain()
    res = {
        "installed": True,
        "version": mujoco.__version__,
        "states": n,
        "mj_inverse_alone": {"ns_per_state": _best(alone, repeats) / n * 1e9,
                             "what": "mj_inverse on the 18-joint open tree, called in a Python loop (state fixed)"},
        "mj_inverse_with_state": {"ns_per_state": _best(with_state, repeats) / n * 1e9,
                                  "what": "the same with q, dq, ddq set per state"},
        "closed_chain": {"ns_per_state": _best(closed_chain, repeats) / n * 1e9,
                         "what": "numpy loop closure (batched) + per state: set q, dq, ddq, mj_inverse, "
                                 "read tau_tree; projection tau = G^T tau_tree (batched)",
                         "max_abs_diff_from_rcube_nm": float(np.abs(tau_mj - tau_rc).max())},
    }
    try:
        import pinocchio as pin
    except ImportError:
        res["pinocchio"] = {"installed": False}
        return res
    pmodel, vidx = _pinocchio_tree(m)
    pdata = pmodel.createData()
    arm = np.array(m.dof_armature)

    def pin_chain():
        q, dq, ddq, cs = tree.tree_state(th, dth, ddth)
        qp, vp, ap = (np.zeros((n, pmodel.nv)) for _ in range(3))
        qp[:, vidx], vp[:, vidx], ap[:, vidx] = q, dq, ddq
        out = np.empty((n, pmodel.nv))
        rnea = pin.rnea
        for k in range(n):
            out[k] = rnea(pmodel, pdata, qp[k], vp[k], ap[k])
        tau_tree = out[:, vidx] + arm * ddq  # rotor armature, as MuJoCo adds it
        return np.einsum("nqj,nq->nj", cs.G, tau_tree[:, tree.vadr])

    tau_pin = pin_chain()
    qp0, vp0, ap0 = (np.zeros(pmodel.nv) for _ in range(3))
    qp0[vidx], vp0[vidx], ap0[vidx] = q[0], dq[0], ddq[0]

    def pin_alone():
        for _ in range(n):
            pin.rnea(pmodel, pdata, qp0, vp0, ap0)

    res["pinocchio"] = {"installed": True, "version": pin.__version__,
                        "rnea_alone": {"ns_per_state": _best(pin_alone, repeats) / n * 1e9,
                                       "what": "pinocchio.rnea on the open tree, Python loop (state fixed)"},
                        "closed_chain": {"ns_per_state": _best(pin_chain, repeats) / n * 1e9,
                                         "what": "same closure, pinocchio.rnea per state in a Python loop, projection",
                                         "max_abs_diff_from_rcube_nm": float(np.abs(tau_pin - tau_rc).max())}}
    return res


def side_by_side(dev: Device, r: dict, mj: dict) -> dict:
    """Ratios of the figures (how many times faster rcube is)."""
    batched = r["inverse_dynamics"]["ns_per_state"]
    rust = criterion_estimate()
    out = {
        "rcube_batched_ns": batched,
        "rcube_single_state_python_call_ns": r["inverse_dynamics_single_call_us"] * 1e3,
        "rcube_single_state_rust": rust,
        "mujoco": mj,
    }
    if mj.get("installed"):
        alone = mj["mj_inverse_alone"]["ns_per_state"]
        closed = mj["closed_chain"]["ns_per_state"]
        ratios = {"mj_inverse_alone / rcube_batched": alone / batched,
                  "mujoco_closed_chain / rcube_batched": closed / batched}
        if rust:
            ratios["mj_inverse_alone / rcube_rust_single"] = alone / rust["ns_per_state"]
            ratios["mujoco_closed_chain / rcube_rust_single"] = closed / rust["ns_per_state"]
        pin_ = mj.get("pinocchio", {})
        if pin_.get("installed"):
            ratios["pinocchio_rnea_alone / rcube_batched"] = pin_["rnea_alone"]["ns_per_state"] / batched
            ratios["pinocchio_closed_chain / rcube_batched"] = pin_["closed_chain"]["ns_per_state"] / batched
        out["ratios"] = ratios
        out["goal"] = {"what": f"rcube batched >= {MJ_GOAL:g}x faster per state than mj_inverse alone",
                       "ratio": alone / batched, "met": alone / batched >= MJ_GOAL}
    return out


def format_results(r: dict) -> str:
    lines = [f"rcube batched model from Python, {r['states']} states per call ({r['timing']}):"]
    for k, v in r.items():
        if isinstance(v, dict) and "ns_per_state" in v:
            lines.append(f"  {k:30s} {v['ns_per_state']:8.1f} ns/state   {v['states_per_s'] / 1e6:7.2f} M states/s")
    lines.append(f"  {'inverse_dynamics, one state':30s} {r['inverse_dynamics_single_call_us']:8.2f} µs per Python call")
    goal = 8e6
    got = r["inverse_dynamics"]["states_per_s"]
    lines.append(f"  goal: batched inverse dynamics ≥ 8 M states/s on one core: {got / 1e6:.2f} M states/s "
                 f"({'met' if got >= goal else 'NOT met'}, ratio {got / goal:.2f})")
    k = r["kernels"]
    ns = k["ns_per_state_by_copy"]
    row = "   ".join(f"{name} {v:.1f}" for name, v in ns.items())
    ratio = f", baseline / avx2 {k['baseline / avx2']:.2f}x" if "baseline / avx2" in k else " (no AVX2 on this CPU)"
    lines.append(f"  batched inverse_dynamics per kernel copy (ns/state): {row}{ratio}; "
                 f"bit-identical: {k['bit_identical']}; used by default: {k['selected']}")
    if "side_by_side" in r:
        lines.append(format_side_by_side(r["side_by_side"]))
    return "\n".join(lines)


def format_side_by_side(s: dict) -> str:
    mj = s["mujoco"]
    lines = ["", "closed-chain inverse dynamics, side by side (ns per state, one run):"]
    lines.append(f"  {'rcube batched (one inverse_dynamics call)':52s} {s['rcube_batched_ns']:10.1f}")
    rust = s["rcube_single_state_rust"]
    if rust:
        lines.append(f"  {'rcube single state, Rust (criterion, cargo bench)':52s} {rust['ns_per_state']:10.1f}"
                     f"   (from the last make bench, {rust['measured_at']})")
    else:
        lines.append(f"  {'rcube single state, Rust':52s} {'-':>10s}   (no criterion figure: run make bench)")
    lines.append(f"  {'rcube single state, one Python call':52s} {s['rcube_single_state_python_call_ns']:10.1f}")
    if not mj.get("installed"):
        lines.append("  MuJoCo: not installed")
        return "\n".join(lines)
    lines.append(f"  {'MuJoCo ' + mj['version'] + ' mj_inverse alone (open tree, Python loop)':52s} "
                 f"{mj['mj_inverse_alone']['ns_per_state']:10.1f}")
    lines.append(f"  {'MuJoCo mj_inverse, setting q, dq, ddq per state':52s} {mj['mj_inverse_with_state']['ns_per_state']:10.1f}")
    lines.append(f"  {'MuJoCo closed chain (closure + mj_inverse + projection)':52s} {mj['closed_chain']['ns_per_state']:10.1f}"
                 f"   (max |tau - rcube| {mj['closed_chain']['max_abs_diff_from_rcube_nm']:.1e} N·m)")
    pin_ = mj["pinocchio"]
    if pin_.get("installed"):
        lines.append(f"  {'Pinocchio ' + pin_['version'] + ' rnea alone (open tree, Python loop)':52s} "
                     f"{pin_['rnea_alone']['ns_per_state']:10.1f}")
        lines.append(f"  {'Pinocchio ' + pin_['version'] + ' rnea + projection (Python loop)':52s} "
                     f"{pin_['closed_chain']['ns_per_state']:10.1f}"
                     f"   (max |tau - rcube| {pin_['closed_chain']['max_abs_diff_from_rcube_nm']:.1e} N·m)")
    else:
        lines.append(f"  {'Pinocchio (pin)':52s} {'-':>10s}   not installed")
    lines.append("  ratios (how many times faster rcube is):")
    for k, v in s["ratios"].items():
        lines.append(f"    {k:48s} {v:8.1f}x")
    g = s["goal"]
    lines.append(f"  goal: {g['what']}: {g['ratio']:.1f}x ({'met' if g['met'] else 'NOT met'})")
    return "\n".join(lines)
