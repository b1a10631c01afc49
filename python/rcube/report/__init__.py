"""The analysis report (`rcube report`): the paper's sizing computations reproduced beside its
numbers, and the design analyses it lacks.

One module per section declares, in one place, its analysis, figures, page fragment and
results.json keys (`section.Section`); `registry.SECTIONS` lists them in page order and
assembles the rest. `compute(dev)` runs every computation (pure functions of the device, no
plotting) and returns per section {"results": JSON-ready values, "data": arrays for the
figures}; `results_json(...)` assembles results.json; `write(dev, out_dir)` writes the whole
report."""

from __future__ import annotations

from ..device import Device
from .common import Progress
from .registry import SECTIONS, compute, results_json

__all__ = ["SECTIONS", "compute", "results_json", "write"]


def write(dev: Device, out_dir, device_file: str | None = None, progress: Progress | None = None,
          t_start: float | None = None, session=None) -> dict:
    """Compute, plot and write the report into out_dir (see `rcube.report.writer`)."""
    from .writer import write_report

    return write_report(dev, out_dir, device_file=device_file, progress=progress, t_start=t_start, session=session)
