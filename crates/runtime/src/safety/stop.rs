//! An operator's stop (Ctrl-C, SIGTERM, SIGHUP, a button): the force on the hand ramps to zero
//! over `STOP_FORCE_RAMP`, gravity compensation is held `stop_hold` so that the handle does not
//! drop out of a hand letting go, then ramps out over `stop_ramp`; then the loop ends.

use super::config::SafetyConfig;

/// The force ramp of an operator's stop (s).
pub const STOP_FORCE_RAMP: f64 = 0.005;

#[derive(Clone, Debug, Default)]
pub struct OperatorStop {
    /// When the stop began (session s).
    pub at: Option<f64>,
}

impl OperatorStop {
    /// The stop's scale of the force on the hand: 1 down to 0 over `STOP_FORCE_RAMP`.
    pub fn force_scale(&self, time: f64) -> f64 {
        self.at.map_or(1.0, |t0| (1.0 - (time - t0) / STOP_FORCE_RAMP).clamp(0.0, 1.0))
    }

    /// The stop's scale of gravity compensation: 1 while held, then down to 0 over `stop_ramp`.
    pub fn gravity_scale(&self, cfg: &SafetyConfig, time: f64) -> f64 {
        self.at.map_or(1.0, |t0| (1.0 - (time - t0 - cfg.stop_hold) / cfg.stop_ramp).clamp(0.0, 1.0))
    }

    /// The stop is over: force and compensation at zero.
    pub fn finished(&self, cfg: &SafetyConfig, time: f64) -> bool {
        self.at.is_some_and(|t0| time - t0 >= (cfg.stop_hold + cfg.stop_ramp).max(STOP_FORCE_RAMP))
    }
}
