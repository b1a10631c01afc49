//! The TOML device file: its schema (paper units: mm, g, kg·mm², degrees), unknown keys
//! rejected, converted to SI `DeviceParams`. The format is versioned: later versions add
//! sections (motors, sensors, friction) beside these.

use serde::Deserialize;

use crate::device::{Axis, BaseParams, Device, DeviceParams, EncoderParams, FrictionParams, LegParams, MotorParams, WristParams};
use crate::error::DeviceError;
use crate::units::{G, KG_MM2, MM, RPM};

/// The device-file format this crate reads.
pub const FORMAT_VERSION: u32 = 1;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDoc {
    #[allow(dead_code)]
    format_version: toml::Value,
    name: Option<String>,
    base: Option<FileBase>,
    platform: Option<FilePlatform>,
    leg: Option<FileLeg>,
    leg1: Option<FileLeg>,
    leg2: Option<FileLeg>,
    leg3: Option<FileLeg>,
    wrist: Option<FileWrist>,
    validation: Option<FileValidation>,
    motors: Option<FileMotors>,
    friction: Option<FileFriction>,
    encoders: Option<FileEncoders>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileMotors {
    torque_constant_nm_per_a: Option<f64>,
    continuous_torque_nm: Option<f64>,
    peak_torque_nm: Option<f64>,
    max_speed_rpm: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileFriction {
    viscous_nm_s_per_rad: Option<f64>,
    coulomb_nm: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileEncoders {
    counts_per_turn: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileBase {
    beta_deg: Option<f64>,
    gamma_deg: Option<f64>,
    alpha_deg: Option<f64>,
    gravity_m_s2: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePlatform {
    mass_g: Option<f64>,
}

#[derive(Deserialize, Default, Clone)]
#[serde(deny_unknown_fields)]
struct FileLeg {
    s_mm: Option<f64>,
    workspace_mm: Option<f64>,
    l1_mm: Option<f64>,
    l2_mm: Option<f64>,
    l3_mm: Option<f64>,
    l4_mm: Option<f64>,
    l5_mm: Option<f64>,
    m1_g: Option<f64>,
    m2_g: Option<f64>,
    m3_g: Option<f64>,
    m4_g: Option<f64>,
    m5_g: Option<f64>,
    i1_kg_mm2: Option<f64>,
    i3_kg_mm2: Option<f64>,
    i4_kg_mm2: Option<f64>,
    i5_kg_mm2: Option<f64>,
    rotor_kg_mm2: Option<f64>,
    lm1_mm: Option<f64>,
    lm3_mm: Option<f64>,
    lm4_mm: Option<[f64; 2]>,
    lm5_mm: Option<[f64; 2]>,
    coupler_joint_mm: Option<[f64; 2]>,
    platform_joint_mm: Option<[f64; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileWrist {
    axes: Option<[String; 3]>,
    gain_deg_per_unit: Option<[f64; 3]>,
    offset: Option<[f64; 3]>,
    resolution: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileValidation {
    singularity_margin_mm: Option<f64>,
}

fn need<T: Clone>(v: &Option<T>, field: &str, table: &str) -> Result<T, DeviceError> {
    v.clone().ok_or_else(|| DeviceError::Missing { field: field.into(), table: table.into() })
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
    // The version first, so that a file of another version is not reported as typos.
    let table: toml::Table = toml::from_str(text).map_err(|e| DeviceError::Syntax(e.to_string().trim().into()))?;
    match table.get("format_version") {
        None => return Err(DeviceError::Missing { field: "format_version".into(), table: "top level".into() }),
        Some(toml::Value::Integer(v)) if *v == FORMAT_VERSION as i64 => {}
        Some(v) => return Err(DeviceError::Version { found: v.to_string(), supported: FORMAT_VERSION }),
    }
    let doc: FileDoc = toml::from_str(text).map_err(|e| DeviceError::Syntax(e.to_string().trim().into()))?;

    let base = doc.base.as_ref().ok_or_else(|| DeviceError::Missing { field: "base".into(), table: "base".into() })?;
    let base = BaseParams {
        beta: need(&base.beta_deg, "base.beta_deg", "base")?.to_radians(),
        gamma: need(&base.gamma_deg, "base.gamma_deg", "base")?.to_radians(),
        alpha: base.alpha_deg.unwrap_or(0.0).to_radians(),
        gravity: base.gravity_m_s2.unwrap_or(9.81),
    };
    let platform = doc
        .platform
        .as_ref()
        .ok_or_else(|| DeviceError::Missing { field: "platform.mass_g".into(), table: "platform".into() })?;
    let platform_mass = need(&platform.mass_g, "platform.mass_g", "platform")? * G;

    let common = doc.leg.clone().unwrap_or_default();
    let per_leg = [&doc.leg1, &doc.leg2, &doc.leg3];
    let mut legs = Vec::with_capacity(3);
    for (k, own) in per_leg.iter().enumerate() {
        legs.push(leg_params(k + 1, &common, own.as_ref())?);
    }
    let legs: [LegParams; 3] = legs.try_into().map_err(|_| DeviceError::Syntax("three legs".into()))?;

    let wrist = doc.wrist.as_ref().ok_or_else(|| DeviceError::Missing { field: "wrist".into(), table: "wrist".into() })?;
    let axes_txt = need(&wrist.axes, "wrist.axes", "wrist")?;
    let mut axes = [Axis::Z; 3];
    for (j, a) in axes_txt.iter().enumerate() {
        axes[j] = match a.as_str() {
            "x" => Axis::X,
            "y" => Axis::Y,
            "z" => Axis::Z,
            other => {
                return Err(DeviceError::Invalid {
                    field: format!("wrist.axes[{j}]"),
                    value: format!("{other:?}"),
                    reason: "must be \"x\", \"y\" or \"z\" (a world axis)".into(),
                })
            }
        };
    }
    let gain_deg = need(&wrist.gain_deg_per_unit, "wrist.gain_deg_per_unit", "wrist")?;
    let wrist = WristParams {
        axes,
        gain: gain_deg.map(f64::to_radians),
        offset: need(&wrist.offset, "wrist.offset", "wrist")?,
        resolution: wrist.resolution,
    };
    let margin = doc.validation.as_ref().and_then(|v| v.singularity_margin_mm).unwrap_or(5.0) * MM;

    let motors = match &doc.motors {
        None => None,
        Some(m) => Some(MotorParams {
            torque_constant: need(&m.torque_constant_nm_per_a, "motors.torque_constant_nm_per_a", "motors")?,
            continuous_torque: need(&m.continuous_torque_nm, "motors.continuous_torque_nm", "motors")?,
            peak_torque: need(&m.peak_torque_nm, "motors.peak_torque_nm", "motors")?,
            max_speed: need(&m.max_speed_rpm, "motors.max_speed_rpm", "motors")? * RPM,
        }),
    };
    let friction = match &doc.friction {
        None => None,
        Some(f) => Some(FrictionParams {
            viscous: need(&f.viscous_nm_s_per_rad, "friction.viscous_nm_s_per_rad", "friction")?,
            coulomb: need(&f.coulomb_nm, "friction.coulomb_nm", "friction")?,
        }),
    };
    let encoders = match &doc.encoders {
        None => None,
        Some(e) => Some(EncoderParams { counts_per_turn: need(&e.counts_per_turn, "encoders.counts_per_turn", "encoders")? }),
    };
    Ok(DeviceParams {
        name: doc.name.unwrap_or_else(|| "unnamed device".into()),
        base,
        platform_mass,
        legs,
        wrist,
        singularity_margin: margin,
        motors,
        friction,
        encoders,
    })
}

/// Leg `k` (1-based): its own table's values over the shared `[leg]` table's.
fn leg_params(k: usize, common: &FileLeg, own: Option<&FileLeg>) -> Result<LegParams, DeviceError> {
    let table = format!("leg{k}] or [leg");
    macro_rules! get {
        ($f:ident) => {
            own.and_then(|o| o.$f.clone())
                .or_else(|| common.$f.clone())
                .ok_or_else(|| DeviceError::Missing { field: format!("leg{}.{}", k, stringify!($f)), table: table.clone() })?
        };
    }
    let pair = |v: [f64; 2]| [v[0] * MM, v[1] * MM];
    Ok(LegParams {
        s: get!(s_mm) * MM,
        workspace: get!(workspace_mm) * MM,
        l1: get!(l1_mm) * MM,
        l2: get!(l2_mm) * MM,
        l3: get!(l3_mm) * MM,
        l4: get!(l4_mm) * MM,
        l5: get!(l5_mm) * MM,
        m1: get!(m1_g) * G,
        m2: get!(m2_g) * G,
        m3: get!(m3_g) * G,
        m4: get!(m4_g) * G,
        m5: get!(m5_g) * G,
        i1: get!(i1_kg_mm2) * KG_MM2,
        i3: get!(i3_kg_mm2) * KG_MM2,
        i4: get!(i4_kg_mm2) * KG_MM2,
        i5: get!(i5_kg_mm2) * KG_MM2,
        rotor: get!(rotor_kg_mm2) * KG_MM2,
        lm1: get!(lm1_mm) * MM,
        lm3: get!(lm3_mm) * MM,
        lm4: pair(get!(lm4_mm)),
        lm5: pair(get!(lm5_mm)),
        coupler_joint: pair(get!(coupler_joint_mm)),
        platform_joint: pair(get!(platform_joint_mm)),
    })
}

/// Write parameters back as a device file (paper units), e.g. to derive a variant of a device.
/// A device read from a file writes back exactly; parameters set in code may move by an ulp
/// (the mm ↔ m and degree ↔ radian conversions do not invert exactly).
pub fn to_toml_string(p: &DeviceParams) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "format_version = {FORMAT_VERSION}\nname = {:?}\n", p.name);
    let _ = writeln!(
        s,
        "[base]\nbeta_deg = {:?}\ngamma_deg = {:?}\nalpha_deg = {:?}\ngravity_m_s2 = {:?}\n",
        p.base.beta.to_degrees(),
        p.base.gamma.to_degrees(),
        p.base.alpha.to_degrees(),
        p.base.gravity
    );
    let _ = writeln!(s, "[platform]\nmass_g = {:?}\n", p.platform_mass / G);
    for (k, l) in p.legs.iter().enumerate() {
        let pr = |v: [f64; 2]| format!("[{:?}, {:?}]", v[0] / MM, v[1] / MM);
        let _ = writeln!(s, "[leg{}]", k + 1);
        for (key, v) in [
            ("s_mm", l.s / MM),
            ("workspace_mm", l.workspace / MM),
            ("l1_mm", l.l1 / MM),
            ("l2_mm", l.l2 / MM),
            ("l3_mm", l.l3 / MM),
            ("l4_mm", l.l4 / MM),
            ("l5_mm", l.l5 / MM),
            ("m1_g", l.m1 / G),
            ("m2_g", l.m2 / G),
            ("m3_g", l.m3 / G),
            ("m4_g", l.m4 / G),
            ("m5_g", l.m5 / G),
            ("i1_kg_mm2", l.i1 / KG_MM2),
            ("i3_kg_mm2", l.i3 / KG_MM2),
            ("i4_kg_mm2", l.i4 / KG_MM2),
            ("i5_kg_mm2", l.i5 / KG_MM2),
            ("rotor_kg_mm2", l.rotor / KG_MM2),
            ("lm1_mm", l.lm1 / MM),
            ("lm3_mm", l.lm3 / MM),
        ] {
            let _ = writeln!(s, "{key} = {v:?}");
        }
        let _ = writeln!(s, "lm4_mm = {}\nlm5_mm = {}", pr(l.lm4), pr(l.lm5));
        let _ = writeln!(s, "coupler_joint_mm = {}\nplatform_joint_mm = {}\n", pr(l.coupler_joint), pr(l.platform_joint));
    }
    let w = &p.wrist;
    let _ = writeln!(
        s,
        "[wrist]\naxes = [{:?}, {:?}, {:?}]\ngain_deg_per_unit = [{:?}, {:?}, {:?}]\noffset = [{:?}, {:?}, {:?}]",
        w.axes[0].name(),
        w.axes[1].name(),
        w.axes[2].name(),
        w.gain[0].to_degrees(),
        w.gain[1].to_degrees(),
        w.gain[2].to_degrees(),
        w.offset[0],
        w.offset[1],
        w.offset[2]
    );
    if let Some(r) = w.resolution {
        let _ = writeln!(s, "resolution = {r:?}");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "[validation]\nsingularity_margin_mm = {:?}", p.singularity_margin / MM);
    if let Some(m) = &p.motors {
        let _ = writeln!(
            s,
            "\n[motors]\ntorque_constant_nm_per_a = {:?}\ncontinuous_torque_nm = {:?}\npeak_torque_nm = {:?}\nmax_speed_rpm = {:?}",
            m.torque_constant,
            m.continuous_torque,
            m.peak_torque,
            m.max_speed / RPM
        );
    }
    if let Some(f) = &p.friction {
        let _ = writeln!(s, "\n[friction]\nviscous_nm_s_per_rad = {:?}\ncoulomb_nm = {:?}", f.viscous, f.coulomb);
    }
    if let Some(e) = &p.encoders {
        let _ = writeln!(s, "\n[encoders]\ncounts_per_turn = {}", e.counts_per_turn);
    }
    s
}
