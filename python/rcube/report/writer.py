"""Writing the report: compute, draw, write results.json and report.html into a temporary
directory beside the destination, then move the files into place, so that a failure leaves
no partial report."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

from ..device import Device
from . import registry
from .common import Progress


def write_report(dev: Device, out_dir, device_file: str | None = None, progress: Progress | None = None,
                 t_start: float | None = None, session=None) -> dict:
    """Write DIR/report.html, DIR/results.json and the figures (PNG and SVG); returns the
    results. `t_start` (time.perf_counter()) is when the report began (device loading).
    `session`: an rcube MCAP recording (`rcube run --record`) whose plots and summary the
    report adds (read first, so that a bad recording writes no report either)."""
    t_start = time.perf_counter() if t_start is None else t_start
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OSError(f"{out}: exists and is not a directory")
    inputs = {}
    if session is not None:
        from ..teleop.record import is_teleop

        if is_teleop(str(session)):
            from ..teleop.record import read

            inputs = {"teleop": (session, read(str(session)))}
        else:
            from ..session import read_recording

            recording = read_recording(session)
            if not recording.telemetry:
                raise ValueError(f"{session}: no /rcube/ticks messages to plot")
            inputs = {"session": (session, recording)}
    out.parent.mkdir(parents=True, exist_ok=True)
    progress = progress or Progress(registry.steps(inputs))
    tmp = Path(tempfile.mkdtemp(prefix=".rcube-report-", dir=out.parent))
    try:
        sections = registry.compute(dev, progress, inputs=inputs)
        t_fig = time.perf_counter()
        files = registry.draw_all(sections, tmp, progress)
        figures_s = time.perf_counter() - t_fig
        total_s = time.perf_counter() - t_start
        R = registry.results_json(dev, sections, device_file=device_file, figures=files,
                                  timing={"figures_s": figures_s, "total_s": total_s})
        (tmp / "results.json").write_text(json.dumps(R, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        (tmp / "report.html").write_text(registry.page(R), encoding="utf-8")
        progress.step("page", stage="writing the page")
        out.mkdir(exist_ok=True)
        last = ("results.json", "report.html")
        for p in sorted(tmp.iterdir(), key=lambda p: p.name in last):
            os.replace(p, out / p.name)
        progress.finish(f"done in {time.perf_counter() - t_start:.1f} s")
        return R
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
