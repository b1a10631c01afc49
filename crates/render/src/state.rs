//! The per-tick working state of a scene: each object's proxy, contact and friction state
//! and ice phase, and each releasing fixture's hold. Sized once (`SceneState::new`,
//! `with_capacity`; the holds are inline, `MAX_RELEASING` of them): rendering a tick does not
//! allocate. Binding to another scene resets it, without allocating within the capacity.

use super::fields::Hold;
use super::ice::IceState;
use super::motion::{MotionState, Path, PoseUpdate};
use super::scene::{Scene, MAX_RELEASING};

use nalgebra::Vector3;

/// One object's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObjectState {
    pub(crate) ready: bool,
    pub(crate) proxy: Vector3<f64>,
    pub(crate) in_contact: bool,
    pub(crate) sliding: bool,
    pub(crate) ice: IceState,
    /// A moving object's pose (its proxy is in its rest frame).
    pub(crate) motion: MotionState,
}

impl ObjectState {
    /// The proxy on the untextured surface (W, m; for a moving object, in its rest frame:
    /// where the scene defines it); None before the first tick.
    pub fn proxy(&self) -> Option<Vector3<f64>> {
        self.ready.then_some(self.proxy)
    }

    pub fn in_contact(&self) -> bool {
        self.in_contact
    }

    /// Whether friction is sliding (rather than sticking).
    pub fn sliding(&self) -> bool {
        self.sliding
    }

    pub fn ice(&self) -> &IceState {
        &self.ice
    }

    /// Its pose and the velocities of its motion (at rest for an object that does not move).
    pub fn motion(&self) -> &MotionState {
        &self.motion
    }
}

/// The working state for rendering one scene at a time.
#[derive(Clone, Debug, Default)]
pub struct SceneState {
    scene: u64,
    pub(crate) objects: Vec<ObjectState>,
    /// The releasing fixtures' holds, in the order of the scene's fields.
    pub(crate) holds: [Hold; MAX_RELEASING],
}

impl SceneState {
    /// A state for `scene`.
    pub fn new(scene: &Scene) -> SceneState {
        let mut s = SceneState::with_capacity(scene.objects().len());
        s.bind(scene);
        s
    }

    /// A state that can take any scene of up to `objects` objects without allocating.
    pub fn with_capacity(objects: usize) -> SceneState {
        SceneState { scene: 0, objects: Vec::with_capacity(objects), holds: Default::default() }
    }

    pub fn capacity(&self) -> usize {
        self.objects.capacity()
    }

    /// Forget every proxy, contact and ice phase, and every fixture's release: the next tick
    /// starts the scene afresh (each proxy at the handle; an object the handle is inside is
    /// felt once it has left; every fixture holds).
    pub fn reset(&mut self) {
        for o in &mut self.objects {
            *o = ObjectState::default();
        }
        self.holds = Default::default();
    }

    /// Reset for `scene`; false if it has more objects than the capacity (then this
    /// allocates).
    pub fn bind(&mut self, scene: &Scene) -> bool {
        let n = scene.objects().len();
        let fits = n <= self.objects.capacity();
        self.objects.clear();
        self.objects.resize(n, ObjectState::default());
        self.holds = Default::default();
        self.scene = scene.id();
        fits
    }

    /// The scene this state belongs to (its `Scene::id`, 0 before any).
    pub fn scene_id(&self) -> u64 {
        self.scene
    }

    pub fn object(&self, i: usize) -> Option<&ObjectState> {
        self.objects.get(i)
    }

    /// Whether field `i` of `scene` (a fixture with a release force) is released now; None for
    /// another field.
    pub fn released(&self, scene: &Scene, i: usize) -> Option<bool> {
        let fields = scene.fields();
        fields.get(i)?.release()?;
        let slot = fields[..i].iter().filter(|f| f.release().is_some()).count();
        Some(self.holds[slot].released())
    }

    /// A pose update for driven object i of `scene`, arrived at t (s): the object moves toward
    /// it from the next tick. False (and nothing changes) for another scene than the one this
    /// state is bound to, an object not driven or not there, or a time that is not finite.
    pub fn drive(&mut self, scene: &Scene, i: usize, update: &PoseUpdate, t: f64) -> bool {
        let max_speed = match scene.objects().get(i).and_then(|o| o.motion.as_ref()).map(|m| &m.path) {
            Some(Path::Driven { max_speed, .. }) => *max_speed,
            _ => return false,
        };
        if self.scene != scene.id() || !t.is_finite() || !update.is_sane(max_speed) {
            return false;
        }
        match self.objects.get_mut(i) {
            Some(o) => {
                o.motion.drive(update, t);
                true
            }
            None => false,
        }
    }
}
