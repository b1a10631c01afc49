//! What the loop takes from outside, swapped atomically as one value through a lock-free
//! triple buffer: which scene of the session's preloaded table to render, an external force
//! (a teleoperation link, a Python script) that adds to the scene under the same limits and
//! that the watchdog supervises, and the model-based compensation to add.

/// A force set from outside the loop, world frame (N); `seq` changes on every update, so the
/// watchdog sees a stream that stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct External {
    pub force: [f64; 3],
    pub seq: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlParams {
    /// The index of the scene to render in the session's table (`Servo::with_scenes`). An
    /// index past the table is a command fault (zero torque, latched), never silent.
    pub scene: u16,
    /// Added to what the scene renders (None: no external force, no watchdog).
    pub external: Option<External>,
    /// Add τ_g(θ), the gravity compensation (eq. 18).
    pub gravity_compensation: bool,
    /// Add the model's inverse dynamics M θ̈ + h for the measured motion (filtered θ̈).
    pub feedforward: bool,
}

impl Default for ControlParams {
    fn default() -> Self {
        ControlParams { scene: 0, external: None, gravity_compensation: true, feedforward: false }
    }
}

impl ControlParams {
    /// The same parameters rendering scene `i` of the table.
    pub fn with_scene(self, i: u16) -> ControlParams {
        ControlParams { scene: i, ..self }
    }
}
