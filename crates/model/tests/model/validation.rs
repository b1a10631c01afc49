//! Device-file validation: every error a bad device file can give, its variant, and a message
//! that names the file, the field as written in the file (e.g. `leg2.m4_g`), the value, the
//! leg and the workspace point. Also the leg-band check (MODEL.md §3) against the geometry it
//! claims to bound, over the whole workspace cube and not only its corners.

use crate::common::{asymmetric, asymmetric_toml, Rng};
use rcube_model::{device_file, kinematics, leg_reach, Configuration, Device, DeviceError, Vector3, PROTOTYPE_TOML};

const ORIGIN: &str = "devices/bad.toml";

// ---------------------------------------------------------------------------------------------
// A device file built from the prototype's: lines of the shared tables replaced or removed,
// per-leg tables added. Every key of the prototype file is unique, so a key names its line.

#[derive(Clone, Default)]
struct File {
    set: Vec<(&'static str, String)>,
    remove: Vec<&'static str>,
    legs: [Vec<(&'static str, String)>; 3],
    extra: String,
}

impl File {
    fn new() -> File {
        File::default()
    }
    /// Replace `key = …` in the prototype's tables.
    fn set(mut self, key: &'static str, value: &str) -> File {
        self.set.push((key, value.into()));
        self
    }
    fn remove(mut self, key: &'static str) -> File {
        self.remove.push(key);
        self
    }
    /// `key = value` in the table [leg{n}] (1-based).
    fn leg(mut self, n: usize, key: &'static str, value: &str) -> File {
        self.legs[n - 1].push((key, value.into()));
        self
    }
    fn extra(mut self, text: &str) -> File {
        self.extra.push_str(text);
        self
    }
    fn text(&self) -> String {
        let mut out = String::new();
        let mut found = vec![0usize; self.set.len() + self.remove.len()];
        for line in PROTOTYPE_TOML.lines() {
            let key = line.split('=').next().unwrap().trim();
            if let Some(k) = self.remove.iter().position(|r| *r == key) {
                found[self.set.len() + k] += 1;
                continue;
            }
            if let Some(k) = self.set.iter().position(|(r, _)| *r == key) {
                found[k] += 1;
                out.push_str(&format!("{key} = {}\n", self.set[k].1));
                continue;
            }
            out.push_str(line);
            out.push('\n');
        }
        assert!(found.iter().all(|&n| n == 1), "every edited key is in the prototype file once: {found:?}");
        for (n, kv) in self.legs.iter().enumerate() {
            if !kv.is_empty() {
                out.push_str(&format!("\n[leg{}]\n", n + 1));
                for (k, v) in kv {
                    out.push_str(&format!("{k} = {v}\n"));
                }
            }
        }
        out.push_str(&self.extra);
        out
    }
    fn load(&self) -> Result<Device, DeviceError> {
        Device::from_toml_str(&self.text(), ORIGIN)
    }
    /// The error, which must name the file first; returns it unwrapped and its message.
    fn error(&self) -> (DeviceError, String) {
        let e = match self.load() {
            Ok(_) => panic!("device file accepted:\n{}", self.text()),
            Err(e) => e,
        };
        let msg = e.to_string();
        assert!(msg.starts_with(&format!("{ORIGIN}: ")), "message does not name the file first: {msg:?}");
        match e {
            DeviceError::InFile { path, source } => {
                assert_eq!(path, ORIGIN);
                assert!(!matches!(*source, DeviceError::InFile { .. }), "nested InFile: {msg}");
                (*source, msg)
            }
            other => panic!("error not wrapped in InFile: {other:?}"),
        }
    }
}

fn contains(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} does not contain {p:?}");
    }
}

#[test]
fn the_builder_reproduces_the_prototype() {
    let d = File::new().load().expect("unchanged prototype text");
    assert_eq!(d, Device::prototype());
    // And per-leg tables do override.
    let d = File::new().leg(2, "m4_g", "50.0").load().unwrap();
    assert_eq!(d.leg(1).m4, 0.05);
    assert_eq!(d.leg(0).m4, Device::prototype().leg(0).m4);
}

// ---------------------------------------------------------------------------------------------
// Presence.

#[test]
fn missing_field_in_the_shared_leg_table() {
    let (e, msg) = File::new().remove("m4_g").error();
    assert_eq!(e, DeviceError::Missing { field: "leg1.m4_g".into(), table: "leg1] or [leg".into() });
    contains(&msg, &["leg1.m4_g", "missing", "[leg1] or [leg]"]);
}

#[test]
fn missing_field_when_only_some_legs_override_it() {
    // Not in [leg], given for legs 1 and 3 only: leg 2 is named.
    let (e, msg) = File::new().remove("m4_g").leg(1, "m4_g", "44.1").leg(3, "m4_g", "44.1").error();
    assert_eq!(e, DeviceError::Missing { field: "leg2.m4_g".into(), table: "leg2] or [leg".into() });
    contains(&msg, &["leg2.m4_g", "missing", "[leg2] or [leg]"]);
    // Only leg 1 given: leg 2 is the first missing.
    let (e, _) = File::new().remove("l5_mm").leg(1, "l5_mm", "155.0").error();
    assert!(matches!(e, DeviceError::Missing { ref field, .. } if field == "leg2.l5_mm"), "{e:?}");
    // Legs 1 and 2 given: leg 3.
    let (e, msg) = File::new().remove("lm5_mm").leg(1, "lm5_mm", "[74.81, -11.36]").leg(2, "lm5_mm", "[74.81, -11.36]").error();
    assert!(matches!(e, DeviceError::Missing { ref field, .. } if field == "leg3.lm5_mm"), "{e:?}");
    contains(&msg, &["leg3.lm5_mm"]);
    // All three given: accepted, same device.
    let d = File::new().remove("m4_g").leg(1, "m4_g", "44.1").leg(2, "m4_g", "44.1").leg(3, "m4_g", "44.1").load().unwrap();
    assert_eq!(d, Device::prototype());
}

#[test]
fn missing_fields_and_tables_elsewhere() {
    let (e, msg) = File::new().remove("mass_g").error();
    assert!(matches!(e, DeviceError::Missing { ref field, .. } if field == "platform.mass_g"), "{e:?}");
    contains(&msg, &["platform.mass_g", "missing"]);
    let (e, msg) = File::new().remove("beta_deg").error();
    assert!(matches!(e, DeviceError::Missing { ref field, .. } if field == "base.beta_deg"), "{e:?}");
    contains(&msg, &["base.beta_deg"]);
    let (e, msg) = File::new().remove("axes").error();
    assert!(matches!(e, DeviceError::Missing { ref field, .. } if field == "wrist.axes"), "{e:?}");
    contains(&msg, &["wrist.axes"]);
    let (e, msg) = File::new().remove("format_version").error();
    assert!(matches!(e, DeviceError::Missing { ref field, .. } if field == "format_version"), "{e:?}");
    contains(&msg, &["format_version", "missing"]);
    // Optional fields have their documented defaults.
    let d = File::new().remove("alpha_deg").remove("gravity_m_s2").remove("singularity_margin_mm").load().unwrap();
    assert_eq!(d.params.base.alpha, 0.0);
    assert_eq!(d.params.base.gravity, 9.81);
    assert!((d.params.singularity_margin - 0.005).abs() <= 1e-18);
}

// ---------------------------------------------------------------------------------------------
// Values.

#[test]
fn non_finite_values() {
    for (value, shown) in [("nan", "NaN"), ("inf", "inf"), ("-inf", "-inf"), ("+nan", "NaN")] {
        let (e, msg) = File::new().leg(2, "m4_g", value).error();
        match &e {
            DeviceError::NotFinite { field, value: v } => {
                assert_eq!(field, "leg2.m4_g");
                assert!(!v.is_finite());
            }
            other => panic!("{value}: {other:?}"),
        }
        contains(&msg, &["leg2.m4_g", &format!("= {shown}:"), "finite"]);
    }
    let (e, msg) = File::new().set("l4_mm", "inf").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "leg1.l4_mm"), "{e:?}");
    contains(&msg, &["leg1.l4_mm = inf"]);
    let (e, msg) = File::new().leg(3, "lm4_mm", "[43.13, nan]").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "leg3.lm4_mm[1]"), "{e:?}");
    contains(&msg, &["leg3.lm4_mm[1] = NaN"]);
    let (e, msg) = File::new().leg(1, "lm1_mm", "-inf").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "leg1.lm1_mm"), "{e:?}");
    contains(&msg, &["leg1.lm1_mm = -inf"]);
    let (e, msg) = File::new().set("mass_g", "nan").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "platform.mass_g"), "{e:?}");
    contains(&msg, &["platform.mass_g = NaN"]);
    let (e, msg) = File::new().set("gravity_m_s2", "inf").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "base.gravity_m_s2"), "{e:?}");
    contains(&msg, &["base.gravity_m_s2 = inf"]);
    let (e, msg) = File::new().set("gamma_deg", "nan").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "base.gamma_deg"), "{e:?}");
    contains(&msg, &["base.gamma_deg = NaN"]);
    let (e, msg) = File::new().set("offset", "[2.5, inf, 2.5]").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "wrist.offset[1]"), "{e:?}");
    contains(&msg, &["wrist.offset[1] = inf"]);
    let (e, msg) = File::new().set("singularity_margin_mm", "nan").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "validation.singularity_margin_mm"), "{e:?}");
    contains(&msg, &["validation.singularity_margin_mm = NaN"]);
}

#[test]
fn non_positive_masses_inertias_and_lengths() {
    // (table or leg, key, bad value as written, field named)
    let cases: &[(usize, &'static str, &str, &str)] = &[
        (2, "m4_g", "0.0", "leg2.m4_g"),
        (2, "m4_g", "-44.1", "leg2.m4_g"),
        (1, "m1_g", "-5.0", "leg1.m1_g"),
        (3, "m5_g", "0", "leg3.m5_g"),
        (3, "i5_kg_mm2", "-165.96", "leg3.i5_kg_mm2"),
        (1, "i1_kg_mm2", "0.0", "leg1.i1_kg_mm2"),
        (2, "rotor_kg_mm2", "-1.5", "leg2.rotor_kg_mm2"),
        (1, "l4_mm", "0.0", "leg1.l4_mm"),
        (3, "l5_mm", "-155.0", "leg3.l5_mm"),
        (2, "l2_mm", "-76.0", "leg2.l2_mm"),
        (2, "s_mm", "-233.0", "leg2.s_mm"),
        (1, "workspace_mm", "0.0", "leg1.workspace_mm"),
    ];
    for &(n, key, value, field) in cases {
        let (e, msg) = File::new().leg(n, key, value).error();
        let v: f64 = value.parse().unwrap();
        match &e {
            DeviceError::NotPositive { field: f, value: got } => {
                assert_eq!(f, field, "{msg}");
                assert_eq!(*got, v, "{field}: the value is reported in the file's units as written: {msg}");
            }
            other => panic!("{field} = {value}: {other:?}"),
        }
        contains(&msg, &[field, &format!("= {v}:"), "must be positive"]);
    }
    // In the shared [leg] table it is leg 1 that is named.
    let (e, msg) = File::new().set("m3_g", "-100.8").error();
    assert!(matches!(e, DeviceError::NotPositive { ref field, value } if field == "leg1.m3_g" && value == -100.8), "{e:?}");
    contains(&msg, &["leg1.m3_g = -100.8: must be positive"]);
    let (e, msg) = File::new().set("mass_g", "0.0").error();
    assert!(matches!(e, DeviceError::NotPositive { ref field, .. } if field == "platform.mass_g"), "{e:?}");
    contains(&msg, &["platform.mass_g = 0: must be positive"]);
}

#[test]
fn unknown_keys_are_rejected_by_name() {
    let (e, msg) = File::new().set("m4_g", "44.1\nm4g = 1").error();
    assert!(matches!(e, DeviceError::Syntax(_)), "{e:?}");
    contains(&msg, &["m4g"]);
    let (e, msg) = File::new().leg(2, "i4_kg_mm", "45.3").error();
    assert!(matches!(e, DeviceError::Syntax(_)), "{e:?}");
    contains(&msg, &["i4_kg_mm"]);
    let (e, msg) = File::new().set("beta_deg", "45.0\nbeta = 45.0").error();
    assert!(matches!(e, DeviceError::Syntax(_)), "{e:?}");
    contains(&msg, &["beta"]);
    let (e, msg) = File::new().extra("\n[leg4]\nm4_g = 1.0\n").error();
    assert!(matches!(e, DeviceError::Syntax(_)), "{e:?}");
    contains(&msg, &["leg4"]);
    let (e, msg) = File::new().extra("\n[actuator]\nkt = 1.0\n").error();
    assert!(matches!(e, DeviceError::Syntax(_)), "{e:?}");
    contains(&msg, &["actuator"]);
    // A value of the wrong type and broken TOML are syntax errors too, naming the key.
    let (e, msg) = File::new().set("m2_g", "\"heavy\"").error();
    assert!(matches!(e, DeviceError::Syntax(_)), "{e:?}");
    contains(&msg, &["m2_g"]);
    let (e, _) = File::new().set("m2_g", "").error();
    assert!(matches!(e, DeviceError::Syntax(_)), "{e:?}");
    let (e, msg) = File::new().set("axes", "[\"z\", \"w\", \"x\"]").error();
    assert!(matches!(e, DeviceError::Invalid { ref field, .. } if field == "wrist.axes[1]"), "{e:?}");
    contains(&msg, &["wrist.axes[1]", "\"w\""]);
}

#[test]
fn wrong_format_version() {
    for (v, shown) in [("2", "2"), ("0", "0"), ("1.0", "1.0"), ("\"1\"", "\"1\"")] {
        let (e, msg) = File::new().set("format_version", v).error();
        assert_eq!(e, DeviceError::Version { found: shown.into(), supported: device_file::FORMAT_VERSION }, "{msg}");
        contains(&msg, &[&format!("format_version = {shown} is not supported"), "format_version = 1"]);
    }
    // A file of another version is reported as such, not as typos in fields of that version.
    let (e, _) = File::new().set("format_version", "2").extra("\n[actuator]\nkt = 1.0\n").error();
    assert!(matches!(e, DeviceError::Version { .. }), "{e:?}");
}

#[test]
fn parallelogram_must_close() {
    let (e, msg) = File::new().leg(3, "l3_mm", "66.0").error();
    match &e {
        DeviceError::Invalid { field, value, .. } => {
            assert_eq!(field, "leg3.l3_mm");
            assert_eq!(value, "66");
        }
        other => panic!("{other:?}"),
    }
    contains(&msg, &["leg3.l3_mm = 66", "l1_mm = 65", "parallelogram"]);
    // Changing l1 alone breaks it too, naming l3 of that leg against the new l1.
    let (e, msg) = File::new().leg(2, "l1_mm", "70.0").error();
    assert!(matches!(e, DeviceError::Invalid { ref field, .. } if field == "leg2.l3_mm"), "{e:?}");
    contains(&msg, &["leg2.l3_mm = 65", "l1_mm = 70"]);
}

#[test]
fn crank_must_reach_the_workspace() {
    // W = 2 l1 sin(θ_T/2) needs W < 2 l1: W = 2 l1 exactly is already out.
    for (n, side, shown) in [(1usize, "130.0", "130"), (2, "131.0", "131"), (3, "200.0", "200")] {
        let (e, msg) = File::new().leg(n, "workspace_mm", side).error();
        match &e {
            DeviceError::Unreachable { leg, side_mm, l1_mm, min_l1_mm } => {
                assert_eq!(*leg, n);
                let s: f64 = side.parse().unwrap();
                assert!(
                    (side_mm - s).abs() <= 1e-12 && (l1_mm - 65.0).abs() <= 1e-12 && (min_l1_mm - s / 2.0).abs() <= 1e-12,
                    "{e:?}"
                );
            }
            other => panic!("{other:?}"),
        }
        contains(&msg, &[&format!("leg {n}:"), "cannot reach", "workspace_mm", shown, "l1_mm"]);
    }
    // In [leg]: leg 1 is named.
    let (e, _) = File::new().set("workspace_mm", "130.0").error();
    assert!(matches!(e, DeviceError::Unreachable { leg: 1, .. }), "{e:?}");
}

#[test]
fn other_invalid_values() {
    let (e, msg) = File::new().set("gravity_m_s2", "-9.81").error();
    assert!(matches!(e, DeviceError::Invalid { ref field, .. } if field == "base.gravity_m_s2"), "{e:?}");
    contains(&msg, &["base.gravity_m_s2 = -9.81"]);
    let (e, msg) = File::new().set("gain_deg_per_unit", "[68.0, 68.0, 0.0]").error();
    assert!(matches!(e, DeviceError::Invalid { ref field, .. } if field == "wrist.gain_deg_per_unit[2]"), "{e:?}");
    contains(&msg, &["wrist.gain_deg_per_unit[2]"]);
    let (e, msg) = File::new().set("singularity_margin_mm", "-1.0").error();
    assert!(matches!(e, DeviceError::Invalid { ref field, .. } if field == "validation.singularity_margin_mm"), "{e:?}");
    contains(&msg, &["validation.singularity_margin_mm = -1"]);
}

#[test]
fn optional_sections() {
    // The prototype gives [motors], [friction] and [encoders]; without them the device is the
    // same mechanism with the sections absent.
    let p = Device::prototype();
    let m = p.params.motors.as_ref().expect("the prototype file has [motors]");
    assert_eq!((m.torque_constant, m.continuous_torque, m.peak_torque), (0.23, 0.6, 3.6));
    assert!((m.max_speed - 600.0 * std::f64::consts::PI / 30.0).abs() <= 1e-12, "rpm → rad/s");
    let bare = PROTOTYPE_TOML.split("\n[motors]").next().unwrap();
    let d = Device::from_toml_str(bare, "bare.toml").unwrap();
    assert!(d.params.motors.is_none() && d.params.friction.is_none() && d.params.encoders.is_none());
    assert_eq!(d.params.legs, p.params.legs);
    assert_eq!(d.legs, p.legs);

    // Missing fields of a section that is given.
    let (e, msg) = File::new().remove("peak_torque_nm").error();
    assert!(matches!(e, DeviceError::Missing { ref field, .. } if field == "motors.peak_torque_nm"), "{e:?}");
    contains(&msg, &["motors.peak_torque_nm", "missing", "[motors]"]);
    let (e, _) = File::new().remove("coulomb_nm").error();
    assert!(matches!(e, DeviceError::Missing { ref field, .. } if field == "friction.coulomb_nm"), "{e:?}");
    let (e, _) = File::new().remove("counts_per_turn").error();
    assert!(matches!(e, DeviceError::Missing { ref field, .. } if field == "encoders.counts_per_turn"), "{e:?}");
    // Values.
    for (key, value, field) in [
        ("torque_constant_nm_per_a", "0.0", "motors.torque_constant_nm_per_a"),
        ("continuous_torque_nm", "-0.6", "motors.continuous_torque_nm"),
        ("max_speed_rpm", "-600.0", "motors.max_speed_rpm"),
    ] {
        let (e, msg) = File::new().set(key, value).error();
        assert!(matches!(e, DeviceError::NotPositive { field: ref f, .. } if f == field), "{key}: {e:?}");
        contains(&msg, &[field, "must be positive"]);
    }
    let (e, msg) = File::new().set("peak_torque_nm", "nan").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "motors.peak_torque_nm"), "{e:?}");
    contains(&msg, &["motors.peak_torque_nm = NaN"]);
    let (e, msg) = File::new().set("peak_torque_nm", "0.5").error();
    assert!(matches!(e, DeviceError::Invalid { ref field, .. } if field == "motors.peak_torque_nm"), "{e:?}");
    contains(&msg, &["motors.peak_torque_nm = 0.5", "continuous_torque_nm = 0.6"]);
    let (e, msg) = File::new().set("viscous_nm_s_per_rad", "-1.0e-3").error();
    assert!(matches!(e, DeviceError::Invalid { ref field, .. } if field == "friction.viscous_nm_s_per_rad"), "{e:?}");
    contains(&msg, &["friction.viscous_nm_s_per_rad = -0.001", "zero or positive"]);
    let (e, msg) = File::new().set("coulomb_nm", "inf").error();
    assert!(matches!(e, DeviceError::NotFinite { ref field, .. } if field == "friction.coulomb_nm"), "{e:?}");
    contains(&msg, &["friction.coulomb_nm = inf"]);
    assert!(File::new().set("coulomb_nm", "0.0").load().is_ok(), "no friction is allowed");
    let (e, msg) = File::new().set("counts_per_turn", "0").error();
    assert!(matches!(e, DeviceError::Invalid { ref field, .. } if field == "encoders.counts_per_turn"), "{e:?}");
    contains(&msg, &["encoders.counts_per_turn = 0"]);
    let (e, msg) = File::new().set("counts_per_turn", "-5").error();
    assert!(matches!(e, DeviceError::Syntax(_)), "{e:?}");
    contains(&msg, &["counts_per_turn"]);
    let (e, msg) = File::new().set("counts_per_turn", "20000\nresolution = 1").error();
    assert!(matches!(e, DeviceError::Syntax(_)), "{e:?}");
    contains(&msg, &["resolution"]);
}

// ---------------------------------------------------------------------------------------------
// The leg band: |p_i5 − p_i3| strictly inside (|l4 − l5|, l4 + l5), less the margin, over the
// whole workspace cube.

struct Band {
    leg: usize,
    dist_mm: f64,
    at_mm: Vector3<f64>,
    side: &'static str,
    radius_mm: f64,
    lo_mm: f64,
    hi_mm: f64,
    min_mm: f64,
    max_mm: f64,
    msg: String,
}

fn band_error(f: &File) -> Band {
    let (e, msg) = f.error();
    match e {
        DeviceError::LegBand { leg, dist_mm, x_mm, y_mm, z_mm, side, radius_mm, lo_mm, hi_mm, min_mm, max_mm, .. } => {
            let at_mm = Vector3::new(x_mm, y_mm, z_mm);
            contains(
                &msg,
                &[
                    &format!("leg {leg}:"),
                    &format!("|p_{leg}5 − p_{leg}3| = {dist_mm:.3} mm"),
                    &format!("({x_mm:.3}, {y_mm:.3}, {z_mm:.3}) mm"),
                    &format!("{radius_mm:.3} mm"),
                    "singularity_margin_mm",
                ],
            );
            Band { leg, dist_mm, at_mm, side, radius_mm, lo_mm, hi_mm, min_mm, max_mm, msg }
        }
        other => panic!("not a leg-band error: {other:?} ({msg})"),
    }
}

/// |p_i5 − p_i3| of leg i (0-based) at the workspace point p (R, m), through IK and the
/// configuration of `dev`, and independently from MODEL.md §3's definitions.
fn leg_distance(dev: &Device, i: usize, p: &Vector3<f64>) -> f64 {
    let th = kinematics::inverse(dev, p).unwrap_or_else(|e| panic!("the reported point is not in the workspace: {e}"));
    let cfg = Configuration::new(dev, &th);
    let d = (cfg.legs[i].p5 - cfg.legs[i].p3).norm();
    let (a, n) = ((i + 1) % 3, (i + 2) % 3);
    let l = dev.leg(i);
    let da = p[a] + l.platform_joint[0] - l.coupler_joint[0];
    let dn = p[n] + l.platform_joint[1] - (l.l1 * th[i].cos() + l.coupler_joint[1]);
    assert!((d - da.hypot(dn)).abs() <= 1e-15, "configuration vs MODEL.md §3: {d} vs {}", da.hypot(dn));
    d
}

fn in_cube(dev: &Device, p: &Vector3<f64>) -> bool {
    (0..3).all(|i| {
        let h = dev.leg(i).l1 * dev.legs[i].theta_max.sin();
        (p[i] - dev.leg(i).s).abs() <= h * (1.0 + 1e-12)
    })
}

/// The reported point is in the cube, and the leg's distance there (computed on `witness`, a
/// valid device with the same p3 and p5 geometry) is the reported one.
fn check_reported_point(b: &Band, witness: &Device) {
    let p = b.at_mm * 1e-3;
    assert!(in_cube(witness, &p), "reported point {:?} mm outside the workspace cube ({})", b.at_mm, b.msg);
    let d = leg_distance(witness, b.leg - 1, &p);
    assert!(
        (d * 1e3 - b.dist_mm).abs() <= 1e-9,
        "at the reported point the distance is {} mm, reported {} mm",
        d * 1e3,
        b.dist_mm
    );
    // It is the extreme of the leg's whole range, and the witness agrees on that range.
    let r = leg_reach(witness, b.leg - 1);
    assert!((r.min * 1e3 - b.min_mm).abs() <= 1e-9 && (r.max * 1e3 - b.max_mm).abs() <= 1e-9);
    assert!(b.dist_mm == b.min_mm || b.dist_mm == b.max_mm);
}

/// |p_i5 − p_i3| over a grid of the cube (and the corners) stays within leg_reach's range,
/// which its reported points attain: the range is the whole cube's.
fn check_reach_over_cube(dev: &Device, i: usize, seed: u64) -> (f64, f64) {
    let r = leg_reach(dev, i);
    let c = dev.workspace_center();
    let h = Vector3::from_fn(|k, _| dev.leg(k).l1 * dev.legs[k].theta_max.sin());
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    let mut visit = |p: Vector3<f64>| {
        let d = leg_distance(dev, i, &p);
        assert!(
            d >= r.min * (1.0 - 1e-12) && d <= r.max * (1.0 + 1e-12),
            "leg {}: {d} outside {}..{} at {p:?}",
            i + 1,
            r.min,
            r.max
        );
        lo = lo.min(d);
        hi = hi.max(d);
    };
    let n = 8;
    for a in 0..=n {
        for b in 0..=n {
            for k in 0..=n {
                let u = Vector3::new(a as f64, b as f64, k as f64) * (2.0 / n as f64) - Vector3::repeat(1.0);
                visit(c + u.component_mul(&h));
            }
        }
    }
    let mut rng = Rng::new(seed);
    for _ in 0..300 {
        visit(c + rng.sym3(1.0).component_mul(&h));
    }
    let (pmin, pmax) = (Vector3::from(r.min_at), Vector3::from(r.max_at));
    assert!(in_cube(dev, &pmin) && in_cube(dev, &pmax));
    assert!((leg_distance(dev, i, &pmin) - r.min).abs() <= 1e-15);
    assert!((leg_distance(dev, i, &pmax) - r.max).abs() <= 1e-15);
    (lo, hi)
}

fn corner_distances(dev: &Device, i: usize) -> Vec<f64> {
    kinematics::workspace_corners(dev).iter().map(|p| leg_distance(dev, i, p)).collect()
}

#[test]
fn prototype_band_is_as_documented() {
    let dev = Device::prototype();
    for i in 0..3 {
        let r = leg_reach(&dev, i);
        // MODEL.md §3: 88.0..222.9 mm.
        assert!((r.min * 1e3 - 88.0).abs() < 0.05 && (r.max * 1e3 - 222.9).abs() < 0.05, "{} {}", r.min, r.max);
        let (lo, hi) = check_reach_over_cube(&dev, i, 200 + i as u64);
        assert!(lo - r.min < 2e-3 && r.max - hi < 1e-12, "the grid comes close to the reported range");
    }
    let dev = asymmetric();
    for i in 0..3 {
        check_reach_over_cube(&dev, i, 210 + i as u64);
    }
}

#[test]
fn band_beyond_the_outer_singular_radius() {
    // l5 = 120 mm: l4 + l5 = 213.15 mm < 222.85 mm, the prototype's largest distance.
    let b = band_error(&File::new().leg(3, "l5_mm", "120.0"));
    assert_eq!(b.leg, 3);
    assert!(b.side.contains("beyond"), "{}", b.msg);
    assert!((b.radius_mm - 213.15).abs() <= 1e-9 && (b.hi_mm - 213.15).abs() <= 1e-9);
    assert!(b.dist_mm > b.hi_mm, "the distance really is beyond l4 + l5: {}", b.msg);
    // p3 and p5 do not depend on l4 and l5: the prototype is a witness.
    check_reported_point(&b, &Device::prototype());
}

#[test]
fn band_within_the_margin_of_the_outer_radius() {
    // l5 = 132 mm: l4 + l5 = 225.15 mm, 222.85 mm is inside the band but within 5 mm of it.
    let f = File::new().leg(2, "l5_mm", "132.0");
    let b = band_error(&f);
    assert_eq!(b.leg, 2);
    assert!(b.side.contains("beyond"), "{}", b.msg);
    assert!(b.dist_mm < b.hi_mm && b.dist_mm >= b.hi_mm - 5.0);
    // Without the margin the same device is valid: check the point on it.
    let witness = f.clone().set("singularity_margin_mm", "0.0").load().unwrap();
    check_reported_point(&b, &witness);
    check_reach_over_cube(&witness, 1, 220);
    // A margin is mm in the file: 2 mm is still too much (2.3 mm left), 2.2 mm is not.
    assert!(f.clone().set("singularity_margin_mm", "2.2").load().is_ok());
    assert!(f.clone().set("singularity_margin_mm", "2.4").load().is_err());
}

#[test]
fn band_inside_the_inner_singular_radius() {
    // p_a − c_a from −85 to −120 mm: d_a over the workspace from 88..208 to 53..173 mm, below
    // |l4 − l5| = 61.85 mm.
    let f = File::new().leg(1, "platform_joint_mm", "[-80.0, -58.0]");
    let b = band_error(&f);
    assert_eq!(b.leg, 1);
    assert!(b.side.contains("inside"), "{}", b.msg);
    assert!((b.radius_mm - 61.85).abs() <= 1e-9);
    assert!(b.dist_mm < b.lo_mm, "{}", b.msg);
    assert!((b.dist_mm - 53.0).abs() <= 1e-9, "{}", b.msg);
    // The witness: same p3/p5 geometry, a leg long enough both ways (|l4 − l5| = 0, l4 + l5 = 300).
    let witness = f.clone().leg(1, "l4_mm", "150.0").leg(1, "l5_mm", "150.0").set("singularity_margin_mm", "0.0").load().unwrap();
    check_reported_point(&b, &witness);
}

#[test]
fn band_within_the_margin_of_the_inner_radius() {
    // l5 = 178.15 mm in [leg]: |l4 − l5| = 85 mm, and the prototype's closest 88 mm is within
    // 5 mm. Leg 1 is the first named.
    let f = File::new().set("l5_mm", "178.15");
    let b = band_error(&f);
    assert_eq!(b.leg, 1);
    assert!(b.side.contains("inside"), "{}", b.msg);
    assert!(b.dist_mm > b.lo_mm && b.dist_mm <= b.lo_mm + 5.0);
    let witness = f.clone().set("singularity_margin_mm", "0.0").load().unwrap();
    check_reported_point(&b, &witness);
    // Here already the closest point is not a corner (θ_1 is interior there): every corner
    // keeps more than the margin, so a check of the corners alone would accept this file.
    let p = b.at_mm * 1e-3;
    let th = kinematics::inverse(&witness, &p).unwrap();
    assert!(th[0].abs() < witness.legs[0].theta_max - 0.1, "θ_1 = {} at the closest point", th[0]);
    for d in corner_distances(&witness, 0) {
        assert!(d * 1e3 > b.lo_mm + 5.0, "a corner is within the margin too: {d}");
    }
}

#[test]
fn band_minimum_inside_the_workspace() {
    // Leg 2's platform joint at (p_a, p_n) = (−193, 86) mm: d_a = W_3 − 233 mm straddles 0 over
    // the workspace and d_n = W_1 − 44 mm − l1 cos θ_2 spans 64..224 mm. The closest approach,
    // 64 mm (< 61.85 + 5), is at d_a = 0, θ_2 = 0: the centre of the cube's W_3 range, a face
    // point, not a corner; every corner keeps ≥ 120 mm.
    let f = File::new().leg(2, "platform_joint_mm", "[-193.0, 86.0]");
    let b = band_error(&f);
    assert_eq!(b.leg, 2);
    assert!(b.side.contains("inside"), "{}", b.msg);
    assert!((b.dist_mm - 64.0).abs() <= 1e-9, "{}", b.msg);
    let witness = f.clone().set("singularity_margin_mm", "0.0").load().unwrap();
    check_reported_point(&b, &witness);
    // The reported point: W_2 = S (θ_2 = 0), W_3 = S (d_a = 0), W_1 = S − 60 mm.
    assert!((b.at_mm - Vector3::new(173.0, 233.0, 233.0)).amax() <= 1e-9, "{:?}", b.at_mm);
    let corners = corner_distances(&witness, 1);
    let closest_corner = corners.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(closest_corner * 1e3 >= 120.0 - 1e-9, "{closest_corner}");
    // The whole cube sampled: nothing below the reported minimum, and the grid does reach it.
    let (lo, _) = check_reach_over_cube(&witness, 1, 230);
    assert!((lo * 1e3 - 64.0).abs() <= 1e-9, "the grid contains the minimum point: {lo}");
}

// ---------------------------------------------------------------------------------------------
// Files.

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let path = std::path::Path::new("/nonexistent/rcube/no-such-device.toml");
    let e = Device::from_toml_file(path).unwrap_err();
    let msg = e.to_string();
    match &e {
        DeviceError::InFile { path: p, source } => {
            assert_eq!(p, "/nonexistent/rcube/no-such-device.toml");
            assert!(matches!(**source, DeviceError::Io(_)), "{source:?}");
        }
        other => panic!("{other:?}"),
    }
    contains(&msg, &["/nonexistent/rcube/no-such-device.toml", "cannot read"]);
    // And an error in a file read from disk names that file.
    let dir = std::env::temp_dir().join(format!("rcube-validation-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, File::new().leg(2, "m4_g", "-1.0").text()).unwrap();
    let msg = Device::from_toml_file(&bad).unwrap_err().to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    contains(&msg, &[&bad.display().to_string(), "leg2.m4_g = -1"]);
}

#[test]
fn prototype_file_loads() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../devices/prototype.toml");
    let dev = Device::from_toml_file(&path).unwrap();
    assert_eq!(dev, Device::prototype());
    assert_eq!(dev.params.name, "R-CUBE prototype");
    let l = dev.leg(0);
    assert_eq!((l.s, l.l1, l.l4, l.l5, l.m4), (233.0 * 1e-3, 65.0 * 1e-3, 93.15 * 1e-3, 155.0 * 1e-3, 44.1 * 1e-3));
    assert!((dev.params.base.gamma - (1.0 / 2f64.sqrt()).atan()).abs() <= 1e-15);
    assert!((dev.legs[0].theta_max.to_degrees() - 67.38).abs() < 0.005);
}

#[test]
fn device_file_round_trips() {
    for (dev, what) in [(Device::prototype(), "prototype"), (asymmetric(), "asymmetric")] {
        let text = device_file::to_toml_string(&dev.params);
        let back = Device::from_toml_str(&text, "round-trip.toml").unwrap_or_else(|e| panic!("{what}: {e}\n{text}"));
        assert_eq!(back, dev, "{what}: the written file reads back as another device:\n{text}");
        // Twice is a fixed point.
        assert_eq!(device_file::to_toml_string(&back.params), text);
    }
    assert!(asymmetric_toml().contains("[leg3]"));
}

/// Every number of a device's parameters, in a fixed order.
fn numbers(p: &rcube_model::DeviceParams) -> Vec<f64> {
    let mut v = vec![p.base.alpha, p.base.beta, p.base.gamma, p.base.gravity, p.platform_mass, p.singularity_margin];
    for l in &p.legs {
        v.extend([
            l.s,
            l.workspace,
            l.l1,
            l.l2,
            l.l3,
            l.l4,
            l.l5,
            l.m1,
            l.m2,
            l.m3,
            l.m4,
            l.m5,
            l.i1,
            l.i3,
            l.i4,
            l.i5,
            l.rotor,
            l.lm1,
            l.lm3,
        ]);
        v.extend(l.lm4.iter().chain(&l.lm5).chain(&l.coupler_joint).chain(&l.platform_joint));
    }
    v.extend(p.wrist.gain.iter().chain(&p.wrist.offset));
    if let Some(m) = &p.motors {
        v.extend([m.torque_constant, m.continuous_torque, m.peak_torque, m.max_speed]);
    }
    if let Some(f) = &p.friction {
        v.extend([f.viscous, f.coulomb]);
    }
    if let Some(e) = &p.encoders {
        v.push(e.counts_per_turn as f64);
    }
    v
}

#[test]
fn device_file_round_trips_parameters_made_in_code() {
    // Parameters not read from a file (a variant derived in code, every value perturbed) are
    // written with all their digits: they read back to within the SI ↔ file-unit conversion
    // (mm, g, kg·mm², degrees), a few ulps, not rounded to the file's usual precision.
    let mut rng = Rng::new(300);
    for _ in 0..50 {
        let mut p = Device::prototype().params;
        let mut jiggle = |x: &mut f64| *x *= 1.0 + rng.sym(1e-3);
        for l in p.legs.iter_mut() {
            for x in [
                &mut l.s,
                &mut l.workspace,
                &mut l.l1,
                &mut l.l2,
                &mut l.l4,
                &mut l.l5,
                &mut l.m1,
                &mut l.m2,
                &mut l.m3,
                &mut l.m4,
                &mut l.m5,
                &mut l.i1,
                &mut l.i3,
                &mut l.i4,
                &mut l.i5,
                &mut l.rotor,
                &mut l.lm1,
                &mut l.lm3,
            ] {
                jiggle(x);
            }
            l.l3 = l.l1;
            for x in l.lm4.iter_mut().chain(l.lm5.iter_mut()).chain(l.coupler_joint.iter_mut()).chain(l.platform_joint.iter_mut())
            {
                jiggle(x);
            }
        }
        for x in [&mut p.base.alpha, &mut p.base.beta, &mut p.base.gamma, &mut p.base.gravity, &mut p.platform_mass] {
            jiggle(x);
        }
        p.base.alpha = 0.2;
        p.wrist.axes = [rcube_model::Axis::X, rcube_model::Axis::Z, rcube_model::Axis::Y];
        p.wrist.gain[1] *= -1.3;
        p.name = "variant \"B\"".into();
        let m = p.motors.as_mut().expect("the prototype has [motors]");
        for x in [&mut m.torque_constant, &mut m.continuous_torque, &mut m.peak_torque, &mut m.max_speed] {
            jiggle(x);
        }
        let f = p.friction.as_mut().expect("the prototype has [friction]");
        jiggle(&mut f.viscous);
        jiggle(&mut f.coulomb);
        let dev = Device::new(p).unwrap();
        let text = device_file::to_toml_string(&dev.params);
        let back = Device::from_toml_str(&text, "variant.toml").unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back.params.name, dev.params.name);
        assert_eq!(back.params.wrist.axes, dev.params.wrist.axes);
        assert!(back.params.motors.is_some() && back.params.friction.is_some());
        assert_eq!(back.params.encoders, dev.params.encoders);
        assert_eq!(numbers(&back.params).len(), numbers(&dev.params).len());
        for (k, (a, b)) in numbers(&dev.params).iter().zip(numbers(&back.params)).enumerate() {
            assert!((a - b).abs() <= 4.0 * f64::EPSILON * a.abs(), "number {k}: {a:e} written and read back as {b:e}\n{text}");
        }
    }
}

#[test]
fn reported_values_are_as_written() {
    let (e, msg) = File::new().leg(2, "m4_g", "-15.7").error();
    assert!(matches!(e, DeviceError::NotPositive { value, .. } if value == -15.7), "{e:?}");
    contains(&msg, &["leg2.m4_g = -15.7:"]);
    let (_, msg) = File::new().leg(1, "i4_kg_mm2", "-0.97").error();
    contains(&msg, &["leg1.i4_kg_mm2 = -0.97:"]);
    let (_, msg) = File::new().leg(1, "l3_mm", "62.8").error();
    contains(&msg, &["leg1.l3_mm = 62.8:"]);
}

#[test]
fn physically_absurd_values_are_refused_naming_the_field_and_the_plausible_size() {
    for (from, to, field, says) in [
        ("m4_g = 44.1", "m4_g = 1e308", "m4_g", "at most 50000 g"),
        ("gravity_m_s2 = 9.81", "gravity_m_s2 = 1e308", "base.gravity_m_s2", "at most 50 m/s²"),
        ("rotor_kg_mm2 = 164.65", "rotor_kg_mm2 = 1e300", "rotor_kg_mm2", "at most 1e7 kg·mm²"),
        ("beta_deg = 45.0", "beta_deg = 1e308", "base.beta_deg", "at most 360°"),
        ("peak_torque_nm = 3.6", "peak_torque_nm = 1e9", "motors.peak_torque_nm", "at most 100 N·m"),
        ("pole_pairs = 14", "pole_pairs = 4000000000", "halls.pole_pairs", "at most 100 pole pairs"),
    ] {
        assert!(PROTOTYPE_TOML.contains(from), "{from} not in the prototype's file");
        let e = Device::from_toml_str(&PROTOTYPE_TOML.replace(from, to), "absurd.toml").unwrap_err().to_string();
        contains(&e, &["absurd.toml", field, "not plausible", says]);
    }
    let e = Device::from_toml_str(&PROTOTYPE_TOML.replace("pole_pairs = 14", "pole_pairs = 0"), "zero.toml").unwrap_err();
    contains(&e.to_string(), &["zero.toml", "halls.pole_pairs", "positive"]);
}
