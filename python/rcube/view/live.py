"""The live page of a running service: the mechanism, the scene, the proxy and the force as they
happen, live plots, and controls that go through the service's commands and lease (the page
holds no privilege a remote client lacks: the device's safety decides).

The update thread redraws from the service's `view` stream (up to 60 Hz) and never talks to the
servo directly: a slow page slows nobody but itself."""

from __future__ import annotations

import sys
import threading
import time
import traceback

import numpy as np

from ..session import FIELDS, SHIPPED_SCENES
from .mechanism import Mechanism
from .plots import Plots
from .scene import Overlay, SceneDrawing

STATES = ("DISABLED", "ENABLED", "PAUSED", "FAULT")


def _vec(x) -> np.ndarray:
    """A JSON vector as floats: null (a NaN sent as JSON) reads as NaN."""
    return np.array([np.nan if a is None else a for a in (x if x is not None else [None] * 3)], dtype=float)


def _num(x) -> float:
    return float("nan") if x is None else float(x)


def _quoted(text, most: int = 120) -> str:
    """Text from the network for the panel's markdown: as code, cut short, no backticks."""
    t = str(text).replace("`", "'").replace("\n", " ")
    return f"`{t[:most]}{'…' if len(t) > most else ''}`"


class LiveView:
    """One page on one service. `start()` begins redrawing; `stats()` says how fast it does."""

    def __init__(self, server, client, rate_hz: float = 60.0):
        self.server, self.client = server, client
        self.info = client.info()
        self.dev = client.device()
        self.rate_hz = rate_hz
        half = float(np.min(self.dev.workspace_half_sides))
        centre = self.dev.to_world(self.dev.workspace_center)
        self.centre = centre
        server.initial_camera.position = tuple(centre + np.array([0.42, -0.36, 0.26]))
        server.initial_camera.look_at = tuple(centre)
        self.mechanism = Mechanism(server, self.dev)
        self.scene = SceneDrawing(server, centre, half)
        self.overlay = Overlay(server, self.info["limits"]["max_force_n"], half)
        self._lock = threading.Lock()
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None
        self.frames = 0
        self.errors = 0
        self._synced = False
        self.started = None
        self._last_tick = None
        self._controls(centre, half)
        self.plots = Plots(server)

    # -- the panel --------------------------------------------------------------------------
    def _controls(self, centre, half) -> None:
        g, c = self.server.gui, self.client
        g.add_markdown(f"**{_quoted(self.info['device'])}** · service `{c.name}` · {_quoted(self.info['backend'])} · "
                       f"{float(self.info['servo_rate_hz']):g} Hz servo"
                       + (" · handle drawn at nominal size (no [handle] section)" if self.mechanism.handle_assumed else ""))
        self.status = g.add_markdown("connecting…")
        with g.add_folder("Controls"):
            row = g.add_button_group("Device", ("Enable", "Pause", "Disable"))
            row.on_click(lambda e: self._command({"Enable": c.enable, "Pause": c.pause, "Disable": c.disable}[e.target.value]))
            self.clear_button = g.add_button("Clear faults", color="red")
            self.clear_button.on_click(lambda _: self._command(c.clear))
            self.gravity = g.add_checkbox("Gravity compensation", True)
            # The value the click set, not the handle's (the stream writes it every frame).
            self.gravity.on_update(lambda e: e.client is not None and self._command(
                lambda on=bool(e.target.value): c.set_gravity_compensation(on)))
            options = tuple(dict.fromkeys(FIELDS + SHIPPED_SCENES))
            self.scene_menu = g.add_dropdown("Scene", options, initial_value=options[0])
            self.scene_menu.on_update(lambda e: e.client is not None and self._scene_chosen(str(e.target.value), options))
            self.hold_box = g.add_checkbox("Hold at the target", False, hint="servo_cp: drag the gizmo to move the target")
            self.hold_box.on_update(lambda e: e.client is not None and self._hold_toggled())
            self.buttons = []
            for k in range(int(self.info.get("buttons", 0))):
                b = g.add_checkbox(f"Button {k + 1}", False, hint="pressed on the twin's handle while checked")
                b.on_update(lambda e: e.client is not None and self._command(lambda: c.press([x.value for x in self.buttons])))
                self.buttons.append(b)
        self.gizmo = self.server.scene.add_transform_controls(
            "/target", scale=0.06, disable_rotations=True, disable_sliders=True, position=tuple(centre))
        self.gizmo.on_update(lambda e: self._gizmo_moved())
        self.refusal = None

    def _command(self, fn) -> None:
        try:
            fn()
        except (OSError, ValueError) as e:
            self.refusal = str(e)

    def _scene_chosen(self, name: str, options: tuple[str, ...]) -> None:
        """A scene from the menu: one of its options, never a value a page made up (a path to a
        host file would be read, and the refusal would quote it)."""
        if name not in options:
            self.refusal = f"scene {name[:40]!r}: not one of the menu's scenes"
            return
        self._command(lambda: self.client.set_scene(name))

    def _hold_toggled(self) -> None:
        if self.hold_box.value:
            self._command(lambda: self.client.hold(np.asarray(self.gizmo.position)))
        else:
            self._command(self.client.release)

    def _gizmo_moved(self) -> None:
        if self.hold_box.value:
            self._command(lambda: self.client.hold(np.asarray(self.gizmo.position)))

    # -- redrawing --------------------------------------------------------------------------
    def start(self) -> LiveView:
        self.started = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="rcube-view", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        next_t = time.monotonic()
        last_plot = 0.0
        while not self._halt.is_set():
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))
            if time.monotonic() - next_t > 10 * period:
                next_t = time.monotonic()
            v = self.client.view()
            if v is None:
                continue
            try:
                self.draw(v)
                now = time.monotonic()
                if now - last_plot > 0.1:
                    # The panel at 10 Hz: text and plots need no more, and each refresh re-renders it.
                    self.plots.refresh()
                    self.status.content = self._status(v)
                    last_plot = now
            except Exception as e:  # noqa: BLE001 - a bad message or a service gone: say so, keep drawing
                self.refusal = f"{type(e).__name__}: {e}"
                self.errors += 1
                if self.errors == 1:
                    traceback.print_exc(file=sys.stderr)

    def draw(self, v: dict) -> None:
        """Redraw from one `view` message."""
        r = v["record"]
        if r["tick"] == self._last_tick:
            return
        self._last_tick = r["tick"]
        if v.get("scene_id") != self.scene.id:
            # (Short: the page's thread must not outlive `stop` waiting for a service gone.)
            self.scene.show(self.client.scene_info(timeout=1.0))
        if not self._synced:
            # The controls start as the service is; from then on they say what this page asked
            # (written from the stream, they would race the user's clicks), the panel's text
            # what the service does.
            name = v.get("scene_name")
            if name in self.scene_menu.options:
                self.scene_menu.value = name
            self.gravity.value = bool(v["gravity_compensation"])
            self._synced = True
        self.mechanism.update(_vec(r["theta"]), _vec(r["wrist_q"]))
        anchor = v.get("hold_anchor_w")
        with self.server.atomic():
            self.overlay.update(_vec(r["pos_w"]), _vec(r.get("proxy_w")), _vec(r["force_w"]), int(r.get("contacts") or 0),
                                None if anchor is None else _vec(anchor))
        self.plots.push(_num(r["time"]), _vec(r["force_w"]), _vec(r["torque"]), _num(r.get("penetration")),
                        _num(v.get("late_peak_s")))
        with self._lock:
            self.frames += 1

    def _status(self, v: dict) -> str:
        state = v["operating_state"]
        colour = {"ENABLED": "green", "PAUSED": "orange", "DISABLED": "gray", "FAULT": "red"}.get(state, "black")
        faults = ", ".join(v["faults"]) or "none"
        p = _vec(v["record"]["pos_w"]) - self.centre
        f = np.linalg.norm(_vec(v["record"]["force_w"]))
        lines = [f"<span style='color:{colour}'>**{_quoted(state)}**</span> · faults: **{_quoted(faults)}**",
                 f"scene {_quoted(v.get('scene_name') or '—')} · contacts {int(v['record'].get('contacts') or 0)} · "
                 f"gravity compensation {'on' if v.get('gravity_compensation') else 'off'}",
                 f"handle (mm from the centre) {1e3 * p[0]:+.1f}, {1e3 * p[1]:+.1f}, {1e3 * p[2]:+.1f} · |F| {f:.2f} N"]
        if self.mechanism.near_singular:
            lines.append("near a singular radius: leg " + ", ".join(str(i + 1) for i in self.mechanism.near_singular))
        # This page's own refusals only (status goes to every client), their text quoted: it may
        # echo what another client sent.
        mine = [s for s in self.client.status if s.get("sender") == self.client.sender]
        if mine:
            lines.append(f"refused: {_quoted(mine[-1].get('key'))}: {_quoted(mine[-1].get('message'))}")
        if self.refusal:
            lines.append(f"error: {_quoted(self.refusal)}")
        return "  \n".join(lines)

    def stats(self) -> dict:
        """Frames drawn and their rate since `start` (Hz)."""
        with self._lock:
            n = self.frames
        t = time.monotonic() - self.started if self.started else 0.0
        return {"frames": n, "seconds": t, "rate_hz": n / t if t > 0 else 0.0}

    def stop(self) -> None:
        self._halt.set()
        if self._thread:
            self._thread.join(timeout=2.0)
