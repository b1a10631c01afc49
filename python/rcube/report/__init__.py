"""The analysis report (`rcube report`): the paper's sizing computations reproduced beside its
numbers, and the design analyses it lacks.

`compute(dev)` runs every computation (pure functions of the device, no plotting) and returns
per section {"results": JSON-ready values, "data": arrays for the figures};
`results_json(...)` assembles results.json; `write(dev, out_dir)` writes the whole report."""

from __future__ import annotations

import time

import numpy as np

from ..device import Device
from . import balancing, capability, dynamics, paper, sizing, statics, stiffness, transparency, workspace, worst_case
from .common import NullProgress, Progress, grid

SECTIONS = ("workspace", "statics", "dynamics", "worst_case", "sensitivity", "sizing", "transparency",
            "capability", "balancing", "stiffness")


def compute(dev: Device, progress: Progress | None = None, step: float = 0.005,
            sensitivity: bool = True) -> dict:
    """Every computation of the report for one device. Returns {section: {"results", "data"}}
    and "timing" (seconds per section and in total, "compute_s")."""
    progress = progress or NullProgress()
    out, timing = {}, {}
    t0 = time.perf_counter()

    def run(name, fn):
        t = time.perf_counter()
        out[name] = fn()
        timing[name] = time.perf_counter() - t
        progress.step(name, stage="computing")

    run("grid", lambda: grid(dev, step))
    g = out["grid"]
    run("workspace", lambda: workspace.analyse(dev, g))
    run("statics", lambda: statics.analyse(dev, g))
    run("dynamics", lambda: dynamics.analyse(dev))
    run("worst_case", lambda: worst_case.analyse(dev, fig9=out["dynamics"]["data"]))
    if sensitivity:
        run("sensitivity", lambda: {"results": worst_case.geometry_sensitivity(dev), "data": None})
    else:
        out["sensitivity"] = {"results": {"available": False, "note": "not computed"}, "data": None}
    run("sizing", lambda: sizing.analyse(dev, out["worst_case"]["results"]["worst_case"],
                                         out["statics"]["results"]["gravity_max_torque_nm"],
                                         out["dynamics"]["results"]["fig9_max_torque_nm"]))
    run("transparency", lambda: transparency.analyse(dev, g))
    run("capability", lambda: capability.analyse(dev, g))
    run("balancing", lambda: balancing.analyse(dev, g, fig9=out["dynamics"]["data"]))
    run("stiffness", lambda: stiffness.analyse(dev, g))
    timing["compute_s"] = time.perf_counter() - t0
    out["timing"] = timing
    return out


def _clean(x):
    """JSON-ready: numpy scalars and arrays to Python, NaN and inf to None."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if np.isfinite(x) else None
    return x


def results_json(dev: Device, sections: dict, device_file: str | None = None,
                 figures: list[str] | None = None, timing: dict | None = None, session: dict | None = None) -> dict:
    r = {k: sections[k]["results"] for k in SECTIONS}
    ws, st, dy, wc = r["workspace"], r["statics"], r["dynamics"], r["worst_case"]
    timing = dict(sections["timing"], **(timing or {}))
    out = {
        "schema_version": 1,
        "device": {"name": dev.name, "file": device_file or "(built-in prototype)",
                   "is_prototype": dev.to_toml() == Device.prototype().to_toml()},
        "theta_total_deg": ws["theta_total_deg_per_leg"][0],
        "static_max_torque_nm": st["static_max_torque_nm"],
        "gravity_max_torque_nm": st["gravity_max_torque_nm"],
        "fig9_max_torque_nm": dy["fig9_max_torque_nm"],
        "worst_case": wc["worst_case"],
        "fast_to_gravity_ratio": r["sizing"]["fast_to_gravity_ratio"],
        "paper": {
            "theta_total_deg": paper.THETA_TOTAL_DEG,
            "static_max_torque_nm": paper.STATIC_MAX_NM,
            "fig9_max_torque_nm": paper.FIG9_MAX_NM,
            "fast_to_gravity_ratio": paper.FAST_TO_GRAVITY,
            "worst_case": [{"range_cm": a, "freq_hz": f, "max_torque_nm": v} for a, f, v in paper.WORST_CASE],
        },
        "workspace": ws,
        "statics": st,
        "dynamics": dy,
        "worst_case_study": {"definitions": wc["definitions"], "explanation": wc["explanation"],
                             "samples_per_period": wc["samples_per_period"],
                             "geometry_sensitivity": r["sensitivity"]},
        "sizing": r["sizing"],
        "transparency": r["transparency"],
        "capability": r["capability"],
        "balancing": r["balancing"],
        "stiffness": r["stiffness"],
        "compute_s": timing.get("compute_s"),
        "total_s": timing.get("total_s"),
        "timing_s": timing,
        "figures": figures or [],
    }
    if session is not None:
        out["session"] = session
    return _clean(out)


def write(dev: Device, out_dir, device_file: str | None = None, progress: Progress | None = None,
          t_start: float | None = None, session=None) -> dict:
    """Compute, plot and write the report into out_dir (see `rcube.report.writer`)."""
    from .writer import write_report

    return write_report(dev, out_dir, device_file=device_file, progress=progress, t_start=t_start, session=session)
