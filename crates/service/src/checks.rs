//! What a received command must pass before it reaches the live session: a sender the service
//! can name (for the lease and the order of its messages), a frame it knows, and a stamp not
//! older than the newest already applied from the same sender on the same key. Clocks are
//! never compared across senders.

use std::collections::HashMap;

use crate::msgs::Time;

/// The sender a client names in its messages' attachment: `sender=ID`, ID of 1 to 64 letters,
/// digits and `_.:-`. Anything else (no attachment, or another's, such as a ROS 2 bridge's) is
/// the sender `anonymous`: all such senders share one lease and one order.
pub fn sender(attachment: Option<&[u8]>) -> String {
    let parsed = attachment
        .and_then(|a| std::str::from_utf8(a).ok())
        .and_then(|s| s.strip_prefix("sender="))
        .filter(|id| !id.is_empty() && id.len() <= 64 && id.chars().all(|c| c.is_ascii_alphanumeric() || "_.:-".contains(c)));
    parsed.map_or_else(|| ANONYMOUS.to_string(), str::to_string)
}

pub const ANONYMOUS: &str = "anonymous";

/// The frames a command may be given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame {
    World,
    Device,
}

pub fn frame(frame_id: &str) -> Option<Frame> {
    match frame_id {
        "world" => Some(Frame::World),
        "device" => Some(Frame::Device),
        _ => None,
    }
}

/// The newest stamp applied per (sender, key). Bounded: past `MAX_SENDERS` entries the oldest
/// senders are forgotten (a flood of invented names cannot grow it without end).
#[derive(Debug, Default)]
pub struct Order {
    newest: HashMap<(String, &'static str), (Time, u64)>,
    counter: u64,
}

pub const MAX_SENDERS: usize = 1024;

impl Order {
    /// How many (sender, key) entries it keeps (at most `MAX_SENDERS`).
    pub fn entries(&self) -> usize {
        self.newest.len()
    }

    /// Whether a message stamped `stamp` from `sender` on `key` is in order (not older than
    /// the newest applied). It is not recorded: `applied` does that once the command went in.
    pub fn in_order(&self, sender: &str, key: &'static str, stamp: Time) -> bool {
        self.newest.get(&(sender.to_string(), key)).is_none_or(|(t, _)| (stamp.sec, stamp.nanosec) >= (t.sec, t.nanosec))
    }

    /// Forget a sender's stamps: its order holds only while it holds the lease, so that a
    /// stamp from a wrong clock (far in the future) cannot lock its later commands out for
    /// longer than the lease lasts.
    pub fn forget(&mut self, sender: &str) {
        self.newest.retain(|(s, _), _| s != sender);
    }

    pub fn applied(&mut self, sender: &str, key: &'static str, stamp: Time) {
        self.counter += 1;
        if self.newest.len() >= MAX_SENDERS && !self.newest.contains_key(&(sender.to_string(), key)) {
            if let Some(oldest) = self.newest.iter().min_by_key(|(_, (_, n))| *n).map(|(k, _)| k.clone()) {
                self.newest.remove(&oldest);
            }
        }
        self.newest.insert((sender.to_string(), key), (stamp, self.counter));
    }
}
