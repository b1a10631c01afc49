//! First-order adaptive windowing (Janabi-Sharifi, Hayward & Chen, IEEE TCST 2000): the
//! velocity is the slope of the longest recent window whose straight line passes within the
//! noise bound d of every sample in it. Slow motion gets a long window (little quantisation
//! noise), fast or changing motion a short one (little lag). This is the end-fit form: the
//! line through the newest sample and the window's first; the window grows until a sample
//! leaves the band, and the last that fitted is used.
//!
//! The check is cheap: an encoder's angle is constant between counts, and the line's distance
//! from a run of equal samples is linear in time, so it is largest at the run's ends. Only the
//! samples on either side of each count change are checked (`changes`), which in slow motion
//! are a few of the window's tens.

/// The most samples a window holds (a fixed ring: the tick does not allocate).
pub const MAX_WINDOW: usize = 64;

#[derive(Clone, Copy, Debug)]
pub struct Foaw {
    /// The longest window (s) and the noise bound (rad).
    window: f64,
    noise: f64,
    theta: [[f64; 3]; MAX_WINDOW],
    time: [f64; MAX_WINDOW],
    /// Samples taken so far; the newest is at `taken − 1` (slot `% MAX_WINDOW`).
    taken: u64,
    /// Per joint, the samples at which the angle changed from the one before (newest last).
    changes: [[u64; MAX_WINDOW]; 3],
    nchanges: [usize; 3],
    velocity: [f64; 3],
}

impl Foaw {
    pub fn new(window_s: f64, noise_rad: f64) -> Foaw {
        Foaw {
            window: window_s,
            noise: noise_rad,
            theta: [[0.0; 3]; MAX_WINDOW],
            time: [0.0; MAX_WINDOW],
            taken: 0,
            changes: [[0; MAX_WINDOW]; 3],
            nchanges: [0; 3],
            velocity: [0.0; 3],
        }
    }

    /// Sample number `s` (absolute; within the last `MAX_WINDOW`).
    #[inline]
    fn at(&self, s: u64) -> (&[f64; 3], f64) {
        let i = (s % MAX_WINDOW as u64) as usize;
        (&self.theta[i], self.time[i])
    }

    /// Update with angles sampled at `time`; a repeated time keeps the estimate.
    #[inline]
    pub fn update(&mut self, theta: &[f64; 3], time: f64) -> [f64; 3] {
        if self.taken > 0 && time <= self.at(self.taken - 1).1 {
            return self.velocity;
        }
        let s = self.taken;
        #[allow(clippy::needless_range_loop)] // j indexes the state and the reading alike
        for j in 0..3 {
            if s > 0 && theta[j] != self.at(s - 1).0[j] {
                self.push_change(j, s);
            }
        }
        let i = (s % MAX_WINDOW as u64) as usize;
        self.theta[i] = *theta;
        self.time[i] = time;
        self.taken += 1;
        #[allow(clippy::needless_range_loop)] // j indexes the state and the reading alike
        for j in 0..3 {
            self.velocity[j] = self.slope(j);
        }
        self.velocity
    }

    #[inline]
    fn push_change(&mut self, j: usize, s: u64) {
        let n = self.nchanges[j];
        if n == MAX_WINDOW {
            self.changes[j].copy_within(1.., 0);
            self.changes[j][MAX_WINDOW - 1] = s;
        } else {
            self.changes[j][n] = s;
            self.nchanges[j] = n + 1;
        }
    }

    /// The slope of the longest window that fits, for joint j (0 with one sample).
    #[inline]
    fn slope(&self, j: usize) -> f64 {
        let k = self.taken - 1;
        let (y0, t0) = (self.at(k).0[j], self.at(k).1);
        let held = (self.taken as usize).min(MAX_WINDOW);
        let changes = &self.changes[j][..self.nchanges[j]];
        let mut best = None;
        for n in 1..held as u64 {
            let first = k - n;
            let (yn, tn) = (self.at(first).0[j], self.at(first).1);
            if t0 - tn > self.window && best.is_some() {
                break;
            }
            let b = (y0 - yn) / (t0 - tn);
            let off = |s: u64| {
                let (y, t) = (self.at(s).0[j], self.at(s).1);
                (y - (y0 - b * (t0 - t))).abs() > self.noise
            };
            // The ends of each run inside the window: the sample of each change and the one before.
            let fits =
                !changes.iter().rev().take_while(|&&c| c > first).any(|&c| (c < k && off(c)) || (c - 1 > first && off(c - 1)));
            if !fits {
                break;
            }
            best = Some(b);
        }
        best.unwrap_or(0.0)
    }

    pub fn velocity(&self) -> [f64; 3] {
        self.velocity
    }
}
