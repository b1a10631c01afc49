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

    /// The number a device file writes for the SI value `v`: the one nearest `from_si(v)`, at
    /// most four ulps off, that reads back to `v` bit for bit. A value read from a file has
    /// one, the number it was read from; a value without one (set in code) is written as
    /// `from_si(v)`, an ulp or so off.
    pub fn written(self, v: f64) -> f64 {
        let x = self.from_si(v);
        let (mut below, mut above) = (x, x);
        for _ in 0..=4 {
            for c in [below, above] {
                if self.to_si(c).to_bits() == v.to_bits() {
                    return c;
                }
            }
            (below, above) = (below.next_down(), above.next_up());
        }
        x
    }
}
