//! What the loop takes from outside, swapped atomically as one value through a lock-free
//! triple buffer: which scene of the session's preloaded table to render, an external force
//! (a teleoperation link, a Python script) that adds to the scene under the same limits and
//! that the watchdog supervises, the model-based compensation to add, a point to hold the
//! handle at, and the operating mode a live session's client sets.

/// A force set from outside the loop, world frame (N); `seq` changes on every update, so the
/// watchdog sees a stream that stops. A teleoperation link brings a watchdog of its own
/// (`watchdog`: timeout and ramp, s), tighter than the session's: only the smaller of each is
/// used, so a sender can tighten the watchdog but never loosen it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct External {
    pub force: [f64; 3],
    pub seq: u64,
    pub watchdog: Option<[f64; 2]>,
}

/// Hold the handle at a point through a spring and a damper (as DRD's `moveTo`): the spring's
/// anchor starts where the handle is and moves to `target` at `speed`, so a far target pulls
/// the handle along a straight line instead of yanking it. W, absolute (m, N/m, N·s/m, m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hold {
    pub target: [f64; 3],
    pub stiffness: f64,
    pub damping: f64,
    pub speed: f64,
}

/// What a client asks the loop to do (CRTK's operating states, less FAULT, which only the
/// safety layer sets and a `clear` lifts).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mode {
    /// Force and compensation on.
    #[default]
    Enabled,
    /// Zero torque: nothing on the hand, the mechanism not held up.
    Disabled,
    /// Gravity compensation only: the handle is held up, no force on the hand.
    Paused,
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
    /// A point to hold the handle at, its force added to the scene's.
    pub hold: Option<Hold>,
    pub mode: Mode,
    /// Counts the clients' requests to clear the latched faults: each new value is one.
    pub clear: u32,
    /// Buttons a client presses on a simulated device's handle (bit k: button k + 1), beside
    /// its hand script's; hardware has no simulated hand (`Simulated::press`).
    pub press: u32,
    /// Counts the hand-overs of the external force to another commander (a lease taken over):
    /// at each new value the loop blends from the force it applies to the new one's over
    /// `TAKEOVER_RAMP`, so that the hand never feels the jump between two clients' forces.
    pub takeover: u32,
}

/// How long a hand-over of the external force blends from the old commander's to the new one's (s).
pub const TAKEOVER_RAMP: f64 = 0.2;

impl Default for ControlParams {
    fn default() -> Self {
        ControlParams {
            scene: 0,
            external: None,
            gravity_compensation: true,
            feedforward: false,
            hold: None,
            mode: Mode::Enabled,
            clear: 0,
            press: 0,
            takeover: 0,
        }
    }
}

impl ControlParams {
    /// The same parameters rendering scene `i` of the table.
    pub fn with_scene(self, i: u16) -> ControlParams {
        ControlParams { scene: i, ..self }
    }
}
