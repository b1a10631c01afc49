#![allow(dead_code)]
use std::sync::Arc;

use rcube_model::Device;
use rcube_runtime::session::{self, Backend, SessionConfig, SessionOutput};
use rcube_runtime::{ControlParams, TwinConfig};

pub fn prototype() -> Arc<Device> {
    Arc::new(Device::prototype())
}

/// A stepped session on the prototype's twin.
pub fn stepped(duration: f64, rate: f64, control: ControlParams, twin: TwinConfig) -> SessionOutput {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.duration = duration;
    cfg.servo.rate_hz = rate;
    cfg.realtime = None;
    cfg.control = control;
    cfg.backend = Backend::Twin(Box::new(twin));
    cfg.keep_telemetry = true;
    session::run(dev, cfg).expect("session runs")
}
