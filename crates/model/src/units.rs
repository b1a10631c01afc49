//! The device file's units by their SI values: a length of `x` millimetres is `x * MM` metres.
//! Degrees convert by `f64::to_radians` and `f64::to_degrees`.

/// Millimetre, in metres.
pub const MM: f64 = 1e-3;
/// Gram, in kilograms.
pub const G: f64 = 1e-3;
/// kg·mm², in kg·m².
pub const KG_MM2: f64 = 1e-6;
/// Revolution per minute, in rad/s.
pub const RPM: f64 = std::f64::consts::PI / 30.0;
