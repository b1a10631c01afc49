//! Velocity from encoder angles: the backward difference through a first-order low-pass
//! (the encoder quantum makes the raw difference noisy: 0.3 mrad / 100 µs = 3 rad/s steps).

/// First-order low-pass of the backward difference, per joint.
#[derive(Clone, Copy, Debug)]
pub struct VelocityFilter {
    cutoff_hz: f64,
    last: Option<([f64; 3], f64)>,
    velocity: [f64; 3],
}

impl VelocityFilter {
    pub fn new(cutoff_hz: f64) -> VelocityFilter {
        VelocityFilter { cutoff_hz, last: None, velocity: [0.0; 3] }
    }

    /// Update with angles sampled at `time`; a repeated time (a stale sample) keeps the estimate.
    #[inline]
    pub fn update(&mut self, theta: &[f64; 3], time: f64) -> [f64; 3] {
        if let Some((prev, t0)) = self.last {
            let dt = time - t0;
            if dt > 0.0 {
                let alpha = dt / (dt + 1.0 / (std::f64::consts::TAU * self.cutoff_hz));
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
