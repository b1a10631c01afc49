//! The high-frequency part of the force on the hand (`force_ripple_rms_n`): the applied force
//! minus its centred moving average over 5 ms, whose norm's RMS is taken over the ticks where
//! the handle moves faster than 5 mm/s. What a damping term makes of velocity noise shows here;
//! the rendered force's own shape (slower than 5 ms) does not. A fixed ring: no allocation.

/// The moving average's length (s) and the speed above which a tick counts (m/s).
pub const WINDOW_S: f64 = 5e-3;
pub const MIN_SPEED: f64 = 5e-3;
/// The ring's room: a centred window of up to 2 × 255 + 1 ticks (5 ms at 100 kHz).
const CAP: usize = 512;
const MAX_HALF: usize = 255;

#[derive(Clone, Debug)]
pub struct Ripple {
    /// Ticks each side of the window's centre.
    half: usize,
    force: [[f64; 3]; CAP],
    moving: [bool; CAP],
    /// Samples pushed so far, and the ring's newest slot.
    pushed: usize,
    head: usize,
    /// Σ |f − mean|² over the counted ticks, and how many.
    pub sum_sq: f64,
    pub counted: u64,
}

impl Ripple {
    pub fn new(rate_hz: f64) -> Ripple {
        let half = ((0.5 * WINDOW_S * rate_hz).round() as usize).clamp(1, MAX_HALF);
        Ripple { half, force: [[0.0; 3]; CAP], moving: [false; CAP], pushed: 0, head: 0, sum_sq: 0.0, counted: 0 }
    }

    /// One tick's applied force (W, N) and the handle's speed (m/s). A tick whose force is not
    /// finite counts as zero force (the loop has then zeroed the torque).
    #[inline]
    pub fn push(&mut self, f: [f64; 3], speed: f64) {
        self.head = (self.head + 1) % CAP;
        self.force[self.head] = if f.iter().all(|x| x.is_finite()) { f } else { [0.0; 3] };
        self.moving[self.head] = speed > MIN_SPEED;
        self.pushed += 1;
        let w = 2 * self.half + 1;
        if self.pushed < w {
            return;
        }
        let centre = (self.head + CAP - self.half) % CAP;
        if !self.moving[centre] {
            return;
        }
        let mut mean = [0.0; 3];
        for back in 0..w {
            let f = &self.force[(self.head + CAP - back) % CAP];
            for k in 0..3 {
                mean[k] += f[k];
            }
        }
        let c = &self.force[centre];
        self.sum_sq += (0..3).map(|k| (c[k] - mean[k] / w as f64).powi(2)).sum::<f64>();
        self.counted += 1;
    }

    /// The RMS (N); None before any tick counted.
    pub fn rms(&self) -> Option<f64> {
        (self.counted > 0).then(|| (self.sum_sq / self.counted as f64).sqrt())
    }
}
