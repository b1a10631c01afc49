//! Ownership of the commands: one client commands at a time, under a lease. The first command
//! takes a free lease; the lease lapses `timeout` after its holder's last command; another
//! client's commands are refused until then, unless it takes over explicitly. Readers need no
//! lease.

use std::time::{Duration, Instant};

/// The default lapse (s).
pub const LEASE_TIMEOUT: f64 = 0.5;

#[derive(Debug)]
pub struct Lease {
    holder: Option<(String, Instant)>,
    timeout: Duration,
    /// How many times the lease went to another sender.
    pub changes: u64,
}

impl Lease {
    pub fn new(timeout: f64) -> Lease {
        Lease { holder: None, timeout: Duration::from_secs_f64(timeout), changes: 0 }
    }

    /// The holder now, if its lease has not lapsed.
    pub fn holder(&self, now: Instant) -> Option<&str> {
        self.holder.as_ref().filter(|(_, t)| now.duration_since(*t) <= self.timeout).map(|(h, _)| h.as_str())
    }

    /// Whether `sender` may command at `now` (it holds the lease, or the lease is free), or the
    /// holder's name. Nothing is taken: a command takes the lease only once it is applied
    /// (`command`), so that a refused one (undecodable, NaN, out of reach) is no bid for it.
    pub fn permits(&self, sender: &str, now: Instant) -> Result<(), String> {
        match self.holder(now) {
            Some(h) if h != sender => Err(h.to_string()),
            _ => Ok(()),
        }
    }

    /// A command from `sender` at `now`, applied: the lease taken or renewed; or refused with
    /// the holder's name.
    pub fn command(&mut self, sender: &str, now: Instant) -> Result<(), String> {
        self.permits(sender, now)?;
        self.grant(sender, now);
        Ok(())
    }

    /// `sender` takes the lease over, whoever held it.
    pub fn take(&mut self, sender: &str, now: Instant) {
        self.grant(sender, now);
    }

    fn grant(&mut self, sender: &str, now: Instant) {
        if self.holder.as_ref().map(|(h, _)| h.as_str()) != Some(sender) {
            self.changes += 1;
        }
        self.holder = Some((sender.to_string(), now));
    }

    /// Seconds until the lease lapses (None: free).
    pub fn remaining(&self, now: Instant) -> Option<f64> {
        self.holder(now)?;
        self.holder.as_ref().map(|(_, t)| (self.timeout.as_secs_f64() - now.duration_since(*t).as_secs_f64()).max(0.0))
    }
}
