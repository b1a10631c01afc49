"""Live plots of the last seconds: the force on the hand, the motor torques, the penetration below
the surface and the loop's timing (uPlot, in the page's panel)."""

from __future__ import annotations

import collections

import numpy as np

from ..extras import require

# (title, series labels, unit)
PLOTS = [
    ("force on the hand (N)", ("Fx", "Fy", "Fz")),
    ("motor torques (N·m)", ("τ1", "τ2", "τ3")),
    ("penetration (mm)", ("depth",)),
    ("loop: greatest lateness (µs)", ("late",)),
]
COLOURS = ["#d6453f", "#3c8c50", "#3264c8"]


class Plots:
    """Samples kept for `seconds`; `refresh()` sends them to the page (at 10 Hz is plenty)."""

    def __init__(self, server, seconds: float = 5.0):
        up = require("viser.uplot", "the view's plots")

        self.seconds = seconds
        self.samples: collections.deque = collections.deque()
        self.handles = []
        with server.gui.add_folder("Plots", expand_by_default=True):
            for title, labels in PLOTS:
                series = (up.Series(label="t (s)"),) + tuple(
                    up.Series(label=lab, stroke=COLOURS[k % 3], width=1.5) for k, lab in enumerate(labels))
                data = tuple(np.zeros(2) for _ in range(len(labels) + 1))
                self.handles.append(server.gui.add_uplot(
                    data=data, series=series, title=title, aspect=2.2,
                    scales={"x": up.Scale(time=False, auto=True), "y": up.Scale(auto=True)},
                    legend=up.Legend(show=True)))

    def push(self, t: float, force, torque, penetration: float, late: float) -> None:
        self.samples.append((t, *np.asarray(force, float), *np.asarray(torque, float), 1e3 * penetration, 1e6 * late))
        while self.samples and self.samples[0][0] < t - self.seconds:
            self.samples.popleft()

    def clear(self) -> None:
        self.samples.clear()

    def refresh(self) -> None:
        if len(self.samples) < 2:
            return
        a = np.array(self.samples, dtype=float)
        a = np.where(np.isfinite(a), a, 0.0)
        t = a[:, 0] - a[-1, 0]
        cols = [(1, 2, 3), (4, 5, 6), (7,), (8,)]
        for h, c in zip(self.handles, cols):
            h.data = (t,) + tuple(a[:, k] for k in c)
