"""`rcube view --static`: a device file with no session, for its designer: the mechanism at a pose
picked with sliders (the actuator angles θ, or a wrist point by the inverse kinematics), the
workspace, each leg's reach band, and a warning when a leg comes close to a singular radius."""

from __future__ import annotations

import numpy as np

from ..device import Device
from .mechanism import NEAR_SINGULAR, Mechanism


class StaticView:
    def __init__(self, server, dev: Device):
        self.server, self.dev = server, dev
        centre = dev.to_world(dev.workspace_center)
        server.initial_camera.position = tuple(centre + np.array([0.42, -0.36, 0.26]))
        server.initial_camera.look_at = tuple(centre)
        self.mechanism = Mechanism(server, dev)
        g = server.gui
        p = dev.params
        g.add_markdown(f"**{p['name']}** · device file, no session"
                       + (" · handle drawn at nominal size (no [handle] section)" if self.mechanism.handle_assumed else ""))
        self.status = g.add_markdown("")
        self.mode = g.add_dropdown("Pose by", ("actuator angles", "wrist point"), initial_value="actuator angles")
        tmax = np.floor(10 * np.degrees([leg["theta_max"] for leg in p["legs"]])) / 10
        self.theta = [g.add_slider(f"θ{i + 1} (°)", -float(tmax[i]), float(tmax[i]), 0.1, 0.0) for i in range(3)]
        lo, hi = dev.workspace_bounds[:, 0], dev.workspace_bounds[:, 1]
        c = dev.workspace_center
        self.point = [g.add_slider(f"{'xyz'[i]}_R (mm)", 1e3 * lo[i], 1e3 * hi[i], 0.5, 1e3 * c[i]) for i in range(3)]
        self.q = [g.add_slider(f"q{4 + i} wrist (°)", -90.0, 90.0, 1.0, 0.0) for i in range(3)]
        for s in self.theta + self.point + self.q + [self.mode]:
            s.on_update(lambda _: self.refresh())
        self.refresh()

    def pose(self) -> np.ndarray:
        """θ (rad) from the sliders: the angles themselves, or the wrist point's inverse kinematics."""
        if self.mode.value == "wrist point":
            x = 1e-3 * np.array([s.value for s in self.point])
            return self.dev.inverse_kinematics(x)
        return np.radians([s.value for s in self.theta])

    def refresh(self) -> None:
        try:
            theta = self.pose()
        except ValueError as e:
            self.status.content = f"**unreachable**: {e}"
            return
        q = np.radians([s.value for s in self.q])
        self.mechanism.update(theta, q)
        x = self.dev.forward_kinematics(theta)
        pts = self.dev.joint_points(theta)
        lines = [f"θ = {', '.join(f'{np.degrees(t):+.1f}°' for t in theta)} · wrist point (R, mm) "
                 + ", ".join(f"{1e3 * v:.1f}" for v in x)]
        for i, r in enumerate(self.mechanism.reach):
            d = float(np.linalg.norm(pts["p5"][i] - pts["p3"][i]))
            inner, outer = r["singular_radii"]
            margin = min(d - inner, outer - d)
            warn = " **close to a singular radius**" if margin < NEAR_SINGULAR else ""
            lines.append(f"leg {i + 1}: |p5 − p3| {1e3 * d:.1f} mm in ({1e3 * inner:.1f}, {1e3 * outer:.1f}), "
                         f"over the workspace {1e3 * r['min']:.1f} to {1e3 * r['max']:.1f}; margin {1e3 * margin:.1f} mm{warn}")
        self.status.content = "  \n".join(lines)
