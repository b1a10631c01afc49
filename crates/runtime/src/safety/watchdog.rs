//! The watchdog on the external force: an update not renewed within the timeout ramps the
//! external force to zero, and it comes back up over the ramp, not in one step, when updates
//! resume. Each episode is a fault of its own (recorded, not latched). A teleoperation link may
//! ask for a tighter timeout and ramp of its own.

use super::config::SafetyConfig;
use super::faults::{Fault, FaultKind, Faults};

#[derive(Clone, Debug)]
pub struct Watchdog {
    /// The last update's sequence number and when it arrived (session s).
    last_seq: Option<(u64, f64)>,
    /// A teleoperation link's own watchdog (timeout, ramp; s) for this tick's external force.
    pub link: Option<[f64; 2]>,
    /// The scale and when it was last set.
    scale: f64,
    time: f64,
    /// In an episode: the external force has been quiet past the timeout.
    tripped: bool,
}

impl Default for Watchdog {
    fn default() -> Watchdog {
        Watchdog { last_seq: None, link: None, scale: 1.0, time: 0.0, tripped: false }
    }
}

impl Watchdog {
    /// Forget the last update: the force starts afresh.
    pub fn rearm(&mut self) {
        self.last_seq = None;
        self.scale = 1.0;
        self.tripped = false;
    }

    /// The timeout and ramp for the external force now (s): the link's, each where it is
    /// tighter than the session's (a value that is not a positive number is ignored).
    fn times(&self, cfg: &SafetyConfig) -> (f64, f64) {
        let (t, r) = (cfg.watchdog_timeout, cfg.watchdog_ramp);
        let tighter = |own: f64, link: f64| if link > 0.0 && link < own { link } else { own };
        match self.link {
            Some([lt, lr]) => (tighter(t, lt), tighter(r, lr)),
            None => (t, r),
        }
    }

    /// The external force's scale at `time` for the update numbered `seq`.
    pub fn scale(&mut self, cfg: &SafetyConfig, faults: &mut Faults, time: f64, seq: u64) -> f64 {
        match self.last_seq {
            Some((s, _)) if s == seq => {}
            _ => self.last_seq = Some((seq, time)),
        }
        let (_, since) = self.last_seq.unwrap_or((seq, time));
        let quiet = time - since;
        let (timeout, ramp) = self.times(cfg);
        let mut target = 1.0;
        if quiet > timeout {
            // Each episode is a fault of its own: the first tick past the timeout records it.
            if !self.tripped {
                self.tripped = true;
                faults.record(Fault { kind: FaultKind::Watchdog, time, motor: None, value: quiet });
            }
            target = (1.0 - (quiet - timeout) / ramp.max(1e-9)).clamp(0.0, 1.0);
        }
        if quiet <= timeout {
            self.tripped = false;
        }
        let rise = (time - self.time).max(0.0) / ramp.max(1e-9);
        self.scale = target.min(self.scale + rise);
        self.time = time;
        self.scale
    }
}
