//! The session schema: every setting of a session, as serde types with unknown keys refused
//! and their defaults here (`SessionConfig::new`). The Python API and the CLI send a JSON
//! object of the settings they change (`SessionConfig::from_json`: merged over the device's
//! defaults), and recordings store the whole configuration, so a recording replays from Rust
//! alone (`SessionConfig::from_recording`).

use std::collections::BTreeMap;
use std::path::PathBuf;

use rcube_model::{Device, SettingError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::RuntimeError;
use crate::rt::RealTime;
use crate::safety::SafetyConfig;
use crate::servo::ServoConfig;
use crate::velocity::VelocityConfig;
use rcube_render::{shipped, FieldParams, MeasuredZWidth, PassivityPolicy};

/// The scene name that is `free` with an external force set from outside the loop.
pub const EXTERNAL: &str = "external";

pub use crate::backends::BackendConfig;

/// A change of the loop's parameters at session time `t` (s). Keys left out keep their
/// values; a scene change resets the scene's parameters and the external force to the new
/// scene's defaults; an entry that sets `force` or changes the scene is a new update of the
/// external force (the watchdog sees it).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScheduleEntry {
    /// When the change applies (session time, s).
    #[schemars(range(min = 0.0), extend("unit" = "s"))]
    pub t: f64,
    /// The scene from then on (its parameters and the external force start from its defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<String>,
    /// The built-in scene's anchor (W, relative to the workspace centre, m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("unit" = "m"))]
    pub anchor: Option<[f64; 3]>,
    /// The built-in scene's stiffness (N/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0.0), extend("unit" = "N/m"))]
    pub stiffness: Option<f64>,
    /// The built-in scene's damping (N·s/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0.0), extend("unit" = "N·s/m"))]
    pub damping: Option<f64>,
    /// The external force (W, N): a new update, which the watchdog sees.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "crate::nonfinite::vec3")]
    #[schemars(schema_with = "crate::schema::nonfinite_vec3", extend("unit" = "N"))]
    pub force: Option<[f64; 3]>,
    /// Gravity compensation on or off from then on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_compensation: Option<bool>,
    /// The feed-forward on or off from then on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feedforward: Option<bool>,
}

impl ScheduleEntry {
    /// The keys an entry takes besides `t`.
    pub const KEYS: [&'static str; 7] =
        ["scene", "anchor", "stiffness", "damping", "force", "gravity_compensation", "feedforward"];

    pub fn params(&self) -> FieldParams {
        FieldParams { anchor: self.anchor, stiffness: self.stiffness, damping: self.damping }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionConfig {
    /// The scene at the start: a built-in one (free, spring, damping), a shipped one, `external`
    /// (free, with an external force), or a scene file (a path ending .toml).
    pub scene: String,
    /// The built-in scene's anchor, W relative to the workspace centre (m); None: its default.
    #[schemars(extend("unit" = "m"))]
    pub anchor: Option<[f64; 3]>,
    /// The built-in scene's stiffness (N/m); None: its default.
    #[schemars(range(min = 0.0), extend("unit" = "N/m"))]
    pub stiffness: Option<f64>,
    /// The built-in scene's damping (N·s/m); None: its default.
    #[schemars(range(min = 0.0), extend("unit" = "N·s/m"))]
    pub damping: Option<f64>,
    /// An external force (W, N) added to what the scene renders, under the same limits.
    #[serde(with = "crate::nonfinite::vec3")]
    #[schemars(schema_with = "crate::schema::nonfinite_vec3", extend("unit" = "N"))]
    pub force: Option<[f64; 3]>,
    /// Add τ_g(θ), the gravity compensation (eq. 18).
    pub gravity_compensation: bool,
    /// Add the model's M θ̈ + h of the measured motion.
    pub feedforward: bool,
    /// Parameter changes at session times, applied through the loop's triple buffer.
    pub schedule: Vec<ScheduleEntry>,
    /// The servo loop: its rate and velocity estimator.
    pub servo: ServoConfig,
    /// The session's length (s).
    #[schemars(extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub duration: f64,
    /// None: stepped (a simulated clock, deterministic).
    pub realtime: Option<RealTime>,
    /// The device the loop drives: one of the registered backends (`backends`), by name with
    /// its settings: the digital twin, a recording played back, real drives.
    pub backend: BackendConfig,
    /// The safety layer's limits.
    pub safety: SafetyConfig,
    /// What to do with a scene that breaks the passivity condition at the servo rate.
    pub passivity: PassivityPolicy,
    /// A Z-width measured at the servo rate (`rcube zwidth`'s map: the largest stable stiffness
    /// per virtual damping), which the passivity check reports beside its own bound.
    pub zwidth: Option<MeasuredZWidth>,
    /// An MCAP file to record to.
    #[schemars(length(min = 1))]
    pub record: Option<PathBuf>,
    /// Replace the recording's file when it exists (otherwise the session is refused).
    pub overwrite: bool,
    /// Hand the records back to the caller (for the Python API's arrays).
    pub keep_telemetry: bool,
    /// Extra entries for the recording's `rcube.session` metadata.
    pub metadata: BTreeMap<String, String>,
    /// Homing before the session, where the device does not know its encoders' zero: None
    /// leaves it unhomed, and the loop then writes no torque at all.
    pub homing: Option<crate::startup::HomingConfig>,
    /// Homing and the self-test before the session, where the device has not passed them since
    /// it powered up (a twin built miswired or with an unknown zero, any real device).
    #[serde(default)]
    pub startup_checks: StartupChecks,
}

/// What a session does on a device that has not passed homing and the self-test since power-up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StartupChecks {
    /// A simulated device runs them first; a real one is refused (run `rcube selftest` on it).
    #[default]
    Required,
    /// Run them first, on any device.
    Run,
    /// Go on without them (a warning): a wiring fault is left to the run-time checks.
    Waived,
}

pub use crate::record::{CONFIG_KEY, FORMAT_KEY, FORMAT_VERSION};

impl SessionConfig {
    /// The defaults for a device: the twin, free space, 10 s in real time at 10 kHz, the
    /// device's safety limits.
    pub fn new(dev: &Device) -> SessionConfig {
        SessionConfig {
            scene: "free".into(),
            anchor: None,
            stiffness: None,
            damping: None,
            force: None,
            gravity_compensation: true,
            feedforward: false,
            schedule: Vec::new(),
            servo: ServoConfig { velocity: VelocityConfig::for_device(dev), ..ServoConfig::default() },
            duration: 10.0,
            realtime: Some(RealTime::default()),
            backend: BackendConfig::default(),
            safety: SafetyConfig::for_device(dev),
            passivity: PassivityPolicy::Warn,
            zwidth: None,
            record: None,
            overwrite: false,
            keep_telemetry: false,
            metadata: BTreeMap::new(),
            homing: Some(crate::startup::HomingConfig::default()),
            startup_checks: StartupChecks::Required,
        }
    }

    /// The initial scene's parameters.
    pub fn params(&self) -> FieldParams {
        FieldParams { anchor: self.anchor, stiffness: self.stiffness, damping: self.damping }
    }

    /// `changes` (a JSON object of settings, nested as this schema is) over the device's
    /// defaults, checked against the schema (`schema::validate`: unknown keys, types, ranges)
    /// and then read. A backend of another kind replaces the default one whole. A refusal
    /// names the key path, the value and the rule.
    pub fn from_json(dev: &Device, changes: &Value) -> Result<SessionConfig, RuntimeError> {
        Ok(SessionConfig::read(SessionConfig::merged(dev, changes), &SessionConfig::type_schema())?)
    }

    /// The device's defaults with `changes` merged over them (as `from_json` reads them).
    pub fn merged(dev: &Device, changes: &Value) -> Value {
        let mut merged = serde_json::to_value(SessionConfig::new(dev)).expect("the defaults serialise");
        merge(&mut merged, changes);
        // A backend of another kind starts from its own defaults.
        if let Some(Value::Object(b)) = merged.get_mut("backend") {
            if let (1, Some((name, given))) = (b.len(), b.iter_mut().next()) {
                if let Ok(factory) = crate::backends::find(name) {
                    let mut settings = factory.defaults();
                    merge(&mut settings, given);
                    *given = settings;
                }
            }
        }
        merged
    }

    /// A whole configuration (`merged`) checked against `schema`, then read.
    pub fn read(merged: Value, schema: &Value) -> Result<SessionConfig, SettingError> {
        crate::schema::validate(schema, &merged)?;
        // What the schema cannot say (a hand script's or a scene's text) is read here; the
        // error still names the key's path, e.g. `backend.twin.hand`.
        let mut cfg: SessionConfig = rcube_hal::settings::read(&merged)?;
        cfg.backend.read()?;
        Ok(cfg)
    }

    /// The schema of the configuration type (no defaults), built once for the backends
    /// registered (again after another is registered).
    pub fn type_schema() -> Value {
        static SCHEMA: std::sync::Mutex<Option<(u64, Value)>> = std::sync::Mutex::new(None);
        let mut cached = SCHEMA.lock().unwrap_or_else(|e| e.into_inner());
        let now = crate::backends::generation();
        match &*cached {
            Some((g, schema)) if *g == now => schema.clone(),
            _ => cached.insert((now, crate::schema::of::<SessionConfig>())).1.clone(),
        }
    }

    /// The session schema for a device: `type_schema` with each setting's `"default"` the
    /// device's (`SessionConfig::new`), its help (`"description"`), unit and range.
    pub fn schema(dev: &Device) -> Value {
        let mut schema = SessionConfig::type_schema();
        crate::schema::fill_defaults(&mut schema, &SessionConfig::new(dev).to_json());
        schema
    }

    /// The whole configuration as JSON (what a recording stores).
    pub fn to_json(&self) -> Value {
        serde_json::to_value(self).expect("a configuration serialises")
    }

    /// The ticks the session runs.
    pub fn ticks(&self) -> u64 {
        (self.duration * self.servo.rate_hz).round().max(1.0) as u64
    }

    /// Every name list of the schema, for the bindings and the CLI help.
    pub fn names() -> Value {
        serde_json::json!({
            "builtin_scenes": shipped::BUILTIN.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
            "shipped_scenes": rcube_render::Scene::shipped_names(),
            "external_scene": EXTERNAL,
            "scene_params": shipped::BUILTIN.iter().map(|(n, p)| (n.to_string(), Value::from(p.to_vec())))
                .chain([(EXTERNAL.to_string(), Value::from(vec!["force"]))]).collect::<serde_json::Map<_, _>>(),
            "hands": rcube_twin::HandScript::NAMES,
            "faults": rcube_twin::FaultPlan::KINDS.iter().map(|(n, p)| (n.to_string(), Value::from(p.to_vec())))
                .collect::<serde_json::Map<_, _>>(),
            "safety": crate::schema::of::<SafetyConfig>()["properties"].as_object().into_iter().flatten()
                .map(|(n, s)| (n.clone(), s.get("description").cloned().unwrap_or_default())).collect::<serde_json::Map<_, _>>(),
            "overrun": crate::rt::Overrun::ALL.map(|o| o.name()),
            "schedule_keys": ScheduleEntry::KEYS,
            "passivity": ["warn", "refuse"],
        })
    }
}

/// The settings that are one of several kinds (`{"twin": {...}}` or `{"playback": ...}`): given
/// as another kind, they replace the default whole instead of merging into it.
const ONE_OF: [&str; 1] = ["backend"];
/// The settings that replace the default whole whenever given: the velocity estimator (a
/// method's parameters left out take that method's defaults, not the device's method's).
const WHOLE: [&str; 1] = ["velocity"];

/// Objects merge key by key; anything else is replaced.
fn merge(base: &mut Value, changes: &Value) {
    match (base, changes) {
        (Value::Object(b), Value::Object(c)) => {
            for (k, v) in c {
                match b.get_mut(k) {
                    Some(slot @ Value::Object(_)) if v.is_object() => {
                        let keys = |x: &Value| x.as_object().map(|o| o.keys().cloned().collect::<Vec<_>>());
                        if WHOLE.contains(&k.as_str()) || (ONE_OF.contains(&k.as_str()) && keys(slot) != keys(v)) {
                            *slot = v.clone();
                        } else {
                            merge(slot, v);
                        }
                    }
                    Some(slot) if slot.is_null() && v.is_object() => *slot = v.clone(),
                    _ => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, c) => *b = c.clone(),
    }
}
