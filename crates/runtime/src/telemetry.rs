//! What each tick reports (a plain `Copy` record pushed into an SPSC ring for the recording
//! thread) and the timing statistics the loop keeps without allocating.

/// One tick of the servo loop. Positions in W are absolute (m); forces are those the device
/// applies to the hand (N); times in session seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickRecord {
    pub tick: u64,
    /// When the tick was scheduled to start, and how late it started (s).
    pub scheduled: f64,
    pub lateness: f64,
    /// From tick start to torque written, the twin's step included (s).
    pub compute: f64,
    /// Sensor time of the reading (s).
    pub time: f64,
    pub counts: [i64; 3],
    pub theta: [f64; 3],
    /// Filtered joint velocity (rad/s).
    pub dtheta: [f64; 3],
    pub pos_w: [f64; 3],
    pub vel_w: [f64; 3],
    /// The controller's force before safety, and the force actually applied after it (W).
    pub force_cmd_w: [f64; 3],
    pub force_w: [f64; 3],
    /// Motor torques written (N·m).
    pub torque: [f64; 3],
    pub pots: [f64; 3],
    /// Wrist joint angles (rad) and handle orientation in W as a quaternion (w, x, y, z).
    pub wrist_q: [f64; 3],
    pub quat: [f64; 4],
    /// Safety: force ramp scale, torque scale, bits of the faults raised so far.
    pub force_scale: f64,
    pub torque_scale: f64,
    pub fault_bits: u32,
}

/// A fixed-bin histogram of durations: 0.1 µs bins up to 2 ms, then one overflow bin.
#[derive(Clone, Debug)]
pub struct Histogram {
    bins: Vec<u32>,
    count: u64,
    max: f64,
    sum: f64,
}

const BIN: f64 = 1e-7;
const BINS: usize = 20_000;

impl Default for Histogram {
    fn default() -> Self {
        Histogram::new()
    }
}

impl Histogram {
    /// Allocates its bins once, before the loop starts.
    pub fn new() -> Histogram {
        Histogram { bins: vec![0; BINS + 1], count: 0, max: 0.0, sum: 0.0 }
    }

    #[inline]
    pub fn add(&mut self, seconds: f64) {
        let s = seconds.max(0.0);
        let k = ((s / BIN) as usize).min(BINS);
        self.bins[k] += 1;
        self.count += 1;
        self.sum += s;
        if s > self.max {
            self.max = s;
        }
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    pub fn max(&self) -> f64 {
        self.max
    }

    pub fn mean(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum / self.count as f64
        }
    }

    /// The q-quantile (0..1), to the bin's upper edge (s); the maximum for the overflow bin.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let target = (q * self.count as f64).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (k, &n) in self.bins.iter().enumerate() {
            seen += n as u64;
            if seen >= target {
                return if k == BINS { self.max } else { ((k + 1) as f64 * BIN).min(self.max) };
            }
        }
        self.max
    }
}
