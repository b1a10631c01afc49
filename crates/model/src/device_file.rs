//! The TOML device file: its schema (paper units: mm, g, kg·mm², degrees), unknown keys
//! rejected, converted to SI `DeviceParams`. The format is versioned: later versions add
//! sections (motors, sensors, friction) beside these.
//!
//! The schema is written once, a `table!` per table of the file: each key with the parameter
//! it sets, its unit, what its value must be and its default if it has one. From that list come
//! the serde struct that reads the table, its conversion to SI, and the parameter struct's
//! `fields()`: the (field, value) pairs that [`to_toml_string`] writes, `validate::check` checks
//! and Python's `Device.params` shows.

use serde::Deserialize;

use crate::device::{
    Axis, BaseParams, Device, DeviceParams, EncoderParams, FrictionParams, HallParams, HandleParams, InputParams, LegParams,
    MotorParams, ThermalParams, VelocityParams, WristParams,
};
use crate::error::DeviceError;
use crate::units::Unit;

/// The device-file format this crate reads.
/// The paper's prototype device file, compiled in so that it is there after any install.
pub const PROTOTYPE_TOML: &str = include_str!("../../../devices/prototype.toml");

impl Device {
    /// The paper's prototype (`devices/prototype.toml`).
    pub fn prototype() -> Device {
        from_toml_str(PROTOTYPE_TOML, "devices/prototype.toml").expect("the shipped prototype device file is valid")
    }

    /// Load and validate a device file; errors name the file, the field and the leg.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Device, DeviceError> {
        from_toml_file(path)
    }

    /// Parse a device file's text; `origin` names it in error messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Device, DeviceError> {
        from_toml_str(text, origin)
    }
}

pub const FORMAT_VERSION: u32 = 1;

/// What the value of a field must be (`validate::check`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    Finite,
    /// Finite and above zero (a count: not zero).
    Positive,
    /// Finite and not below zero.
    NonNegative,
    /// Finite and not zero.
    NonZero,
    /// Whatever the file can say (the wrist axes: the loader reads only x, y and z).
    Any,
}

/// One key of a table of the device file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// As written in the file, e.g. `m4_g`.
    pub key: &'static str,
    /// The parameter it sets: the field of the parameter struct, e.g. `m4` of `LegParams`.
    pub name: &'static str,
    pub unit: Unit,
    pub rule: Rule,
    /// Why the rule, where a message should say it (empty if it goes without saying).
    pub note: &'static str,
}

/// The value of a field, in SI.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Number(f64),
    /// The numbers of a fixed-size array (a pair, a triple).
    Numbers(Vec<f64>),
    /// An optional field that is not given.
    Absent,
    Count(u32),
    Flag(bool),
    Axes([Axis; 3]),
    /// A name (the velocity estimator's method).
    Text(String),
}

/// A key of a table being read, for the messages: `prefix.key` names it (`leg2.m4_g`) and
/// `[table]` is where to give it (`[leg2] or [leg]`).
struct At<'a> {
    prefix: &'a str,
    key: &'static str,
    table: &'a str,
}

impl At<'_> {
    fn field(&self) -> String {
        format!("{}.{}", self.prefix, self.key)
    }
    fn missing(&self) -> DeviceError {
        DeviceError::Missing { field: self.field(), table: self.table.into() }
    }
}

/// The type of a parameter, read from its key's value of type `F` in the file (`None`: the
/// key is not there) and shown as a [`Value`].
trait Param<F>: Sized {
    fn from_file(v: Option<F>, unit: Unit, at: &At) -> Result<Self, DeviceError>;
    fn value(&self) -> Value;
}

impl Param<f64> for f64 {
    fn from_file(v: Option<f64>, unit: Unit, at: &At) -> Result<f64, DeviceError> {
        v.map(|x| unit.to_si(x)).ok_or_else(|| at.missing())
    }
    fn value(&self) -> Value {
        Value::Number(*self)
    }
}

impl<const N: usize> Param<[f64; N]> for [f64; N] {
    fn from_file(v: Option<[f64; N]>, unit: Unit, at: &At) -> Result<[f64; N], DeviceError> {
        v.map(|x| x.map(|x| unit.to_si(x))).ok_or_else(|| at.missing())
    }
    fn value(&self) -> Value {
        Value::Numbers(self.to_vec())
    }
}

/// An optional field: absent is `None`.
impl Param<f64> for Option<f64> {
    fn from_file(v: Option<f64>, unit: Unit, _: &At) -> Result<Option<f64>, DeviceError> {
        Ok(v.map(|x| unit.to_si(x)))
    }
    fn value(&self) -> Value {
        self.map_or(Value::Absent, Value::Number)
    }
}

impl Param<u32> for u32 {
    fn from_file(v: Option<u32>, _: Unit, at: &At) -> Result<u32, DeviceError> {
        v.ok_or_else(|| at.missing())
    }
    fn value(&self) -> Value {
        Value::Count(*self)
    }
}

impl Param<bool> for bool {
    fn from_file(v: Option<bool>, _: Unit, at: &At) -> Result<bool, DeviceError> {
        v.ok_or_else(|| at.missing())
    }
    fn value(&self) -> Value {
        Value::Flag(*self)
    }
}

impl Param<String> for String {
    fn from_file(v: Option<String>, _: Unit, at: &At) -> Result<String, DeviceError> {
        v.ok_or_else(|| at.missing())
    }
    fn value(&self) -> Value {
        Value::Text(self.clone())
    }
}

impl Param<[String; 3]> for [Axis; 3] {
    fn from_file(v: Option<[String; 3]>, _: Unit, at: &At) -> Result<[Axis; 3], DeviceError> {
        let names = v.ok_or_else(|| at.missing())?;
        let mut axes = [Axis::Z; 3];
        for (j, name) in names.iter().enumerate() {
            axes[j] = Axis::from_name(name).ok_or_else(|| DeviceError::Invalid {
                field: format!("{}[{j}]", at.field()),
                value: format!("{name:?}"),
                reason: "must be \"x\", \"y\" or \"z\" (a world axis)".into(),
            })?;
        }
        Ok(axes)
    }
    fn value(&self) -> Value {
        Value::Axes(*self)
    }
}

/// One table of the device file and the parameter struct it fills. A line per key:
/// `key: type in the file => parameter, unit, rule` and, for a key that may be left out,
/// `= default` (in the file's unit). Makes the serde struct `$file` that reads the table,
/// every key optional so that a missing one is named with its table, and on `$params` the
/// list `FIELDS` and `fields()`, each field with its value.
/// A key's value as the file gives it: an array of exactly its length (serde's arrays would
/// take the first N of a longer one and drop the rest unsaid).
trait Exact<'de>: Sized {
    fn read<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error>;
}

macro_rules! exact_as_is {
    ($($t:ty),+) => {$(
        impl<'de> Exact<'de> for $t {
            fn read<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                <$t>::deserialize(d)
            }
        }
    )+};
}
exact_as_is!(f64, u32, bool, String);

impl<'de, T: Deserialize<'de>, const N: usize> Exact<'de> for [T; N] {
    fn read<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<T>::deserialize(d)?;
        let n = v.len();
        v.try_into().map_err(|_| serde::de::Error::custom(format!("an array of {N} entries, not {n}")))
    }
}

fn exact<'de, D: serde::Deserializer<'de>, T: Exact<'de>>(d: D) -> Result<Option<T>, D::Error> {
    T::read(d).map(Some)
}

macro_rules! table {
    ($file:ident => $params:ident {
        $($key:ident: $ty:ty => $name:ident, $unit:ident, $rule:ident $(($note:literal))? $(= $default:expr)?;)+
    }) => {
        #[derive(Deserialize, Default, Clone)]
        #[serde(deny_unknown_fields)]
        struct $file {
            $(#[serde(default, deserialize_with = "exact")] $key: Option<$ty>,)+
        }

        impl $file {
            /// Each key as given here, else as given in `under` (a `[legN]` table over `[leg]`).
            #[allow(dead_code)] // only the leg tables are layered
            fn over(self, under: &$file) -> $file {
                $file { $($key: self.$key.or_else(|| under.$key.clone()),)+ }
            }

            /// In SI; `prefix` and `table` name a missing key (`leg2`, `leg2] or [leg`).
            fn to_si(&self, prefix: &str, table: &str) -> Result<$params, DeviceError> {
                Ok($params {
                    $($name: Param::from_file(
                        self.$key.clone()$(.or(Some($default)))?,
                        Unit::$unit,
                        &At { prefix, key: stringify!($key), table },
                    )?,)+
                })
            }
        }

        impl $params {
            /// The keys of its table in the device file, in the file's order.
            pub const FIELDS: &'static [Field] = &[$(Field {
                key: stringify!($key),
                name: stringify!($name),
                unit: Unit::$unit,
                rule: Rule::$rule,
                note: concat!($($note)?),
            },)+];

            /// Each field with its value, in the order of `FIELDS`.
            pub fn fields(&self) -> Vec<(&'static Field, Value)> {
                Self::FIELDS.iter().zip([$(<_ as Param<$ty>>::value(&self.$name)),+]).collect()
            }
        }
    };
}

table!(FileBase => BaseParams {
    beta_deg: f64 => beta, Deg, Finite;
    gamma_deg: f64 => gamma, Deg, Finite;
    alpha_deg: f64 => alpha, Deg, Finite = 0.0;
    gravity_m_s2: f64 => gravity, One, NonNegative("its direction is −z(W)") = 9.81;
});

/// `[platform]` sets one parameter of `DeviceParams`.
struct Platform {
    platform_mass: f64,
}

table!(FilePlatform => Platform {
    mass_g: f64 => platform_mass, G, Positive;
});

table!(FileLeg => LegParams {
    s_mm: f64 => s, Mm, Positive;
    workspace_mm: f64 => workspace, Mm, Positive;
    l1_mm: f64 => l1, Mm, Positive;
    l2_mm: f64 => l2, Mm, Positive;
    l3_mm: f64 => l3, Mm, Positive;
    l4_mm: f64 => l4, Mm, Positive;
    l5_mm: f64 => l5, Mm, Positive;
    m1_g: f64 => m1, G, Positive;
    m2_g: f64 => m2, G, Positive;
    m3_g: f64 => m3, G, Positive;
    m4_g: f64 => m4, G, Positive;
    m5_g: f64 => m5, G, Positive;
    i1_kg_mm2: f64 => i1, KgMm2, Positive;
    i3_kg_mm2: f64 => i3, KgMm2, Positive;
    i4_kg_mm2: f64 => i4, KgMm2, Positive;
    i5_kg_mm2: f64 => i5, KgMm2, Positive;
    rotor_kg_mm2: f64 => rotor, KgMm2, Positive;
    lm1_mm: f64 => lm1, Mm, Finite;
    lm3_mm: f64 => lm3, Mm, Finite;
    lm4_mm: [f64; 2] => lm4, Mm, Finite;
    lm5_mm: [f64; 2] => lm5, Mm, Finite;
    coupler_joint_mm: [f64; 2] => coupler_joint, Mm, Finite;
    platform_joint_mm: [f64; 2] => platform_joint, Mm, Finite;
});

table!(FileWrist => WristParams {
    axes: [String; 3] => axes, One, Any;
    gain_deg_per_unit: [f64; 3] => gain, Deg, NonZero;
    offset: [f64; 3] => offset, One, Finite;
    resolution: f64 => resolution, One, Positive;
});

/// `[validation]` sets one parameter of `DeviceParams`.
struct Validation {
    singularity_margin: f64,
}

table!(FileValidation => Validation {
    singularity_margin_mm: f64 => singularity_margin, Mm, NonNegative = 5.0;
});

table!(FileMotors => MotorParams {
    torque_constant_nm_per_a: f64 => torque_constant, One, Positive;
    continuous_torque_nm: f64 => continuous_torque, One, Positive;
    peak_torque_nm: f64 => peak_torque, One, Positive;
    max_speed_rpm: f64 => max_speed, Rpm, Positive;
});

table!(FileFriction => FrictionParams {
    viscous_nm_s_per_rad: f64 => viscous, One, NonNegative;
    coulomb_nm: f64 => coulomb, One, NonNegative;
});

table!(FileEncoders => EncoderParams {
    counts_per_turn: u32 => counts_per_turn, One, Positive;
    index_deg: f64 => index, Deg, Finite;
});

table!(FileThermal => ThermalParams {
    winding_resistance_ohm: f64 => winding_resistance, One, Positive;
    thermal_resistance_k_per_w: f64 => thermal_resistance, One, Positive;
    time_constant_s: f64 => time_constant, One, Positive;
    max_winding_c: f64 => max_winding, One, Finite;
    ambient_c: f64 => ambient, One, Finite = 25.0;
    derate_band_k: f64 => derate_band, One, Positive = 10.0;
});

table!(FileHalls => HallParams {
    pole_pairs: u32 => pole_pairs, One, Positive;
});

table!(FileInputs => InputParams {
    buttons: u32 => buttons, One, Any;
    presence_switch: bool => presence_switch, One, Any;
});

// The defaults are the runtime's (docs/RUNTIME.md, "Velocity estimation"): the table may be
// left out, or give only the method.
table!(FileVelocity => VelocityParams {
    method: String => method, One, Any = "filtered".to_string();
    cutoff_hz: f64 => cutoff_hz, One, Positive = 300.0;
    window_ms: f64 => window_ms, One, Positive = 6.0;
    noise_counts: f64 => noise_counts, One, Positive = 1.0;
    bandwidth_hz: f64 => bandwidth_hz, One, Positive = 150.0;
    lipschitz_rad_s2: f64 => lipschitz, One, Positive = 2000.0;
});

table!(FileHandle => HandleParams {
    gimbal_radius_mm: f64 => gimbal_radius, Mm, Positive;
    length_mm: f64 => length, Mm, Positive;
    radius_mm: f64 => radius, Mm, Positive;
});

/// The whole file: the tables a device needs are empty when absent (their keys are then named
/// as missing); the optional sections are `None`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDoc {
    #[allow(dead_code)]
    format_version: toml::Value,
    name: Option<String>,
    #[serde(default)]
    base: FileBase,
    #[serde(default)]
    platform: FilePlatform,
    #[serde(default)]
    leg: FileLeg,
    #[serde(default)]
    leg1: FileLeg,
    #[serde(default)]
    leg2: FileLeg,
    #[serde(default)]
    leg3: FileLeg,
    #[serde(default)]
    wrist: FileWrist,
    #[serde(default)]
    validation: FileValidation,
    motors: Option<FileMotors>,
    friction: Option<FileFriction>,
    encoders: Option<FileEncoders>,
    halls: Option<FileHalls>,
    inputs: Option<FileInputs>,
    handle: Option<FileHandle>,
    velocity: Option<FileVelocity>,
    thermal: Option<FileThermal>,
}

/// The tables of a device file that `p` fills, in the file's order, with their fields' values.
pub(crate) fn tables(p: &DeviceParams) -> Vec<(String, Vec<(&'static Field, Value)>)> {
    let mut t = vec![
        ("base".to_string(), p.base.fields()),
        ("platform".to_string(), Platform { platform_mass: p.platform_mass }.fields()),
    ];
    t.extend(p.legs.iter().enumerate().map(|(k, l)| (format!("leg{}", k + 1), l.fields())));
    t.push(("wrist".into(), p.wrist.fields()));
    t.push(("validation".into(), Validation { singularity_margin: p.singularity_margin }.fields()));
    t.extend(p.motors.iter().map(|m| ("motors".into(), m.fields())));
    t.extend(p.friction.iter().map(|f| ("friction".into(), f.fields())));
    t.extend(p.encoders.iter().map(|e| ("encoders".into(), e.fields())));
    t.extend(p.halls.iter().map(|h| ("halls".into(), h.fields())));
    t.extend(p.inputs.iter().map(|h| ("inputs".into(), h.fields())));
    t.extend(p.handle.iter().map(|h| ("handle".into(), h.fields())));
    t.extend(p.velocity.iter().map(|v| ("velocity".into(), v.fields())));
    t.extend(p.thermal.iter().map(|v| ("thermal".into(), v.fields())));
    t
}

/// Read and validate a device file; every error is prefixed with the file's path.
pub fn from_toml_file(path: &std::path::Path) -> Result<Device, DeviceError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| DeviceError::InFile { path: shown.clone(), source: Box::new(DeviceError::Io(e.to_string())) })?;
    from_toml_str(&text, &shown)
}

/// Parse and validate a device file's text; `origin` names it in error messages.
pub fn from_toml_str(text: &str, origin: &str) -> Result<Device, DeviceError> {
    params_from_toml_str(text).and_then(Device::new).map_err(|e| DeviceError::InFile { path: origin.into(), source: Box::new(e) })
}

/// Parse a device file into SI parameters (not yet validated beyond presence and syntax).
pub fn params_from_toml_str(text: &str) -> Result<DeviceParams, DeviceError> {
    let syntax = |e: toml::de::Error| DeviceError::Syntax(e.to_string().trim().into());
    // The version first, so that a file of another version is not reported as typos.
    let table: toml::Table = toml::from_str(text).map_err(syntax)?;
    match table.get("format_version") {
        None => return Err(DeviceError::Missing { field: "format_version".into(), table: "top level".into() }),
        Some(toml::Value::Integer(v)) if *v == FORMAT_VERSION as i64 => {}
        Some(v) => return Err(DeviceError::Version { found: v.to_string(), supported: FORMAT_VERSION }),
    }
    let doc: FileDoc = toml::from_str(text).map_err(syntax)?;
    // The name is printed by every command and drawn on every page: text, not terminal codes.
    if let Some(n) = &doc.name {
        if !crate::error::printable(n, 200) {
            return Err(DeviceError::Invalid {
                field: "name".into(),
                value: format!("{:?}", n.chars().take(40).collect::<String>()),
                reason: "must be printable text of at most 200 characters (no control characters, no bidirectional marks)".into(),
            });
        }
    }
    // Leg k: its own table's values over the shared [leg] table's.
    let leg = |k: usize, own: &FileLeg| own.clone().over(&doc.leg).to_si(&format!("leg{k}"), &format!("leg{k}] or [leg"));
    Ok(DeviceParams {
        name: doc.name.clone().unwrap_or_else(|| "unnamed device".into()),
        base: doc.base.to_si("base", "base")?,
        platform_mass: doc.platform.to_si("platform", "platform")?.platform_mass,
        legs: [leg(1, &doc.leg1)?, leg(2, &doc.leg2)?, leg(3, &doc.leg3)?],
        wrist: doc.wrist.to_si("wrist", "wrist")?,
        singularity_margin: doc.validation.to_si("validation", "validation")?.singularity_margin,
        motors: doc.motors.as_ref().map(|m| m.to_si("motors", "motors")).transpose()?,
        friction: doc.friction.as_ref().map(|f| f.to_si("friction", "friction")).transpose()?,
        encoders: doc.encoders.as_ref().map(|e| e.to_si("encoders", "encoders")).transpose()?,
        halls: doc.halls.as_ref().map(|h| h.to_si("halls", "halls")).transpose()?,
        inputs: doc.inputs.as_ref().map(|h| h.to_si("inputs", "inputs")).transpose()?,
        handle: doc.handle.as_ref().map(|h| h.to_si("handle", "handle")).transpose()?,
        velocity: doc.velocity.as_ref().map(|v| v.to_si("velocity", "velocity")).transpose()?,
        thermal: doc.thermal.as_ref().map(|v| v.to_si("thermal", "thermal")).transpose()?,
    })
}

/// Write parameters back as a device file (paper units), e.g. to derive a variant of a device.
/// A device read from a file writes back exactly; parameters set in code may move by an ulp
/// (the mm ↔ m and degree ↔ radian conversions do not invert exactly: `Unit::written`).
pub fn to_toml_string(p: &DeviceParams) -> String {
    let head = format!("format_version = {FORMAT_VERSION}\nname = {:?}\n", p.name);
    let tables = tables(p).into_iter().map(|(table, fields)| {
        let lines: String =
            fields.iter().filter_map(|(f, v)| toml_value(f.unit, v).map(|v| format!("{} = {v}\n", f.key))).collect();
        format!("[{table}]\n{lines}")
    });
    std::iter::once(head).chain(tables).collect::<Vec<_>>().join("\n")
}

/// A value as the device file writes it in `unit`; `None` for an optional one not given.
fn toml_value(unit: Unit, v: &Value) -> Option<String> {
    let number = |x: f64| {
        let x = unit.written(x);
        // TOML spells it `nan`.
        if x.is_nan() {
            "nan".to_string()
        } else {
            format!("{x:?}")
        }
    };
    Some(match v {
        Value::Number(x) => number(*x),
        Value::Numbers(xs) => format!("[{}]", xs.iter().map(|x| number(*x)).collect::<Vec<_>>().join(", ")),
        Value::Absent => return None,
        Value::Count(n) => n.to_string(),
        Value::Flag(b) => b.to_string(),
        Value::Axes(axes) => format!("[{}]", axes.map(|a| format!("{:?}", a.name())).join(", ")),
        Value::Text(s) => format!("{s:?}"),
    })
}
