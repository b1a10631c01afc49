//! What a device reports as wrong with itself.

use thiserror::Error;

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
