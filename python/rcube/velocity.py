"""The joint velocity estimators (docs/RUNTIME.md, "Velocity estimation"): their specs, the
estimate over recorded or synthetic angles, and the comparison that chose the default: noise at
rest and in motion, lag at 10 and 50 Hz, the spring push's force ripple and the cost per sample.

A spec is a method name with optional parameters, "tracker" or "tracker:bandwidth_hz=120", or a
dict {"method": "tracker", "bandwidth_hz": 120}; `METHODS` lists each method's parameters with
their defaults (the runtime's)."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import _native
from .device import Device

#: {method: {parameter: default}}, from the runtime.
METHODS: dict[str, dict[str, float]] = {m: dict(p) for m, p in _native.VELOCITY.items()}
#: The test motions of the lag (amplitude at the handle (m), frequency (Hz)).
LAG_MOTIONS = ((0.002, 10.0), (0.0002, 50.0))
#: The centred moving average whose residue is the "high-frequency part" (s), as in the
#: summary's force_ripple_rms_n, and the speed above which the handle counts as moving (m/s).
WINDOW_S = 5e-3
MIN_SPEED = 5e-3


def parse(spec) -> dict:
    """A spec as the session schema's `servo.velocity` object. A spec that is not written as one
    is a ValueError; one the runtime's schema refuses (a method or parameter it does not have, a
    value out of range) is its `SettingError` on `servo.velocity`."""
    if isinstance(spec, Mapping):
        d = dict(spec)
        method = d.pop("method", None)
        items = list(d.items())
    elif isinstance(spec, str) and spec:
        method, _, rest = spec.partition(":")
        items = []
        for part in filter(None, rest.split(",")):
            k, eq, v = part.partition("=")
            if not eq:
                raise ValueError(f"velocity {spec!r}: {part!r} is not key=value")
            items.append((k.strip(), v))
    else:
        raise ValueError(f"velocity must be a method name, NAME:key=value,... or a dict, got {spec!r}")
    out: dict = {"method": method}
    for k, v in items:
        try:
            out[k] = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"velocity {method}: {k} = {v!r} is not a number") from None
    from .schema import check

    check(Device.prototype(), {"servo": {"velocity": out}})
    return out


def label(spec: Mapping) -> str:
    """`method:key=value,...`, every parameter shown (defaults filled in)."""
    p = {**METHODS[spec["method"]], **{k: v for k, v in spec.items() if k != "method"}}
    return spec["method"] + ":" + ",".join(f"{k}={v:g}" for k, v in p.items())


def quantum(device: Device) -> float:
    """The encoder's count (rad): 2π over the device file's counts per turn."""
    return 2 * np.pi / (device.params["encoder_counts_per_turn"] or 20_000)


def estimate(spec, theta, t, rate: float = 10_000.0, quantum_rad: float = 2 * np.pi / 20_000) -> np.ndarray:
    """The estimate (N, 3) (rad/s) over angles (N, 3) (rad) at times (N,) (s), run as the loop runs it."""
    th = np.ascontiguousarray(theta, dtype=np.float64)
    tt = np.ascontiguousarray(t, dtype=np.float64)
    return _native.estimate_velocity(json.dumps(parse(spec)), th, tt, float(rate), float(quantum_rad))


def high_frequency(x: np.ndarray, rate: float) -> np.ndarray:
    """x minus its centred moving average over WINDOW_S (the first and last half-windows: NaN)."""
    half = max(1, int(round(0.5 * WINDOW_S * rate)))
    w = 2 * half + 1
    x = np.asarray(x, dtype=np.float64)
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    mean = (c[w:] - c[:-w]) / w
    out = np.full_like(x, np.nan)
    out[half:len(x) - half] = x[half:len(x) - half] - mean
    return out


def lag(spec, amplitude: float, freq: float, rate: float = 10_000.0, device: Device | None = None) -> dict:
    """Phase (degrees, negative: lagging) and gain of the estimate on a sine of `amplitude` (m at
    the handle, through the crank l1 at θ = 0) and `freq` (Hz), through the encoder's quantiser,
    over 0.6 s after a 0.2 s settling."""
    dev = device or Device.prototype()
    q = quantum(dev)
    l1 = dev.params["legs"][0]["l1"]
    t = np.arange(int(0.8 * rate)) / rate
    w = 2 * np.pi * freq
    true = amplitude / l1 * np.sin(w * t) + 0.37 * q      # off a count edge
    theta = np.repeat((np.round(true / q) * q)[:, None], 3, axis=1)
    v = estimate(spec, theta, t, rate, q)[:, 0]
    m = t >= 0.2
    c, s = np.sum(v[m] * np.cos(w * t[m])), np.sum(v[m] * np.sin(w * t[m]))
    amp = 2 * np.hypot(c, s) / m.sum()
    return {"phase_deg": float(np.degrees(np.arctan2(-s, c))), "gain": float(amp / (amplitude / l1 * w))}


def cost_ns(spec, samples: int = 200_000, rate: float = 10_000.0) -> float:
    """Time per sample of the estimator (ns), three joints, from one pass over a slow ramp (a
    benchmark figure: measured, never asserted)."""
    t = np.arange(samples) / rate
    q = 2 * np.pi / 20_000
    theta = np.repeat((np.round(0.3 * t / q) * q)[:, None], 3, axis=1)
    t0 = time.perf_counter()
    estimate(spec, theta, t, rate, q)
    return (time.perf_counter() - t0) / samples * 1e9


def rest_noise(spec, rate: float = 10_000.0, device: Device | None = None) -> float:
    """The speed read (RMS, mm/s at the handle through l1) from a handle at rest on a count's edge:
    it trembles by 0.3 counts at 1 Hz across the edge (a true speed below 0.04 mm/s), so the
    encoder toggles between two counts twice a second, on every joint, for 2 s."""
    dev = device or Device.prototype()
    q = quantum(dev)
    l1 = dev.params["legs"][0]["l1"]
    t = np.arange(int(2.0 * rate)) / rate
    true = (100.5 + 0.3 * np.sin(2 * np.pi * t)) * q
    theta = np.repeat((np.round(true / q) * q)[:, None], 3, axis=1)
    v = estimate(spec, theta, t, rate, q)[t >= 0.5] * l1
    return float(np.sqrt(np.mean(np.sum(v ** 2, axis=1))) * 1e3)


def session_figures(spec, device: Device | None = None, duration: float = 10.0) -> dict:
    """On the twin, stepped: the spring push's force ripple (the summary's force_ripple_rms_n) and
    the high-frequency part of the estimated handle velocity while it moves; and `rest_noise`."""
    from .session import Session

    dev = device or Device.prototype()
    push = Session(dev, scene="spring", hand="push", duration=duration, velocity=spec, keep_telemetry=True)
    summary = push.run(realtime=False)
    v = push.velocity_w
    hf = high_frequency(v, push.config["rate"])
    moving = np.linalg.norm(v, axis=1) > MIN_SPEED
    ok = moving & np.isfinite(hf[:, 0])
    return {
        "force_ripple_rms_n": summary["force_ripple_rms_n"],
        "motion_noise_mm_s": float(np.sqrt(np.mean(np.sum(hf[ok] ** 2, axis=1))) * 1e3),
        "rest_noise_mm_s": rest_noise(spec, push.config["rate"], dev),
        "max_force_n": summary["max_force_n"],
    }


def candidates() -> list[dict]:
    """The estimators compared: each method at its default, and the FOAW, the tracker and Levant's
    at a second setting (a shorter window, a lower bandwidth, a smaller L)."""
    return [parse(s) for s in ("filtered", "foaw", "foaw:window_ms=2", "tracker", "tracker:bandwidth_hz=100",
                               "levant", "levant:lipschitz_rad_s2=500")]


def compare(device: Device | None = None, specs=None, duration: float = 10.0, cost: bool = True) -> list[dict]:
    """Every candidate's figures: lag at each `LAG_MOTIONS`, `session_figures`, and the cost per
    sample (when `cost`). The first row is the filtered difference, the one to improve on."""
    dev = device or Device.prototype()
    specs = [parse(spec) for spec in specs or candidates()]

    def one(spec):
        row = {"velocity": label(spec), "spec": spec}
        for amp, f in LAG_MOTIONS:
            r = lag(spec, amp, f, device=dev)
            row[f"phase_{f:g}hz_deg"] = r["phase_deg"]
            row[f"gain_{f:g}hz"] = r["gain"]
        row.update(session_figures(spec, dev, duration))
        return row

    # The twin's sessions and the estimators run in the runtime with the GIL released: one
    # candidate per core (the cost, a timing, is measured afterwards, one at a time).
    with ThreadPoolExecutor(max_workers=max(1, min(len(specs), _cores()))) as pool:
        rows = list(pool.map(one, specs))
    if cost:
        for row in rows:
            row["cost_ns"] = cost_ns(row["spec"])
    return rows


def _cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def recorded(path, specs=None, device: Device | None = None) -> list[dict]:
    """Each estimator over a recording's angles: the high-frequency part of its handle speed over
    the ticks the handle moved (mm/s), and its lag (ms) against a zero-phase reference (the central
    difference smoothed by the centred 5 ms mean: non-causal, so it lags by nothing)."""
    from .session import read_recording

    dev = device or Device.prototype()
    rec = read_recording(path)
    tel = rec.telemetry
    # The sensor's own time, as the loop's estimator saw it.
    t, theta = np.asarray(tel["time"], dtype=np.float64), np.asarray(tel["theta"], dtype=np.float64)
    if len(t) < 200:
        raise ValueError(f"{path}: {len(t)} ticks: too short to compare estimators (at least 200)")
    rate = float(rec.config["rate"])
    q = quantum(dev)
    l1cos = np.array([leg["l1"] for leg in dev.params["legs"]]) * np.cos(theta)
    ref = high_frequency(np.gradient(theta, t, axis=0), rate)
    ref = np.gradient(theta, t, axis=0) - ref                # the centred mean itself
    rows = []
    for spec in specs or candidates():
        spec = parse(spec)
        v = estimate(spec, theta, t, rate, q)
        hf = high_frequency(v * l1cos, rate)
        moving = np.linalg.norm(ref * l1cos, axis=1) > MIN_SPEED
        ok = moving & np.isfinite(hf[:, 0]) & np.isfinite(ref[:, 0])
        lags = np.arange(0, int(0.005 * rate) + 1)
        a = ref[ok]
        err = [np.mean((np.roll(v, -k, axis=0)[ok] - a) ** 2) for k in lags] if ok.any() else [np.nan]
        rows.append({
            "velocity": label(spec),
            "motion_noise_mm_s": float(np.sqrt(np.mean(np.sum(hf[ok] ** 2, axis=1))) * 1e3) if ok.any() else None,
            "lag_ms": float(lags[int(np.nanargmin(err))] / rate * 1e3) if ok.any() else None,
            "ticks_moving": int(ok.sum()),
        })
    return rows
