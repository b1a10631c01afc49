#![allow(dead_code)]
use std::sync::Arc;

use rcube_model::Device;
use rcube_runtime::render::{FieldParams, Scene};
use rcube_runtime::session::{self, BackendConfig, SessionConfig, SessionOutput};
use rcube_runtime::TwinConfig;

pub fn prototype() -> Arc<Device> {
    Arc::new(Device::prototype())
}

/// A built-in scene with its default parameters, for a servo's scene table.
pub fn builtin(name: &str) -> Arc<Scene> {
    Arc::new(Scene::builtin(name, &FieldParams::default()).expect("a built-in scene").expect("valid"))
}

/// A stepped session on the prototype's twin; `set` changes the configuration (the scene,
/// its parameters, the control) before it runs.
pub fn stepped(duration: f64, rate: f64, set: impl FnOnce(&mut SessionConfig), twin: TwinConfig) -> SessionOutput {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.duration = duration;
    cfg.servo.rate_hz = rate;
    cfg.realtime = None;
    set(&mut cfg);
    cfg.backend = BackendConfig::twin(twin);
    cfg.keep_telemetry = true;
    session::run(dev, cfg).expect("session runs")
}

/// splitmix64 (Steele, Lea, Flood 2014): deterministic, seedable random numbers for the tests.
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A sensor reading sampled at `time` (device s), with no hall sensors.
pub fn reading(time: f64, theta: &[f64; 3], pots: &[f64; 3]) -> rcube_runtime::hal::JointReading {
    rcube_runtime::hal::JointReading { time, theta: *theta, pots: *pots, ..Default::default() }
}
