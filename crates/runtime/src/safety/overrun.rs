//! Supervision of the loop's own timing. A loop that cannot keep its rate renders its scenes at
//! a rate their passivity was not checked for, and one stalled for long has left the last
//! torque on the motors (until the drive's watchdog cuts it). Two criteria, from each tick's
//! release point and how late it began:
//!
//! - a **stall**: more than `max_stall` between two tick starts beyond the period;
//! - **sustained overrun**: more than `overrun_fraction` of the release points missed (late by
//!   more than a period, or skipped) over the last `overrun_window`, kept in ten buckets so
//!   that nothing allocates.
//!
//! The defaults leave room for the stalls of a busy desktop (5-13 ms now and then, see
//! docs/REALTIME.md) and trip on a scene too heavy for the rate within one window.

const BUCKETS: usize = 10;

/// The state of the supervision; `period` is set by the servo from its rate.
#[derive(Clone, Debug)]
pub struct OverrunMonitor {
    period: f64,
    /// (release points due, missed) per bucket of `window / BUCKETS`, a ring.
    buckets: [(u32, u32); BUCKETS],
    /// The bucket the last tick fell in (its index since the session began).
    current: Option<i64>,
    /// The previous tick's release point and start (session s).
    prev: Option<(f64, f64)>,
}

/// What the supervision found: a stall of so many seconds, or a missed fraction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Overrun {
    Stall(f64),
    Sustained(f64),
}

impl OverrunMonitor {
    pub fn new(period: f64) -> OverrunMonitor {
        OverrunMonitor { period, buckets: [(0, 0); BUCKETS], current: None, prev: None }
    }

    pub fn set_period(&mut self, period: f64) {
        self.period = period;
    }

    /// A tick released at `scheduled` began `lateness` after it (s); `window`, `fraction` and
    /// `max_stall` are the settings.
    pub fn check(&mut self, scheduled: f64, lateness: f64, window: f64, fraction: f64, max_stall: f64) -> Option<Overrun> {
        let start = scheduled + lateness;
        let (prev_scheduled, prev_start) = self.prev.replace((scheduled, start))?;
        let p = self.period;
        let gap = start - prev_start;
        let stall = (gap - p > max_stall).then_some(Overrun::Stall(gap - p));
        // The release points since the last tick: one, or more where some were skipped.
        let due = ((scheduled - prev_scheduled) / p).round().max(1.0);
        let missed = due - 1.0 + if lateness > p { 1.0 } else { 0.0 };
        let width = window / BUCKETS as f64;
        let k = (scheduled / width).floor() as i64;
        match self.current {
            Some(c) if k > c => {
                for j in (c + 1)..=k.min(c + BUCKETS as i64) {
                    self.buckets[j.rem_euclid(BUCKETS as i64) as usize] = (0, 0);
                }
            }
            _ => {}
        }
        self.current = Some(self.current.map_or(k, |c| c.max(k)));
        let b = &mut self.buckets[k.rem_euclid(BUCKETS as i64) as usize];
        b.0 = b.0.saturating_add(due.min(u32::MAX as f64) as u32);
        b.1 = b.1.saturating_add(missed.min(u32::MAX as f64) as u32);
        let (d, m) = self.buckets.iter().fold((0u64, 0u64), |(d, m), b| (d + b.0 as u64, m + b.1 as u64));
        // Judged once a window's worth of release points is in (no verdict on a few ticks).
        let full = d as f64 * p >= window * (BUCKETS - 1) as f64 / BUCKETS as f64;
        let sustained = (full && m as f64 > fraction * d as f64).then(|| Overrun::Sustained(m as f64 / d as f64));
        stall.or(sustained)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(m: &mut OverrunMonitor, times: impl Iterator<Item = (f64, f64)>) -> Option<Overrun> {
        times.filter_map(|(s, l)| m.check(s, l, 0.5, 0.2, 0.02)).next()
    }

    #[test]
    fn a_steady_loop_and_a_short_stall_pass() {
        let mut m = OverrunMonitor::new(1e-4);
        assert_eq!(run(&mut m, (0..20_000).map(|k| (k as f64 * 1e-4, 0.0))), None);
        // A 13 ms stall, then caught up (late ticks, every one a miss).
        let mut m = OverrunMonitor::new(1e-4);
        let stall = (0..20_000).map(|k| {
            let s = k as f64 * 1e-4;
            (s, if (5000..5130).contains(&k) { 0.013 - (k - 5000) as f64 * 1e-4 } else { 0.0 })
        });
        assert_eq!(run(&mut m, stall), None);
    }

    #[test]
    fn a_long_stall_and_a_heavy_scene_trip() {
        let mut m = OverrunMonitor::new(1e-4);
        let times = (0..1000).map(|k| k as f64 * 1e-4).chain((0..1000).map(|k| 0.125 + k as f64 * 1e-4));
        assert!(matches!(run(&mut m, times.map(|t| (t, 0.0))), Some(Overrun::Stall(s)) if (s - 0.025).abs() < 1e-9));
        // 600 Hz instead of 10 kHz, release points skipped: 94 % missed.
        let mut m = OverrunMonitor::new(1e-4);
        let r = run(&mut m, (0..1000).map(|k| (k as f64 * 16e-4, 0.0)));
        assert!(matches!(r, Some(Overrun::Sustained(f)) if f > 0.9), "{r:?}");
    }
}
