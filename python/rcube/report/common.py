"""Shared pieces of the report's computations: the workspace grid, sinusoidal wrist motions
mapped to joint states, refinement of a sampled peak; the progress on stderr is `rcube.progress`'s."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..device import Device
from ..progress import NullProgress, Progress  # noqa: F401  (rcube.report's Progress)

#: The force the paper applies in its quasi-static study (N).
PAPER_FORCE_N = 0.8


# -- the workspace grid --------------------------------------------------------------------
def grid_axes(dev: Device, step: float = 0.005) -> list[np.ndarray]:
    """Per axis of R, the grid coordinates over the workspace cube: both bounds included and
    the nearest whole number of steps in between (5 mm on the prototype's 173..293 mm, the
    paper's Figure 8). Same points as `rcube.summary.workspace_grid`."""
    axes = []
    for lo, hi in dev.workspace_bounds:
        n = int(round((hi - lo) / step))
        axes.append(np.linspace(lo, hi, n + 1))
    return axes


def grid(dev: Device, step: float = 0.005) -> dict:
    """The grid as axes, (N, 3) points in R ('ij' order, so values reshape to `shape`) and
    the joint angles of every point."""
    axes = grid_axes(dev, step)
    mesh = np.meshgrid(*axes, indexing="ij")
    points = np.stack([m.ravel() for m in mesh], axis=1)
    return {
        "axes": axes,
        "shape": tuple(len(a) for a in axes),
        "points": points,
        "theta": dev.inverse_kinematics(points),
    }


def slice_indices(n: int, count: int = 5) -> list[int]:
    """`count` evenly spread indices of an axis of n points, ends included."""
    return sorted({int(round(k)) for k in np.linspace(0, n - 1, count)})


def argmax_nd(a: np.ndarray) -> tuple[int, ...]:
    return tuple(int(k) for k in np.unravel_index(int(np.argmax(a)), a.shape))


# -- sinusoidal motions --------------------------------------------------------------------
def sinusoid_states(dev: Device, centers, directions, amplitude, omega: float, t) -> dict:
    """P motions x_p(t) = c_p + A_p e_p sin(ω t) of the wrist point (R frame), sampled at
    times t ((n,) shared or (P, n) per motion): joint states, each (P, n, 3).

    `centers`, `directions` are (P, 3) (e_p unit vectors in R), `amplitude` a scalar or (P,)."""
    c = np.atleast_2d(np.asarray(centers, dtype=float))
    e = np.atleast_2d(np.asarray(directions, dtype=float))
    P = c.shape[0]
    A = np.broadcast_to(np.asarray(amplitude, dtype=float), (P,))[:, None]
    t = np.asarray(t, dtype=float)
    t = np.broadcast_to(t, (P, t.shape[-1]))
    s, co = np.sin(omega * t), np.cos(omega * t)
    x = c[:, None, :] + (A * s)[..., None] * e[:, None, :]
    v = (A * omega * co)[..., None] * e[:, None, :]
    a = (-A * omega * omega * s)[..., None] * e[:, None, :]
    n = t.shape[1]
    theta = dev.inverse_kinematics(x.reshape(-1, 3))
    dtheta = dev.joint_velocity(theta, v.reshape(-1, 3))
    ddtheta = dev.joint_acceleration(theta, dtheta, a.reshape(-1, 3))
    shape = (P, n, 3)
    return {"t": t, "p": x, "v": v, "a": a, "theta": theta.reshape(shape),
            "dtheta": dtheta.reshape(shape), "ddtheta": ddtheta.reshape(shape)}


def sinusoid_torque(dev: Device, centers, directions, amplitude, omega: float, t) -> np.ndarray:
    """Inverse-dynamics torque τ (P, n, 3) of `sinusoid_states` (gravity included, F = 0)."""
    s = sinusoid_states(dev, centers, directions, amplitude, omega, t)
    P, n, _ = s["theta"].shape
    tau = dev.inverse_dynamics(s["theta"].reshape(-1, 3), s["dtheta"].reshape(-1, 3),
                               s["ddtheta"].reshape(-1, 3))
    return tau.reshape(P, n, 3)


def refine_peaks(fn: Callable[[np.ndarray], np.ndarray], t: np.ndarray, y: np.ndarray,
                 rounds: int = 3, points: int = 21) -> tuple[np.ndarray, np.ndarray]:
    """Refine the maximum of each row of a sampled smooth function.

    `y` (P, n) are samples at times `t` (n,) (uniform); `fn(tt)` evaluates the function at
    times tt (P, m). Around each row's largest sample the bracket ±dt is resampled at
    `points` points, `rounds` times, each round shrinking the bracket to ±1 new step: the
    bracket falls by (points−1)/2 per round, so the peak time is known to dt·(2/(points−1))^rounds
    and the peak value (quadratic there) far better. Returns (peak values (P,), times (P,))."""
    k = np.argmax(y, axis=1)
    best_t = t[k]
    best_y = y[np.arange(len(k)), k]
    half = np.full(len(k), t[1] - t[0])
    u = np.linspace(-1.0, 1.0, points)
    for _ in range(rounds):
        tt = best_t[:, None] + half[:, None] * u[None, :]
        yy = fn(tt)
        j = np.argmax(yy, axis=1)
        cand_y = yy[np.arange(len(j)), j]
        better = cand_y > best_y
        best_t = np.where(better, tt[np.arange(len(j)), j], best_t)
        best_y = np.where(better, cand_y, best_y)
        half = half * 2.0 / (points - 1)
    return best_y, best_t


def legs_equal(dev: Device, keys=None) -> bool:
    legs = dev.params["legs"]
    keys = keys or legs[0].keys()
    return all(np.allclose(np.asarray(legs[0][k], dtype=float), np.asarray(leg[k], dtype=float))
               for leg in legs[1:] for k in keys)


def is_prototype_section(dev: Device, section: str) -> bool:
    """Whether the device's `section` (motors, friction) has the prototype's values, which
    the prototype file marks as assumed."""
    mine, proto = dev.params.get(section), Device.prototype().params.get(section)
    if mine is None or proto is None:
        return False
    return all(np.isclose(mine[k], proto[k]) for k in proto)
