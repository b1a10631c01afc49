//! The twin's settings: its physics (integration step, friction, joint stops), the hand it
//! carries, the wrist's motion, how it starts (angles, windings, an unknown encoder zero), how
//! it is wired, and the faults it is told to produce. Their ranges are in their schema (the
//! `schemars` attributes), checked before a session; a refusal names its key path under
//! `backend.twin`.

use serde::{Deserialize, Serialize};

use crate::hand::ArmImpedance;
use crate::script::HandScript;

/// Faults the twin can be told to produce, to test the loop's safety responses. Motors are
/// numbered 1..3, as in fault messages.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct FaultPlan {
    /// At `t`, the encoder of `motor` jumps by `counts` (and stays offset).
    pub encoder_glitch: Option<EncoderGlitch>,
    /// From `t`, the encoder of `motor` stops changing.
    pub stuck_encoder: Option<StuckEncoder>,
    /// From `t`, `count` consecutive exchanges are lost: reads return the previous sample
    /// and torque commands do not arrive.
    pub dropped_ticks: Option<DroppedTicks>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EncoderGlitch {
    /// When (s).
    #[schemars(range(min = 0.0), extend("unit" = "s"))]
    pub t: f64,
    /// The motor (1..3).
    #[schemars(range(min = 1, max = 3))]
    pub motor: usize,
    /// The jump (counts, at most ±2^31: past what an encoder register holds it is an overflow).
    #[schemars(range(min = -2147483648i64, max = 2147483648i64), extend("unit" = "counts"))]
    pub counts: i64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StuckEncoder {
    /// From when (s).
    #[schemars(range(min = 0.0), extend("unit" = "s"))]
    pub t: f64,
    /// The motor (1..3).
    #[schemars(range(min = 1, max = 3))]
    pub motor: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DroppedTicks {
    /// From when (s).
    #[schemars(range(min = 0.0), extend("unit" = "s"))]
    pub t: f64,
    /// How many exchanges are lost.
    #[schemars(range(min = 1, max = u32::MAX))]
    pub count: u32,
}

impl FaultPlan {
    /// The injectable faults and their parameters (t in s, motor 1..3, counts, count).
    pub const KINDS: [(&'static str, &'static [&'static str]); 3] =
        [("encoder_glitch", &["t", "motor", "counts"]), ("stuck_encoder", &["t", "motor"]), ("dropped_ticks", &["t", "count"])];

    /// When each planned fault starts (s), with its name.
    pub fn starts(&self) -> impl Iterator<Item = (&'static str, f64)> {
        [
            self.encoder_glitch.map(|g| ("encoder_glitch", g.t)),
            self.stuck_encoder.map(|g| ("stuck_encoder", g.t)),
            self.dropped_ticks.map(|g| ("dropped_ticks", g.t)),
        ]
        .into_iter()
        .flatten()
    }
}

/// A twin wired wrong, for the self-test to find (motors and potentiometers 1..3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Wiring {
    /// This motor's phases swapped: it turns against its command.
    #[schemars(range(min = 1, max = 3))]
    pub reversed_motor: Option<usize>,
    /// This motor's encoder with its A and B channels swapped: it counts backwards.
    #[schemars(range(min = 1, max = 3))]
    pub swapped_encoder: Option<usize>,
    /// This wrist potentiometer disconnected: it reads the bottom of its range (0).
    #[schemars(range(min = 1, max = 3))]
    pub dead_pot: Option<usize>,
}

impl Wiring {
    pub(crate) fn sign(which: Option<usize>, i: usize) -> f64 {
        if which == Some(i + 1) {
            -1.0
        } else {
            1.0
        }
    }
}

/// The twin's settings. Friction is on by default with the device file's values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TwinConfig {
    /// Largest internal integration step (s): 50 µs, two RK4 steps per 10 kHz tick.
    #[schemars(extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub max_step: f64,
    /// The drives' watchdog (s): a command not renewed for this long stops the current, as real
    /// drives do when their host stops talking (20 ms: longer than a period at 100 Hz).
    #[schemars(extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub watchdog: f64,
    /// Joint friction, with the device file's values.
    pub friction: bool,
    /// Gravity on the twin's links.
    pub gravity: bool,
    /// Coulomb friction is τ_c tanh(θ̇/ω_c): smooth through zero speed (rad/s).
    #[schemars(extend("exclusiveMinimum" = 0, "unit" = "rad/s"))]
    pub coulomb_smoothing: f64,
    /// Joint stops at ±θ_iT/2: a one-sided spring-damper (N·m/rad, N·m·s/rad).
    #[schemars(range(min = 0.0), extend("unit" = "N·m/rad"))]
    pub stop_stiffness: f64,
    #[schemars(range(min = 0.0), extend("unit" = "N·m·s/rad"))]
    pub stop_damping: f64,
    /// The scripted hand: free, hold, push, stroke, circle, sine with NAME:key=value,...
    /// parameters, or a CSV file of t,x,y,z rows.
    pub hand: HandScript,
    /// The hand's arm impedance.
    pub arm: ArmImpedance,
    /// Wrist joint angles over time: q_j = amplitude_j sin(2π f_j t) (rad, Hz).
    #[schemars(extend("unit" = "rad"))]
    pub wrist_amplitude: [f64; 3],
    #[schemars(extend("unit" = "Hz"))]
    pub wrist_freq: [f64; 3],
    /// Potentiometer reading quantum (reading units); None: the device file's wrist resolution.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub pot_quantum: Option<f64>,
    /// The cranks' angles at the start (rad), within the joint limits.
    #[schemars(extend("unit" = "rad"))]
    pub initial_theta: [f64; 3],
    /// The cranks' speeds at the start (rad/s).
    #[schemars(extend("unit" = "rad/s"))]
    pub initial_dtheta: [f64; 3],
    /// The windings' temperature at the start (°C); None: the device file's ambient.
    #[schemars(extend("unit" = "°C"))]
    pub winding_start_c: Option<f64>,
    /// The encoders count from where the cranks were at power-up, as incremental encoders do:
    /// an offset drawn from this seed (anywhere in the joint range) that homing must find.
    /// None: the twin's encoders know their zero (homed from the start).
    pub unknown_zero_seed: Option<u64>,
    /// The twin wired wrong, for the self-test to find.
    pub wiring: Wiring,
    /// Faults injected, to test the loop's safety responses.
    pub faults: FaultPlan,
}

impl Default for TwinConfig {
    fn default() -> Self {
        TwinConfig {
            max_step: 50e-6,
            watchdog: 0.02,
            friction: true,
            gravity: true,
            coulomb_smoothing: 0.01,
            stop_stiffness: 2000.0,
            stop_damping: 2.0,
            hand: HandScript::default(),
            arm: ArmImpedance::default(),
            wrist_amplitude: [0.3, 0.2, 0.5],
            wrist_freq: [0.2, 0.3, 0.25],
            pot_quantum: None,
            initial_theta: [0.0; 3],
            initial_dtheta: [0.0; 3],
            winding_start_c: None,
            unknown_zero_seed: None,
            wiring: Wiring::default(),
            faults: FaultPlan::default(),
        }
    }
}
