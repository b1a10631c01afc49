"""`rcube replay FILE.mcap --view`: a recording in the live page: a timeline to scrub, play and
change speed, its faults marked on the timeline; the mechanism, scene, proxy and force at each
moment as the loop recorded them."""

from __future__ import annotations

import threading
import time

import numpy as np

from .. import _native
from ..device import Device
from ..session import SCENE_PARAMS, Recording
from .mechanism import Mechanism
from .plots import Plots
from .scene import Overlay, SceneDrawing

SPEEDS = ("0.1×", "0.25×", "0.5×", "1×", "2×", "5×")
STATE_NAMES = ("DISABLED", "ENABLED", "PAUSED", "FAULT")


def scene_drawing(config: dict) -> dict | None:
    """The drawing of a recording's scene, from its settings (None if it cannot be loaded here,
    e.g. a scene file that has moved)."""
    kw = {k: config[k] for k in SCENE_PARAMS if config.get(k) is not None and k in ("anchor", "stiffness", "damping")}
    try:
        return _native.scene_drawing(config.get("scene", "free"), **kw)
    except ValueError:
        return None


class ReplayView:
    def __init__(self, server, dev: Device, rec: Recording, max_force: float):
        self.server, self.dev, self.rec = server, dev, rec
        t = rec.telemetry
        if len(t.get("tick", [])) == 0:
            raise ValueError(f"{rec.path}: the recording has no ticks to view")
        recorded_on = rec.metadata.get("device")
        if recorded_on is not None and recorded_on != dev.name:
            # Drawn on another linkage, the bodies would not meet the recorded handle.
            raise ValueError(f"{rec.path}: recorded on device {recorded_on!r}, not {dev.name!r}: "
                             f"give its device file with --device")
        self.t = t["time"] - t["time"][0]
        self.n = len(self.t)
        centre = dev.to_world(dev.workspace_center)
        half = float(np.min(dev.workspace_half_sides))
        server.initial_camera.position = tuple(centre + np.array([0.42, -0.36, 0.26]))
        server.initial_camera.look_at = tuple(centre)
        self.mechanism = Mechanism(server, dev)
        self.scene = SceneDrawing(server, centre, half)
        self.scene.show(scene_drawing(rec.config))
        self.overlay = Overlay(server, max_force, half)
        g = server.gui
        g.add_markdown(f"**{rec.path}** · {self.n} ticks, {self.t[-1]:.2f} s · scene `{rec.config.get('scene')}`"
                       + (" · handle drawn at nominal size (no [handle] section)" if self.mechanism.handle_assumed else ""))
        self.status = g.add_markdown("")
        # The faults on the timeline: a mark at each, named.
        marks = [(float(f["time_s"] - t["time"][0]), f["kind"]) for f in rec.faults if "time_s" in f]
        self.fault_marks = marks
        # Faults raised in one tick share one mark.
        at: dict[float, list[str]] = {}
        for m, k in marks:
            at.setdefault(round(m, 6), []).append(k)
        self.timeline = g.add_slider("time (s)", 0.0, float(self.t[-1]), max(float(self.t[-1]) / 2000, 1e-4), 0.0,
                                     marks=tuple((m, " + ".join(ks)) for m, ks in at.items()) or None)
        self.play = g.add_button("Play / pause")
        self.speed = g.add_dropdown("Speed", SPEEDS, initial_value="1×")
        if marks:
            g.add_markdown("faults: " + ", ".join(f"{k} at {m:.3f} s" for m, k in marks))
        self.plots = Plots(server, seconds=2.0)
        self.playing = False
        self.play.on_click(lambda _: self._toggle())
        self.timeline.on_update(lambda _: self.show_at(self.timeline.value))
        self._halt = threading.Event()
        self._thread = None
        # The slider's callback runs in viser's pool (a drag) and in the player's thread (a set):
        # one frame drawn at a time.
        self._drawing = threading.Lock()
        self.show_at(0.0)

    def _toggle(self) -> None:
        self.playing = not self.playing

    def index_at(self, t: float) -> int:
        return int(np.clip(np.searchsorted(self.t, t), 0, self.n - 1))

    def show_at(self, t: float) -> None:
        with self._drawing:
            self._show(self.index_at(t))

    def _show(self, k: int) -> None:
        tel = self.rec.telemetry
        self.mechanism.update(tel["theta"][k], tel["wrist_q"][k])
        proxy = tel["proxy_w"][k] if "proxy_w" in tel else None
        contacts = int(tel["contacts"][k]) if "contacts" in tel else 0
        with self.server.atomic():
            self.overlay.update(tel["pos_w"][k], proxy, tel["force_w"][k], contacts)
        # The plots: the two seconds before this moment.
        self.plots.clear()
        lo = self.index_at(self.t[k] - 2.0)
        step = max(1, (k - lo) // 400)
        pen = tel.get("penetration", np.zeros(self.n))
        for j in range(lo, k + 1, step):
            self.plots.push(self.t[j], tel["force_w"][j], tel["torque"][j], pen[j], tel["lateness"][j])
        self.plots.refresh()
        state = STATE_NAMES[int(tel["state"][k])] if "state" in tel and 0 <= int(tel["state"][k]) < 4 else "ENABLED"
        faults = _native.FAULT_BITS
        latched = int(tel["latched_faults"][k]) if "latched_faults" in tel else int(tel["fault_bits"][k])
        names = [name for name, bit in faults.items() if latched & bit]
        self.status.content = (f"t = {self.t[k]:.4f} s · tick {int(tel['tick'][k])} · **{state}** · faults: "
                               f"**{', '.join(names) or 'none'}** · |F| {np.linalg.norm(tel['force_w'][k]):.2f} N")

    def start(self) -> ReplayView:
        self._thread = threading.Thread(target=self._run, name="rcube-replay-view", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        last = time.monotonic()
        while not self._halt.is_set():
            time.sleep(1 / 30)
            now = time.monotonic()
            if self.playing:
                speed = float(self.speed.value.rstrip("×"))
                t = self.timeline.value + speed * (now - last)
                if t >= self.t[-1]:
                    t, self.playing = float(self.t[-1]), False
                self.timeline.value = t  # calls show_at through the slider's callback
            last = now

    def stop(self) -> None:
        self._halt.set()
        if self._thread:
            self._thread.join(timeout=2.0)
