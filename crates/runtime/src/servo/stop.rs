//! The operator's stop: a flag any thread may set, that the loop and the start-up procedures
//! read every tick.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// An operator's stop for a running session (Ctrl-C, SIGTERM, SIGHUP, a button): `request`
/// it from any thread; the loop ramps the force on the hand to zero in 5 ms, holds gravity
/// compensation for `safety.stop_hold`, ramps it out over `safety.stop_ramp`, disables the
/// device and finishes the recording; the summary says `interrupted`.
#[derive(Clone, Debug, Default)]
pub struct Stop(Arc<AtomicBool>);

impl Stop {
    pub fn new() -> Stop {
        Stop::default()
    }

    pub fn request(&self) {
        self.0.store(true, Ordering::Release);
    }

    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }

    /// The flag itself, for the loop (`Servo::with_stop`).
    pub fn flag(&self) -> Arc<AtomicBool> {
        self.0.clone()
    }
}
