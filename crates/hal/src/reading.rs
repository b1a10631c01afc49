//! What the sensors say: one sample of the encoders, the wrist's potentiometers, the halls,
//! the buttons and the presence switch, stamped with the device's clock.

/// One sample of the device's sensors.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointReading {
    /// The device clock when the sensors were sampled (s).
    pub time: f64,
    /// Raw actuator encoder counts.
    pub counts: [i64; 3],
    /// Actuator angles θ from the counts (rad).
    pub theta: [f64; 3],
    /// Raw wrist potentiometer readings (device units, e.g. V).
    pub pots: [f64; 3],
    /// The motors' hall states (0..5), where the device has hall sensors.
    pub halls: Option<[u8; 3]>,
    /// The handle's buttons pressed (bit k: button k + 1).
    pub buttons: u32,
    /// The presence (deadman) switch, where the device has one: closed while a hand holds it.
    pub presence: Option<bool>,
    /// Per encoder with an index pulse: the raw count latched at the last index pulse, None
    /// before the first (or without an index).
    pub index: [Option<i64>; 3],
}

/// The mask of a handle's `n` buttons (n ≤ 32).
pub fn button_mask(n: u32) -> u32 {
    if n >= 32 {
        u32::MAX
    } else {
        (1u32 << n) - 1
    }
}
