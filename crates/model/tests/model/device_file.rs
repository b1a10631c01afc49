//! The device-file parser against what it is given. The shipped device files load to the
//! parameters computed here from their text alone, and write back to the same bits. Random
//! documents built from the real keys with garbage in them (NaN, inf, 1e308, negative, zero,
//! strings, arrays, missing and unknown keys and tables) either load a valid device or give an
//! error that names the file and a field the document changed; none panics.

use std::collections::BTreeSet;
use std::f64::consts::PI;

use crate::common::Rng;
use rcube_model::units::Unit;
use rcube_model::{
    device_file, Axis, BaseParams, Device, DeviceError, DeviceParams, EncoderParams, FrictionParams, HallParams, HandleParams,
    InputParams, LegParams, MotorParams, ThermalParams, VelocityParams, WristParams, PROTOTYPE_TOML,
};

/// Every bit of the parameters: `{:?}` writes each f64 with the shortest digits that read back
/// to it, so two parameter sets print alike exactly when their numbers are the same bits.
fn bits(p: &DeviceParams) -> String {
    format!("{p:?}")
}

// ---------------------------------------------------------------------------------------------
// The shipped device files.

/// The parameters a device file gives, read with `toml` alone: the format's keys, defaults and
/// units (README.md), converted to SI as the format defines it: mm and g × 1e-3, kg·mm² × 1e-6,
/// degrees by `to_radians`, rpm × π/30; a `[legN]` value over the `[leg]` one.
fn expected(text: &str) -> DeviceParams {
    let doc: toml::Table = toml::from_str(text).unwrap();
    let table = |name: &str| doc.get(name).map(|t| t.as_table().unwrap());
    let number = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap();
    let get = |t: Option<&toml::Table>, key: &str| t.and_then(|t| t.get(key)).map(number);
    let need = |t: &str, key: &str| get(table(t), key).unwrap_or_else(|| panic!("{t}.{key}"));
    let numbers = |v: &toml::Value| v.as_array().unwrap().iter().map(number).collect::<Vec<f64>>();
    let leg =
        |k: usize, key: &str| table(&format!("leg{k}")).and_then(|t| t.get(key)).or(table("leg").unwrap().get(key)).unwrap();
    let mm = |k: usize, key: &str| number(leg(k, key)) * 1e-3;
    let g = |k: usize, key: &str| number(leg(k, key)) * 1e-3;
    let kg_mm2 = |k: usize, key: &str| number(leg(k, key)) * 1e-6;
    let pair = |k: usize, key: &str| {
        let v = numbers(leg(k, key));
        assert_eq!(v.len(), 2);
        [v[0] * 1e-3, v[1] * 1e-3]
    };
    let wrist = table("wrist").unwrap();
    let triple = |key: &str| <[f64; 3]>::try_from(numbers(&wrist[key])).unwrap();
    let axes = wrist["axes"].as_array().unwrap();
    DeviceParams {
        name: doc.get("name").map_or("unnamed device".into(), |v| v.as_str().unwrap().into()),
        base: BaseParams {
            alpha: get(table("base"), "alpha_deg").unwrap_or(0.0).to_radians(),
            beta: need("base", "beta_deg").to_radians(),
            gamma: need("base", "gamma_deg").to_radians(),
            gravity: get(table("base"), "gravity_m_s2").unwrap_or(9.81),
        },
        platform_mass: need("platform", "mass_g") * 1e-3,
        legs: [1, 2, 3].map(|k| LegParams {
            s: mm(k, "s_mm"),
            workspace: mm(k, "workspace_mm"),
            l1: mm(k, "l1_mm"),
            l2: mm(k, "l2_mm"),
            l3: mm(k, "l3_mm"),
            l4: mm(k, "l4_mm"),
            l5: mm(k, "l5_mm"),
            m1: g(k, "m1_g"),
            m2: g(k, "m2_g"),
            m3: g(k, "m3_g"),
            m4: g(k, "m4_g"),
            m5: g(k, "m5_g"),
            i1: kg_mm2(k, "i1_kg_mm2"),
            i3: kg_mm2(k, "i3_kg_mm2"),
            i4: kg_mm2(k, "i4_kg_mm2"),
            i5: kg_mm2(k, "i5_kg_mm2"),
            rotor: kg_mm2(k, "rotor_kg_mm2"),
            lm1: mm(k, "lm1_mm"),
            lm3: mm(k, "lm3_mm"),
            lm4: pair(k, "lm4_mm"),
            lm5: pair(k, "lm5_mm"),
            coupler_joint: pair(k, "coupler_joint_mm"),
            platform_joint: pair(k, "platform_joint_mm"),
        }),
        wrist: WristParams {
            axes: std::array::from_fn(|j| match axes[j].as_str().unwrap() {
                "x" => Axis::X,
                "y" => Axis::Y,
                "z" => Axis::Z,
                other => panic!("axis {other}"),
            }),
            gain: triple("gain_deg_per_unit").map(f64::to_radians),
            offset: triple("offset"),
            resolution: get(Some(wrist), "resolution"),
        },
        singularity_margin: get(table("validation"), "singularity_margin_mm").unwrap_or(5.0) * 1e-3,
        motors: table("motors").map(|_| MotorParams {
            torque_constant: need("motors", "torque_constant_nm_per_a"),
            continuous_torque: need("motors", "continuous_torque_nm"),
            peak_torque: need("motors", "peak_torque_nm"),
            max_speed: need("motors", "max_speed_rpm") * (PI / 30.0),
        }),
        friction: table("friction").map(|_| FrictionParams {
            viscous: need("friction", "viscous_nm_s_per_rad"),
            coulomb: need("friction", "coulomb_nm"),
        }),
        encoders: table("encoders").map(|t| EncoderParams {
            counts_per_turn: t["counts_per_turn"].as_integer().unwrap() as u32,
            index: t.get("index_deg").map(|v| v.as_float().unwrap().to_radians()),
        }),
        halls: table("halls").map(|t| HallParams { pole_pairs: t["pole_pairs"].as_integer().unwrap() as u32 }),
        inputs: table("inputs").map(|t| InputParams {
            buttons: t["buttons"].as_integer().unwrap() as u32,
            presence_switch: t["presence_switch"].as_bool().unwrap(),
        }),
        handle: table("handle").map(|_| HandleParams {
            gimbal_radius: need("handle", "gimbal_radius_mm") * 1e-3,
            length: need("handle", "length_mm") * 1e-3,
            radius: need("handle", "radius_mm") * 1e-3,
        }),
        velocity: table("velocity").map(|t| {
            let num = |k: &str, d: f64| t.get(k).map_or(d, |v| v.as_float().unwrap());
            VelocityParams {
                method: t.get("method").map_or("filtered", |v| v.as_str().unwrap()).into(),
                cutoff_hz: num("cutoff_hz", 300.0),
                window_ms: num("window_ms", 6.0),
                noise_counts: num("noise_counts", 1.0),
                bandwidth_hz: num("bandwidth_hz", 150.0),
                lipschitz: num("lipschitz_rad_s2", 2000.0),
            }
        }),
        thermal: table("thermal").map(|t| {
            let num = |k: &str, d: Option<f64>| t.get(k).map(|v| v.as_float().unwrap()).or(d).unwrap();
            ThermalParams {
                winding_resistance: num("winding_resistance_ohm", None),
                thermal_resistance: num("thermal_resistance_k_per_w", None),
                time_constant: num("time_constant_s", None),
                max_winding: num("max_winding_c", None),
                ambient: num("ambient_c", Some(25.0)),
                derate_band: num("derate_band_k", Some(10.0)),
            }
        }),
    }
}

#[test]
fn shipped_files_load_to_the_parameters_they_give() {
    for name in ["prototype", "asymmetric", "long_crank"] {
        let path = format!("{}/../../devices/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let dev = Device::from_toml_str(&text, &path).unwrap_or_else(|e| panic!("{e}"));
        let want = expected(&text);
        assert_eq!(bits(&dev.params), bits(&want), "{name}");
        assert_eq!(dev.params, want, "{name}");
        // Written back and read again: the same bits, the same device.
        let written = device_file::to_toml_string(&dev.params);
        let again = Device::from_toml_str(&written, "written.toml").unwrap_or_else(|e| panic!("{name}: {e}\n{written}"));
        assert_eq!(bits(&again.params), bits(&dev.params), "{name}:\n{written}");
        assert_eq!(again, dev);
    }
}

#[test]
fn numbers_are_written_to_read_back_to_their_bits() {
    // Converted back plainly, 33.8191750451696° reads back an ulp off its radians.
    let v = 33.8191750451696f64.to_radians();
    assert_ne!(Unit::Deg.from_si(v).to_radians(), v);
    assert_eq!(Unit::Deg.written(v).to_radians(), v);
    // Any number of a file, in every unit, over sixteen decades.
    let mut rng = Rng::new(77);
    for unit in [Unit::One, Unit::Mm, Unit::G, Unit::KgMm2, Unit::Deg, Unit::Rpm] {
        for _ in 0..20_000 {
            let x = rng.sym(1.0) * 10f64.powi((rng.next_u64() % 16) as i32 - 8);
            let v = unit.to_si(x);
            assert_eq!(unit.to_si(unit.written(v)).to_bits(), v.to_bits(), "{unit:?}: {x:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Random documents.

/// A device file as its top-level lines and its tables of `key = value` lines.
#[derive(Clone, Debug)]
struct Doc {
    top: Vec<(String, String)>,
    tables: Vec<(String, Vec<(String, String)>)>,
}

impl Doc {
    /// The prototype's file, comments dropped.
    fn prototype() -> Doc {
        let mut doc = Doc { top: vec![], tables: vec![] };
        for line in PROTOTYPE_TOML.lines() {
            let line = line.split(" #").next().unwrap().trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            if let Some(name) = line.strip_prefix('[') {
                doc.tables.push((name.trim_end_matches(']').into(), vec![]));
                continue;
            }
            let (key, value) = line.split_once('=').unwrap();
            let kv = (key.trim().to_string(), value.trim().to_string());
            match doc.tables.last_mut() {
                Some((_, lines)) => lines.push(kv),
                None => doc.top.push(kv),
            }
        }
        doc
    }

    fn text(&self) -> String {
        let mut s = String::new();
        for (k, v) in &self.top {
            s.push_str(&format!("{k} = {v}\n"));
        }
        for (name, lines) in &self.tables {
            s.push_str(&format!("\n[{name}]\n"));
            for (k, v) in lines {
                s.push_str(&format!("{k} = {v}\n"));
            }
        }
        s
    }

    /// The lines of table `name` (`""`: the top level), made if absent.
    fn lines(&mut self, name: &str) -> &mut Vec<(String, String)> {
        if name.is_empty() {
            return &mut self.top;
        }
        if !self.tables.iter().any(|(n, _)| n == name) {
            self.tables.push((name.into(), vec![]));
        }
        &mut self.tables.iter_mut().find(|(n, _)| n == name).unwrap().1
    }
}

/// Values that a device file should not have, or only sometimes may: numbers first.
const GARBAGE: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "0",
    "0.0",
    "-0.0",
    "-1",
    "-1.0",
    "5e-324",
    "1e-300",
    "9007199254740993",
    "99999999999999999999",
    "\"text\"",
    "\"\"",
    "\"1\"",
    "true",
    "[]",
    "[1.0]",
    "[1.0, 2.0]",
    "[1.0, 2.0, 3.0]",
    "[nan, 1.0]",
    "[1.0, inf, 2.0]",
    "[0.0, 0.0, 0.0]",
    "[1.0, \"a\"]",
    "[\"x\", \"y\", \"z\"]",
    "[\"z\", \"w\", \"x\"]",
    "[\"x\", \"y\"]",
    "{ a = 1.0 }",
    "1979-05-27",
    "",
    "1.0.0",
];

/// Garbage, numbers two times in three.
fn garbage(rng: &mut Rng) -> String {
    let numbers = GARBAGE.iter().position(|g| g.starts_with('"')).unwrap();
    let of = if rng.unit() < 2.0 / 3.0 { &GARBAGE[..numbers] } else { GARBAGE };
    pick(rng, of).to_string()
}

const UNKNOWN_KEYS: &[&str] = &["m4g", "beta", "kt_nm", "l6_mm", "mass_kg", "leg_count", "units"];
const UNKNOWN_TABLES: &[&str] = &["leg4", "leg0", "actuator", "Leg1", "motor", "sensors"];

/// The fields a case changed: `table.key` for every leg a key reaches (a `[leg]` key reaches
/// the three), and whole tables.
#[derive(Default)]
struct Touched(BTreeSet<String>);

impl Touched {
    fn key(&mut self, table: &str, key: &str) {
        match table {
            "leg" => (1..=3).for_each(|k| self.key(&format!("leg{k}"), key)),
            "" => _ = self.0.insert(key.into()),
            _ => _ = self.0.insert(format!("{table}.{key}")),
        }
    }
    fn table(&mut self, table: &str) {
        if table == "leg" {
            (1..=3).for_each(|k| self.table(&format!("leg{k}")));
        }
        self.0.insert(format!("[{table}]"));
    }
    /// `table.key` changed, or its whole table.
    fn has(&self, field: &str) -> bool {
        let field = field.split('[').next().unwrap();
        let table = field.split('.').next().unwrap();
        self.0.contains(field) || self.0.contains(&format!("[{table}]"))
    }
    fn any_of_leg(&self, leg: usize) -> bool {
        self.0.iter().any(|f| f.starts_with(&format!("leg{leg}.")) || f.starts_with(&format!("[leg{leg}]")))
    }
    /// A changed key or table that the message shows (the source line, or its name).
    fn shown_in(&self, msg: &str) -> bool {
        self.0.iter().any(|f| {
            let name = f.trim_start_matches('[').trim_end_matches(']');
            msg.contains(name.rsplit('.').next().unwrap())
        })
    }
}

fn pick<'a, T>(rng: &mut Rng, of: &'a [T]) -> &'a T {
    &of[(rng.next_u64() % of.len() as u64) as usize]
}

/// One random change of `doc`, recorded in `touched`.
fn mutate(doc: &mut Doc, rng: &mut Rng, touched: &mut Touched) {
    let leg_keys: Vec<String> =
        doc.tables.iter().find(|(n, _)| n == "leg").map_or(vec![], |t| t.1.iter().map(|kv| kv.0.clone()).collect());
    let names: Vec<String> = std::iter::once(String::new()).chain(doc.tables.iter().map(|t| t.0.clone())).collect();
    let table = pick(rng, &names).clone();
    let n = doc.lines(&table).len();
    match rng.next_u64() % 12 {
        // An existing value: garbage, or a plausible other value (×0.5..1.5, or its negative).
        0..=4 | 11 if n > 0 => {
            let k = (rng.next_u64() % n as u64) as usize;
            let plausible = rng.unit() < 0.5;
            let line = &mut doc.lines(&table)[k];
            touched.key(&table, &line.0);
            line.1 = match line.1.parse::<f64>() {
                Ok(x) if plausible => format!("{:?}", x * rng.uniform(0.5, 1.5)),
                Ok(_) if rng.unit() < 0.2 => format!("-{}", line.1),
                _ => garbage(rng),
            };
        }
        5 if n > 0 => {
            let k = (rng.next_u64() % n as u64) as usize;
            let (key, _) = doc.lines(&table).remove(k);
            touched.key(&table, &key);
        }
        6 if !table.is_empty() => {
            doc.tables.retain(|(name, _)| *name != table);
            touched.table(&table);
        }
        // A per-leg value over the shared one.
        7 | 8 if !leg_keys.is_empty() => {
            let leg = format!("leg{}", 1 + rng.next_u64() % 3);
            let key = pick(rng, &leg_keys).clone();
            let shared = doc
                .tables
                .iter()
                .find(|(n, _)| n == "leg")
                .and_then(|t| t.1.iter().find(|kv| kv.0 == key))
                .map(|kv| kv.1.clone());
            let value = match shared.and_then(|v| v.parse::<f64>().ok()) {
                Some(x) if rng.unit() < 0.7 => format!("{:?}", x * rng.uniform(0.8, 1.2)),
                _ => garbage(rng),
            };
            let lines = doc.lines(&leg);
            lines.retain(|kv| kv.0 != key);
            lines.push((key.clone(), value));
            touched.key(&leg, &key);
        }
        9 => {
            let key = pick(rng, UNKNOWN_KEYS).to_string();
            doc.lines(&table).push((key.clone(), "1.0".into()));
            touched.key(&table, &key);
        }
        _ => {
            let name = pick(rng, UNKNOWN_TABLES).to_string();
            let lines = doc.lines(&name);
            if lines.is_empty() {
                lines.push(("m4_g".into(), "44.1".into()));
            }
            touched.table(&name);
        }
    }
}

/// Whether `e`, the error of a case, names a field the case changed.
fn names_a_change(e: &DeviceError, msg: &str, touched: &Touched) -> bool {
    match e {
        DeviceError::Missing { field, .. } | DeviceError::NotFinite { field, .. } | DeviceError::NotPositive { field, .. } => {
            touched.has(field)
        }
        DeviceError::Invalid { field, .. } => {
            // Relations: l3 against l1 of the same leg, the peak torque against the continuous, the
            // continuous torque's heating against the winding's limit, the derating band
            // between the ambient and the limit.
            let leg = field.split('.').next().unwrap();
            let heating = ["thermal.winding_resistance_ohm", "thermal.thermal_resistance_k_per_w", "thermal.max_winding_c"];
            touched.has(field)
                || (field.ends_with(".l3_mm") && touched.has(&format!("{leg}.l1_mm")))
                || (field == "motors.peak_torque_nm" && touched.has("motors.continuous_torque_nm"))
                || (field == "motors.continuous_torque_nm"
                    && (heating.iter().any(|k| touched.has(k))
                        || touched.has("thermal.ambient_c")
                        || touched.has("motors.torque_constant_nm_per_a")))
                || (field == "thermal" && touched.has("motors.torque_constant_nm_per_a"))
                || (field == "thermal.derate_band_k"
                    && (touched.has("thermal.max_winding_c") || touched.has("thermal.ambient_c")))
        }
        DeviceError::Unreachable { leg, .. } => {
            touched.has(&format!("leg{leg}.workspace_mm")) || touched.has(&format!("leg{leg}.l1_mm"))
        }
        // The band depends on the leg's geometry and on its neighbours' workspace sides.
        DeviceError::LegBand { .. } => (1..=3).any(|k| touched.any_of_leg(k)) || touched.has("validation.singularity_margin_mm"),
        DeviceError::Version { .. } => touched.has("format_version"),
        DeviceError::Syntax(_) => touched.shown_in(msg),
        DeviceError::InFile { .. } | DeviceError::Io(_) => false,
    }
}

#[test]
fn random_documents_load_or_name_the_file_and_the_field() {
    let mut rng = Rng::new(2024);
    let base = Doc::prototype();
    assert!(Device::from_toml_str(&base.text(), "base.toml").is_ok());
    let mut seen = BTreeSet::new();
    for case in 0..3000 {
        let mut doc = base.clone();
        let mut touched = Touched::default();
        for _ in 0..1 + rng.next_u64() % 4 {
            mutate(&mut doc, &mut rng, &mut touched);
        }
        let text = doc.text();
        let origin = format!("fuzz/{case}.toml");
        let loaded = std::panic::catch_unwind(|| Device::from_toml_str(&text, &origin))
            .unwrap_or_else(|_| panic!("case {case} panicked on:\n{text}"));
        match loaded {
            Ok(dev) => {
                seen.insert("valid");
                // A valid device: its parameters validate again, and write back to the same bits.
                assert_eq!(Device::new(dev.params.clone()).as_ref(), Ok(&dev), "case {case}");
                let written = device_file::to_toml_string(&dev.params);
                let again =
                    Device::from_toml_str(&written, "again.toml").unwrap_or_else(|e| panic!("case {case}: {e}\n{written}"));
                assert_eq!(bits(&again.params), bits(&dev.params), "case {case}:\n{text}");
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.starts_with(&format!("{origin}: ")), "case {case}: the message does not name the file: {msg}");
                let DeviceError::InFile { source, .. } = e else { panic!("case {case}: not in a file: {msg}") };
                seen.insert(variant(&source));
                assert!(names_a_change(&source, &msg, &touched), "case {case}: {msg}\nchanged: {:?}\n{text}", touched.0);
            }
        }
    }
    // The documents reach every outcome.
    let all = ["valid", "Missing", "NotFinite", "NotPositive", "Invalid", "Syntax", "Version", "Unreachable", "LegBand"];
    assert_eq!(seen, all.into_iter().collect(), "outcomes seen");
}

fn variant(e: &DeviceError) -> &'static str {
    match e {
        DeviceError::Missing { .. } => "Missing",
        DeviceError::NotFinite { .. } => "NotFinite",
        DeviceError::NotPositive { .. } => "NotPositive",
        DeviceError::Invalid { .. } => "Invalid",
        DeviceError::Syntax(_) => "Syntax",
        DeviceError::Version { .. } => "Version",
        DeviceError::Unreachable { .. } => "Unreachable",
        DeviceError::LegBand { .. } => "LegBand",
        DeviceError::InFile { .. } => "InFile",
        DeviceError::Io(_) => "Io",
    }
}
