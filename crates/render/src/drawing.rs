//! What a view needs to draw a scene, as JSON: every object's shape and surface, every force
//! field's anchor, in W relative to the workspace centre (m), as the scene file gives them.
//! The live page, the service's `scene_info` and the recordings' Foxglove channels all draw
//! from this one description.

use nalgebra::Vector3;
use serde_json::{json, Value};

use super::fields::ForceField;
use super::geometry::Shape;
use super::scene::{Object, Scene};

/// The format of [`drawing`]'s JSON: a new key is added, an old one keeps its meaning.
pub const DRAWING_FORMAT: u32 = 1;

/// The scene drawn: `{"format_version", "id", "name", "description", "frame", "objects", "fields"}`.
pub fn drawing(scene: &Scene) -> Value {
    json!({
        "format_version": DRAWING_FORMAT,
        "id": scene.id(),
        "name": scene.name(),
        "description": scene.description(),
        "frame": "world, relative to the workspace centre (m)",
        "objects": scene.objects().iter().map(object).collect::<Vec<_>>(),
        "fields": scene.fields().iter().map(field).collect::<Vec<_>>(),
    })
}

/// A point or direction as JSON's [x, y, z].
fn xyz(v: Vector3<f64>) -> [f64; 3] {
    v.into()
}

fn object(o: &Object) -> Value {
    let mut v = match &o.shape {
        Shape::Plane(p) => json!({"type": "plane", "point": xyz(p.point), "normal": xyz(p.normal)}),
        Shape::Sphere(s) => json!({"type": "sphere", "center": xyz(s.center), "radius": s.radius}),
        // The box's own axes are W's turned by `angle` (rad) about z(W).
        Shape::Box(b) => json!({"type": "box", "center": xyz(b.center), "half": xyz(b.half), "angle": b.angle}),
        Shape::Mesh(m) => json!({
            "type": "mesh",
            "vertices": m.vertices.iter().copied().map(xyz).collect::<Vec<_>>(),
            "triangles": m.triangles.iter().map(|t| t.v).collect::<Vec<_>>(),
        }),
    };
    v["stiffness"] = json!(o.stiffness);
    v["damping"] = json!(o.damping);
    v["friction"] = json!([o.friction.mu_static, o.friction.mu_dynamic]);
    v["texture"] = json!(o.texture.is_some());
    v["ice"] = json!(o.ice.is_some());
    v
}

fn field(f: &ForceField) -> Value {
    let mut v = match *f {
        ForceField::Viscosity { damping } => json!({"type": "viscosity", "damping": damping}),
        ForceField::Magnet { point, radius, stiffness, .. } => {
            json!({"type": "magnet", "point": xyz(point), "radius": radius, "stiffness": stiffness})
        }
        ForceField::SnapLine { point, direction, radius, stiffness, .. } => {
            json!({"type": "snap_line", "point": xyz(point), "direction": xyz(direction), "radius": radius, "stiffness": stiffness})
        }
        ForceField::Spring { anchor, stiffness, .. } => json!({"type": "spring", "point": xyz(anchor), "stiffness": stiffness}),
        ForceField::FixtureLine { point, direction, stiffness, .. } => {
            json!({"type": "fixture_line", "point": xyz(point), "direction": xyz(direction), "stiffness": stiffness})
        }
        ForceField::FixturePlane { point, normal, stiffness, .. } => {
            json!({"type": "fixture_plane", "point": xyz(point), "normal": xyz(normal), "stiffness": stiffness})
        }
        // The polyline the fixture follows: the points, or the spline's samples.
        ForceField::FixtureCurve { ref curve, stiffness, .. } => {
            json!({"type": "fixture_curve", "points": curve.vertices().iter().copied().map(xyz).collect::<Vec<_>>(), "spline": curve.is_spline(), "stiffness": stiffness})
        }
    };
    if let Some(r) = f.release() {
        v["release_force"] = json!(r);
    }
    v
}
