//! rcube-runtime: the haptic runtime of the R-CUBE device.
//!
//! [`device`] is the interface the loop drives (the [`twin`] implements it, real hardware
//! will); [`servo`] is the loop and its two runners (real time, stepped); [`safety`] sits
//! between the controller ([`control`]) and the motors; [`record`] writes MCAP files;
//! [`session`] ties them together for the CLI and the Python API.

pub mod clock;
pub mod control;
pub mod device;
pub mod filter;
pub mod playback;
pub mod record;
pub mod render;
pub mod rt;
pub mod safety;
pub mod servo;
pub mod session;
pub mod telemetry;
pub mod twin;

pub use clock::Clock;
pub use control::{ControlParams, Field};
pub use device::{DeviceFault, HapticDevice, JointReading};
pub use rt::{Overrun, RealTime, Schedule};
pub use safety::{Fault, FaultKind, Safety, SafetyConfig};
pub use servo::{run_realtime, run_stepped, run_stepped_at, zero_on_panic, RunStats, Servo, ServoConfig};
pub use telemetry::{Histogram, TickRecord};
pub use twin::{ArmImpedance, FaultPlan, HandScript, Twin, TwinConfig};
