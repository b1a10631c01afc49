//! A teleoperation link on the service (`serve --teleop`): the master's port of
//! `rcube_runtime::teleop` at the link's rate, on Zenoh. A thread samples the device's latest
//! state, runs the port and publishes `teleop/master`; the slave's `teleop/slave` samples come
//! in on Zenoh's callback, under the lease, and are checked by the port (malformed, stale, out
//! of order: counted, never rendered). The force reaches the loop as an external force with
//! the link's own watchdog, so that a silent slave's force leaves the hand within
//! `timeout + ramp` even if this thread stops.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use rcube_runtime::live::LiveSession;
use rcube_runtime::telemetry::Histogram;
use rcube_runtime::teleop::{MasterPort, Refused, TeleopConfig};
use serde_json::{json, Value};
use zenoh::pubsub::Publisher;
use zenoh::Wait;

use crate::msgs::{self, TeleopMaster, TeleopSlave};

/// What the link counts.
/// Why a slave's sample was not taken: it did not decode, or the port refused it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleDrop {
    Undecodable,
    Refused(Refused),
}

pub struct LinkState {
    pub port: MasterPort,
    /// The slave's samples: one-way latency (its stamp to their arrival here, one host clock).
    pub latency: Histogram,
    pub received: u64,
    /// Refused by the live session (the device's own checks) after the port took them.
    pub refused: u64,
    pub sent: u64,
    /// The force commands the port gave the loop.
    pub forces: u64,
}

pub struct Teleop {
    pub cfg: TeleopConfig,
    pub state: Mutex<LinkState>,
    publisher: Publisher<'static>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// CLOCK_REALTIME now (s).
pub fn realtime() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

impl Teleop {
    pub fn new(cfg: TeleopConfig, publisher: Publisher<'static>) -> Teleop {
        Teleop {
            cfg,
            state: Mutex::new(LinkState {
                port: MasterPort::new(cfg),
                latency: Histogram::new(),
                received: 0,
                refused: 0,
                sent: 0,
                forces: 0,
            }),
            publisher,
        }
    }

    /// A slave sample's payload, its sender already holding the lease.
    /// Take a slave's sample; a refusal says why, as the service counts it.
    pub fn receive(&self, bytes: &[u8]) -> Result<(), SampleDrop> {
        let now = realtime();
        let mut st = lock(&self.state);
        st.received += 1;
        match msgs::decode::<TeleopSlave>(bytes, "rcube_msgs/msg/TeleopSlave") {
            Ok(m) => {
                let s = m.sample();
                st.port.receive(s, now).map_err(SampleDrop::Refused)?;
                st.latency.add((now - s.stamp).max(0.0));
                Ok(())
            }
            Err(_) => {
                st.port.malformed();
                Err(SampleDrop::Undecodable)
            }
        }
    }

    /// The link's thread: sample, run the port, command the loop, publish; at the link's rate
    /// until `halt` or the session's end.
    pub fn run(&self, live: &Arc<LiveSession>, halt: &AtomicBool) {
        let period = Duration::from_secs_f64(1.0 / self.cfg.rate_hz);
        let mut next = Instant::now();
        while !halt.load(Ordering::Acquire) && !live.finished() {
            next += period;
            let st = live.state();
            let now = realtime();
            let (force, sample) = {
                let mut s = lock(&self.state);
                let r = &st.rec;
                s.port.step(now, r.pos_w, r.vel_w, r.force_w, r.buttons)
            };
            if let Some((f, seq)) = force {
                let ok = live.set_link_force(f, seq, self.cfg.watchdog()).is_ok();
                let mut s = lock(&self.state);
                s.forces += 1;
                if !ok {
                    s.refused += 1;
                }
            }
            let _ = self.publisher.put(msgs::encode(&TeleopMaster::of(&sample))).wait();
            lock(&self.state).sent += 1;
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else if now - next > 10 * period {
                // Fallen far behind (a stalled host): start afresh rather than burst.
                next = now;
            }
        }
    }

    /// The link's figures, for `stats` and the service's summary.
    pub fn to_json(&self) -> Value {
        let s = lock(&self.state);
        let p = &s.port;
        let q = |x: f64| if s.latency.count() > 0 { json!(x * 1e3) } else { Value::Null };
        json!({
            "stabiliser": self.cfg.stabiliser.name(),
            "rate_hz": self.cfg.rate_hz,
            "timeout_s": self.cfg.timeout,
            "ramp_s": self.cfg.ramp,
            "sent": s.sent,
            "received": s.received,
            "taken": p.taken(),
            "dropped": {"malformed": p.drops.malformed, "stale": p.drops.stale, "out_of_order": p.drops.out_of_order},
            "refused": s.refused,
            "links_restarted": p.streams,
            "latency_ms": {"p50": q(s.latency.quantile(0.5)), "p99": q(s.latency.quantile(0.99)), "max": q(s.latency.max())},
            "energy_in_j": p.port.e_in,
            "energy_out_j": p.port.e_out,
            "dissipated_j": p.port.dissipated,
            "min_observed_j": p.min_observed,
        })
    }
}
