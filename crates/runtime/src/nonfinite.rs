//! Floats that may be non-finite on purpose (an infinite limit, a NaN force that tests the
//! loop's guard): JSON has no NaN or infinity, so they are written as the strings "NaN",
//! "inf" and "-inf", and read back from those or from numbers.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum Repr {
    Number(f64),
    Word(String),
}

fn write(x: f64) -> Repr {
    if x.is_finite() {
        Repr::Number(x)
    } else if x.is_nan() {
        Repr::Word("NaN".into())
    } else {
        Repr::Word(if x > 0.0 { "inf" } else { "-inf" }.into())
    }
}

fn read<E: serde::de::Error>(r: Repr) -> Result<f64, E> {
    match r {
        Repr::Number(x) => Ok(x),
        Repr::Word(w) => match w.as_str() {
            "NaN" | "nan" => Ok(f64::NAN),
            "inf" | "Infinity" => Ok(f64::INFINITY),
            "-inf" | "-Infinity" => Ok(f64::NEG_INFINITY),
            other => Err(E::custom(format!("{other:?} is not a number"))),
        },
    }
}

pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    write(*x).serialize(s)
}

pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    read(Repr::deserialize(d)?)
}

/// The same for an optional three-vector.
pub mod vec3 {
    use super::*;

    pub fn serialize<S: Serializer>(x: &Option<[f64; 3]>, s: S) -> Result<S::Ok, S::Error> {
        x.map(|v| v.map(write)).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
        match Option::<[Repr; 3]>::deserialize(d)? {
            None => Ok(None),
            Some([a, b, c]) => Ok(Some([read(a)?, read(b)?, read(c)?])),
        }
    }
}
