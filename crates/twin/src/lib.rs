//! rcube-twin: the digital twin of the R-CUBE device, the default device of the runtime.
//!
//! [`Twin`] (`twin`) simulates the device's closed-chain dynamics with friction, joint stops,
//! motor limits, sensor quantisation, hall states, the windings' heating and injected faults,
//! behind the same `rcube_hal::HapticDevice` interface as real drives. [`TwinConfig`]
//! (`config`) is its settings; [`HandScript`] (`script`, `hand`) is the hand holding the
//! handle: a scripted motion, its impedance, its buttons and presence switch. [`TwinBackend`]
//! (`backend`) is its factory, registered as `twin`.

pub mod backend;
pub mod config;
pub mod hand;
pub mod script;
pub mod twin;

pub use backend::TwinBackend;
pub use config::{DroppedTicks, EncoderGlitch, FaultPlan, StuckEncoder, TwinConfig, Wiring};
pub use hand::{ArmImpedance, HandScriptError, Motion};
pub use script::{HandScript, Press};
pub use twin::{Twin, TwinTruth};
