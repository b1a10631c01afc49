//! The safety layer's settings: the limits, the ramps, the watchdog, the encoder and timing
//! checks, the operator's stop; each checked before a session, and the device's defaults.

use super::encoder::acceleration_bound;

/// The safety layer's limits. Each setting's range is in its schema (`schemars` attributes,
/// checked by `crate::schema::validate`); the limits that depend on the device's ratings are
/// checked against them before a session (`session::plan`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Per-motor torque limit (N·m): torques are scaled as a vector to stay within it. A
    /// negative one would reverse the torque.
    #[schemars(transform = crate::schema::positive_items, extend("unit" = "N·m"))]
    pub max_torque: [f64; 3],
    /// Largest force applied to the hand (N); at most what the motors' peak torque gives at
    /// the handle.
    #[serde(with = "crate::nonfinite")]
    #[schemars(schema_with = "crate::schema::nonfinite", extend("exclusiveMinimum" = 0, "unit" = "N"))]
    pub max_force: f64,
    /// Handle speed that latches the velocity fault (m/s); at most the motors' top speed at
    /// the handle.
    #[serde(with = "crate::nonfinite")]
    #[schemars(schema_with = "crate::schema::nonfinite", extend("exclusiveMinimum" = 0, "unit" = "m/s"))]
    pub max_velocity: f64,
    /// Damping after a velocity fault (N·s/m); 0 for zero force. At most 50: more, on the
    /// velocity estimate's noise, shakes the handle.
    #[schemars(range(min = 0.0, max = 50.0), extend("unit" = "N·s/m"))]
    pub velocity_fault_damping: f64,
    /// Soft walls start this far inside the workspace faces (m); less than half the
    /// workspace's side (the device's bound, `session::plan::check`).
    #[schemars(range(min = 0.0), extend("unit" = "m"))]
    pub wall_margin: f64,
    /// Soft wall stiffness (N/m); at most 5000, a stiff but passive wall at the loop's rates.
    #[schemars(range(min = 0.0, max = 5000.0), extend("unit" = "N/m"))]
    pub wall_stiffness: f64,
    /// Soft wall damping (N·s/m).
    #[schemars(range(min = 0.0, max = 50.0), extend("unit" = "N·s/m"))]
    pub wall_damping: f64,
    /// An external force not updated for this long ramps to zero over `watchdog_ramp` (s); at
    /// most 0.5 s, so that a force whose sender is gone cannot stay on.
    #[schemars(range(min = 0.0, max = 0.5), extend("unit" = "s"))]
    pub watchdog_timeout: f64,
    /// The watchdog's ramp to zero (s).
    #[schemars(range(min = 0.0, max = 1.0), extend("unit" = "s"))]
    pub watchdog_ramp: f64,
    /// The external force's ramp-in at start (s).
    #[schemars(range(min = 0.0, max = 5.0), extend("unit" = "s"))]
    pub ramp_in: f64,
    /// At start the scene's force is off until it asks for at most this (N), then on in full
    /// (inf: ramp the scene in over `ramp_in`).
    #[serde(with = "crate::nonfinite")]
    #[schemars(schema_with = "crate::schema::nonfinite", range(min = 0.0), extend("unit" = "N"))]
    pub start_force: f64,
    /// Repeated sensor samples (same timestamp) tolerated before a fault; at most 100 (10 ms
    /// at 10 kHz of torque on frozen readings).
    #[schemars(range(max = 100))]
    pub max_stale_readings: u32,
    /// An encoder step implying more joint acceleration than this is a fault, a jump or a
    /// sudden stop (rad/s²; the default is the model's, `acceleration_bound`).
    #[schemars(extend("exclusiveMinimum" = 0, "unit" = "rad/s²"))]
    pub max_joint_acceleration: f64,
    /// How far the encoder's angle may lie outside the state the motor's hall sensors report
    /// (hall states), for the halls' placement on the stator.
    #[schemars(range(max = 1.0), extend("exclusiveMinimum" = 0, "unit" = "hall states"))]
    pub hall_tolerance: f64,
    /// After an operator's stop (Ctrl-C, SIGTERM, SIGHUP): the force on the hand ramps to zero
    /// over `STOP_FORCE_RAMP`, gravity compensation is held this long (s) so that the handle
    /// does not drop out of a hand letting go, then ramps out over `stop_ramp`.
    #[schemars(range(min = 0.0, max = 2.0), extend("unit" = "s"))]
    pub stop_hold: f64,
    /// The ramp-out of gravity compensation after a stop (s, at most `MAX_STOP_RAMP`).
    #[schemars(range(max = MAX_STOP_RAMP), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub stop_ramp: f64,
    /// The loop's timing is judged over this window (s): more than `overrun_fraction` of the
    /// release points missed over it is a latched fault.
    #[schemars(range(max = 60.0), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub overrun_window: f64,
    /// The share of a window's release points that may be missed.
    #[schemars(extend("exclusiveMinimum" = 0, "exclusiveMaximum" = 1))]
    pub overrun_fraction: f64,
    /// A stall of the loop longer than this is a fault (s).
    #[schemars(range(max = 1.0), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub max_stall: f64,
}

/// The longest gravity-compensation ramp of a stop (s): a stop completes within about a second.
pub const MAX_STOP_RAMP: f64 = 0.5;

impl SafetyConfig {
    /// Every setting in range, by its schema, or the refusal naming it (keys relative to the
    /// safety table: `max_force`). A NaN limit would switch its check off (every comparison
    /// with NaN is false), and a negative torque limit would reverse the torque: neither may
    /// reach the loop.
    pub fn check(&self) -> Result<(), rcube_model::SettingError> {
        crate::schema::check(self)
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
