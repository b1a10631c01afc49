//! `rcube home` and `rcube selftest`: a start-up procedure on the backend a session
//! configuration names, planned and checked as the session would be.

use std::sync::Arc;

use rcube_hal::{Clock, HapticDevice};
use serde_json::{json, Value};

use crate::config::SessionConfig;
use crate::error::RuntimeError;
use crate::servo::Stop;
use crate::startup::{home, selftest, At, HomingConfig, SelftestConfig};

/// Which start-up procedure `run_on_backend` runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Which {
    Home(HomingConfig),
    Selftest(SelftestConfig),
}

/// Run homing or the self-test on the backend a session configuration names (real time or
/// stepped, as it says), for `rcube home` and `rcube selftest`. The result as JSON; on a
/// simulated device, with what it knows and a host does not (its encoders' true offset, so
/// the homing's error in counts).
pub fn run_on_backend(
    dev: Arc<rcube_model::Device>,
    cfg: &SessionConfig,
    which: Which,
    stop: &Stop,
) -> Result<serde_json::Value, RuntimeError> {
    super::plan(&dev, cfg)?;
    match &which {
        Which::Home(h) => h.check().map_err(|e| e.at("homing"))?,
        Which::Selftest(s) => s.check().map_err(|e| e.at("selftest"))?,
    }
    let clock = if cfg.realtime.is_some() { Clock::monotonic() } else { Clock::simulated() };
    let mut device = cfg.backend.open(&dev, cfg.servo.rate_hz, cfg.duration, &clock)?.device;
    if !device.drives_motors() {
        return Err(rcube_model::SettingError::new(
            cfg.backend.key(),
            device.name(),
            "homing and the self-test run on a device that drives motors",
        )
        .into());
    }
    let at = At { clock: clock.clone(), stop: stop.clone() };
    let truth = device.simulation_ref().and_then(|s| s.true_encoder_offset());
    let known = device.homed();
    let mut out = match which {
        Which::Home(h) => {
            if known {
                json!({"homed": true, "homing": Value::Null, "note": "the encoders' zero is known: nothing to home"})
            } else {
                let r = home(&mut device, &dev, &at, &h)?;
                let error = truth.map(|t| (0..3).map(|i| r.zero[i] - t[i]).collect::<Vec<i64>>());
                json!({"homed": device.homed(), "homing": r.to_json(), "zero_error_counts": error})
            }
        }
        Which::Selftest(s) => {
            let r = selftest(&mut device, &dev, &at, &s);
            json!({"homed": device.homed(), "selftest": r.to_json()})
        }
    };
    out["backend"] = Value::from(device.name());
    out["true_zero_counts"] = json!(truth);
    out["disabled"] = Value::from(device.write(&[0.0; 3]).is_err());
    Ok(out)
}
