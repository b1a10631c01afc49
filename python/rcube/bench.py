"""`rcube bench` / `make bench`: throughput of the batched model from Python, measured in one
run, printed as ns per state and states per second."""

from __future__ import annotations

import time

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
    return results


def format_results(r: dict) -> str:
    lines = [f"rcube batched model from Python, {r['states']} states per call ({r['timing']}):"]
    for k, v in r.items():
        if isinstance(v, dict):
            lines.append(f"  {k:30s} {v['ns_per_state']:8.1f} ns/state   {v['states_per_s'] / 1e6:7.2f} M states/s")
    lines.append(f"  {'inverse_dynamics, one state':30s} {r['inverse_dynamics_single_call_us']:8.2f} µs per Python call")
    goal = 8e6
    got = r["inverse_dynamics"]["states_per_s"]
    lines.append(f"  goal: batched inverse dynamics ≥ 8 M states/s on one core: {got / 1e6:.2f} M states/s "
                 f"({'met' if got >= goal else 'NOT met'}, ratio {got / goal:.2f})")
    return "\n".join(lines)
