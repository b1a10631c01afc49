//! The runtime's one error type. Every message names what is wrong: the setting and its
//! value, the file, the scene object and key, the schedule entry. Warnings are not errors:
//! they are returned with a session's output (`SessionOutput::warnings`), never printed.

use thiserror::Error;

use rcube_hal::DeviceFault;
use rcube_render::SceneError;
use rcube_twin::hand::HandScriptError;

#[derive(Debug, Error)]
pub enum RuntimeError {
    /// A session setting refused: its key path as the session schema writes it (e.g.
    /// `safety.max_force`, `schedule[2].scene`), the value given and the rule it breaks.
    #[error(transparent)]
    Setting(#[from] rcube_model::SettingError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Hand(#[from] HandScriptError),
    /// A scene that breaks the passivity condition, under `PassivityPolicy::Refuse`.
    #[error("{0}")]
    NotPassive(String),
    /// A file that cannot be read or written, or is not what it should be.
    #[error("{path}: {message}")]
    File { path: String, message: String },
    /// A recording made by a version of rcube whose format this one does not read.
    #[error("{path}: recording format version {version}: {message}")]
    RecordingVersion { path: String, version: String, message: String },
    /// A backend that could not open its device, for a reason of its own.
    #[error("backend {backend}: {message}")]
    Backend { backend: String, message: String },
    #[error("the device refused: {0}")]
    Device(#[from] DeviceFault),
    /// The servo loop panicked; the device was left at zero torque and disabled.
    #[error("the servo loop panicked: zero torque written, device disabled")]
    Panicked,
    #[error("{0}")]
    Thread(String),
    /// Homing or the self-test stopped; the device was left at zero torque and disabled.
    #[error("{0}")]
    Startup(#[from] StartupFault),
}

pub use rcube_model::shown;

impl RuntimeError {
    pub fn file(path: &std::path::Path, e: impl std::fmt::Display) -> RuntimeError {
        RuntimeError::File { path: path.display().to_string(), message: e.to_string() }
    }
}

/// Why a start-up procedure stopped: what, on which motor or sensor (1..3), in a sentence.
#[derive(Clone, Debug, PartialEq)]
pub struct StartupFault {
    /// A short name: `against_command`, `encoder_backwards`, `no_stop`, `span`, `halls`,
    /// `speed`, `reading`, `device`, `potentiometer`, `drift`, `no_index`, `no_motion`.
    pub kind: &'static str,
    pub motor: Option<usize>,
    pub message: String,
}

impl std::fmt::Display for StartupFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for StartupFault {}

impl StartupFault {
    pub(crate) fn new(kind: &'static str, motor: Option<usize>, message: impl Into<String>) -> StartupFault {
        StartupFault { kind, motor: motor.map(|m| m + 1), message: message.into() }
    }
}
