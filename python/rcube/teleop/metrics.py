"""The teleoperation summary's figures from a run's samples (the lockstep harness's, or those
`rcube teleop` recorded from both sides), and the stability criterion.

`stable` holds when
- both ports' observed energy stays at or above −`ENERGY_EPS` (the link has not generated more
  than that), and
- after the first `SETTLE_S`, the force on the hand has no sustained oscillation: its part above
  `HIGH_HZ`, in windows of `WINDOW_S`, has a median RMS below `OSCILLATION_N`. (The median of the
  windows, not the RMS of the whole: a contact's impact and release ring for a window or two and
  then decay, while a limit cycle fills every window.)

The second is needed because an unstable coupling under the force limit and the velocity latch
saturates into a bounded limit cycle: its energy stays bounded, and only the oscillation tells
it from a stable contact.
"""

from __future__ import annotations

import math

import numpy as np

# 10 mJ: the energy of the force limit (4 N) over 2.5 mm, small beside a push's (about 50 mJ).
ENERGY_EPS = 0.01
# The oscillation threshold (N RMS above HIGH_HZ), 5 % of the prototype's 4 N force limit.
OSCILLATION_N = 0.2
HIGH_HZ = 5.0
SETTLE_S = 1.0
WINDOW_S = 0.5
# Free motion: the probe out of contact for this long around the sample (s).
FREE_MARGIN_S = 0.05
# The force on the hand counts as gone below this (N).
ZERO_FORCE_N = 0.01


def high_rms(t: np.ndarray, f: np.ndarray, above_hz: float = HIGH_HZ) -> float:
    """The RMS of the norm of the part of `f` (n, 3), sampled at the times `t`, above `above_hz`
    (an ideal high-pass: the spectrum's bins above it, each axis, by Parseval)."""
    if len(t) < 8:
        return 0.0
    dt = float(np.median(np.diff(t)))
    x = f - f.mean(axis=0)
    spec = np.fft.rfft(x, axis=0)
    freq = np.fft.rfftfreq(len(x), dt)
    spec[freq <= above_hz] = 0.0
    high = np.fft.irfft(spec, n=len(x), axis=0)
    return float(np.sqrt(np.mean(np.sum(high * high, axis=1))))


def sustained_rms(t: np.ndarray, f: np.ndarray, above_hz: float = HIGH_HZ, window: float = WINDOW_S) -> float:
    """The median over windows of `window` s of the RMS of the norm of `f`'s part above `above_hz`."""
    if len(t) < 8:
        return 0.0
    dt = float(np.median(np.diff(t)))
    x = f - f.mean(axis=0)
    spec = np.fft.rfft(x, axis=0)
    spec[np.fft.rfftfreq(len(x), dt) <= above_hz] = 0.0
    high = np.fft.irfft(spec, n=len(x), axis=0)
    n = max(1, int(round(window / dt)))
    w = [np.sqrt(np.mean(np.sum(high[i:i + n] ** 2, axis=1))) for i in range(0, len(high) - n + 1, n)]
    return float(np.median(w)) if w else float(np.sqrt(np.mean(np.sum(high ** 2, axis=1))))


def _dilate(mask: np.ndarray, n: int) -> np.ndarray:
    if n <= 0 or not mask.any():
        return mask
    k = np.ones(2 * n + 1)
    return np.convolve(mask.astype(float), k, mode="same") > 0


def stability(t: np.ndarray, f: np.ndarray, observed_master: np.ndarray, observed_slave: np.ndarray) -> dict:
    """The criterion on the force on the hand `f` (n, 3) at the times `t` and each port's observed
    energy: `stable`, the oscillation's RMS and each port's least observed energy."""
    settled = t >= t[0] + SETTLE_S
    osc = sustained_rms(t[settled], f[settled]) if settled.sum() > 8 else 0.0
    min_obs = {side: float(np.min(o)) if len(o) else 0.0 for side, o in (("master", observed_master), ("slave", observed_slave))}
    return {
        "stable": bool(min(min_obs.values()) >= -ENERGY_EPS and osc < OSCILLATION_N),
        "oscillation_rms_n": osc,
        "energy_observed_min_j": min_obs,
        "criterion": {"energy_eps_j": ENERGY_EPS, "oscillation_threshold_n": OSCILLATION_N, "above_hz": HIGH_HZ,
                      "after_s": SETTLE_S, "window_s": WINDOW_S},
    }


def summarise(s: dict, until: float | None = None) -> dict:
    """The summary from the samples `s` (numpy arrays on one time base): `t`, `force_hand` (n, 3,
    N on the hand), `contact` (n, 3), `in_contact` (n,), `target` and `probe` (n, 3, slave m),
    `observed_master` / `observed_slave`, `energy_in`/`dissipated` of each port (J). Stability
    is judged up to `until` (s), the slave's last message: the watchdog's ramp after it is not
    the link's."""
    t = s["t"]
    f = s["force_hand"]
    alive = t <= (t[-1] if until is None else until)
    st = stability(t[alive], f[alive], s["observed_master"][alive], s["observed_slave"][alive])
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1e-3
    touching = _dilate(np.asarray(s["in_contact"], bool), int(round(FREE_MARGIN_S / dt)))
    err = np.linalg.norm(s["target"] - s["probe"], axis=1)
    free = ~touching
    c = np.linalg.norm(s["contact"], axis=1)
    fn = np.linalg.norm(f, axis=1)
    out = {
        "max_contact_force_n": float(c.max()) if len(c) else 0.0,
        "max_force_on_hand_n": float(fn.max()) if len(fn) else 0.0,
        "tracking_error_rms_mm": float(np.sqrt(np.mean(err[free] ** 2)) * 1e3) if free.any() else None,
        "free_motion_force_rms_n": float(np.sqrt(np.mean(fn[free] ** 2))) if free.any() else None,
        "energy_observed_j": {"master": float(s["observed_master"][-1]), "slave": float(s["observed_slave"][-1])},
        "energy_observed_min_j": st["energy_observed_min_j"],
        "energy_dissipated_j": {"master": float(s["dissipated_master"][-1]), "slave": float(s["dissipated_slave"][-1])},
        "energy_in_j": {"master": float(s["energy_in_master"][-1]), "slave": float(s["energy_in_slave"][-1])},
        "oscillation_rms_n": st["oscillation_rms_n"],
        "stable": st["stable"],
        "criterion": st["criterion"],
    }
    return out


def force_zero_after(t: np.ndarray, f: np.ndarray, last_msg: float | None) -> float | None:
    """From the slave's last message (s) to the first sample after it with the force on the hand
    below `ZERO_FORCE_N` and staying there (ms); None without a drop."""
    if last_msg is None or not math.isfinite(last_msg):
        return None
    n = np.linalg.norm(f, axis=1)
    after = t > last_msg
    idx = np.nonzero(after)[0]
    if len(idx) == 0:
        return None
    below = n[idx] < ZERO_FORCE_N
    # The first index from which it stays below.
    above = np.nonzero(~below)[0]
    k = 0 if len(above) == 0 else above[-1] + 1
    if k >= len(idx):
        return None
    return float((t[idx[k]] - last_msg) * 1e3)


def perceived_stiffness(x: np.ndarray, f: np.ndarray, mask: np.ndarray, axis: int = 2) -> float | None:
    """The stiffness (N/m) of a least-squares line of force against position along `axis` over the
    samples in `mask`: what a press feels like, without the offset where contact starts."""
    if mask.sum() < 10:
        return None
    xs, fs = x[mask, axis], f[mask, axis]
    if np.ptp(xs) < 1e-4:
        return None
    slope = np.polyfit(xs, fs, 1)[0]
    return float(abs(slope))
