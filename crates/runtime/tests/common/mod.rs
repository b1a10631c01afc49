#![allow(dead_code)]
use std::sync::Arc;

use rcube_model::Device;
use rcube_runtime::render::{FieldParams, Scene};
use rcube_runtime::session::{self, Backend, SessionConfig, SessionOutput};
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
    cfg.backend = Backend::Twin(Box::new(twin));
    cfg.keep_telemetry = true;
    session::run(dev, cfg).expect("session runs")
}
