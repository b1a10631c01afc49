//! Backends by name: one registered from outside the runtime (here, a handle held in a vice)
//! is configured, checked, refused and run like the built-in ones, with no runtime change.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use rcube_runtime::backends::{self, BackendConfig};
use rcube_runtime::hal::{Backend, Clock, Context, DeviceFault, HapticDevice, JointReading, OpenError, Opened};
use rcube_runtime::{session, RuntimeError, SessionConfig};
use schemars::{Schema, SchemaGenerator};
use serde_json::{json, Value};

use crate::common::prototype;

/// The vice's settings.
#[derive(serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
struct ViceConfig {
    /// Where the vice holds the cranks (rad).
    #[schemars(extend("unit" = "rad"))]
    theta: [f64; 3],
    /// Its drive's watchdog (s).
    #[schemars(range(min = 0.001, max = 0.1), extend("unit" = "s"))]
    watchdog: f64,
}

impl Default for ViceConfig {
    fn default() -> Self {
        ViceConfig { theta: [0.0; 3], watchdog: 0.02 }
    }
}

/// How many torque commands the vice received, over every session.
static WRITES: AtomicU64 = AtomicU64::new(0);

struct Vice {
    dev: Arc<rcube_model::Device>,
    cfg: ViceConfig,
    clock: Clock,
}

impl HapticDevice for Vice {
    fn enable(&mut self) -> Result<(), DeviceFault> {
        Ok(())
    }
    fn disable(&mut self) {}
    fn read(&mut self) -> Result<JointReading, DeviceFault> {
        let q = self.dev.encoder_quantum;
        let halls = self
            .dev
            .params
            .halls
            .as_ref()
            .map(|h| std::array::from_fn(|i| rcube_model::sensors::hall_state(h.sector(), self.cfg.theta[i])));
        Ok(JointReading {
            time: self.clock.now(),
            counts: self.cfg.theta.map(|t| (t / q).round() as i64),
            theta: self.cfg.theta,
            halls,
            presence: self.dev.params.inputs.as_ref().filter(|i| i.presence_switch).map(|_| true),
            pots: self.dev.params.wrist.offset,
            ..JointReading::default()
        })
    }
    fn write(&mut self, _torque: &[f64; 3]) -> Result<(), DeviceFault> {
        WRITES.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
    fn name(&self) -> &'static str {
        "vice"
    }
    fn watchdog(&self) -> Option<f64> {
        Some(self.cfg.watchdog)
    }
}

struct ViceBackend;

impl Backend for ViceBackend {
    fn name(&self) -> &'static str {
        "vice"
    }
    fn about(&self) -> &'static str {
        "A handle held still in a vice (a test device)."
    }
    fn schema(&self, gen: &mut SchemaGenerator) -> Schema {
        gen.subschema_for::<ViceConfig>()
    }
    fn defaults(&self) -> Value {
        json!({"theta": [0.0, 0.0, 0.0], "watchdog": 0.02})
    }
    fn read(&self, settings: &Value) -> Result<Value, rcube_runtime::SettingError> {
        let c: ViceConfig = rcube_runtime::hal::settings::read(settings)?;
        Ok(json!({"theta": c.theta, "watchdog": c.watchdog}))
    }
    fn check(&self, cx: &Context, settings: &Value) -> Result<(), rcube_runtime::SettingError> {
        let c: ViceConfig = rcube_runtime::hal::settings::read(settings)?;
        match c.theta.iter().position(|t| t.abs() > cx.dev.legs[0].theta_max) {
            Some(i) => Err(rcube_runtime::SettingError::new(format!("theta[{i}]"), c.theta[i], "within the joint limits")),
            None => Ok(()),
        }
    }
    fn open(&self, cx: &Context, clock: &Clock, settings: &Value) -> Result<Opened, OpenError> {
        let cfg: ViceConfig = rcube_runtime::hal::settings::read(settings)?;
        if cfg.theta[2] == 0.125 {
            return Err("the vice is jammed".into());
        }
        Ok(Opened::device(Box::new(Vice { dev: cx.dev.clone(), cfg, clock: clock.clone() })))
    }
}

static VICE: ViceBackend = ViceBackend;

fn registered() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| backends::register(&VICE).expect("the name is free"));
}

fn refusal(changes: Value) -> String {
    let dev = prototype();
    match SessionConfig::from_json(&dev, &changes).and_then(|cfg| session::plan(&dev, &cfg).map(|_| cfg)) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{changes} accepted"),
    }
}

#[test]
fn a_registered_backend_is_in_the_schema_with_its_settings() {
    registered();
    assert!(backends::names().contains(&"vice"));
    let dev = prototype();
    let schema = SessionConfig::schema(&dev);
    let variants = schema["properties"]["backend"]["oneOf"].as_array().expect("the backends");
    let names: Vec<&str> = variants.iter().flat_map(|v| v["required"].as_array().unwrap()).map(|n| n.as_str().unwrap()).collect();
    assert_eq!(&names[..2], ["twin", "playback"]);
    assert!(names.contains(&"vice"), "{names:?}");
    let vice = variants.iter().find(|v| v["required"][0] == "vice").unwrap();
    assert_eq!(vice["properties"]["vice"]["properties"]["watchdog"]["unit"], "s");
    assert_eq!(vice["properties"]["vice"]["properties"]["watchdog"]["maximum"], 0.1);
}

#[test]
fn a_registered_backend_is_refused_by_key_value_and_rule() {
    registered();
    let e = refusal(json!({"backend": {"vice": {"watchdog": 5.0}}}));
    assert!(e.starts_with("backend.vice.watchdog = 5: "), "{e}");
    let e = refusal(json!({"backend": {"vice": {"theta": [0.0, 0.0, 3.0]}}}));
    assert_eq!(e, "backend.vice.theta[2] = 3: within the joint limits");
    let e = refusal(json!({"backend": {"vice": {"grip": 1}}}));
    assert!(e.starts_with("backend.vice.grip"), "{e}");
    let e = refusal(json!({"backend": {"clamp": {}}}));
    assert_eq!(e, r#"backend = {"clamp":{}}: must be {twin: ...} or {playback: ...} or {vice: ...}"#);
    // A name taken is refused.
    assert!(backends::register(&VICE).is_err());
    // What the device itself refuses comes back under the backend's name.
    let dev = prototype();
    let mut cfg = SessionConfig::from_json(&dev, &json!({"backend": {"vice": {"theta": [0.0, 0.0, 0.125]}}})).unwrap();
    cfg.realtime = None;
    cfg.duration = 0.01;
    match session::run(dev, cfg) {
        Err(RuntimeError::Backend { backend, message }) => {
            assert_eq!((backend.as_str(), message.as_str()), ("vice", "the vice is jammed"))
        }
        other => panic!("{:?}", other.map(|o| o.summary)),
    }
}

#[test]
fn a_session_runs_on_a_registered_backend_by_name() {
    registered();
    let dev = prototype();
    let mut cfg = SessionConfig::from_json(&dev, &json!({"backend": {"vice": {}}, "scene": "spring"})).unwrap();
    // Left out, its settings are its defaults.
    assert_eq!(cfg.backend, BackendConfig::new("vice", json!({"theta": [0.0, 0.0, 0.0], "watchdog": 0.02})));
    cfg.realtime = None;
    cfg.duration = 0.1;
    // A device that drives motors and has not passed the start-up checks is not enabled.
    let e = session::run(dev.clone(), cfg.clone()).err().expect("refused").to_string();
    assert!(e.starts_with("startup_checks = required: backend vice has not passed homing and the self-test"), "{e}");
    cfg.startup_checks = session::StartupChecks::Waived;
    let before = WRITES.load(Ordering::Relaxed);
    let out = session::run(dev, cfg).expect("runs");
    assert_eq!(out.summary["backend"], "vice");
    assert_eq!(out.summary["hand"], "(vice)");
    assert_eq!(out.stats.ticks, 1000);
    assert!(out.faults.is_empty(), "{:?}", out.faults);
    assert!(out.warnings.iter().any(|w| w.contains("startup_checks is waived")), "{:?}", out.warnings);
    assert!(WRITES.load(Ordering::Relaxed) - before >= 1000);
    // Homing and the self-test run on it (it drives motors); a stepped session does not (no
    // simulated hand).
    let dev = prototype();
    let cfg = SessionConfig::from_json(&dev, &json!({"backend": {"vice": {}}, "realtime": null})).unwrap();
    let which = session::startup::Which::Home(rcube_runtime::startup::HomingConfig::default());
    let out = session::startup::run_on_backend(dev.clone(), &cfg, which, &session::Stop::new()).expect("homing runs");
    assert_eq!((out["backend"].as_str(), out["homed"].as_bool()), (Some("vice"), Some(true)));
    assert!(out["true_zero_counts"].is_null(), "{out}");
    let e = session::stepper::Stepper::new(dev, &cfg).err().expect("refused").to_string();
    assert_eq!(e, "backend.vice = vice: a stepped session runs on a simulated device with a simulated hand (the twin)");
}
