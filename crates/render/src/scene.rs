//! A scene: objects (a shape with its stiffness, damping, friction and optional texture and
//! ice) and force fields, in SI, world frame W relative to the workspace centre. Immutable
//! once built and validated (`Scene::new`, or a scene file: `scene_file`); `Clone`, and
//! cheap to share behind an `Arc`.

use std::sync::atomic::{AtomicU64, Ordering};

use super::curve::{CurveError, MAX_SEGMENTS, MIN_SEGMENT, SPLINE_STEP};
use super::error::{field_item, num, object_item, vec3, SceneError};
use super::fields::ForceField;
use super::geometry::{perp, unit, Cuboid, Mesh, MeshError, Plane, Shape, Sphere};
use super::ice::{Ice, MAX_ACCELERATION, MAX_SLIDE, MIN_DURATION, MIN_TANGENTIAL, PEAK_ACCELERATION};
use super::motion::{Motion, Path, MAX_ANGULAR, MAX_OFFSET, MAX_SPEED};
use super::texture::Texture;

use nalgebra::Vector3;
use rcube_model::units::MM;

/// The most fixtures with a release force a scene may have: their holds are kept inline, so
/// that a state sized for a scene's objects takes any scene's fixtures.
pub const MAX_RELEASING: usize = 32;

/// Coulomb friction of a surface, through the proxy: it sticks until the tangential force
/// exceeds μ_s times the normal force, then slides with μ_d.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Friction {
    pub mu_static: f64,
    pub mu_dynamic: f64,
}

impl Friction {
    pub const NONE: Friction = Friction { mu_static: 0.0, mu_dynamic: 0.0 };
}

/// One object of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub shape: Shape,
    /// N/m.
    pub stiffness: f64,
    /// Along the contact normal (N·s/m).
    pub damping: f64,
    pub friction: Friction,
    /// Plane and box only.
    pub texture: Option<Texture>,
    /// Plane and box only.
    pub ice: Option<Ice>,
    /// How it moves; None: it stays where it was defined (and costs a tick nothing more).
    pub motion: Option<Motion>,
    /// What the live session's `move_object` may call it.
    pub name: Option<String>,
}

impl Object {
    pub fn new(shape: Shape, stiffness: f64) -> Object {
        Object { shape, stiffness, damping: 0.0, friction: Friction::NONE, texture: None, ice: None, motion: None, name: None }
    }

    /// A plane through `point` (m) facing `normal` (any length).
    pub fn plane(point: Vector3<f64>, normal: Vector3<f64>, stiffness: f64) -> Result<Object, SceneError> {
        let p = Plane::new(point, normal)
            .ok_or_else(|| SceneError::new(None, Some("normal"), format!("normal = {}: must not be zero", vec3(normal))))?;
        Ok(Object::new(Shape::Plane(p), stiffness))
    }

    /// A sphere (m).
    pub fn sphere(center: Vector3<f64>, radius: f64, stiffness: f64) -> Object {
        Object::new(Shape::Sphere(Sphere { center, radius }), stiffness)
    }

    /// A box of edge lengths `size` (m) turned by `angle` (rad) about z(W).
    pub fn cuboid(center: Vector3<f64>, size: Vector3<f64>, angle: f64, stiffness: f64) -> Object {
        Object::new(Shape::Box(Cuboid::new(center, size, angle)), stiffness)
    }

    /// A triangle mesh (m); triangles counter-clockwise seen from outside.
    pub fn mesh(vertices: Vec<Vector3<f64>>, triangles: &[[u32; 3]], stiffness: f64) -> Result<Object, SceneError> {
        let n = vertices.len();
        let m = Mesh::new(vertices, triangles).map_err(|e| mesh_error(&e, triangles, n, None))?;
        Ok(Object::new(Shape::Mesh(m), stiffness))
    }

    pub fn with_damping(mut self, damping: f64) -> Object {
        self.damping = damping;
        self
    }

    pub fn with_friction(mut self, mu_static: f64, mu_dynamic: f64) -> Object {
        self.friction = Friction { mu_static, mu_dynamic };
        self
    }

    pub fn with_texture(mut self, texture: Texture) -> Object {
        self.texture = Some(texture);
        self
    }

    pub fn with_ice(mut self, ice: Ice) -> Object {
        self.ice = Some(ice);
        self
    }

    /// Moving along `path`, turning about the shape's pivot (`Object::pivot`).
    pub fn with_motion(mut self, path: Path) -> Object {
        self.motion = Some(Motion { path, pivot: self.pivot() });
        self
    }

    /// Driven by the application's pose updates, up to the fastest any object may move.
    pub fn driven(self) -> Object {
        self.with_motion(Path::Driven { max_speed: MAX_SPEED, max_angular: MAX_ANGULAR })
    }

    pub fn with_name(mut self, name: impl Into<String>) -> Object {
        self.name = Some(name.into());
        self
    }

    /// The point a motion turns the object about: the plane's point, the centre of a box or
    /// sphere, the centre of a mesh's bounding sphere (W, m).
    pub fn pivot(&self) -> Vector3<f64> {
        match &self.shape {
            Shape::Plane(p) => p.point,
            Shape::Box(b) => b.center,
            Shape::Sphere(s) => s.center,
            Shape::Mesh(m) => m.bound_center,
        }
    }

    /// Whether the application may move it (`SceneState::drive`).
    pub fn is_driven(&self) -> bool {
        matches!(self.motion, Some(Motion { path: Path::Driven { .. }, .. }))
    }

    pub fn kind(&self) -> &'static str {
        self.shape.kind()
    }
}

/// A mesh construction error in the scene file's terms.
pub(crate) fn mesh_error(e: &MeshError, triangles: &[[u32; 3]], vertices: usize, item: Option<String>) -> SceneError {
    match *e {
        MeshError::Empty => SceneError::new(item, Some("triangles"), "a mesh needs at least one triangle (the list is empty)"),
        MeshError::IndexOutOfRange { triangle, index } => SceneError::new(
            item,
            Some(&format!("triangles[{triangle}]")),
            format!(
                "{:?}: vertex index {index} is out of range (the mesh has {vertices} vertices, indices 0..{})",
                triangles[triangle],
                vertices.saturating_sub(1)
            ),
        ),
        MeshError::Degenerate { triangle, area } => SceneError::new(
            item,
            Some(&format!("triangles[{triangle}]")),
            format!(
                "{:?}: degenerate triangle (area {} mm²): its corners must not be collinear",
                triangles[triangle],
                area / (MM * MM)
            ),
        ),
    }
}

/// A curve construction error in the scene file's terms (`points_mm`, `spline`).
pub fn curve_error(e: &CurveError, item: Option<String>) -> SceneError {
    let mm = |p: Vector3<f64>| vec3(p.map(|x| x / MM));
    match *e {
        CurveError::TooFewPoints { points } => SceneError::new(
            item,
            Some("points_mm"),
            format!("points_mm has {points} point{}: a curve needs at least 2", if points == 1 { "" } else { "s" }),
        ),
        CurveError::NonFinite { index, point } => {
            let key = format!("points_mm[{index}]");
            SceneError::new(item, Some(&key), format!("{key} = {}: every coordinate must be a finite number", mm(point)))
        }
        CurveError::Repeated { index, point, gap } => {
            let key = format!("points_mm[{index}]");
            SceneError::new(
                item,
                Some(&key),
                format!(
                    "{key} = {} is {} mm from points_mm[{}]: consecutive points must be at least {} mm apart (a segment needs a direction)",
                    mm(point),
                    gap / MM,
                    index - 1,
                    MIN_SEGMENT / MM
                ),
            )
        }
        CurveError::TooManySegments { points, segments, spline: true } => SceneError::new(
            item,
            Some("spline"),
            format!(
                "spline = true: the spline through {points} points samples to {segments} segments of at most {} mm, over {MAX_SEGMENTS}: give a shorter curve",
                SPLINE_STEP / MM
            ),
        ),
        CurveError::TooManySegments { points, segments, spline: false } => SceneError::new(
            item,
            Some("points_mm"),
            format!("points_mm has {points} points, {segments} segments: over {MAX_SEGMENTS}, give fewer"),
        ),
    }
}

static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// A validated scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    id: u64,
    name: String,
    description: String,
    objects: Vec<Object>,
    fields: Vec<ForceField>,
    /// Objects and no field with a stiffness: at start its force waits for a small one
    /// (`Safety::limit_force`); a spring or magnet, whose force may never be small, ramps in.
    waits_at_start: bool,
}

impl Scene {
    /// Validate and build a scene; directions and normals are normalised. Errors name the
    /// object or field by index and type and the key as the scene file writes it.
    pub fn new(
        name: impl Into<String>,
        description: impl Into<String>,
        mut objects: Vec<Object>,
        mut fields: Vec<ForceField>,
    ) -> Result<Scene, SceneError> {
        for (i, o) in objects.iter_mut().enumerate() {
            check_object(i, o)?;
        }
        check_names(&objects)?;
        for (i, f) in fields.iter_mut().enumerate() {
            check_field(i, f)?;
        }
        check_releasing(&fields)?;
        let waits_at_start = !objects.is_empty() && fields.iter().all(|f| f.stiffness_damping().0 == 0.0);
        Ok(Scene {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            name: name.into(),
            description: description.into(),
            objects,
            fields,
            waits_at_start,
        })
    }

    /// A scene with nothing in it (free space).
    pub fn empty(name: impl Into<String>) -> Scene {
        Scene::new(name, "", Vec::new(), Vec::new()).expect("an empty scene is valid")
    }

    /// Identifies this scene (clones share it): the rendering state resets when it changes.
    pub fn id(&self) -> u64 {
        self.id
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn description(&self) -> &str {
        &self.description
    }

    /// Whether its force waits for a small one at start rather than ramp in.
    pub fn waits_at_start(&self) -> bool {
        self.waits_at_start
    }

    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    pub fn fields(&self) -> &[ForceField] {
        &self.fields
    }
}

fn finite3(v: Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// `key = value (file units): must be ...`
fn bad(item: &Option<String>, key: &str, value: String, why: &str) -> SceneError {
    SceneError::new(item.clone(), Some(key), format!("{key} = {value}: {why}"))
}

fn positive(item: &Option<String>, key: &str, x: f64, unit: f64) -> Result<(), SceneError> {
    if !x.is_finite() {
        return Err(bad(item, key, num(x / unit), "must be a finite number"));
    }
    if x <= 0.0 {
        return Err(bad(item, key, num(x / unit), "must be positive"));
    }
    Ok(())
}

fn non_negative(item: &Option<String>, key: &str, x: f64, unit: f64) -> Result<(), SceneError> {
    if !x.is_finite() {
        return Err(bad(item, key, num(x / unit), "must be a finite number"));
    }
    if x < 0.0 {
        return Err(bad(item, key, num(x / unit), "must not be negative"));
    }
    Ok(())
}

fn finite_point(item: &Option<String>, key: &str, p: Vector3<f64>) -> Result<(), SceneError> {
    if !finite3(p) {
        return Err(bad(item, key, vec3(p.map(|x| x / MM)), "every coordinate must be a finite number"));
    }
    Ok(())
}

/// A direction: finite, not zero; returns it normalised.
fn direction(item: &Option<String>, key: &str, d: Vector3<f64>) -> Result<Vector3<f64>, SceneError> {
    if !finite3(d) {
        return Err(bad(item, key, vec3(d), "every component must be a finite number"));
    }
    unit(d).ok_or_else(|| bad(item, key, vec3(d), "must not be zero"))
}

fn check_object(i: usize, o: &mut Object) -> Result<(), SceneError> {
    let item = object_item(i, o.kind());
    let it = &item;
    match &mut o.shape {
        Shape::Plane(p) => {
            finite_point(it, "point_mm", p.point)?;
            let n = direction(it, "normal", p.normal)?;
            *p = Plane::new(p.point, n).expect("a unit normal");
        }
        Shape::Box(b) => {
            finite_point(it, "center_mm", b.center)?;
            let size = b.half.map(|h| 2.0 * h);
            if !finite3(size) || size.iter().any(|&s| s <= 0.0) {
                return Err(bad(it, "size_mm", vec3(size.map(|s| s / MM)), "every edge length must be a positive finite number"));
            }
            if !b.angle.is_finite() {
                return Err(bad(it, "rotation_deg", num(b.angle.to_degrees()), "must be a finite number"));
            }
            *b = Cuboid::new(b.center, size, b.angle);
        }
        Shape::Sphere(s) => {
            finite_point(it, "center_mm", s.center)?;
            positive(it, "radius_mm", s.radius, MM)?;
        }
        Shape::Mesh(m) => {
            if let Some(k) = m.vertices.iter().position(|v| !finite3(*v)) {
                let key = format!("vertices_mm[{k}]");
                return Err(bad(it, &key, vec3(m.vertices[k].map(|x| x / MM)), "every coordinate must be a finite number"));
            }
            if m.triangles.is_empty() {
                return Err(SceneError::new(
                    item.clone(),
                    Some("triangles"),
                    "a mesh needs at least one triangle (the list is empty)",
                ));
            }
        }
    }
    positive(it, "stiffness_n_per_m", o.stiffness, 1.0)?;
    non_negative(it, "damping_n_s_per_m", o.damping, 1.0)?;
    let f = o.friction;
    non_negative(it, "friction_static", f.mu_static, 1.0)?;
    non_negative(it, "friction_dynamic", f.mu_dynamic, 1.0)?;
    if f.mu_dynamic > f.mu_static {
        return Err(bad(
            it,
            "friction_dynamic",
            num(f.mu_dynamic),
            &format!("must not exceed friction_static = {} (μ_d ≤ μ_s)", f.mu_static),
        ));
    }
    let flat = matches!(o.shape, Shape::Plane(_) | Shape::Box(_));
    if let Some(t) = &o.texture {
        if !flat {
            return Err(SceneError::new(
                item.clone(),
                Some("texture"),
                format!("a texture needs flat faces: give it to a plane or a box, not a {}", o.kind()),
            ));
        }
        non_negative(it, "texture.amplitude_mm", t.amplitude, MM)?;
        positive(it, "texture.wavelength_mm", t.wavelength, MM)?;
        non_negative(it, "texture.noise_mm", t.noise, MM)?;
    }
    if let Some(ice) = &mut o.ice {
        if !flat {
            return Err(SceneError::new(
                item.clone(),
                Some("ice"),
                format!("the ice slide runs along a flat face: give it to a plane or a box, not a {}", o.kind()),
            ));
        }
        positive(it, "ice.threshold_n", ice.threshold, 1.0)?;
        positive(it, "ice.slide_mm", ice.slide, MM)?;
        if !(ice.duration >= MIN_DURATION && ice.duration.is_finite()) {
            return Err(bad(
                it,
                "ice.duration_s",
                num(ice.duration),
                &format!("must be at least 1/7 s = {MIN_DURATION:.4} s (the hand's 7 Hz bandwidth) and finite"),
            ));
        }
        // The slide drives the hand: its length and acceleration stay within what a hand follows.
        if ice.slide > MAX_SLIDE {
            return Err(bad(it, "ice.slide_mm", num(ice.slide / MM), &format!("must be at most {} mm", MAX_SLIDE / MM)));
        }
        let peak = PEAK_ACCELERATION * ice.slide / (ice.duration * ice.duration);
        if peak > MAX_ACCELERATION {
            let shortest = (PEAK_ACCELERATION * ice.slide / MAX_ACCELERATION).sqrt();
            return Err(bad(
                it,
                "ice.duration_s",
                num(ice.duration),
                &format!(
                    "the slide would accelerate the hand at {peak:.3} m/s², over {MAX_ACCELERATION} m/s²: give it at least {shortest:.4} s"
                ),
            ));
        }
        ice.direction = direction(it, "ice.direction", ice.direction)?;
        if let Shape::Plane(p) = &o.shape {
            if perp(ice.direction, p.normal).norm() < MIN_TANGENTIAL {
                return Err(bad(
                    it,
                    "ice.direction",
                    vec3(ice.direction),
                    &format!("must run along the plane (normal {}), not into it", vec3(p.normal)),
                ));
            }
        }
        positive(it, "ice.stiffness_n_per_m", ice.stiffness, 1.0)?;
        non_negative(it, "ice.damping_n_s_per_m", ice.damping, 1.0)?;
    }
    let (pivot, ice) = (o.pivot(), o.ice.is_some());
    if let Some(m) = &mut o.motion {
        // The pivot follows the shape as validated (a normalised plane keeps its point).
        m.pivot = pivot;
        check_motion(it, &mut m.path, ice)?;
    }
    Ok(())
}

fn check_motion(it: &Option<String>, path: &mut Path, ice: bool) -> Result<(), SceneError> {
    if ice {
        return Err(SceneError::new(
            it.clone(),
            Some("motion"),
            "the ice slide drives the hand along a surface that stays put: give an object either ice or a motion",
        ));
    }
    match path {
        Path::Driven { max_speed, max_angular } => {
            positive(it, "motion.max_speed_mm_s", *max_speed, MM)?;
            positive(it, "motion.max_angular_deg_s", *max_angular, 1f64.to_radians())?;
        }
        Path::Periodic { amplitude, period, phase } => {
            finite_point(it, "motion.amplitude_mm", *amplitude)?;
            positive(it, "motion.period_s", *period, 1.0)?;
            if !phase.is_finite() {
                return Err(bad(it, "motion.phase_deg", num(phase.to_degrees()), "must be a finite number"));
            }
        }
        Path::Keyframes { times, offsets, axis, angles, .. } => {
            if times.is_empty() || offsets.len() != times.len() || angles.len() != times.len() {
                return Err(SceneError::new(
                    it.clone(),
                    Some("motion.times_s"),
                    format!(
                        "{} times, {} offsets and {} angles: give one of each per keyframe, at least one",
                        times.len(),
                        offsets.len(),
                        angles.len()
                    ),
                ));
            }
            if times[0] != 0.0 {
                return Err(bad(it, "motion.times_s", num(times[0]), "the first keyframe is at 0 s"));
            }
            if let Some(k) = (1..times.len()).find(|&k| !(times[k] > times[k - 1] && times[k].is_finite())) {
                return Err(bad(
                    it,
                    &format!("motion.times_s[{k}]"),
                    num(times[k]),
                    "each time must be finite and after the one before",
                ));
            }
            if let Some(k) = offsets.iter().position(|o| !finite3(*o) || o.norm() > MAX_OFFSET) {
                return Err(bad(
                    it,
                    &format!("motion.offsets_mm[{k}]"),
                    vec3(offsets[k].map(|x| x / MM)),
                    &format!("must be finite and within {} mm of where the object is defined", MAX_OFFSET / MM),
                ));
            }
            if let Some(k) = angles.iter().position(|a| !a.is_finite()) {
                return Err(bad(it, &format!("motion.angles_deg[{k}]"), num(angles[k].to_degrees()), "must be a finite number"));
            }
            *axis = direction(it, "motion.axis", *axis)?;
        }
    }
    let (v, w) = path.peak_speeds();
    if v > MAX_SPEED {
        return Err(SceneError::new(
            it.clone(),
            Some("motion"),
            format!("moves at up to {:.0} mm/s: at most {:.0} mm/s", v / MM, MAX_SPEED / MM),
        ));
    }
    if w > MAX_ANGULAR {
        return Err(SceneError::new(
            it.clone(),
            Some("motion"),
            format!("turns at up to {:.0} °/s: at most {:.0} °/s", w.to_degrees(), MAX_ANGULAR.to_degrees()),
        ));
    }
    Ok(())
}

/// A name names one object.
fn check_names(objects: &[Object]) -> Result<(), SceneError> {
    for (i, o) in objects.iter().enumerate() {
        let Some(name) = &o.name else { continue };
        if name.is_empty() {
            return Err(SceneError::new(object_item(i, o.kind()), Some("name"), "name = \"\": give a name, or none"));
        }
        if let Some(j) = objects[..i].iter().position(|p| p.name.as_ref() == Some(name)) {
            return Err(SceneError::new(
                object_item(i, o.kind()),
                Some("name"),
                format!("name = {name:?}: object {j} has that name already"),
            ));
        }
    }
    Ok(())
}

/// The index of the object `name` names: its name, or its index written as a number.
impl Scene {
    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.objects
            .iter()
            .position(|o| o.name.as_deref() == Some(name))
            .or_else(|| name.parse::<usize>().ok().filter(|&i| i < self.objects.len()))
    }
}

fn check_field(i: usize, f: &mut ForceField) -> Result<(), SceneError> {
    let item = field_item(i, f.kind());
    let it = &item;
    let (k, b) = f.stiffness_damping();
    match f {
        ForceField::Viscosity { .. } => {}
        ForceField::Magnet { point, radius, .. } => {
            finite_point(it, "point_mm", *point)?;
            positive(it, "radius_mm", *radius, MM)?;
        }
        ForceField::SnapLine { point, direction: d, radius, .. } => {
            finite_point(it, "point_mm", *point)?;
            *d = direction(it, "direction", *d)?;
            positive(it, "radius_mm", *radius, MM)?;
        }
        ForceField::Spring { anchor, .. } => finite_point(it, "anchor_mm", *anchor)?,
        ForceField::FixtureLine { point, direction: d, .. } => {
            finite_point(it, "point_mm", *point)?;
            *d = direction(it, "direction", *d)?;
        }
        ForceField::FixturePlane { point, normal, .. } => {
            finite_point(it, "point_mm", *point)?;
            *normal = direction(it, "normal", *normal)?;
        }
        // Checked when built (`Curve::new`).
        ForceField::FixtureCurve { .. } => {}
    }
    if !matches!(f, ForceField::Viscosity { .. }) {
        positive(it, "stiffness_n_per_m", k, 1.0)?;
    }
    non_negative(it, "damping_n_s_per_m", b, 1.0)?;
    if let Some(r) = f.release() {
        positive(it, "release_force_n", r, 1.0)?;
    }
    Ok(())
}

/// At most `MAX_RELEASING` fixtures with a release force (their holds are inline).
fn check_releasing(fields: &[ForceField]) -> Result<(), SceneError> {
    let over = fields.iter().enumerate().filter(|(_, f)| f.release().is_some()).nth(MAX_RELEASING);
    match over {
        None => Ok(()),
        Some((i, f)) => Err(SceneError::new(
            field_item(i, f.kind()),
            Some("release_force_n"),
            format!(
                "release_force_n = {}: a scene takes at most {MAX_RELEASING} fixtures with a release force",
                num(f.release().unwrap_or(0.0))
            ),
        )),
    }
}
