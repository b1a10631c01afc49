//! The controller's force: what the device should apply to the hand, in the world frame,
//! from the handle's position and velocity. Here the basic fields (free space, a spring to a
//! point, damping) and an external force set from outside the loop (a teleoperation link,
//! a Python script), which the watchdog supervises. Parameters reach the loop through a
//! lock-free triple buffer (`ControlParams`).

/// A force field, world frame, positions relative to the workspace centre (m, N/m, N·s/m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Field {
    /// No force: the device is transparent (gravity compensation only).
    Free,
    /// F = −k (x − anchor) − b v.
    Spring { anchor: [f64; 3], stiffness: f64, damping: f64 },
    /// F = −b v.
    Damping { damping: f64 },
    /// A force set from outside; `seq` changes on every update (the watchdog watches it).
    External { force: [f64; 3], seq: u64 },
    /// A rendered scene: an index into the table of scenes the session preloads
    /// (`Servo::with_scenes`); the servo renders it (`render::render`), `force` gives zero.
    Scene(u16),
}

impl Field {
    pub const NAMES: [&'static str; 3] = ["free", "spring", "damping"];

    /// The built-in scenes by name, with their defaults.
    pub fn by_name(name: &str) -> Option<Field> {
        match name {
            "free" => Some(Field::Free),
            "spring" => Some(Field::Spring { anchor: [0.0; 3], stiffness: 200.0, damping: 2.0 }),
            "damping" => Some(Field::Damping { damping: 5.0 }),
            _ => None,
        }
    }

    /// Force on the hand (W), from the handle's position relative to the centre and velocity (W).
    #[inline]
    pub fn force(&self, x: &[f64; 3], v: &[f64; 3]) -> [f64; 3] {
        match *self {
            Field::Free => [0.0; 3],
            Field::Spring { anchor, stiffness, damping } => {
                std::array::from_fn(|i| -stiffness * (x[i] - anchor[i]) - damping * v[i])
            }
            Field::Damping { damping } => std::array::from_fn(|i| -damping * v[i]),
            Field::External { force, .. } => force,
            Field::Scene(_) => [0.0; 3],
        }
    }

    /// The scene table index of a rendered scene (None for the other fields).
    pub fn scene_index(&self) -> Option<usize> {
        match self {
            Field::Scene(i) => Some(*i as usize),
            _ => None,
        }
    }

    /// The sequence number of an external force (None for the local fields).
    pub fn external_seq(&self) -> Option<u64> {
        match self {
            Field::External { seq, .. } => Some(*seq),
            _ => None,
        }
    }
}

/// Everything the loop takes from outside, swapped atomically as one value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlParams {
    pub field: Field,
    /// Add τ_g(θ), the gravity compensation.
    pub gravity_compensation: bool,
    /// Add the model's inverse dynamics M θ̈ + h for the measured motion (filtered θ̈).
    pub feedforward: bool,
}

impl Default for ControlParams {
    fn default() -> Self {
        ControlParams { field: Field::Free, gravity_compensation: true, feedforward: false }
    }
}
