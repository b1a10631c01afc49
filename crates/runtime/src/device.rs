//! The device interface the servo loop drives: read the joint state, command three torques,
//! enable and disable, report faults. Backends: the digital twin (`twin`), the playback of a
//! recorded session (`playback`), hardware later; any type implementing [`HapticDevice`]
//! can be driven (`session::run_on`). Nothing here assumes a simulation: a reading is what the
//! sensors say at the time it carries. docs/RUNTIME.md says what a hardware backend must add
//! (its own watchdog, the amplifier enable, encoder and hall inputs).

use std::collections::BTreeMap;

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

/// What a backend hands back after a run besides the loop's telemetry: the twin's hidden
/// state, a playback's recorded and replayed torques. Named values, so that the session and
/// the bindings pass on any backend's output without knowing the backend.
#[derive(Clone, Debug, PartialEq)]
pub enum OutputValue {
    Scalar(f64),
    Vector(Vec<f64>),
    /// One row of three per tick (N·m, m, ...).
    Rows(Vec<[f64; 3]>),
}

pub type DeviceOutput = BTreeMap<&'static str, OutputValue>;

/// A haptic device as the servo loop sees it. `read` and `write` are the only calls in a
/// tick; they must not allocate.
pub trait HapticDevice: Send {
    /// Power the amplifiers. The device starts disabled, with zero torque.
    fn enable(&mut self) -> Result<(), DeviceFault>;
    /// Zero the torques and power the amplifiers down.
    fn disable(&mut self);
    /// The latest sensor sample.
    fn read(&mut self) -> Result<JointReading, DeviceFault>;
    /// Command the actuator torques (N·m, about +U_a of each crank, MODEL.md §5).
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault>;
    /// A short name for logs and summaries.
    fn name(&self) -> &'static str;
    /// The loop is about to run its first tick. A simulated device aligns its time with the
    /// clock here, so that the set-up before the loop (threads, memory locking) is not
    /// simulated in the first tick; hardware has nothing to do.
    fn begin(&mut self) {}
    /// The backend's own output after the run (see [`DeviceOutput`]); none by default.
    fn output(&mut self) -> DeviceOutput {
        DeviceOutput::new()
    }
    /// The drive's own watchdog (s): a torque command not renewed for this long and the drive
    /// cuts the current, whatever the host does. None: the backend has none, and a stalled
    /// host leaves the last torque on (the session warns of it). A backend with motors must
    /// have one.
    fn watchdog(&self) -> Option<f64> {
        None
    }
    /// Whether the backend drives motors at all (a playback does not: nothing to cut).
    fn drives_motors(&self) -> bool {
        true
    }
    /// A simulated hand's fingers: these buttons (bit k: button k + 1) are pressed from now
    /// on, beside what its script presses. A device with a real handle ignores it (the hand's
    /// buttons are its own), and says so with `simulated_hand`.
    fn press(&mut self, _buttons: u32) {}
    fn simulated_hand(&self) -> bool {
        false
    }
    /// Whether the encoders' zero is known: incremental encoders do not know where the cranks
    /// are at power-up, until homing sets it (`set_zero`). A twin whose offset is known, and a
    /// playback, are homed.
    fn homed(&self) -> bool {
        true
    }
    /// The raw encoder counts at θ = 0, as homing found them: `read` gives θ from them from now
    /// on, and the device is homed.
    fn set_zero(&mut self, _counts: [i64; 3]) {}
    /// A start-up procedure (homing, the self-test) runs with the handle free: a simulated
    /// hand lets go meanwhile. A real handle is the operator's to leave alone.
    fn hands_off(&mut self, _off: bool) {}
}

impl<D: HapticDevice + ?Sized> HapticDevice for Box<D> {
    fn enable(&mut self) -> Result<(), DeviceFault> {
        (**self).enable()
    }
    fn disable(&mut self) {
        (**self).disable()
    }
    fn read(&mut self) -> Result<JointReading, DeviceFault> {
        (**self).read()
    }
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault> {
        (**self).write(torque)
    }
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn begin(&mut self) {
        (**self).begin()
    }
    fn output(&mut self) -> DeviceOutput {
        (**self).output()
    }
    fn watchdog(&self) -> Option<f64> {
        (**self).watchdog()
    }
    fn drives_motors(&self) -> bool {
        (**self).drives_motors()
    }
    fn press(&mut self, buttons: u32) {
        (**self).press(buttons)
    }
    fn simulated_hand(&self) -> bool {
        (**self).simulated_hand()
    }
    fn homed(&self) -> bool {
        (**self).homed()
    }
    fn set_zero(&mut self, counts: [i64; 3]) {
        (**self).set_zero(counts)
    }
    fn hands_off(&mut self, off: bool) {
        (**self).hands_off(off)
    }
}

/// Zero torque and the amplifiers off: what every way out of a run ends with (the servo's
/// `Drop`, a caught panic).
pub fn zero_and_disable<D: HapticDevice + ?Sized>(d: &mut D) {
    let _ = d.write(&[0.0; 3]);
    d.disable();
}
