//! Haptic rendering of scenes: constraints of any stiffness through a god-object (proxy),
//! friction on the proxy (stick-slip), the ice slip effect, orange-skin texture and force
//! fields. World frame W relative to the workspace centre, SI (m, N, N/m, N·s/m); the force
//! is what the device applies to the hand.
//!
//! A [`Scene`] is immutable (from a scene file, `scene_file`, or built in code) and a
//! [`SceneState`] holds the per-tick working state (each object's proxy, friction and ice
//! state). [`render`] is the tick: it does not allocate, and a state given another scene
//! resets itself for it (swap scenes by passing another one).
//!
//! Each object has its own proxy and the forces add up, so two objects touched at once each
//! push with their own stiffness. A shape the handle is inside when the scene starts (or is
//! swapped in) is not felt until the handle has left it: no jolt on a swap.
//!
//! Modules: `geometry` (shapes, continuous collision), `proxy` (the god-object), `contact`
//! (friction, texture, damping per object), `texture`, `ice` (and `feedforward`, its torque
//! from the model's inverse dynamics), `fields` (and `curve`, a curve fixture's), `passivity`,
//! `scene` / `scene_file` (types, TOML), `shipped` (the scenes a session names), `state`.

pub mod bvh;
pub mod contact;
pub mod cost;
pub mod curve;
pub mod drawing;
pub mod error;
pub mod feedforward;
pub mod fields;
pub mod geometry;
pub mod ice;
pub mod motion;
pub mod passivity;
pub mod proxy;
pub mod scene;
pub mod scene_file;
pub mod shipped;
pub mod state;
pub mod texture;

pub use curve::Curve;
pub use drawing::drawing;
pub use error::SceneError;
pub use feedforward::feedforward_torque;
pub use fields::{ForceField, Hold};
pub use geometry::{Cuboid, Mesh, Plane, Shape, Sphere};
pub use ice::{DesiredMotion, Ice, IcePhase};
pub use motion::{Path, Pose, PoseUpdate};
pub use passivity::{MeasuredZWidth, PassivityPolicy, PassivityReport};
pub use scene::MAX_RELEASING;
pub use scene::{Friction, Object, Scene};
pub use shipped::{scene_names, FieldParams};
pub use state::{ObjectState, SceneState};
pub use texture::Texture;

pub use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// One tick's result.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rendered {
    /// On the hand, W (N): every object's contact, the ice springs and the fields.
    pub force: Vector3<f64>,
    /// The deepest penetration below a surface (m), 0 without contact.
    pub penetration: f64,
    pub in_contact: bool,
    /// How many objects the handle touches.
    pub contacts: usize,
    /// The object of the deepest contact.
    pub object: Option<usize>,
    /// Its proxy on the (textured) surface, W relative to the centre (m); the device point
    /// without contact.
    pub proxy: Vector3<f64>,
    /// Its normal force direction (zero without contact) and size (N).
    pub normal: Vector3<f64>,
    pub normal_force: f64,
    /// Whether its friction is sliding.
    pub sliding: bool,
    /// The motion an ice slide drives the handle along, for the servo's feed-forward.
    pub desired: Option<DesiredMotion>,
}

/// Render one tick: the device point x (W relative to the workspace centre, m) moving at v
/// (m/s), at session time t (s). A non-finite x, v or t gives zero force and leaves the
/// state as it was.
pub fn render(scene: &Scene, state: &mut SceneState, x: Vector3<f64>, v: Vector3<f64>, t: f64) -> Rendered {
    let mut out = Rendered { proxy: x, ..Rendered::default() };
    if !(x.iter().chain(v.iter()).all(|c| c.is_finite()) && t.is_finite()) {
        out.proxy = Vector3::zeros();
        return out;
    }
    if state.scene_id() != scene.id() || state.objects.len() != scene.objects().len() {
        state.bind(scene);
    }
    let mut f = Vector3::zeros();
    for (i, (obj, st)) in scene.objects().iter().zip(state.objects.iter_mut()).enumerate() {
        let c = contact::render_object(obj, i, st, x, v, t);
        f += c.force;
        if c.touching {
            out.contacts += 1;
            if !out.in_contact || c.depth > out.penetration {
                out.in_contact = true;
                out.penetration = c.depth;
                out.object = Some(i);
                out.proxy = c.proxy;
                out.normal = c.normal;
                out.normal_force = c.normal_force;
                out.sliding = c.sliding;
            }
        }
        if c.desired.is_some() {
            out.desired = c.desired;
        }
    }
    // The releasing fixtures' holds, in field order (the scene has at most MAX_RELEASING).
    let mut slot = 0;
    for field in scene.fields() {
        let force = if field.release().is_some() {
            slot += 1;
            field.force_held(x, v, &mut state.holds[slot - 1])
        } else {
            field.force(x, v)
        };
        f += force;
    }
    out.force = f;
    out
}
