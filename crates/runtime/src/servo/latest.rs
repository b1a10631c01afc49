//! What a live session shows its clients: the latest tick and the operating state, written by
//! the servo into a triple buffer every tick (wait-free, no allocation) and read by anyone
//! without blocking it.

use crate::telemetry::TickRecord;

/// CRTK's operating states (`crtk_msgs/OperatingState.state`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OperatingState {
    /// Zero torque.
    Disabled,
    /// Forces and compensation on.
    #[default]
    Enabled,
    /// Gravity compensation only.
    Paused,
    /// The safety layer latched a fault: zero torque (or damping only, after a velocity
    /// fault) until a client clears it.
    Fault,
}

impl OperatingState {
    pub const ALL: [OperatingState; 4] =
        [OperatingState::Disabled, OperatingState::Enabled, OperatingState::Paused, OperatingState::Fault];

    /// The name CRTK uses.
    pub fn name(self) -> &'static str {
        match self {
            OperatingState::Disabled => "DISABLED",
            OperatingState::Enabled => "ENABLED",
            OperatingState::Paused => "PAUSED",
            OperatingState::Fault => "FAULT",
        }
    }

    /// The code the tick record stores (`TickRecord::state`).
    pub fn code(self) -> u32 {
        match self {
            OperatingState::Disabled => 0,
            OperatingState::Enabled => 1,
            OperatingState::Paused => 2,
            OperatingState::Fault => 3,
        }
    }

    pub fn from_code(c: u32) -> Option<OperatingState> {
        OperatingState::ALL.into_iter().find(|s| s.code() == c)
    }
}

/// The latest tick as a live session shows it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LiveState {
    /// The tick's record: pose, velocity, wrist, force applied, torques, buttons, faults.
    pub rec: TickRecord,
    /// CLOCK_MONOTONIC when the tick wrote its torque (ns); 0 before the first tick.
    pub written_ns: u64,
    /// The external force's update the tick applied, and when the first tick that applied it
    /// wrote its torque (CLOCK_MONOTONIC ns): a command's latency to the motors.
    pub external_seq: u64,
    pub external_applied_ns: u64,
    /// The last clear request the loop handled, and the fault bit that refused it (0: done).
    pub cleared: u32,
    pub clear_refused: u32,
    /// The scene index rendered, and whether gravity compensation is on.
    pub scene: u16,
    pub gravity_compensation: bool,
    /// The hold's spring anchor (W, absolute, m) while a hold acts.
    pub hold_anchor: Option<[f64; 3]>,
    /// The anchor is still on its way to the hold's target (CRTK's `is_busy`).
    pub hold_moving: bool,
    /// The device knows its encoders' zero (CRTK's `is_homed`): until then no torque at all.
    pub homed: bool,
    /// The greatest lateness of a tick's start over the last complete window of
    /// [`LATE_WINDOW`] ticks (s). Each window's value stays one window long (25.6 ms at 10 kHz):
    /// a view that samples the state at least that often (the service's `view`, about 59 Hz at
    /// a 1 kHz publish rate) sees every window's worst tick.
    pub late_peak: f64,
}

/// Ticks per window of `LiveState::late_peak` (25.6 ms at 10 kHz).
pub const LATE_WINDOW: u32 = 256;

impl LiveState {
    pub fn operating_state(&self) -> OperatingState {
        OperatingState::from_code(self.rec.state).unwrap_or_default()
    }
}

/// The device's state, the same names for every reader: a live session's `state()`, the
/// service's client (`rcube.connect(...).state()`), and, where a recording has the quantity,
/// its telemetry. Orientation is stated once, here: a unit quaternion [w, x, y, z], the scalar
/// first (as MuJoCo and `rcube_model::wrist::handle_quaternion`), the handle's orientation in W.
/// Each reader adds its own clock: a live session its tick and the sensors' time (`tick`,
/// `time_s`), the client the wall-clock stamp of the messages (`stamp`).
pub const STATE_KEYS: [(&str, &str); 14] = [
    ("state", "the operating state: ENABLED, DISABLED, PAUSED or FAULT (CRTK)"),
    ("faults", "the faults latched now, by name"),
    ("is_homed", "whether the encoders' zero is known"),
    ("position_w", "the handle (wrist point) in W, absolute (m)"),
    ("velocity_w", "its velocity in W (m/s)"),
    ("orientation_wxyz", "the handle's orientation in W, a unit quaternion [w, x, y, z]"),
    ("force_w", "the force applied to the hand after safety, in W (N)"),
    ("theta", "the actuator angles (rad)"),
    ("dtheta", "their estimated velocities (rad/s)"),
    ("torque", "the motor torques written (N·m)"),
    ("buttons", "the handle's buttons, one bool each"),
    ("presence", "the presence switch: closed (true), open, or None without one"),
    ("winding_temp_c", "the windings' estimated temperatures (°C; NaN without a thermal model)"),
    ("torque_limit_nm", "the motors' torque limits in force (N·m)"),
];
