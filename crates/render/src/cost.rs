//! A scene's worst-case cost per tick, estimated at load from what it holds, and the budget a
//! servo rate allows: a scene too heavy for the rate is refused before it runs, rather than
//! run at a fraction of the rate (whose passivity was never checked). The loop's timing
//! supervision (`safety::overrun`) catches what the estimate misses.
//!
//! The unit costs are the rendering benchmark's on the development machine (`make bench`,
//! docs/BENCHMARKS.md), rounded up: an object the handle is not touching costs about 50 ns
//! (5000 spheres took 260 µs a tick), a mesh's segment query through its hierarchy about
//! 0.6 µs plus 10 ns for each triangle it visits (counted at load on sampled segments: a mesh
//! of overlapping triangles defeats the hierarchy), and the contact work of the objects
//! touched at once about 2 µs (ten objects in contact with three fields, p99). A curve
//! fixture's search costs about 4 ns a segment in its worst case (every segment visited: the
//! hand at the centre of a 4096-segment circle took 14.7 µs), counted in full.

use super::fields::ForceField;
use super::geometry::Shape;
use super::scene::Scene;

/// A moving object's motion and transforms on top of its rendering (the benchmark's ten moving
/// objects: about 40 ns each).
pub const MOTION: f64 = 50e-9;
/// Per object, per field, per mesh query (the proxy's walk makes up to `proxy::MAX_STEPS`) and
/// per triangle it visits (the scan: 817 µs for 101 760 triangles), and the contact work (s).
pub const OBJECT: f64 = 50e-9;
pub const FIELD: f64 = 50e-9;
pub const MESH_QUERY: f64 = 0.6e-6;
pub const TRIANGLE: f64 = 10e-9;
pub const CONTACT: f64 = 2e-6;
/// Per segment of a curve fixture (s).
pub const SEGMENT: f64 = 4e-9;
/// The share of the period a scene may take: the rest is the tick's sensing, kinematics,
/// safety and the device's exchange, and room for the host's jitter.
pub const BUDGET_SHARE: f64 = 0.3;

/// The estimated worst-case cost of rendering `scene` once (s).
pub fn tick_cost(scene: &Scene) -> f64 {
    // A mesh: each of the walk's queries, and the triangles the worst sampled query visited
    // (a few through a sound hierarchy; all of them where the triangles overlap).
    let meshes: f64 = scene
        .objects()
        .iter()
        .filter_map(|o| match &o.shape {
            Shape::Mesh(m) => Some((MESH_QUERY + TRIANGLE * m.worst_visits as f64) * super::proxy::MAX_STEPS as f64),
            _ => None,
        })
        .sum();
    let contact = if scene.objects().is_empty() { 0.0 } else { CONTACT };
    let curves: f64 = scene
        .fields()
        .iter()
        .filter_map(|f| match f {
            ForceField::FixtureCurve { curve, .. } => Some(SEGMENT * curve.segments() as f64),
            _ => None,
        })
        .sum();
    let moving = scene.objects().iter().filter(|o| o.motion.is_some()).count() as f64;
    OBJECT * scene.objects().len() as f64 + MOTION * moving + FIELD * scene.fields().len() as f64 + meshes + contact + curves
}

/// Within the budget at `rate_hz`, or what is wrong and what would fit.
pub fn check_budget(scene: &Scene, rate_hz: f64) -> Result<(), String> {
    let cost = tick_cost(scene);
    let budget = BUDGET_SHARE / rate_hz;
    if cost <= budget {
        return Ok(());
    }
    // Rounded down, so that the rate it names does fit.
    let fits = (BUDGET_SHARE / cost).floor();
    Err(format!(
        "scene {:?} ({} objects, {} fields) costs about {:.2} µs a tick, over the budget of {:.2} µs at {rate_hz} Hz ({:.0} % \
         of the period); it fits at {}, or with fewer objects",
        scene.name(),
        scene.objects().len(),
        scene.fields().len(),
        cost * 1e6,
        budget * 1e6,
        BUDGET_SHARE * 100.0,
        if fits >= 100.0 { format!("a rate of {fits:.0} Hz or less") } else { "no rate the loop runs at".to_string() },
    ))
}
