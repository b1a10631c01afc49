//! Time for the loop and the twin: CLOCK_MONOTONIC in real time (the clock that
//! `clock_nanosleep` schedules on), or a simulated clock that the stepped runner advances tick
//! by tick (deterministic runs).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// CLOCK_MONOTONIC in nanoseconds.
#[inline]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid pointer to a timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Seconds since the start of a session.
#[derive(Clone, Debug)]
pub enum Clock {
    /// CLOCK_MONOTONIC, counted from `start` (ns; `restart` moves it for every holder).
    Monotonic { start: Arc<AtomicU64> },
    /// Nanoseconds set by the stepped runner.
    Simulated(Arc<AtomicU64>),
}

impl Clock {
    pub fn monotonic() -> Clock {
        Clock::Monotonic { start: Arc::new(AtomicU64::new(monotonic_ns())) }
    }

    pub fn simulated() -> Clock {
        Clock::Simulated(Arc::new(AtomicU64::new(0)))
    }

    #[inline]
    pub fn now(&self) -> f64 {
        match self {
            Clock::Monotonic { start } => monotonic_ns().saturating_sub(start.load(Ordering::Relaxed)) as f64 * 1e-9,
            Clock::Simulated(ns) => ns.load(Ordering::Acquire) as f64 * 1e-9,
        }
    }

    /// Set a simulated clock (no effect on the monotonic one).
    #[inline]
    pub fn set_ns(&self, ns: u64) {
        if let Clock::Simulated(c) = self {
            c.store(ns, Ordering::Release);
        }
    }

    pub fn start_ns(&self) -> u64 {
        match self {
            Clock::Monotonic { start } => start.load(Ordering::Relaxed),
            Clock::Simulated(_) => 0,
        }
    }

    /// Start the clock again at zero, for every holder: a session begins after its device's
    /// start-up (homing) on a clock of its own.
    pub fn restart(&self) {
        match self {
            Clock::Monotonic { start } => start.store(monotonic_ns(), Ordering::Relaxed),
            Clock::Simulated(ns) => ns.store(0, Ordering::Release),
        }
    }

    pub fn is_simulated(&self) -> bool {
        matches!(self, Clock::Simulated(_))
    }
}
