//! Scene files: TOML, positions in mm in the world frame W relative to the workspace centre,
//! stiffness in N/m, damping in N·s/m (the format: docs/SCENES.md). Unknown keys are errors,
//! and every error names the file, the object or field (index and type), the key and its
//! value. The shipped scenes (`scenes/*.toml`) are compiled in (`shipped`).

use serde::de::DeserializeOwned;
use serde::Deserialize;

use super::curve::Curve;
use super::error::{field_item, object_item, SceneError};
use super::fields::ForceField;
use super::geometry::{Cuboid, Mesh, Plane, Shape, Sphere};
use super::ice::Ice;
use super::motion::{Path, MAX_ANGULAR, MAX_SPEED};
use super::scene::{curve_error, mesh_error, Friction, Object, Scene};
use super::texture::Texture;

/// The scene-file format this crate reads.
pub const FORMAT_VERSION: i64 = 1;

use nalgebra::Vector3;
use rcube_model::units::MM;

const TOP_KEYS: [&str; 5] = ["format_version", "name", "description", "object", "field"];
const OBJECT_TYPES: [&str; 4] = ["plane", "box", "sphere", "mesh"];
const FIELD_TYPES: [&str; 7] = ["viscosity", "magnet", "snap_line", "spring", "fixture_line", "fixture_plane", "fixture_curve"];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTexture {
    amplitude_mm: Option<f64>,
    wavelength_mm: Option<f64>,
    noise_mm: Option<f64>,
    seed: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIce {
    threshold_n: Option<f64>,
    slide_mm: Option<f64>,
    duration_s: Option<f64>,
    direction: Option<[f64; 3]>,
    stiffness_n_per_m: Option<f64>,
    damping_n_s_per_m: Option<f64>,
}

/// An object's `motion` table: `type` and the keys of that type.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMotion {
    #[serde(rename = "type")]
    kind: Option<String>,
    max_speed_mm_s: Option<f64>,
    max_angular_deg_s: Option<f64>,
    amplitude_mm: Option<[f64; 3]>,
    period_s: Option<f64>,
    phase_deg: Option<f64>,
    times_s: Option<Vec<f64>>,
    offsets_mm: Option<Vec<[f64; 3]>>,
    axis: Option<[f64; 3]>,
    angles_deg: Option<Vec<f64>>,
    repeat: Option<bool>,
}

const MOTION_TYPES: [&str; 3] = ["driven", "periodic", "keyframes"];

/// An `[[object]]` table of one type: its own keys and those every object takes.
macro_rules! object_table {
    ($name:ident { $($field:ident : $ty:ty),* $(,)? }) => {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct $name {
            #[serde(rename = "type")]
            _type: String,
            $($field: Option<$ty>,)*
            stiffness_n_per_m: Option<f64>,
            damping_n_s_per_m: Option<f64>,
            friction_static: Option<f64>,
            friction_dynamic: Option<f64>,
            texture: Option<RawTexture>,
            ice: Option<RawIce>,
            name: Option<String>,
            motion: Option<RawMotion>,
        }
        impl $name {
            fn common(&self) -> Common<'_> {
                Common {
                    stiffness: self.stiffness_n_per_m,
                    damping: self.damping_n_s_per_m,
                    mu_s: self.friction_static,
                    mu_d: self.friction_dynamic,
                    texture: self.texture.as_ref(),
                    ice: self.ice.as_ref(),
                    name: self.name.as_deref(),
                    motion: self.motion.as_ref(),
                }
            }
        }
    };
}

object_table!(RawPlane { point_mm: [f64; 3], normal: [f64; 3] });
object_table!(RawBox { center_mm: [f64; 3], size_mm: [f64; 3], rotation_deg: f64 });
object_table!(RawSphere { center_mm: [f64; 3], radius_mm: f64 });
object_table!(RawMesh { vertices_mm: Vec<[f64; 3]>, triangles: Vec<[u32; 3]> });

struct Common<'a> {
    stiffness: Option<f64>,
    damping: Option<f64>,
    mu_s: Option<f64>,
    mu_d: Option<f64>,
    texture: Option<&'a RawTexture>,
    ice: Option<&'a RawIce>,
    name: Option<&'a str>,
    motion: Option<&'a RawMotion>,
}

/// A `[[field]]` table of one type.
macro_rules! field_table {
    ($name:ident { $($field:ident : $ty:ty),* $(,)? }) => {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct $name {
            #[serde(rename = "type")]
            _type: String,
            $($field: Option<$ty>,)*
        }
    };
}

field_table!(RawViscosity { damping_n_s_per_m: f64 });
field_table!(RawMagnet { point_mm: [f64; 3], radius_mm: f64, stiffness_n_per_m: f64, damping_n_s_per_m: f64 });
field_table!(RawSnapLine {
    point_mm: [f64; 3],
    direction: [f64; 3],
    radius_mm: f64,
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64
});
field_table!(RawSpring { anchor_mm: [f64; 3], stiffness_n_per_m: f64, damping_n_s_per_m: f64 });
field_table!(RawFixtureLine {
    point_mm: [f64; 3],
    direction: [f64; 3],
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64,
    release_force_n: f64
});
field_table!(RawFixturePlane {
    point_mm: [f64; 3],
    normal: [f64; 3],
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64,
    release_force_n: f64
});
field_table!(RawFixtureCurve {
    points_mm: Vec<[f64; 3]>,
    spline: bool,
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64,
    release_force_n: f64,
});

fn mm3(v: [f64; 3]) -> Vector3<f64> {
    Vector3::from(v.map(|x| x * MM))
}

fn missing(item: &Option<String>, key: &str) -> SceneError {
    SceneError::new(item.clone(), Some(key), "missing")
}

fn need<T: Clone>(item: &Option<String>, v: &Option<T>, key: &str) -> Result<T, SceneError> {
    v.clone().ok_or_else(|| missing(item, key))
}

/// A table as one of the raw types; serde's message made to name the key.
fn table_as<T: DeserializeOwned>(item: &Option<String>, table: &toml::Table) -> Result<T, SceneError> {
    T::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
        let text = e.to_string();
        let text = text.trim();
        let (message, key) = match text.split_once("\nin `") {
            Some((m, k)) => (m.trim().to_string(), Some(k.trim_end_matches('`').to_string())),
            None => (text.to_string(), None),
        };
        // An unknown key: name it (inside its table, e.g. `texture.roughness`).
        let unknown = message.strip_prefix("unknown field `").and_then(|r| r.split_once('`')).map(|(k, _)| k.to_string());
        let key = match (key, unknown) {
            (Some(table), Some(k)) => Some(format!("{table}.{k}")),
            (None, Some(k)) => Some(k),
            (key, None) => key,
        };
        SceneError::new(item.clone(), key.as_deref(), message)
    })
}

fn common_object(item: &Option<String>, shape: Shape, c: Common<'_>) -> Result<Object, SceneError> {
    let stiffness = need(item, &c.stiffness, "stiffness_n_per_m")?;
    let damping = c.damping.unwrap_or(0.0);
    let mu_s = c.mu_s.unwrap_or(0.0);
    let mut o = Object::new(shape, stiffness).with_damping(damping);
    o.friction = Friction { mu_static: mu_s, mu_dynamic: c.mu_d.unwrap_or(mu_s) };
    if let Some(t) = c.texture {
        o.texture = Some(Texture {
            amplitude: need(item, &t.amplitude_mm, "texture.amplitude_mm")? * MM,
            wavelength: need(item, &t.wavelength_mm, "texture.wavelength_mm")? * MM,
            noise: t.noise_mm.unwrap_or(0.0) * MM,
            seed: t.seed.unwrap_or(0),
        });
    }
    if let Some(i) = c.ice {
        o.ice = Some(Ice {
            threshold: need(item, &i.threshold_n, "ice.threshold_n")?,
            slide: need(item, &i.slide_mm, "ice.slide_mm")? * MM,
            duration: need(item, &i.duration_s, "ice.duration_s")?,
            direction: Vector3::from(need(item, &i.direction, "ice.direction")?),
            stiffness: i.stiffness_n_per_m.unwrap_or(stiffness),
            damping: i.damping_n_s_per_m.unwrap_or(damping),
        });
    }
    o.name = c.name.map(str::to_string);
    if let Some(m) = c.motion {
        let path = motion_from(item, m)?;
        o = o.with_motion(path);
    }
    Ok(o)
}

/// A `motion` table as a path (its values checked with the scene: `Scene::new`).
fn motion_from(item: &Option<String>, m: &RawMotion) -> Result<Path, SceneError> {
    let expected = MOTION_TYPES.iter().map(|t| format!("\"{t}\"")).collect::<Vec<_>>().join(", ");
    let kind = match m.kind.as_deref() {
        None => return Err(SceneError::new(item.clone(), Some("motion.type"), format!("missing: give one of {expected}"))),
        Some(k) if MOTION_TYPES.contains(&k) => k,
        Some(k) => {
            return Err(SceneError::new(
                item.clone(),
                Some("motion.type"),
                format!("motion.type = {k:?}: unknown, give one of {expected}"),
            ))
        }
    };
    // The keys another type takes are an error here, not ignored.
    let given: [(&str, bool, &str); 10] = [
        ("max_speed_mm_s", m.max_speed_mm_s.is_some(), "driven"),
        ("max_angular_deg_s", m.max_angular_deg_s.is_some(), "driven"),
        ("amplitude_mm", m.amplitude_mm.is_some(), "periodic"),
        ("period_s", m.period_s.is_some(), "periodic"),
        ("phase_deg", m.phase_deg.is_some(), "periodic"),
        ("times_s", m.times_s.is_some(), "keyframes"),
        ("offsets_mm", m.offsets_mm.is_some(), "keyframes"),
        ("axis", m.axis.is_some(), "keyframes"),
        ("angles_deg", m.angles_deg.is_some(), "keyframes"),
        ("repeat", m.repeat.is_some(), "keyframes"),
    ];
    if let Some((key, _, owner)) = given.iter().find(|(_, set, owner)| *set && *owner != kind) {
        return Err(SceneError::new(
            item.clone(),
            Some(&format!("motion.{key}")),
            format!("a {owner} motion's key: a {kind} motion does not take it"),
        ));
    }
    Ok(match kind {
        "driven" => Path::Driven {
            max_speed: m.max_speed_mm_s.map_or(MAX_SPEED, |v| v * MM),
            max_angular: m.max_angular_deg_s.map_or(MAX_ANGULAR, f64::to_radians),
        },
        "periodic" => Path::Periodic {
            amplitude: mm3(need(item, &m.amplitude_mm, "motion.amplitude_mm")?),
            period: need(item, &m.period_s, "motion.period_s")?,
            phase: m.phase_deg.unwrap_or(0.0).to_radians(),
        },
        _ => {
            let times = need(item, &m.times_s, "motion.times_s")?;
            let offsets = need(item, &m.offsets_mm, "motion.offsets_mm")?.into_iter().map(mm3).collect();
            let angles =
                m.angles_deg.clone().unwrap_or_else(|| vec![0.0; times.len()]).into_iter().map(f64::to_radians).collect();
            Path::Keyframes {
                times,
                offsets,
                axis: m.axis.map_or(Vector3::z(), Vector3::from),
                angles,
                repeat: m.repeat.unwrap_or(false),
            }
        }
    })
}

fn type_of<'a>(item: &str, table: &'a toml::Table, types: &[&str]) -> Result<&'a str, SceneError> {
    let expected = types.iter().map(|t| format!("\"{t}\"")).collect::<Vec<_>>().join(", ");
    match table.get("type") {
        None => Err(SceneError::new(Some(item.into()), Some("type"), format!("missing: give one of {expected}"))),
        Some(toml::Value::String(s)) if types.contains(&s.as_str()) => Ok(s.as_str()),
        Some(v) => Err(SceneError::new(Some(item.into()), Some("type"), format!("type = {v}: unknown, give one of {expected}"))),
    }
}

fn object_from(index: usize, table: &toml::Table) -> Result<Object, SceneError> {
    let kind = type_of(&format!("object {index}"), table, &OBJECT_TYPES)?;
    let item = object_item(index, kind);
    let it = &item;
    match kind {
        "plane" => {
            let r: RawPlane = table_as(it, table)?;
            let point = mm3(need(it, &r.point_mm, "point_mm")?);
            let normal = Vector3::from(need(it, &r.normal, "normal")?);
            common_object(it, Shape::Plane(Plane { point, normal, offset: 0.0 }), r.common())
        }
        "box" => {
            let r: RawBox = table_as(it, table)?;
            let center = mm3(need(it, &r.center_mm, "center_mm")?);
            let size = mm3(need(it, &r.size_mm, "size_mm")?);
            let angle = r.rotation_deg.unwrap_or(0.0).to_radians();
            common_object(it, Shape::Box(Cuboid::new(center, size, angle)), r.common())
        }
        "sphere" => {
            let r: RawSphere = table_as(it, table)?;
            let center = mm3(need(it, &r.center_mm, "center_mm")?);
            let radius = need(it, &r.radius_mm, "radius_mm")? * MM;
            common_object(it, Shape::Sphere(Sphere { center, radius }), r.common())
        }
        _ => {
            let r: RawMesh = table_as(it, table)?;
            let vertices: Vec<Vector3<f64>> = need(it, &r.vertices_mm, "vertices_mm")?.into_iter().map(mm3).collect();
            let triangles = need(it, &r.triangles, "triangles")?;
            if let Some(k) = vertices.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
                let v = vertices[k].map(|x| x / MM);
                return Err(SceneError::new(
                    item.clone(),
                    Some(&format!("vertices_mm[{k}]")),
                    format!("vertices_mm[{k}] = [{}, {}, {}]: every coordinate must be a finite number", v[0], v[1], v[2]),
                ));
            }
            let n = vertices.len();
            let mesh = Mesh::new(vertices, &triangles).map_err(|e| mesh_error(&e, &triangles, n, item.clone()))?;
            common_object(it, Shape::Mesh(mesh), r.common())
        }
    }
}

fn field_from(index: usize, table: &toml::Table) -> Result<ForceField, SceneError> {
    let kind = type_of(&format!("field {index}"), table, &FIELD_TYPES)?;
    let item = field_item(index, kind);
    let it = &item;
    let b = |v: Option<f64>| v.unwrap_or(0.0);
    Ok(match kind {
        "viscosity" => {
            let r: RawViscosity = table_as(it, table)?;
            ForceField::Viscosity { damping: need(it, &r.damping_n_s_per_m, "damping_n_s_per_m")? }
        }
        "magnet" => {
            let r: RawMagnet = table_as(it, table)?;
            ForceField::Magnet {
                point: mm3(need(it, &r.point_mm, "point_mm")?),
                radius: need(it, &r.radius_mm, "radius_mm")? * MM,
                stiffness: need(it, &r.stiffness_n_per_m, "stiffness_n_per_m")?,
                damping: b(r.damping_n_s_per_m),
            }
        }
        "snap_line" => {
            let r: RawSnapLine = table_as(it, table)?;
            ForceField::SnapLine {
                point: mm3(need(it, &r.point_mm, "point_mm")?),
                direction: Vector3::from(need(it, &r.direction, "direction")?),
                radius: need(it, &r.radius_mm, "radius_mm")? * MM,
                stiffness: need(it, &r.stiffness_n_per_m, "stiffness_n_per_m")?,
                damping: b(r.damping_n_s_per_m),
            }
        }
        "spring" => {
            let r: RawSpring = table_as(it, table)?;
            ForceField::Spring {
                anchor: mm3(need(it, &r.anchor_mm, "anchor_mm")?),
                stiffness: need(it, &r.stiffness_n_per_m, "stiffness_n_per_m")?,
                damping: b(r.damping_n_s_per_m),
            }
        }
        "fixture_line" => {
            let r: RawFixtureLine = table_as(it, table)?;
            ForceField::FixtureLine {
                point: mm3(need(it, &r.point_mm, "point_mm")?),
                direction: Vector3::from(need(it, &r.direction, "direction")?),
                stiffness: need(it, &r.stiffness_n_per_m, "stiffness_n_per_m")?,
                damping: b(r.damping_n_s_per_m),
                release: r.release_force_n,
            }
        }
        "fixture_plane" => {
            let r: RawFixturePlane = table_as(it, table)?;
            ForceField::FixturePlane {
                point: mm3(need(it, &r.point_mm, "point_mm")?),
                normal: Vector3::from(need(it, &r.normal, "normal")?),
                stiffness: need(it, &r.stiffness_n_per_m, "stiffness_n_per_m")?,
                damping: b(r.damping_n_s_per_m),
                release: r.release_force_n,
            }
        }
        _ => {
            let r: RawFixtureCurve = table_as(it, table)?;
            let points = need(it, &r.points_mm, "points_mm")?.into_iter().map(mm3).collect();
            ForceField::FixtureCurve {
                curve: Curve::new(points, r.spline.unwrap_or(false)).map_err(|e| curve_error(&e, item.clone()))?,
                stiffness: need(it, &r.stiffness_n_per_m, "stiffness_n_per_m")?,
                damping: b(r.damping_n_s_per_m),
                release: r.release_force_n,
            }
        }
    })
}

/// The tables of an array-of-tables key (`[[object]]`, `[[field]]`).
fn tables<'a>(doc: &'a toml::Table, key: &str) -> Result<Vec<&'a toml::Table>, SceneError> {
    match doc.get(key) {
        None => Ok(Vec::new()),
        Some(toml::Value::Array(items)) => items
            .iter()
            .enumerate()
            .map(|(i, v)| match v {
                toml::Value::Table(t) => Ok(t),
                other => {
                    Err(SceneError::new(Some(format!("{key} {i}")), None, format!("must be a table ([[{key}]]), got {other}")))
                }
            })
            .collect(),
        Some(_) => Err(SceneError::new(None, Some(key), format!("must be an array of tables: write [[{key}]]"))),
    }
}

fn parse(text: &str) -> Result<Scene, SceneError> {
    let doc: toml::Table = toml::from_str(text).map_err(|e| SceneError::new(None, None, e.to_string().trim().to_string()))?;
    // The version first, so that a file of another version is not reported as typos.
    match doc.get("format_version") {
        None => {
            return Err(SceneError::new(
                None,
                Some("format_version"),
                format!("missing (give format_version = {FORMAT_VERSION})"),
            ))
        }
        Some(toml::Value::Integer(v)) if *v == FORMAT_VERSION => {}
        Some(v) => {
            return Err(SceneError::new(
                None,
                Some("format_version"),
                format!("format_version = {v} is not supported: this rcube reads format_version = {FORMAT_VERSION}"),
            ))
        }
    }
    if let Some(k) = doc.keys().find(|k| !TOP_KEYS.contains(&k.as_str())) {
        return Err(SceneError::new(
            None,
            Some(k),
            format!("unknown key at the top level (expected one of {})", TOP_KEYS.join(", ")),
        ));
    }
    let name = match doc.get("name") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => return Err(SceneError::new(None, Some("name"), format!("name = {v}: must be a string"))),
        None => return Err(SceneError::new(None, Some("name"), "missing")),
    };
    let description = match doc.get("description") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => return Err(SceneError::new(None, Some("description"), format!("description = {v}: must be a string"))),
        None => String::new(),
    };
    // Both are printed and drawn: text, not terminal codes.
    for (key, text, most) in [("name", &name, 200), ("description", &description, 2000)] {
        if !rcube_model::printable(text, most) {
            let shown: String = text.chars().take(40).collect();
            return Err(SceneError::new(
                None,
                Some(key),
                format!(
                    "{key} = {shown:?}: must be printable text of at most {most} characters (no control characters, \
                     no bidirectional marks)"
                ),
            ));
        }
    }
    let objects =
        tables(&doc, "object")?.into_iter().enumerate().map(|(i, t)| object_from(i, t)).collect::<Result<Vec<_>, _>>()?;
    let fields = tables(&doc, "field")?.into_iter().enumerate().map(|(i, t)| field_from(i, t)).collect::<Result<Vec<_>, _>>()?;
    Scene::new(name, description, objects, fields)
}

impl Scene {
    /// Parse and validate a scene file's text; `origin` names it in error messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scene, SceneError> {
        parse(text).map_err(|e| e.in_origin(origin))
    }

    /// Read, parse and validate a scene file.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Scene, SceneError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| SceneError::new(None, None, format!("cannot read the scene file: {e}")).in_origin(&shown))?;
        Scene::from_toml_str(&text, &shown)
    }
}
