//! The device interface the servo loop drives: read the joint state, command three torques,
//! enable and disable, report faults. Backends: the digital twin (`twin`), the playback of a
//! recorded session (`playback`), and real hardware later. Nothing here assumes a simulation:
//! a reading is what the sensors say at the time it carries.

use thiserror::Error;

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
}

/// What a device reports as wrong with itself.
#[derive(Clone, Copy, Debug, Error, PartialEq, Eq)]
pub enum DeviceFault {
    #[error("the device is not enabled")]
    NotEnabled,
    #[error("the device stopped answering")]
    Disconnected,
    #[error("a recording ran out (playback ended)")]
    EndOfRecording,
    #[error("amplifier fault on motor {0}")]
    Amplifier(usize),
}

/// A haptic device as the servo loop sees it. `read` and `write` are the only calls in a
/// tick; they must not allocate.
pub trait HapticDevice: Send {
    /// Power the amplifiers. The device starts disabled, with zero torque.
    fn enable(&mut self) -> Result<(), DeviceFault>;
    /// Zero the torques and power the amplifiers down.
    fn disable(&mut self);
    fn is_enabled(&self) -> bool;
    /// The latest sensor sample.
    fn read(&mut self) -> Result<JointReading, DeviceFault>;
    /// Command the actuator torques (N·m, about +U_a of each crank, MODEL.md §5).
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault>;
    /// Encoder resolution, to turn counts into angles (counts per turn).
    fn counts_per_turn(&self) -> u32;
    /// A short name for logs and summaries.
    fn name(&self) -> &'static str;
    /// The loop is about to run its first tick. A simulated device aligns its time with the
    /// clock here, so that the set-up before the loop (threads, memory locking) is not
    /// simulated in the first tick; hardware has nothing to do.
    fn begin(&mut self) {}
}
