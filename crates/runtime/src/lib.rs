//! rcube-runtime: the haptic runtime of the R-CUBE device.
//!
//! [`hal`] (rcube-hal) is the interface the loop drives (the [`twin`], rcube-twin, and
//! [`playback`] implement it, real hardware will); [`backends`] finds a session's device by
//! name; [`servo`] is the loop, its tick in stages and its two runners (real
//! time, stepped); [`safety`] sits between the command and the motors; [`render`] renders
//! scenes (rcube-render); [`record`] writes MCAP files; [`config`] is the session schema and [`session`]
//! runs one for the CLI and the Python API. Errors are [`RuntimeError`].

pub mod backends;
pub mod config;
pub mod control;
pub mod error;
pub mod live;
pub mod nonfinite;
pub mod playback;
pub mod record;
pub mod rt;
pub mod safety;
pub mod schema;
pub mod servo;
pub mod session;
pub mod startup;
pub mod telemetry;
pub mod teleop;
pub mod velocity;
pub mod zwidth;

pub use rcube_hal as hal;
pub use rcube_render as render;
pub use rcube_twin as twin;

pub use backends::BackendConfig;
pub use config::{ScheduleEntry, SessionConfig};
pub use control::{ControlParams, External};
pub use error::RuntimeError;
pub use rcube_hal::{Clock, DeviceFault, DeviceOutput, HapticDevice, JointReading, OutputValue, Simulated};
pub use rcube_model::SettingError;
pub use rt::{Overrun, RealTime, Schedule};
pub use safety::{Fault, FaultKind, Safety, SafetyConfig};
pub use servo::{run_realtime, run_stepped, run_stepped_at, zero_on_panic, Accounts, RunStats, Servo, ServoConfig};
pub use telemetry::{Column, ColumnData, Histogram, TickRecord};
pub use twin::{ArmImpedance, DroppedTicks, EncoderGlitch, FaultPlan, HandScript, StuckEncoder, Twin, TwinBackend, TwinConfig};
