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

/// The unit a number of the device file is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// As the model uses it, not converted: SI (N·m, m/s²), reading units, counts.
    One,
    Mm,
    G,
    KgMm2,
    Deg,
    Rpm,
}

impl Unit {
    /// A number written in this unit, in SI.
    pub fn to_si(self, x: f64) -> f64 {
        match self {
            Unit::One => x,
            Unit::Mm => x * MM,
            Unit::G => x * G,
            Unit::KgMm2 => x * KG_MM2,
            Unit::Deg => x.to_radians(),
            Unit::Rpm => x * RPM,
        }
    }

    /// An SI value in this unit.
    pub fn from_si(self, v: f64) -> f64 {
        match self {
            Unit::One => v,
            Unit::Mm => v / MM,
            Unit::G => v / G,
            Unit::KgMm2 => v / KG_MM2,
            Unit::Deg => v.to_degrees(),
            Unit::Rpm => v / RPM,
        }
    }
}
