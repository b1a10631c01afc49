"""The mechanism in the 3D view: every body where the model puts it at θ (cranks, couplers, both
leg links, the second cranks, the platform), the wrist's gimbal and the handle at their
orientation, the workspace cube and each leg's reach band. World frame W, metres."""

from __future__ import annotations

import numpy as np

from ..device import Device
from ..extras import require

# The rotations are viser's (its SO3 group): the view needs viser anyway.
SO3 = require("viser.transforms", "the 3D view").SO3

# The handle drawn when the device file has no [handle] section (the prototype's sizes, m).
DEFAULT_HANDLE = {"gimbal_radius": 0.025, "length": 0.09, "radius": 0.009}
LEG_COLOURS = [(214, 69, 65), (60, 140, 80), (50, 100, 200)]
LINK_RADIUS = 0.004
# A leg closer than this to a singular radius is drawn in warning colour (m).
NEAR_SINGULAR = 0.01
_AXIS = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


def wxyz_from_matrix(r: np.ndarray) -> np.ndarray:
    """A rotation matrix as a unit quaternion (w, x, y, z), w ≥ 0 (viser's SO3)."""
    q = SO3.from_matrix(np.asarray(r, dtype=float)).wxyz
    return q if q[0] >= 0 else -q


def wxyz_to_matrix(q) -> np.ndarray:
    """A unit quaternion (w, x, y, z) as a rotation matrix."""
    q = np.asarray(q, dtype=float)
    return SO3(q / np.linalg.norm(q)).as_matrix()


def z_to_many(directions: np.ndarray) -> np.ndarray:
    """The quaternions (N, 4) turning +z onto each of (N, 3) `directions` (cylinders' axes): the
    rotation about z × d by the angle between them, half a turn about x for −z."""
    d = np.asarray(directions, dtype=float)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    axis = np.column_stack([-d[:, 1], d[:, 0], np.zeros(len(d))])
    s = np.linalg.norm(axis, axis=1)
    angle = np.arctan2(s, d[:, 2])
    unit = np.where(s[:, None] > 1e-12, axis / np.maximum(s, 1e-300)[:, None], [[1.0, 0, 0]])
    return SO3.exp(unit * angle[:, None]).wxyz


def z_to(direction: np.ndarray) -> np.ndarray:
    """The quaternion turning +z onto `direction` (a cylinder's axis)."""
    return z_to_many(np.asarray(direction, dtype=float).reshape(1, 3))[0]


def unit_cylinder(sections: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder of radius 1 and height 1 along z, centred: (vertices, faces)."""
    a = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a)])
    v = np.vstack([np.column_stack([ring, np.full(sections, -0.5)]), np.column_stack([ring, np.full(sections, 0.5)]),
                   [[0, 0, -0.5], [0, 0, 0.5]]]).astype(np.float32)
    k = np.arange(sections)
    nxt = (k + 1) % sections
    bottom, top = 2 * sections, 2 * sections + 1
    faces = np.vstack([np.column_stack([k, nxt, sections + nxt]), np.column_stack([k, sections + nxt, sections + k]),
                       np.column_stack([np.full(sections, bottom), nxt, k]),
                       np.column_stack([np.full(sections, top), sections + k, sections + nxt])]).astype(np.uint32)
    return v, faces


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
        # The links and motors: one batched mesh of a unit cylinder (one message a frame for all),
        # each instance turned onto its link and scaled to its radius and length.
        self.radii, colours = [], []
        for i in range(3):
            col = LEG_COLOURS[i]
            pale = tuple(int(c + 0.45 * (255 - c)) for c in col)
            # crank, crank3, coupler, link4, link5: the order of `_links`.
            for r, c in [(1.6, col), (1.2, pale), (1.2, pale), (1.0, col), (1.0, col)]:
                self.radii.append(LINK_RADIUS * r)
                colours.append(c)
        colours += [(70, 70, 75)] * 3
        # The batched mesh takes its instance colours as linear RGB (the single meshes take sRGB):
        # decoded here, so that both look alike.
        self.colours = np.round(255 * (np.array(colours) / 255) ** 2.2).astype(np.uint8)
        v, f = unit_cylinder(16)
        n = len(colours)
        self.bodies = scene.add_batched_meshes_simple(
            f"{root}/bodies", v, f, batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)), batched_positions=np.zeros((n, 3)),
            batched_scales=np.ones((n, 3)), batched_colors=self.colours, lod="off")
        # The motors' axes: U_a of each leg, fixed (eq. 1's frame), in W.
        self.motor_axes = np.array([device.to_world(np.eye(3)[(i + 1) % 3]) for i in range(3)])
        # Each leg's plane's unit circle as 65 points (closed), for the reach band.
        unit = [circle(np.zeros(3), self.normals[i], 1.0) for i in range(3)]
        self.unit_rings = np.stack([np.vstack([c[:, 0], c[-1:, 1]]) for c in unit]).astype(float)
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

    def update(self, theta, wrist_q=None) -> None:
        """Move every body to θ (rad) and the handle to the wrist angles q (rad)."""
        theta = np.asarray(theta, dtype=float)
        if not np.all(np.isfinite(theta)):
            return
        pts = self.dev.joint_points(theta, frame="world")
        wrist = self.dev.forward_kinematics(theta, frame="world")
        # Per leg: crank, crank3, coupler, link4, link5 as (from, to) joint points.
        ends = [("pivot", "tip"), ("crank3_pivot", "crank3_tip"), ("crank3_tip", "tip"), ("p3", "p4"), ("p4", "p5")]
        a = np.stack([pts[u] for u, _ in ends], axis=1).reshape(15, 3)
        b = np.stack([pts[w] for _, w in ends], axis=1).reshape(15, 3)
        length = np.linalg.norm(b - a, axis=1)
        positions = np.concatenate([(a + b) / 2, pts["pivot"]])
        wxyzs = np.concatenate([z_to_many(b - a), z_to_many(self.motor_axes)])
        scales = np.concatenate([np.column_stack([self.radii, self.radii, length]),
                                 np.tile([0.022, 0.022, 0.03], (3, 1))])
        # The reach band: p5 must stay between the singular radii about p3, in the leg's plane.
        inner_outer = np.array([r["singular_radii"] for r in self.reach])
        dist = np.linalg.norm(pts["p5"] - pts["p3"], axis=1)
        margin = np.minimum(dist - inner_outer[:, 0], inner_outer[:, 1] - dist)
        self.near_singular = [i for i in range(3) if margin[i] < NEAR_SINGULAR]
        # Circles of 64 segments: the legs' unit circles (fixed planes) scaled and moved to p3.
        rings = pts["p3"][:, None, None, :] + inner_outer[:, :, None, None] * self.unit_rings[:, None, :, :]
        segs = np.stack([rings[:, :, :-1], rings[:, :, 1:]], axis=3).reshape(-1, 2, 3).astype(np.float32)
        colours = np.full((len(segs), 2, 3), 200, np.uint8)
        for i in self.near_singular:
            colours[i * 128:(i + 1) * 128] = (230, 40, 40)
        with self.server.atomic():
            self.bodies.batched_positions = positions
            self.bodies.batched_wxyzs = wxyzs
            self.bodies.batched_scales = scales
            self.joints.points = np.concatenate([pts[k] for k in pts]).astype(np.float32)
            self.reach_lines.points = segs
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
