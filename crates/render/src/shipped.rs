//! The scenes a session names: the built-in force fields (`free`, `spring`, `damping`, whose
//! parameters a session sets and schedules) and the shipped scene files (`scenes/*.toml`,
//! compiled in). To ship a scene: write `scenes/NAME.toml` (docs/SCENES.md) and add its line
//! to `SHIPPED`.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::fields::ForceField;
use super::scene::Scene;
use super::SceneError;

/// The shipped scenes: name, path in the repository, text.
pub const SHIPPED: [(&str, &str, &str); 7] = [
    ("wall", "scenes/wall.toml", include_str!("../../../scenes/wall.toml")),
    ("box", "scenes/box.toml", include_str!("../../../scenes/box.toml")),
    ("ice", "scenes/ice.toml", include_str!("../../../scenes/ice.toml")),
    ("stick-slip", "scenes/stick-slip.toml", include_str!("../../../scenes/stick-slip.toml")),
    ("texture", "scenes/texture.toml", include_str!("../../../scenes/texture.toml")),
    ("viscous", "scenes/viscous.toml", include_str!("../../../scenes/viscous.toml")),
    ("magnet", "scenes/magnet.toml", include_str!("../../../scenes/magnet.toml")),
];

/// The built-in scenes and the parameters each takes.
pub const BUILTIN: [(&str, &[&str]); 3] =
    [("free", &[]), ("spring", &["anchor", "stiffness", "damping"]), ("damping", &["damping"])];

/// The parameters of a built-in scene, world frame relative to the workspace centre (m, N/m,
/// N·s/m); None keeps the scene's default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldParams {
    pub anchor: Option<[f64; 3]>,
    pub stiffness: Option<f64>,
    pub damping: Option<f64>,
}

impl FieldParams {
    /// The names of the parameters set.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        [("anchor", self.anchor.is_some()), ("stiffness", self.stiffness.is_some()), ("damping", self.damping.is_some())]
            .into_iter()
            .filter_map(|(n, set)| set.then_some(n))
    }

    /// These parameters over `base` (the later wins where both set one).
    pub fn over(self, base: FieldParams) -> FieldParams {
        FieldParams {
            anchor: self.anchor.or(base.anchor),
            stiffness: self.stiffness.or(base.stiffness),
            damping: self.damping.or(base.damping),
        }
    }
}

/// The parameters a scene takes: those of a built-in scene, none for a shipped scene or a file.
pub fn params_of(name: &str) -> &'static [&'static str] {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, p)| *p).unwrap_or(&[])
}

impl Scene {
    /// A built-in scene with its parameters (defaults: a 200 N/m, 2 N·s/m spring to the
    /// centre; 5 N·s/m damping); None for another name. Errors name the parameter.
    pub fn builtin(name: &str, p: &FieldParams) -> Option<Result<Scene, SceneError>> {
        let fields = match name {
            "free" => vec![],
            "spring" => vec![ForceField::Spring {
                anchor: p.anchor.map_or(Vector3::zeros(), Vector3::from),
                stiffness: p.stiffness.unwrap_or(200.0),
                damping: p.damping.unwrap_or(2.0),
            }],
            "damping" => vec![ForceField::Viscosity { damping: p.damping.unwrap_or(5.0) }],
            _ => return None,
        };
        Some(Scene::new(name, "built-in force field", Vec::new(), fields).map_err(|e| e.in_origin(name)))
    }

    /// A shipped scene by name (`Scene::shipped_names`).
    pub fn shipped(name: &str) -> Option<Scene> {
        SHIPPED.iter().find(|(n, _, _)| *n == name).map(|(_, path, text)| {
            Scene::from_toml_str(text, path).unwrap_or_else(|e| panic!("the shipped scene {name} is valid: {e}"))
        })
    }

    /// The shipped scenes' names.
    pub fn shipped_names() -> [&'static str; SHIPPED.len()] {
        SHIPPED.map(|(n, _, _)| n)
    }

    /// The text of a shipped scene file.
    pub fn shipped_text(name: &str) -> Option<&'static str> {
        SHIPPED.iter().find(|(n, _, _)| *n == name).map(|(_, _, t)| *t)
    }
}

/// Every scene name a session takes: the built-in ones, then the shipped ones (or a path
/// ending `.toml`).
pub fn scene_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(n, _)| *n).chain(Scene::shipped_names()).collect()
}
