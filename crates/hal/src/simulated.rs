//! What only a simulated device can do: align its time with the loop's clock, hand back its
//! hidden state after a run, and move a simulated hand. Hardware has none of it: a real
//! backend returns None from `HapticDevice::simulation`, and the loop then calls none of this.

use std::collections::BTreeMap;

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

pub trait Simulated {
    /// The loop is about to run its first tick: align the simulated time with the clock, so
    /// that the set-up before the loop (threads, memory locking) is not simulated in the first
    /// tick.
    fn begin(&mut self) {}
    /// The backend's own output after the run (see [`DeviceOutput`]).
    fn output(&mut self) -> DeviceOutput {
        DeviceOutput::new()
    }
    /// Whether it has a simulated hand: one whose fingers `press` and that `hands_off` moves.
    fn simulated_hand(&self) -> bool {
        false
    }
    /// A simulated hand's fingers: these buttons (bit k: button k + 1) are pressed from now
    /// on, beside what its script presses.
    fn press(&mut self, _buttons: u32) {}
    /// A start-up procedure (homing, the self-test) runs with the handle free: a simulated
    /// hand lets go meanwhile (a real handle is the operator's to leave alone).
    fn hands_off(&mut self, _off: bool) {}
    /// The simulated hand's script, as a session's summary names it.
    fn hand(&self) -> Option<String> {
        None
    }
    /// The encoders' true offset (counts at θ = 0), which homing must find: what a simulation
    /// knows and a host does not, to measure homing's error.
    fn true_encoder_offset(&self) -> Option<[i64; 3]> {
        None
    }
    /// The joints' true angles and speeds (rad, rad/s), which the sensors show only quantised.
    fn true_joints(&self) -> Option<([f64; 3], [f64; 3])> {
        None
    }
}
