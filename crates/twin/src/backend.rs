//! The twin as a backend (`{"twin": {...}}`, the default): its settings are [`TwinConfig`].

use rcube_hal::backend::{Backend, Context, OpenError, Opened};
use rcube_hal::{settings, Clock};
use rcube_model::{shown, SettingError};
use schemars::{Schema, SchemaGenerator};
use serde_json::Value;

use crate::config::TwinConfig;
use crate::twin::Twin;

/// The digital twin's factory.
pub struct TwinBackend;

impl TwinBackend {
    /// Its settings as their type (`read` has checked them).
    pub fn config(settings: &Value) -> Result<TwinConfig, SettingError> {
        settings::read(settings)
    }
}

impl Backend for TwinBackend {
    fn name(&self) -> &'static str {
        "twin"
    }

    fn about(&self) -> &'static str {
        "The digital twin (settings left out keep their defaults)."
    }

    fn schema(&self, gen: &mut SchemaGenerator) -> Schema {
        gen.subschema_for::<TwinConfig>()
    }

    fn defaults(&self) -> Value {
        serde_json::to_value(TwinConfig::default()).expect("the twin's defaults serialise")
    }

    fn read(&self, settings: &Value) -> Result<Value, SettingError> {
        let tc = TwinBackend::config(settings)?;
        Ok(serde_json::to_value(tc).expect("the twin's settings serialise"))
    }

    fn check(&self, cx: &Context, settings: &Value) -> Result<(), SettingError> {
        let tc = TwinBackend::config(settings)?;
        if tc.watchdog < 2.0 / cx.rate_hz {
            return Err(SettingError::new(
                "watchdog",
                shown(tc.watchdog),
                format!(
                    "at least two periods at {} Hz, {} s (shorter, it would cut every command)",
                    shown(cx.rate_hz),
                    shown(2.0 / cx.rate_hz)
                ),
            ));
        }
        // (The fault plan's and the wiring's ranges are the schema's, checked before this.)
        for (i, th) in tc.initial_theta.iter().enumerate() {
            let limit = cx.dev.legs[i].theta_max;
            if th.abs() > limit {
                return Err(SettingError::new(
                    format!("initial_theta[{i}]"),
                    shown(*th),
                    format!("within the joint limits, ±{limit:.4} rad"),
                ));
            }
        }
        let buttons = cx.dev.params.inputs.as_ref().map_or(0, |i| i.buttons);
        let pressed = tc.hand.highest_button();
        if pressed > buttons {
            return Err(SettingError::new(
                "hand",
                format!("{:?}", tc.hand.to_string()),
                format!(
                    "presses button {pressed}, but the device file declares {buttons} button{} ([inputs] buttons)",
                    if buttons == 1 { "" } else { "s" }
                ),
            ));
        }
        for (name, t) in tc.faults.starts() {
            if t >= cx.duration {
                return Err(SettingError::new(
                    format!("faults.{name}.t"),
                    shown(t),
                    format!("before the session's end ({} s)", shown(cx.duration)),
                ));
            }
        }
        Ok(())
    }

    fn open(&self, cx: &Context, clock: &Clock, settings: &Value) -> Result<Opened, OpenError> {
        let tc = TwinBackend::config(settings)?;
        Ok(Opened::device(Box::new(Twin::new(cx.dev.clone(), tc, clock.clone()))))
    }
}
