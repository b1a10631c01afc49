//! The backward difference through a first-order low-pass: the estimator rcube began with.
//! Its group delay is 1/(2π f_c) plus half a period (0.58 ms at 300 Hz and 10 kHz).

/// First-order low-pass of the backward difference, per joint.
#[derive(Clone, Copy, Debug)]
pub struct Filtered {
    cutoff_hz: f64,
    last: Option<([f64; 3], f64)>,
    velocity: [f64; 3],
}

impl Filtered {
    pub fn new(cutoff_hz: f64) -> Filtered {
        Filtered { cutoff_hz, last: None, velocity: [0.0; 3] }
    }

    /// Update with angles sampled at `time`; a repeated time (a stale sample) keeps the estimate.
    #[inline]
    pub fn update(&mut self, theta: &[f64; 3], time: f64) -> [f64; 3] {
        if let Some((prev, t0)) = self.last {
            let dt = time - t0;
            if dt > 0.0 {
                let alpha = smoothing(dt, self.cutoff_hz);
                for i in 0..3 {
                    let raw = (theta[i] - prev[i]) / dt;
                    self.velocity[i] += alpha * (raw - self.velocity[i]);
                }
                self.last = Some((*theta, time));
            }
        } else {
            self.last = Some((*theta, time));
        }
        self.velocity
    }

    pub fn velocity(&self) -> [f64; 3] {
        self.velocity
    }
}

/// The low-pass's weight of a new sample dt (s) after the last, for a cutoff (Hz).
#[inline]
pub fn smoothing(dt: f64, cutoff_hz: f64) -> f64 {
    dt / (dt + 1.0 / (std::f64::consts::TAU * cutoff_hz))
}
