//! The safety layer's settings: the limits, the ramps, the watchdog, the encoder and timing
//! checks, the operator's stop; each checked before a session, and the device's defaults.

use super::encoder::acceleration_bound;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Per-motor torque limits (N·m).
    pub max_torque: [f64; 3],
    /// Largest force the device applies to the hand (N).
    #[serde(with = "crate::nonfinite")]
    pub max_force: f64,
    /// Handle speed above which the velocity fault latches (m/s).
    #[serde(with = "crate::nonfinite")]
    pub max_velocity: f64,
    /// After a velocity fault: damping at the handle (N·s/m); 0 for zero force.
    pub velocity_fault_damping: f64,
    /// Soft walls: start this far inside the workspace faces (m), stiffness, damping.
    pub wall_margin: f64,
    pub wall_stiffness: f64,
    pub wall_damping: f64,
    /// An external force not updated for this long (s) ramps to zero over `watchdog_ramp`.
    pub watchdog_timeout: f64,
    pub watchdog_ramp: f64,
    /// The external force's ramp-in at start (s); the scene's force waits until it asks for at
    /// most `start_force` (N), then is on in full.
    pub ramp_in: f64,
    #[serde(with = "crate::nonfinite")]
    pub start_force: f64,
    /// Consecutive stale readings (same timestamp) tolerated before a fault.
    pub max_stale_readings: u32,
    /// The fastest believable joint acceleration (rad/s²): an encoder step that implies more,
    /// a jump or a sudden stop, is a fault. The default is the model's (`acceleration_bound`).
    pub max_joint_acceleration: f64,
    /// How far the encoder's angle may lie outside the state the motor's hall sensors report
    /// (hall states), for the halls' placement on the stator.
    pub hall_tolerance: f64,
    /// After an operator's stop (Ctrl-C, SIGTERM, SIGHUP): the force on the hand ramps to zero
    /// over `STOP_FORCE_RAMP`, gravity compensation is held this long (s) so that the handle
    /// does not drop out of a hand letting go, then ramps out over `stop_ramp` (s, ≤ 0.5).
    pub stop_hold: f64,
    pub stop_ramp: f64,
    /// The loop's timing: more than `overrun_fraction` of the release points missed over any
    /// `overrun_window` (s), or one stall longer than `max_stall` (s), is a latched fault.
    pub overrun_window: f64,
    pub overrun_fraction: f64,
    pub max_stall: f64,
}

/// The longest gravity-compensation ramp of a stop (s): a stop completes within about a second.
pub const MAX_STOP_RAMP: f64 = 0.5;

impl SafetyConfig {
    /// Every setting, with what it means (SI units): the help of the Python API and the CLI.
    pub const HELP: [(&'static str, &'static str); 19] = [
        ("max_torque", "per-motor torque limit (N·m): one number or three; torques are scaled as a vector"),
        ("max_force", "largest force applied to the hand (N)"),
        ("max_velocity", "handle speed that latches the velocity fault (m/s)"),
        ("velocity_fault_damping", "damping after a velocity fault (N·s/m); 0 for zero force"),
        ("wall_margin", "soft walls start this far inside the workspace faces (m)"),
        ("wall_stiffness", "soft wall stiffness (N/m)"),
        ("wall_damping", "soft wall damping (N·s/m)"),
        ("watchdog_timeout", "an external force not updated for this long ramps to zero (s)"),
        ("watchdog_ramp", "the watchdog's ramp to zero (s)"),
        ("ramp_in", "the external force's ramp-in at start (s)"),
        ("start_force", "at start the scene's force is off until it asks for at most this (N), then on in full"),
        ("max_stale_readings", "repeated sensor samples tolerated before a fault"),
        (
            "max_joint_acceleration",
            "an encoder step implying more joint acceleration is a fault (rad/s²; default from the model)",
        ),
        ("hall_tolerance", "how far the encoder may lie outside the hall state (states, 0..1)"),
        ("stop_hold", "after an operator's stop, gravity compensation is held this long (s)"),
        ("stop_ramp", "then it ramps out over this time (s, at most 0.5)"),
        ("overrun_window", "the loop's timing is judged over this window (s)"),
        ("overrun_fraction", "more release points missed than this share of a window is a fault (0..1)"),
        ("max_stall", "a stall of the loop longer than this is a fault (s)"),
    ];

    /// Every setting in range, or an error naming the setting and its value. A NaN limit would
    /// switch its check off (every comparison with NaN is false), and a negative torque limit
    /// would reverse the torque: neither may reach the loop.
    pub fn check(&self) -> Result<(), String> {
        for (i, t) in self.max_torque.iter().enumerate() {
            if !(*t > 0.0 && t.is_finite()) {
                return Err(format!("safety max_torque of motor {}: {t} N·m, must be a positive number", i + 1));
            }
        }
        // A force, speed or encoder step limit may be infinite (no limit), not NaN or ≤ 0.
        for (name, v) in [("max_force", self.max_force), ("max_velocity", self.max_velocity)] {
            if v.is_nan() || v <= 0.0 {
                return Err(format!("safety {name}: {v}, must be positive"));
            }
        }
        for (name, v) in [
            ("velocity_fault_damping", self.velocity_fault_damping),
            ("wall_margin", self.wall_margin),
            ("wall_stiffness", self.wall_stiffness),
            ("wall_damping", self.wall_damping),
            ("watchdog_timeout", self.watchdog_timeout),
            ("watchdog_ramp", self.watchdog_ramp),
            ("ramp_in", self.ramp_in),
            ("stop_hold", self.stop_hold),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("safety {name}: {v}, must be a finite number ≥ 0"));
            }
        }
        if !(self.max_joint_acceleration > 0.0 && self.max_joint_acceleration.is_finite()) {
            return Err(format!(
                "safety max_joint_acceleration: {} rad/s², must be a positive number",
                self.max_joint_acceleration
            ));
        }
        if !(self.hall_tolerance > 0.0 && self.hall_tolerance <= 1.0) {
            return Err(format!("safety hall_tolerance: {} hall states, must be more than 0 and at most 1", self.hall_tolerance));
        }
        if self.start_force.is_nan() || self.start_force < 0.0 {
            return Err(format!("safety start_force: {} N, must be ≥ 0 (inf: ramp the scene in over ramp_in)", self.start_force));
        }
        if !(self.overrun_window > 0.0 && self.overrun_window <= 60.0) {
            return Err(format!("safety overrun_window: {} s, must be more than 0 and at most 60 s", self.overrun_window));
        }
        if !(self.overrun_fraction > 0.0 && self.overrun_fraction < 1.0) {
            return Err(format!("safety overrun_fraction: {}, must be between 0 and 1", self.overrun_fraction));
        }
        if !(self.max_stall > 0.0 && self.max_stall <= 1.0) {
            return Err(format!("safety max_stall: {} s, must be more than 0 and at most 1 s", self.max_stall));
        }
        if !(self.stop_ramp > 0.0 && self.stop_ramp <= MAX_STOP_RAMP) {
            return Err(format!("safety stop_ramp: {}, must be more than 0 and at most {MAX_STOP_RAMP} s", self.stop_ramp));
        }
        Ok(())
    }

    /// Limits for a device: motor torques from its ratings when given: the peak where the
    /// device file has a thermal model (which then derates it as the windings heat), else the
    /// continuous rating.
    pub fn for_device(dev: &rcube_model::Device) -> SafetyConfig {
        let tmax = match (&dev.params.motors, &dev.params.thermal) {
            (Some(m), Some(_)) => m.peak_torque,
            (Some(m), None) => m.continuous_torque,
            (None, _) => 1.0,
        };
        SafetyConfig {
            max_torque: [tmax; 3],
            max_force: 4.0,
            max_velocity: 2.0,
            velocity_fault_damping: 5.0,
            wall_margin: 0.003,
            wall_stiffness: 800.0,
            wall_damping: 2.0,
            watchdog_timeout: 0.05,
            watchdog_ramp: 0.1,
            ramp_in: 0.2,
            start_force: 0.2,
            max_stale_readings: 5,
            max_joint_acceleration: acceleration_bound(dev),
            hall_tolerance: 0.25,
            stop_hold: 0.5,
            stop_ramp: 0.5,
            overrun_window: 0.5,
            overrun_fraction: 0.2,
            max_stall: 0.02,
        }
    }
}
