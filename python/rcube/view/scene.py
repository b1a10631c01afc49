"""A scene's objects and force fields in the 3D view, from the runtime's drawing of the scene
(`render::drawing`: the service's `scene_info`, a recording's scene), W relative to the
workspace centre. Planes are drawn as a patch the size of the workspace; a solid's colour says
how stiff it is."""

from __future__ import annotations

import numpy as np

from .mechanism import circle, wxyz_from_matrix, z_to

OBJECT_COLOUR = (110, 160, 220)
FIELD_COLOUR = (220, 120, 40)


def _basis(normal) -> np.ndarray:
    """A rotation whose z axis is `normal`."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    u = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    return np.column_stack([u, np.cross(n, u), n])


def _colour(stiffness: float) -> tuple[int, int, int]:
    # Softer is paler: 100 N/m pale, 5000 N/m and above full.
    a = float(np.clip(np.log10(max(stiffness, 1.0) / 100.0) / np.log10(50.0), 0.0, 1.0))
    return tuple(int(255 - a * (255 - c)) for c in OBJECT_COLOUR)


class SceneDrawing:
    """The nodes of one scene under `root`; `show(drawing)` replaces them."""

    def __init__(self, server, centre_w, half_side: float, root: str = "/scene"):
        self.server, self.centre, self.half, self.root = server, np.asarray(centre_w, dtype=float), half_side, root
        self.nodes: list = []
        self.id = None
        self.name = None

    def clear(self) -> None:
        for n in self.nodes:
            n.remove()
        self.nodes, self.id, self.name = [], None, None

    def show(self, drawing: dict | None) -> None:
        if drawing is not None and drawing.get("id") == self.id and self.id is not None:
            return
        self.clear()
        if not drawing:
            return
        self.id, self.name = drawing.get("id"), drawing.get("name")
        s = self.server.scene
        c = self.centre
        for k, o in enumerate(drawing.get("objects", [])):
            name = f"{self.root}/object{k}_{o['type']}"
            col = _colour(o.get("stiffness", 0.0))
            opacity = 0.55
            if o["type"] == "sphere":
                self.nodes.append(s.add_icosphere(name, radius=o["radius"], color=col, position=c + o["center"],
                                                  subdivisions=3, opacity=opacity))
            elif o["type"] == "box":
                a = o["angle"]
                wxyz = (np.cos(a / 2), 0.0, 0.0, np.sin(a / 2))
                self.nodes.append(s.add_box(name, dimensions=2 * np.asarray(o["half"]), color=col, wxyz=wxyz,
                                            position=c + o["center"], opacity=opacity))
            elif o["type"] == "plane":
                r = _basis(o["normal"])
                side = 2.4 * self.half
                # The solid half-space is behind the surface: a thin slab just behind it.
                pos = c + np.asarray(o["point"]) - r[:, 2] * 0.001
                self.nodes.append(s.add_box(name, dimensions=(side, side, 0.002), color=col, wxyz=wxyz_from_matrix(r),
                                            position=pos, opacity=opacity))
            elif o["type"] == "mesh":
                v = np.asarray(o["vertices"], dtype=np.float32) + c.astype(np.float32)
                f = np.asarray(o["triangles"], dtype=np.uint32)
                self.nodes.append(s.add_mesh_simple(name, vertices=v, faces=f, color=col, opacity=opacity, side="double"))
            if o.get("ice") or o.get("texture"):
                what = " ".join(w for w in ("ice", "texture") if o.get(w))
                at = c + np.asarray(o.get("center", o.get("point", [0, 0, 0])))
                self.nodes.append(s.add_label(f"{name}/label", what, position=at, font_screen_scale=0.7))
        for k, f in enumerate(drawing.get("fields", [])):
            name = f"{self.root}/field{k}_{f['type']}"
            if f["type"] == "fixture_curve":
                # The polyline it follows (a spline's samples), as the line fixture's line.
                v = c + np.asarray(f["points"], dtype=float)
                self.nodes.append(s.add_line_segments(f"{name}/curve", np.stack([v[:-1], v[1:]], axis=1).astype(np.float32),
                                                      colors=FIELD_COLOUR, thickness=2.0, thickness_units="screen"))
                continue
            if "point" not in f:
                continue
            p = c + np.asarray(f["point"])
            self.nodes.append(s.add_icosphere(f"{name}/anchor", radius=0.003, color=FIELD_COLOUR, position=p))
            if "radius" in f:
                self.nodes.append(s.add_line_segments(f"{name}/reach", circle(p, [0, 0, 1.0], f["radius"]),
                                                      colors=FIELD_COLOUR, thickness=1.5, thickness_units="screen"))
            if "direction" in f:
                d = np.asarray(f["direction"]) * 1.2 * self.half
                self.nodes.append(s.add_line_segments(f"{name}/line", np.array([[p - d, p + d]], np.float32),
                                                      colors=FIELD_COLOUR, thickness=2.0, thickness_units="screen"))
            if f["type"] == "fixture_plane":
                r = _basis(f["normal"])
                self.nodes.append(s.add_box(f"{name}/plane", dimensions=(2 * self.half, 2 * self.half, 0.0005),
                                            color=FIELD_COLOUR, wxyz=wxyz_from_matrix(r), position=p, opacity=0.25))


class Overlay:
    """The proxy, the force on the hand as an arrow to scale, the hold's target and anchor."""

    def __init__(self, server, max_force: float, half_side: float, root: str = "/overlay"):
        s = server.scene
        # The longest arrow (at the device's largest force) is the workspace's half side.
        self.scale = half_side / max(max_force, 1e-9)
        self.proxy = s.add_icosphere(f"{root}/proxy", radius=0.004, color=(250, 200, 0), visible=False)
        self.tether = s.add_line_segments(f"{root}/tether", np.zeros((1, 2, 3), np.float32), colors=(250, 200, 0),
                                          thickness=1.5, thickness_units="screen", visible=False)
        self.force = s.add_arrows(f"{root}/force", np.zeros((1, 2, 3), np.float32), colors=(220, 30, 120),
                                  shaft_radius=0.0025, head_radius=0.007, head_length=0.012, visible=False)
        self.anchor = s.add_icosphere(f"{root}/hold_anchor", radius=0.003, color=(30, 160, 160), visible=False)

    def update(self, hand, proxy, force, contacts: int, anchor=None) -> None:
        hand, force = np.asarray(hand, dtype=float), np.asarray(force, dtype=float)
        proxy = np.asarray(proxy, dtype=float) if proxy is not None else np.full(3, np.nan)
        touching = contacts > 0 and np.all(np.isfinite(proxy))
        self.proxy.visible = touching
        self.tether.visible = touching
        if touching:
            self.proxy.position = proxy
            self.tether.points = np.array([[hand, proxy]], np.float32)
        n = float(np.linalg.norm(force)) if np.all(np.isfinite(force)) else 0.0
        self.force.visible = n > 1e-3
        if n > 1e-3:
            self.force.points = np.array([[hand, hand + self.scale * force]], np.float32)
        self.anchor.visible = anchor is not None
        if anchor is not None:
            self.anchor.position = np.asarray(anchor, dtype=float)


__all__ = ["Overlay", "SceneDrawing", "z_to"]
