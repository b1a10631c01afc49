//! A link with a network's faults, reproducible from a seed: each message is lost with
//! probability `loss`, else delivered `delay` plus a uniform draw in [0, `jitter`] after it was
//! sent. Without `reorder`, a message is never delivered before one sent earlier (it waits for
//! it, as a TCP-like stream or an in-order transport would); with it, jitter may swap them, as
//! datagrams do. The same link runs in the lockstep harness and in the slave's process.

use std::collections::VecDeque;

/// The impairment of a link (s, probability).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Impairment {
    pub delay: f64,
    pub jitter: f64,
    pub loss: f64,
    pub reorder: bool,
    pub seed: u64,
}

impl Impairment {
    /// Checks that each figure is a finite number in its range; names the one that is not.
    pub fn check(&self) -> Result<(), String> {
        for (name, v, hi) in [("delay", self.delay, 10.0), ("jitter", self.jitter, 10.0), ("loss", self.loss, 1.0)] {
            if !v.is_finite() || v < 0.0 || v > hi {
                return Err(format!("link {name} {v}: must be a number from 0 to {hi}"));
            }
        }
        if self.loss >= 1.0 {
            return Err(format!("link loss {}: every message would be lost", self.loss));
        }
        Ok(())
    }

    /// The longest a delivered message spends in the link (s).
    pub fn worst_delay(&self) -> f64 {
        self.delay + self.jitter
    }
}

/// The messages in flight, with their delivery times.
#[derive(Clone, Debug)]
pub struct Link<T> {
    imp: Impairment,
    rng: u64,
    queue: VecDeque<(f64, u64, T)>,
    last_due: f64,
    order: u64,
    pub sent: u64,
    pub lost: u64,
    pub delivered: u64,
}

impl<T> Link<T> {
    pub fn new(imp: Impairment) -> Link<T> {
        Link {
            imp,
            rng: imp.seed ^ 0x9E37_79B9_7F4A_7C15,
            queue: VecDeque::new(),
            last_due: f64::NEG_INFINITY,
            order: 0,
            sent: 0,
            lost: 0,
            delivered: 0,
        }
    }

    pub fn impairment(&self) -> &Impairment {
        &self.imp
    }

    /// A uniform draw in [0, 1) (splitmix64).
    fn uniform(&mut self) -> f64 {
        self.rng = self.rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Send `msg` at time `now` (s). Returns when it will be delivered, or None if it is lost.
    pub fn send(&mut self, now: f64, msg: T) -> Option<f64> {
        self.sent += 1;
        // (Both draws are made for every message, so that a loss does not shift the jitter of
        // those after it: two runs differing in `loss` alone see the same delays.)
        let lose = self.uniform() < self.imp.loss;
        let mut due = now + self.imp.delay + self.imp.jitter * self.uniform();
        if lose {
            self.lost += 1;
            return None;
        }
        if !self.imp.reorder {
            due = due.max(self.last_due);
        }
        self.last_due = self.last_due.max(due);
        self.order += 1;
        // Kept sorted by delivery time, then by the order sent.
        let at = self.queue.partition_point(|(d, o, _)| (*d, *o) <= (due, self.order));
        self.queue.insert(at, (due, self.order, msg));
        Some(due)
    }

    /// The next message due by `now`, if any (call until None).
    pub fn recv(&mut self, now: f64) -> Option<T> {
        match self.queue.front() {
            Some((due, _, _)) if *due <= now => {
                self.delivered += 1;
                self.queue.pop_front().map(|(_, _, m)| m)
            }
            _ => None,
        }
    }

    /// When the next message is due (None: nothing in flight).
    pub fn next_due(&self) -> Option<f64> {
        self.queue.front().map(|(d, _, _)| *d)
    }
}
