"""The measured Z-width (`rcube zwidth`): for each virtual damping B and servo rate, the largest
wall stiffness K the twin renders stably, bisected on a log scale (the trial and its criterion
are the runtime's, `rcube_runtime::zwidth`; docs/RUNTIME.md, "The measured Z-width"), every
(B, rate) on its own core. Beside it the analytic bound K < 2 (b − |B| g)/T of the passivity
check. The map is cached per device file, keyed by the file's content and the estimator."""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from . import _native
from .device import Device
from .progress import Progress

#: The criterion's constants (wall, press, bounds), from the runtime.
CRITERION: dict = dict(_native.ZWIDTH)
#: The report's resolution: the rates (Hz) and the virtual dampings (N·s/m).
RATES = (1000.0, 2000.0, 5000.0, 10_000.0)
DAMPINGS = (0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0)
#: Bump when the trial or the criterion changes: older caches are then not used.
VERSION = 1


def cache_dir() -> Path:
    """$RCUBE_CACHE_DIR, else $XDG_CACHE_HOME/rcube, else ~/.cache/rcube."""
    if os.environ.get("RCUBE_CACHE_DIR"):
        return Path(os.environ["RCUBE_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "rcube"


def _key(device: Device, velocity, rates, dampings) -> str:
    text = json.dumps({"device": device.to_toml(), "velocity": velocity, "rates": list(rates), "dampings": list(dampings),
                       "criterion": CRITERION, "version": VERSION}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def cache_path(device: Device, velocity=None, rates=RATES, dampings=DAMPINGS) -> Path:
    return cache_dir() / "zwidth" / f"{_key(device, velocity, rates, dampings)}.json"


def cached(device: Device, velocity=None, rates=RATES, dampings=DAMPINGS) -> dict | None:
    """The cached map for this device file's content (and estimator, grid), or None. A cache file
    that does not parse is ignored (it is recomputed and rewritten)."""
    p = cache_path(device, velocity, rates, dampings)
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return None


def analytic(device: Device, rate: float, damping: float, velocity=None) -> float | None:
    """K_max = 2 (b − |B| g)/T of the passivity check (N/m, not below 0); None without [friction]."""
    info = _native.passivity_bound(device._n, json.dumps(_changes(velocity)), float(rate), float(damping))
    return info


def _changes(velocity) -> dict:
    from .velocity import parse

    return {"servo": {"velocity": parse(velocity)}} if velocity is not None else {}


def sweep(device: Device | None = None, velocity=None, rates=RATES, dampings=DAMPINGS, workers: int | None = None,
          progress: bool | None = None, cache: bool = True) -> dict:
    """The map: for each rate and damping the largest stable K (N/m) with its trials, the analytic
    bound beside it, and where the safety layer's limits acted. Written to the cache (unless
    cache=False); `workers` threads (default: every core) each bisect one (B, rate)."""
    dev = device or Device.prototype()
    rates, dampings = tuple(float(r) for r in rates), tuple(float(b) for b in dampings)
    for r in rates:
        if not (r > 0 and r == r and r != float("inf")):
            raise ValueError(f"zwidth: rate {r} Hz must be a positive number")
    for b in dampings:
        if not (b >= 0 and b != float("inf")):
            raise ValueError(f"zwidth: damping {b} N·s/m must be finite and not negative")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"zwidth: workers {workers!r} must be a whole number, at least 1")
    changes = json.dumps(_changes(velocity))
    jobs = [(r, b) for r in rates for b in dampings]
    bar = Progress(len(jobs), name="rcube zwidth", enabled=sys.stderr.isatty() if progress is None else bool(progress))
    t0 = time.perf_counter()

    def one(job):
        r, b = job
        bound, trials = _native.zwidth_bisect(dev._n, changes, r, b)
        bar.step(f"{r:g} Hz, B = {b:g} N·s/m")
        return job, bound, trials

    with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        results = list(pool.map(one, jobs))
    seconds = time.perf_counter() - t0
    bar.finish()
    curves = []
    for (r, b), bound, trials in results:
        curves.append({
            "rate_hz": r, "damping_n_s_per_m": b, "k_max_n_per_m": bound,
            "k_analytic_n_per_m": analytic(dev, r, b, velocity),
            # The limits acted in a trial at or below the bound (they then shaped what was rendered).
            "saturated": any(t["saturated"] for t in trials if t["stiffness"] <= bound),
            "trials": trials,
        })
    out = {"device": dev.name, "key": _key(dev, velocity, rates, dampings), "velocity": velocity,
           "rates_hz": list(rates), "dampings_n_s_per_m": list(dampings), "criterion": CRITERION,
           "seconds": seconds, "workers": workers or os.cpu_count() or 1, "curves": curves}
    if cache:
        p = cache_path(dev, velocity, rates, dampings)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(".tmp")
        tmp.write_text(json.dumps(out))
        tmp.replace(p)
        out["cache"] = str(p)
    return out


def bound_at(zmap: dict, rate: float, damping: float = 0.0) -> float | None:
    """The measured largest stable K (N/m) at a rate and damping of the map; None if not on its grid."""
    for c in zmap["curves"]:
        if c["rate_hz"] == rate and c["damping_n_s_per_m"] == damping:
            return c["k_max_n_per_m"]
    return None


def measured(device: Device, rate: float, velocity=None) -> dict | None:
    """The cached map's curve at `rate` (for the estimator `velocity`, the default grid) as a
    session's `zwidth` setting, {"rate_hz", "points": [[B, K_max], ...]}: the passivity check then
    reports it beside its own bound. None when nothing is cached, or the rate is not on its grid."""
    z = cached(device, velocity)
    try:
        # (No stable K in the bisected range is a bound of 0 N/m: below the range's least.)
        points = [[float(c["damping_n_s_per_m"]), float(c["k_max_n_per_m"] or 0.0)] for c in z["curves"]
                  if c["rate_hz"] == float(rate)]
    except (TypeError, KeyError, ValueError):
        return None      # nothing cached, or a cache not of this shape: as if not measured
    return {"rate_hz": float(rate), "points": points} if points else None

