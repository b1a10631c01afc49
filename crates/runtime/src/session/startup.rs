//! `rcube home` and `rcube selftest`: a start-up procedure on the backend a session
//! configuration names, planned and checked as the session would be.

use std::sync::Arc;

use rcube_hal::{Clock, HapticDevice};
use rcube_twin::Twin;
use serde_json::{json, Value};

use crate::config::{Backend, SessionConfig};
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
/// stepped, as it says), for `rcube home` and `rcube selftest`. The result as JSON; on the
/// twin, with what the twin knows and the host does not (its encoders' true offset, so the
/// homing's error in counts).
pub fn run_on_backend(
    dev: Arc<rcube_model::Device>,
    cfg: &SessionConfig,
    which: Which,
    stop: &Stop,
) -> Result<serde_json::Value, RuntimeError> {
    let Backend::Twin(tc) = &cfg.backend else {
        return Err(rcube_model::SettingError::new(
            "backend",
            "{\"playback\": ...}",
            "homing and the self-test run on a device that drives motors: a playback does not",
        )
        .into());
    };
    super::plan(&dev, cfg)?;
    match &which {
        Which::Home(h) => h.check().map_err(|e| e.at("homing"))?,
        Which::Selftest(s) => s.check().map_err(|e| e.at("selftest"))?,
    }
    let clock = if cfg.realtime.is_some() { Clock::monotonic() } else { Clock::simulated() };
    let mut twin = Twin::new(dev.clone(), (**tc).clone(), clock.clone());
    let at = At { clock: clock.clone(), stop: stop.clone() };
    let truth = twin.encoder_offset();
    let known = twin.homed();
    let mut out = match which {
        Which::Home(h) => {
            if known {
                json!({"homed": true, "homing": Value::Null, "note": "the encoders' zero is known: nothing to home"})
            } else {
                let r = home(&mut twin, &dev, &at, &h)?;
                let error: Vec<i64> = (0..3).map(|i| r.zero[i] - truth[i]).collect();
                json!({"homed": twin.homed(), "homing": r.to_json(), "zero_error_counts": error})
            }
        }
        Which::Selftest(s) => {
            let r = selftest(&mut twin, &dev, &at, &s);
            json!({"homed": twin.homed(), "selftest": r.to_json()})
        }
    };
    out["backend"] = Value::from(twin.name());
    out["true_zero_counts"] = json!(truth);
    out["disabled"] = Value::from(twin.write(&[0.0; 3]).is_err());
    Ok(out)
}
