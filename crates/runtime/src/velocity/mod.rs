//! Joint velocity from the encoder's angles (rad/s). The encoder's quantum makes the raw
//! backward difference noisy (0.3 mrad / 100 µs = 3 rad/s steps on the prototype at 10 kHz),
//! and every damping term turns that noise into force on the hand. Four estimators, chosen
//! per device (`[velocity]` of the device file) and per session (`servo.velocity`), as Force
//! Dimension's `dhdConfigLinearVelocity` sets its window:
//! - `filtered`: the backward difference through a first-order low-pass;
//! - `foaw`: first-order adaptive windowing (Janabi-Sharifi et al. 2000);
//! - `tracker`: a constant-acceleration (α-β-γ) tracker, the steady-state Kalman filter;
//! - `levant`: Levant's super-twisting differentiator.
//!
//! Their noise, lag and cost, measured, are in docs/RUNTIME.md ("Velocity estimation"). The
//! FOAW over up to 6 ms is the only one that cuts the spring push's force ripple five-fold (at a
//! lag of about 1 ms on the test motions); the filtered difference stays the default because
//! its low-pass keeps a virtual damping's factor on passivity at 0.086 against the FOAW's 1, so
//! the built-in spring and damping scenes stay passive with it (and a service accepts them).
//!
//! `VelocityConfig` is the constant description (serde, the session schema) and `Estimator`
//! the working state of one run; `response` gives a linear estimator's frequency response,
//! which the passivity check (`render::passivity`) uses.

mod filtered;
mod foaw;
mod levant;
mod tracker;

use nalgebra::Complex;
use rcube_model::{Device, VelocityParams};
use serde::{Deserialize, Serialize};

pub use filtered::Filtered;
pub use foaw::{Foaw, MAX_WINDOW};
pub use levant::Levant;
pub use tracker::Tracker;

/// The method and its parameter (the session schema's `servo.velocity`, tagged by `method`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum VelocityConfig {
    /// The backward difference through a first-order low-pass at `cutoff_hz` (Hz).
    Filtered {
        #[serde(default = "default_cutoff")]
        #[schemars(extend("exclusiveMinimum" = 0, "unit" = "Hz"))]
        cutoff_hz: f64,
    },
    /// Windows up to `window_ms` (ms, at most `MAX_WINDOW` samples) whose line passes within
    /// `noise_counts` encoder counts of every sample.
    Foaw {
        #[serde(default = "default_window")]
        #[schemars(extend("exclusiveMinimum" = 0, "unit" = "ms"))]
        window_ms: f64,
        #[serde(default = "default_noise")]
        #[schemars(range(min = 0.01, max = 1000.0), extend("unit" = "counts"))]
        noise_counts: f64,
    },
    /// The constant-acceleration tracker of bandwidth `bandwidth_hz` (Hz).
    Tracker {
        #[serde(default = "default_bandwidth")]
        #[schemars(extend("exclusiveMinimum" = 0, "unit" = "Hz"))]
        bandwidth_hz: f64,
    },
    /// Levant's differentiator for |θ̈| up to `lipschitz_rad_s2` (rad/s²).
    Levant {
        #[serde(default = "default_lipschitz")]
        #[schemars(extend("exclusiveMinimum" = 0, "unit" = "rad/s²"))]
        lipschitz_rad_s2: f64,
    },
}

fn default_cutoff() -> f64 {
    300.0
}
fn default_window() -> f64 {
    6.0
}
fn default_noise() -> f64 {
    1.0
}
fn default_bandwidth() -> f64 {
    150.0
}
fn default_lipschitz() -> f64 {
    2000.0
}

impl Default for VelocityConfig {
    fn default() -> Self {
        VelocityConfig::Filtered { cutoff_hz: default_cutoff() }
    }
}

impl VelocityConfig {
    /// The device file's `[velocity]` table; the default without one.
    pub fn for_device(dev: &Device) -> VelocityConfig {
        dev.params.velocity.as_ref().map_or_else(VelocityConfig::default, VelocityConfig::from_params)
    }

    /// The method the table names, with its parameter (the loader has checked the method).
    pub fn from_params(p: &VelocityParams) -> VelocityConfig {
        match p.method.as_str() {
            "filtered" => VelocityConfig::Filtered { cutoff_hz: p.cutoff_hz },
            "foaw" => VelocityConfig::Foaw { window_ms: p.window_ms, noise_counts: p.noise_counts },
            "levant" => VelocityConfig::Levant { lipschitz_rad_s2: p.lipschitz },
            _ => VelocityConfig::Tracker { bandwidth_hz: p.bandwidth_hz },
        }
    }

    /// Every method with its parameters' defaults, in the order of the device file's list.
    pub fn all_defaults() -> [VelocityConfig; 4] {
        [
            VelocityConfig::Filtered { cutoff_hz: default_cutoff() },
            VelocityConfig::Foaw { window_ms: default_window(), noise_counts: default_noise() },
            VelocityConfig::Tracker { bandwidth_hz: default_bandwidth() },
            VelocityConfig::Levant { lipschitz_rad_s2: default_lipschitz() },
        ]
    }

    pub fn method(&self) -> &'static str {
        match self {
            VelocityConfig::Filtered { .. } => "filtered",
            VelocityConfig::Foaw { .. } => "foaw",
            VelocityConfig::Tracker { .. } => "tracker",
            VelocityConfig::Levant { .. } => "levant",
        }
    }

    /// Its parameter's key and value, as the schema names it.
    pub fn parameters(&self) -> Vec<(&'static str, f64)> {
        match *self {
            VelocityConfig::Filtered { cutoff_hz } => vec![("cutoff_hz", cutoff_hz)],
            VelocityConfig::Foaw { window_ms, noise_counts } => vec![("window_ms", window_ms), ("noise_counts", noise_counts)],
            VelocityConfig::Tracker { bandwidth_hz } => vec![("bandwidth_hz", bandwidth_hz)],
            VelocityConfig::Levant { lipschitz_rad_s2 } => vec![("lipschitz_rad_s2", lipschitz_rad_s2)],
        }
    }

    /// Each parameter finite and above zero, and within what the method can do at `rate_hz`:
    /// the refusal names the key (relative: `cutoff_hz`), its value and the rule.
    pub fn check(&self, rate_hz: f64) -> Result<(), rcube_model::SettingError> {
        use rcube_model::{shown, SettingError};
        crate::schema::check(self)?;
        let nyquist = 0.5 * rate_hz;
        let (key, v) = self.parameters()[0];
        // What each parameter can sensibly be: past these the arithmetic overflows or the
        // estimator stops estimating (a window of seconds, a bound of thousands of counts).
        let (lo, hi, unit) = match *self {
            VelocityConfig::Filtered { .. } | VelocityConfig::Tracker { .. } => (0.1, nyquist, "Hz"),
            VelocityConfig::Foaw { .. } => (1e-3, 1000.0, "ms"),
            VelocityConfig::Levant { .. } => (1.0, 1e7, "rad/s²"),
        };
        if !(lo..hi).contains(&v) {
            let why = if unit == "Hz" { format!(" (below half the servo rate, {nyquist} Hz)") } else { String::new() };
            return Err(SettingError::new(key, shown(v), format!("from {lo} to {hi} {unit}{why}")));
        }
        Ok(())
    }

    /// The working state for a run at `period` (s) on an encoder of `quantum` (rad).
    pub fn estimator(&self, period: f64, quantum: f64) -> Estimator {
        match *self {
            VelocityConfig::Filtered { cutoff_hz } => Estimator::Filtered(Filtered::new(cutoff_hz)),
            VelocityConfig::Foaw { window_ms, noise_counts } => {
                Estimator::Foaw(Box::new(Foaw::new(window_ms * 1e-3, noise_counts * quantum)))
            }
            VelocityConfig::Tracker { bandwidth_hz } => Estimator::Tracker(Tracker::new(bandwidth_hz, period)),
            VelocityConfig::Levant { lipschitz_rad_s2 } => Estimator::Levant(Levant::new(lipschitz_rad_s2)),
        }
    }

    /// The velocity per angle at angular frequency ω (rad/s) for a linear estimator sampled
    /// at `period` (s): the z-transform at e^{jωT}. None for the adaptive and sliding-mode
    /// ones (their response depends on the motion). The FOAW's shortest window is the
    /// backward difference, its worst case for passivity: that is given for it.
    pub fn response(&self, period: f64, omega: f64) -> Option<Complex<f64>> {
        let zinv = Complex::from_polar(1.0, -omega * period);
        let diff = (Complex::new(1.0, 0.0) - zinv) / period;
        match *self {
            VelocityConfig::Filtered { cutoff_hz } => {
                let a = filtered::smoothing(period, cutoff_hz);
                Some(diff * a / (Complex::new(1.0, 0.0) - zinv * (1.0 - a)))
            }
            VelocityConfig::Foaw { .. } => Some(diff),
            VelocityConfig::Tracker { bandwidth_hz } => Some(tracker::response(bandwidth_hz, period, omega)),
            VelocityConfig::Levant { .. } => None,
        }
    }
}

/// One run's estimator state. Updated once a tick with the sensor's angles and time; a
/// repeated time (a stale sample) keeps the estimate. No allocation after construction.
#[derive(Clone, Debug)]
pub enum Estimator {
    Filtered(Filtered),
    Foaw(Box<Foaw>),
    Tracker(Tracker),
    Levant(Levant),
}

impl Estimator {
    /// A sample that is not finite (a failed sensor: safety faults on it) is skipped, so the
    /// state is not poisoned for the rest of the run.
    #[inline]
    pub fn update(&mut self, theta: &[f64; 3], time: f64) -> [f64; 3] {
        if !(theta.iter().all(|x| x.is_finite()) && time.is_finite()) {
            return self.update_with_last();
        }
        match self {
            Estimator::Filtered(e) => e.update(theta, time),
            Estimator::Foaw(e) => e.update(theta, time),
            Estimator::Tracker(e) => e.update(theta, time),
            Estimator::Levant(e) => e.update(theta, time),
        }
    }
}

impl Estimator {
    /// The estimate as it stands (a repeated sample leaves it so).
    fn update_with_last(&self) -> [f64; 3] {
        match self {
            Estimator::Filtered(e) => e.velocity(),
            Estimator::Foaw(e) => e.velocity(),
            Estimator::Tracker(e) => e.velocity(),
            Estimator::Levant(e) => e.velocity(),
        }
    }
}

/// The frequencies the factor g is taken over: a fine grid of (0, π/T].
const GRID_POINTS: usize = 4000;

impl VelocityConfig {
    /// g, the estimator's factor on a virtual damping in the passivity condition
    /// b > K T / 2 + |B| g (render::passivity), at `rate_hz`: 1 without a linear response.
    pub fn damping_factor(&self, rate_hz: f64) -> f64 {
        let t = 1.0 / rate_hz;
        let mut g = f64::NEG_INFINITY;
        for i in 1..=GRID_POINTS {
            // Denser toward ω = 0, where the estimators' responses turn.
            let theta = std::f64::consts::PI * (i as f64 / GRID_POINTS as f64).powi(2);
            let Some(d) = self.response(t, theta / t) else { return 1.0 };
            let one_minus = nalgebra::Complex::new(1.0 - theta.cos(), theta.sin());
            let value = 0.5 * t * (one_minus * d).re / (1.0 - theta.cos());
            if value.is_finite() {
                g = g.max(value);
            }
        }
        if g.is_finite() {
            g
        } else {
            1.0
        }
    }
}
