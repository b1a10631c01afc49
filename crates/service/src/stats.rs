//! What the service counts: messages sent per key, commands received per key, commands refused
//! by cause, lease changes. Refused commands are dropped, never rendered; each is counted once,
//! under the first check it failed.

use std::collections::BTreeMap;

use rcube_runtime::live::Cause;
use rcube_runtime::Histogram;
use serde_json::{json, Value};

/// Why the service dropped a command, beyond the live session's own causes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DropCause {
    /// The payload does not decode as the key's type (bad CDR, trailing bytes, bad UTF-8).
    Malformed,
    /// A frame_id other than "world" or "device", or a state_command not in the list.
    WrongType,
    /// Older than the newest applied from the same sender on the same key.
    OutOfOrder,
    /// From a client that does not hold the lease.
    NotOwner,
    /// On a plain key, where the service takes commands only from authenticated senders.
    Unauthenticated,
    /// Refused by the live session (non-finite, absurd, out of reach, bad scene, refused).
    Session(Cause),
}

impl DropCause {
    pub fn name(self) -> &'static str {
        match self {
            DropCause::Malformed => "malformed",
            DropCause::WrongType => "wrong_type",
            DropCause::OutOfOrder => "out_of_order",
            DropCause::NotOwner => "not_owner",
            DropCause::Unauthenticated => "unauthenticated",
            DropCause::Session(c) => c.name(),
        }
    }

    /// Every cause, in the order the summary lists them.
    pub fn all() -> Vec<DropCause> {
        let mut v = vec![
            DropCause::Malformed,
            DropCause::WrongType,
            DropCause::OutOfOrder,
            DropCause::NotOwner,
            DropCause::Unauthenticated,
        ];
        v.extend(Cause::ALL.map(DropCause::Session));
        v
    }
}

#[derive(Debug, Default)]
pub struct Stats {
    pub sent: BTreeMap<&'static str, u64>,
    pub received: BTreeMap<&'static str, u64>,
    pub applied: BTreeMap<&'static str, u64>,
    pub dropped: BTreeMap<DropCause, u64>,
    /// servo_cf: from the put's stamp to the first tick that wrote its torque (same host).
    pub command_latency: Histogram,
    pub publish_errors: u64,
    /// Periods of the publishing thread that panicked (and were skipped).
    pub publish_panics: u64,
}

impl Stats {
    pub fn to_json(&self, lease_changes: u64, holder: Option<&str>) -> Value {
        let dropped: serde_json::Map<String, Value> = DropCause::all()
            .into_iter()
            .map(|d| (d.name().to_string(), json!(self.dropped.get(&d).copied().unwrap_or(0))))
            .collect();
        let lat = &self.command_latency;
        json!({
            "messages_sent": self.sent.values().sum::<u64>(),
            "sent": self.sent,
            "commands_received": self.received.values().sum::<u64>(),
            "received": self.received,
            "commands_applied": self.applied.values().sum::<u64>(),
            "commands_rejected": self.dropped.values().sum::<u64>(),
            "rejected": dropped,
            "lease_changes": lease_changes,
            "lease_holder": holder,
            "publish_errors": self.publish_errors,
            "publish_panics": self.publish_panics,
            "command_latency_ms": if lat.count() == 0 { Value::Null } else { json!({
                "count": lat.count(),
                "p50": lat.quantile(0.5) * 1e3,
                "p99": lat.quantile(0.99) * 1e3,
                "max": lat.max() * 1e3,
            })},
        })
    }
}
