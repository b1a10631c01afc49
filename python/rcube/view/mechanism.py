"""The mechanism in the 3D view: every body where the model puts it at θ (cranks, couplers, both
leg links, the second cranks, the platform), the wrist's gimbal and the handle at their
orientation, the workspace cube and each leg's reach band. World frame W, metres."""

from __future__ import annotations

import numpy as np

from ..device import Device

# The handle drawn when the device file has no [handle] section (the prototype's sizes, m).
DEFAULT_HANDLE = {"gimbal_radius": 0.025, "length": 0.09, "radius": 0.009}
LEG_COLOURS = [(214, 69, 65), (60, 140, 80), (50, 100, 200)]
LINK_RADIUS = 0.004
# A leg closer than this to a singular radius is drawn in warning colour (m).
NEAR_SINGULAR = 0.01
_AXIS = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


def wxyz_from_matrix(r: np.ndarray) -> np.ndarray:
    """A rotation matrix as a unit quaternion (w, x, y, z), w ≥ 0 (Shepperd's method)."""
    m = np.asarray(r, dtype=float)
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0] * 4
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q = np.array(q)
    return q if q[0] >= 0 else -q


def wxyz_to_matrix(q) -> np.ndarray:
    """A unit quaternion (w, x, y, z) as a rotation matrix."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def z_to(direction: np.ndarray) -> np.ndarray:
    """The quaternion turning +z onto `direction` (a cylinder's axis)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    c = float(d[2])
    axis = np.array([-d[1], d[0], 0.0])
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return np.array([1.0, 0, 0, 0]) if c > 0 else np.array([0.0, 1.0, 0, 0])
    angle = np.arctan2(s, c)
    axis = axis / s
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def _rot(axis: str, q: float) -> np.ndarray:
    a = _AXIS[axis]
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(q) * k + (1 - np.cos(q)) * k @ k


def circle(centre, normal, radius: float, n: int = 64) -> np.ndarray:
    """A circle as (n, 2, 3) line segments."""
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    a = np.linspace(0, 2 * np.pi, n + 1)
    p = np.asarray(centre) + radius * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v)
    return np.stack([p[:-1], p[1:]], axis=1).astype(np.float32)


def cube_edges(corners: np.ndarray) -> np.ndarray:
    """The 12 edges of the cube whose 8 corners are given (any order, any frame), as (12, 2, 3)
    segments: the pairs of corners one side apart."""
    c = np.asarray(corners, dtype=float)
    d = np.linalg.norm(c[:, None] - c[None], axis=-1)
    side = d[d > 0].min()
    pairs = [(a, b) for a in range(8) for b in range(a + 1, 8) if abs(d[a, b] - side) < 1e-6 * side]
    return np.array([[c[a], c[b]] for a, b in pairs], dtype=np.float32)


class Mechanism:
    """The device's bodies as scene nodes under `root`; `update(theta, wrist_q)` moves them."""

    def __init__(self, server, device: Device, root: str = "/device"):
        self.server, self.dev, self.root = server, device, root
        scene = server.scene
        p = device.params
        self.handle_geometry = p.get("handle") or DEFAULT_HANDLE
        self.handle_assumed = p.get("handle") is None
        self.wrist_axes = [str(a) for a in p["wrist_axes"]]
        self.normals = [device.to_world(np.eye(3)[i]) for i in range(3)]
        self.reach = device.leg_reach()
        scene.add_frame(f"{root}/world", axes_length=0.05, axes_radius=0.0015, origin_radius=0.003)
        edges = cube_edges(device.workspace_corners(frame="world"))
        self.workspace = scene.add_line_segments(f"{root}/workspace", edges, colors=(120, 120, 120), thickness=1.5,
                                                 thickness_units="screen")
        self.bodies = {}
        for i in range(3):
            col = LEG_COLOURS[i]
            pale = tuple(int(c + 0.45 * (255 - c)) for c in col)
            # (name, from point, to point, radius, colour); the lengths are the model's own.
            for name, r, c in [("crank", 1.6, col), ("crank3", 1.2, pale), ("coupler", 1.2, pale),
                               ("link4", 1.0, col), ("link5", 1.0, col)]:
                self.bodies[(name, i)] = scene.add_cylinder(
                    f"{root}/leg{i + 1}/{name}", radius=LINK_RADIUS * r, height=1.0, color=c, radial_segments=16)
            self.bodies[("motor", i)] = scene.add_cylinder(
                f"{root}/leg{i + 1}/motor", radius=0.022, height=0.03, color=(70, 70, 75), radial_segments=24)
        self.joints = scene.add_point_cloud(f"{root}/joints", np.zeros((21, 3), np.float32), colors=(40, 40, 40),
                                            point_size=0.007, point_shape="circle", precision="float32")
        self.reach_lines = scene.add_line_segments(f"{root}/reach", np.zeros((1, 2, 3), np.float32),
                                                   colors=(200, 200, 200), thickness=1.0, thickness_units="screen")
        self.platform = scene.add_box(f"{root}/platform", dimensions=(0.03, 0.03, 0.012), color=(90, 90, 100))
        h = self.handle_geometry
        self.gimbal = scene.add_line_segments(f"{root}/wrist/gimbal", np.zeros((1, 2, 3), np.float32),
                                              colors=(200, 150, 40), thickness=2.5, thickness_units="screen")
        self.handle = scene.add_cylinder(f"{root}/wrist/handle", radius=h["radius"], height=h["length"],
                                         color=(40, 40, 48), radial_segments=24, opacity=0.55)
        self.handle_frame = scene.add_frame(f"{root}/wrist/frame", axes_length=0.03, axes_radius=0.0012)
        self.near_singular: list[int] = []

    def _segment(self, handle, a, b) -> None:
        d = np.asarray(b) - np.asarray(a)
        n = float(np.linalg.norm(d))
        handle.position = (np.asarray(a) + np.asarray(b)) / 2
        if n > 1e-9:
            handle.wxyz = z_to(d)
            handle.scale = (1.0, 1.0, n)

    def update(self, theta, wrist_q=None) -> None:
        """Move every body to θ (rad) and the handle to the wrist angles q (rad)."""
        theta = np.asarray(theta, dtype=float)
        if not np.all(np.isfinite(theta)):
            return
        pts = self.dev.joint_points(theta, frame="world")
        poses = self.dev.body_poses(theta, frame="world")
        wrist = poses["platform"]["position"]
        segs, self.near_singular = [], []
        with self.server.atomic():
            for i in range(3):
                g = {k: v[i] for k, v in pts.items()}
                self._segment(self.bodies[("crank", i)], g["pivot"], g["tip"])
                self._segment(self.bodies[("crank3", i)], g["crank3_pivot"], g["crank3_tip"])
                self._segment(self.bodies[("coupler", i)], g["crank3_tip"], g["tip"])
                self._segment(self.bodies[("link4", i)], g["p3"], g["p4"])
                self._segment(self.bodies[("link5", i)], g["p4"], g["p5"])
                m = self.bodies[("motor", i)]
                m.position, m.wxyz = g["pivot"], z_to(poses[f"crank{i + 1}"]["rotation"][:, 1])
                # The reach band: p5 must stay between the singular radii about p3, in the leg's plane.
                inner, outer = self.reach[i]["singular_radii"]
                dist = float(np.linalg.norm(g["p5"] - g["p3"]))
                for r in (inner, outer):
                    segs.append(circle(g["p3"], self.normals[i], r))
                if min(dist - inner, outer - dist) < NEAR_SINGULAR:
                    self.near_singular.append(i)
            self.joints.points = np.concatenate([pts[k] for k in pts]).astype(np.float32)
            self.reach_lines.points = np.concatenate(segs)
            colours = np.full((len(self.reach_lines.points), 2, 3), 200, np.uint8)
            for i in self.near_singular:
                colours[i * 128:(i + 1) * 128] = (230, 40, 40)
            self.reach_lines.colors = colours
            self.platform.position = wrist
            self._wrist(wrist, np.zeros(3) if wrist_q is None else np.asarray(wrist_q, dtype=float))

    def _wrist(self, wrist: np.ndarray, q: np.ndarray) -> None:
        if not np.all(np.isfinite(q)):
            q = np.zeros(3)
        h = self.handle_geometry
        # R_handle = R_a0(q4) R_a1(q5) R_a2(q6) in W (MODEL.md, the wrist): each ring turns with
        # the joints before it.
        r, rings = np.eye(3), []
        for k, (axis, qk) in enumerate(zip(self.wrist_axes, q)):
            rings.append(circle(wrist, r @ _AXIS[axis], h["gimbal_radius"] * (1.0 - 0.15 * k), 48))
            r = r @ _rot(axis, qk)
        self.gimbal.points = np.concatenate(rings)
        self.handle.position = wrist + r @ np.array([0, 0, h["length"] / 2])
        self.handle.wxyz = wxyz_from_matrix(r)
        self.handle_frame.position, self.handle_frame.wxyz = wrist, wxyz_from_matrix(r)
