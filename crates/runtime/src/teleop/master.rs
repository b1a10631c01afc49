//! The master's port of a teleoperation link, run at the link's rate on the device's latest
//! state. It takes the slave's samples (checked: a malformed, stale or out-of-order one is
//! counted and dropped, never rendered), turns the latest into the force on the hand through
//! the stabiliser, and says what to send the slave. The force goes to the loop as an external
//! force with the link's own watchdog (`TeleopConfig::watchdog`): should the slave fall
//! silent, the loop ramps it out within `timeout + ramp` whether or not this port still runs.

use super::tdpa::{dot, Port};
use super::{wave, Stabiliser};

/// The link's settings on the master's side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TeleopConfig {
    pub stabiliser: Stabiliser,
    /// The rate the master samples and sends at (Hz).
    pub rate_hz: f64,
    /// The wave impedance (N·s/m).
    pub wave_b: f64,
    /// The most damping the master's passivity controller adds (N·s/m): well within what a
    /// damper sampled at the link's rate renders on the handle's mass (B T / m < 2).
    pub alpha_max: f64,
    /// The energy (J) either passivity controller lets the link run short before it acts
    /// (`tdpa::Port`'s reserve).
    pub reserve: f64,
    /// A slave sample older than this (s) is stale: dropped, and the loop's watchdog ramps the
    /// force out over `ramp` once nothing fresh has come for as long. Must exceed the link's
    /// delay (`for_delay`).
    pub timeout: f64,
    pub ramp: f64,
    /// A force from the slave above this (N) is not a request the device could meet: dropped.
    pub max_force: f64,
}

/// The watchdog's timeout beyond the link's worst delay, and its ramp (s): together within the
/// 50 ms from the slave's last message to no force on the hand, on a link without delay. The
/// timeout leaves a slave on a loaded host 30 ms to answer (a Python slave sharing two cores with
/// the servo misses 20 ms now and then).
pub const TIMEOUT_MARGIN: f64 = 0.03;
pub const RAMP: f64 = 0.015;
/// The passivity controllers' reserve (J): above what the link generates by being sampled. At
/// the link's 1 kHz, a push on a stiff contact with no delay at all leaves up to 4 mJ observed
/// short (a sample's delay each way is a small active element); a controller acting on that
/// alone chatters on the velocity's noise.
pub const RESERVE: f64 = 0.005;
/// The fastest the link's ends move (m/s), for the most energy a sample may add: the safety
/// layer's 2 m/s handle speed at a workspace scale up to 5.
pub const MAX_LINK_SPEED: f64 = 10.0;

impl Default for TeleopConfig {
    fn default() -> Self {
        TeleopConfig {
            stabiliser: Stabiliser::Tdpa,
            rate_hz: 1000.0,
            wave_b: 10.0,
            alpha_max: 150.0,
            reserve: RESERVE,
            timeout: TIMEOUT_MARGIN,
            ramp: RAMP,
            max_force: 40.0,
        }
    }
}

impl TeleopConfig {
    /// The staleness threshold for a link whose messages take up to `worst_delay` (s).
    pub fn for_delay(self, worst_delay: f64) -> TeleopConfig {
        TeleopConfig { timeout: worst_delay + TIMEOUT_MARGIN, ..self }
    }

    pub fn check(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("teleoperation {name} {v}: must be a positive number"))
            }
        };
        pos("rate_hz", self.rate_hz)?;
        pos("wave_b", self.wave_b)?;
        pos("alpha_max", self.alpha_max)?;
        if !(self.reserve.is_finite() && self.reserve >= 0.0) {
            return Err(format!("teleoperation reserve {}: must be a number ≥ 0", self.reserve));
        }
        pos("timeout", self.timeout)?;
        pos("ramp", self.ramp)?;
        pos("max_force", self.max_force)
    }

    /// The loop's watchdog for the link's force (timeout, ramp; s).
    pub fn watchdog(&self) -> [f64; 2] {
        [self.timeout, self.ramp]
    }
}

/// What the master sends (W, host clock).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MasterSample {
    pub seq: u64,
    /// When it was taken (s).
    pub stamp: f64,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    /// The force on the hand as the loop applied it last (N).
    pub force: [f64; 3],
    pub buttons: u32,
    pub stabiliser: u32,
    /// The master port's energies (J) and the observed energy (E_in,slave − E_out,master).
    pub energy_in: f64,
    pub energy_out: f64,
    pub dissipated: f64,
    pub observed: f64,
    /// The forward wave (wave variables only).
    pub wave: [f64; 3],
}

/// What the slave sends back.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SlaveSample {
    pub seq: u64,
    pub stamp: f64,
    /// The force to put on the hand (W, N, in the master's units: the coupling's force times
    /// the scale), or under wave variables the backward wave in `wave`.
    pub force: [f64; 3],
    pub wave: [f64; 3],
    /// The slave port's energies (J) and the observed energy (E_in,master − E_out,slave).
    pub energy_in: f64,
    pub energy_out: f64,
    pub dissipated: f64,
    pub observed: f64,
    /// The probe's contact force with its world (N, the slave's frame).
    pub contact: [f64; 3],
    /// Whether the slave is clutched (holding while the master moves).
    pub clutched: bool,
}

/// Slave samples dropped, by cause.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Drops {
    /// Not decodable, or a value that is not finite or is absurd.
    pub malformed: u64,
    /// Older than the timeout, or stamped in the future.
    pub stale: u64,
    /// Not newer than one already taken.
    pub out_of_order: u64,
}

impl Drops {
    pub fn total(&self) -> u64 {
        self.malformed + self.stale + self.out_of_order
    }
}

/// A stamp this far (s) ahead of the receiver's clock is not believed (one host, one clock).
pub const FUTURE_SLACK: f64 = 0.005;

/// Why the master's port refused a slave's sample (each is counted in `Drops`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refused {
    /// A value that is not finite, a negative energy, or an absurd force or wave.
    Malformed,
    /// Older than the link's timeout, or from the future.
    Stale,
    /// Not newer than the last sample taken (a replay within the timeout).
    OutOfOrder,
}

impl Refused {
    pub fn name(self) -> &'static str {
        match self {
            Refused::Malformed => "malformed",
            Refused::Stale => "stale",
            Refused::OutOfOrder => "out_of_order",
        }
    }
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

pub struct MasterPort {
    pub cfg: TeleopConfig,
    pub port: Port,
    last: Option<SlaveSample>,
    /// When the latest sample was taken in (receiver's clock), and how many have been.
    arrived: f64,
    taken: u64,
    pub drops: Drops,
    seq: u64,
    prev: Option<f64>,
    prev_x: Option<[f64; 3]>,
    /// The least observed energy so far (J).
    pub min_observed: f64,
    /// Links begun again after a silence (a slave restarted).
    pub streams: u64,
}

impl MasterPort {
    pub fn new(cfg: TeleopConfig) -> MasterPort {
        MasterPort {
            cfg,
            port: Port::default(),
            last: None,
            arrived: f64::NEG_INFINITY,
            taken: 0,
            drops: Drops::default(),
            seq: 0,
            prev: None,
            prev_x: None,
            min_observed: 0.0,
            streams: 0,
        }
    }

    /// Count a sample that could not be decoded.
    pub fn malformed(&mut self) {
        self.drops.malformed += 1;
    }

    /// Take a slave sample received at `now` (s): refused, and counted, when it is malformed,
    /// stale or out of order.
    pub fn receive(&mut self, s: SlaveSample, now: f64) -> Result<(), Refused> {
        let scalars = [s.energy_in, s.energy_out, s.dissipated, s.observed, s.stamp];
        let mut values = s.force.iter().chain(&s.wave).chain(&s.contact).chain(&scalars);
        if values.any(|x| !x.is_finite()) || s.energy_in < 0.0 || s.energy_out < 0.0 {
            self.drops.malformed += 1;
            return Err(Refused::Malformed);
        }
        let absurd = self.cfg.max_force;
        if dot(s.force, s.force).sqrt() > absurd || dot(s.wave, s.wave).sqrt() > absurd / self.cfg.wave_b.sqrt() {
            self.drops.malformed += 1;
            return Err(Refused::Malformed);
        }
        if now - s.stamp > self.cfg.timeout || s.stamp - now > FUTURE_SLACK {
            self.drops.stale += 1;
            return Err(Refused::Stale);
        }
        let quiet = now - self.arrived > self.cfg.timeout;
        if self.last.is_some_and(|l| s.seq <= l.seq || s.stamp < l.stamp) {
            if !quiet {
                self.drops.out_of_order += 1;
                return Err(Refused::OutOfOrder);
            }
            // The link was silent past its timeout: a slave started again (its sequence and its
            // energies from zero) is a new link, not a replay. (What the old one left in the
            // port's accounts would otherwise block the new one's force for good.)
            self.port = Port::default();
            self.streams += 1;
        }
        // The energies are running sums: never lower than the last sample's (of this stream),
        // and each sample adds at most what the link can carry in the time since it (force limit
        // × speed × time). A sum that leaps would hand the passivity controller credit it never
        // earned.
        // (A stream begun again counts from zero; one that goes on after a silence, from its last.)
        let (e_in, e_out, since) = match self.last.filter(|l| s.seq > l.seq && s.stamp >= l.stamp) {
            Some(l) => (l.energy_in, l.energy_out, s.stamp - l.stamp),
            None => (0.0, 0.0, self.cfg.timeout),
        };
        let most = self.cfg.max_force * MAX_LINK_SPEED * since.max(0.0) + 1e-9;
        if s.energy_in < e_in || s.energy_out < e_out || s.energy_in - e_in > most || s.energy_out - e_out > most {
            self.drops.malformed += 1;
            return Err(Refused::Malformed);
        }
        self.last = Some(s);
        self.arrived = now;
        self.taken += 1;
        Ok(())
    }

    /// The latest slave sample taken.
    pub fn last(&self) -> Option<&SlaveSample> {
        self.last.as_ref()
    }

    /// Samples taken.
    pub fn taken(&self) -> u64 {
        self.taken
    }

    /// One sample of the master at `now`: the handle at `x` moving at `v` (W), the force the
    /// loop applied last `applied` and the buttons. Returns the force for the loop with the
    /// link's sequence number (None: nothing fresh from the slave, so the loop's watchdog takes
    /// the last force out), and the sample to send.
    pub fn step(
        &mut self,
        now: f64,
        x: [f64; 3],
        v: [f64; 3],
        applied: [f64; 3],
        buttons: u32,
    ) -> (Option<([f64; 3], u64)>, MasterSample) {
        let dt = match self.prev {
            Some(p) => (now - p).clamp(0.0, 10.0 / self.cfg.rate_hz),
            None => 0.0,
        };
        self.prev = Some(now);
        // The energy the last sample exchanged, as it was: the force the loop applied over the
        // handle's displacement (from the hand into the link: −F·Δx).
        if let Some(p) = self.prev_x {
            let dx = std::array::from_fn(|i| x[i] - p[i]);
            self.port.observe(-dot(applied, dx));
        }
        self.prev_x = Some(x);
        let fresh = self.last.filter(|_| now - self.arrived <= self.cfg.timeout);
        let mut u = [0.0; 3];
        let force = fresh.map(|s| {
            let f = match self.cfg.stabiliser {
                Stabiliser::Tdpa | Stabiliser::None => {
                    let control = self.cfg.stabiliser == Stabiliser::Tdpa;
                    self.port.master(s.force, v, dt, s.energy_in, self.cfg.alpha_max, self.cfg.reserve, control)
                }
                Stabiliser::Wave => {
                    let (f_link, fwd) = wave::master(v, s.wave, self.cfg.wave_b);
                    u = fwd;
                    f_link.map(|x| -x)
                }
            };
            (f, self.taken)
        });
        let remote = self.last.map_or(0.0, |s| s.energy_in);
        let observed = self.port.observed(remote);
        self.min_observed = self.min_observed.min(observed);
        self.seq += 1;
        let sample = MasterSample {
            seq: self.seq,
            stamp: now,
            position: x,
            velocity: v,
            force: applied,
            buttons,
            stabiliser: self.cfg.stabiliser.code(),
            energy_in: self.port.e_in,
            energy_out: self.port.e_out,
            dissipated: self.port.dissipated,
            observed,
            wave: u,
        };
        (force, sample)
    }
}
