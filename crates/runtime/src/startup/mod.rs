//! What a device goes through before a session: homing (`homing`: finding where the
//! incremental encoders' zero is) and the self-test (`selftest`: each motor against its
//! encoder and halls, the potentiometers, gravity compensation). Each is a short loop of its
//! own at 1 kHz on the device, at low torque and with limits of its own: a speed past
//! `max_speed`, a reading that is not finite or a device fault ends it at zero torque with the
//! device disabled, and so does every failed check. They run on the session's clock, which
//! the session then restarts for its own loop.

pub mod homing;
pub mod selftest;

use std::fmt;

use crate::clock::{monotonic_ns, Clock};
use crate::device::{zero_and_disable, HapticDevice, JointReading};
use crate::velocity::{Estimator, VelocityConfig};

pub use homing::{home, HomingConfig, HomingReport};
pub use selftest::{selftest, Check, SelftestConfig, SelftestReport};

/// Which start-up procedure `run_on_backend` runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Which {
    Home(HomingConfig),
    Selftest(SelftestConfig),
}

/// Run homing or the self-test on the backend a session configuration names (real time or
/// stepped, as it says), for `rcube home` and `rcube selftest`. The result as JSON; on the
/// twin, with what the twin knows and the host does not (its encoders' true offset, so the
/// homing's error in counts).
pub fn run_on_backend(
    dev: std::sync::Arc<rcube_model::Device>,
    cfg: &crate::SessionConfig,
    which: Which,
    stop: &crate::session::Stop,
) -> Result<serde_json::Value, crate::RuntimeError> {
    use serde_json::{json, Value};
    let crate::Backend::Twin(tc) = &cfg.backend else {
        return Err(rcube_model::SettingError::new(
            "backend",
            "{\"playback\": ...}",
            "homing and the self-test run on a device that drives motors: a playback does not",
        )
        .into());
    };
    crate::session::plan(&dev, cfg)?;
    match &which {
        Which::Home(h) => h.check().map_err(|e| e.at("homing"))?,
        Which::Selftest(s) => s.check().map_err(|e| e.at("selftest"))?,
    }
    let clock = if cfg.realtime.is_some() { Clock::monotonic() } else { Clock::simulated() };
    let mut twin = crate::Twin::new(dev.clone(), (**tc).clone(), clock.clone());
    let at = At { clock: clock.clone(), stop: stop.clone() };
    let truth = twin.encoder_offset();
    let known = twin.homed();
    let mut out = match which {
        Which::Home(h) => {
            if known {
                json!({"homed": true, "homing": Value::Null, "note": "the encoders' zero is known: nothing to home"})
            } else {
                let r = home(&mut twin, &dev, &at, &h)?;
                let error: Vec<i64> = (0..3).map(|i| r.zero[i] - truth[i]).collect();
                json!({"homed": twin.homed(), "homing": r.to_json(), "zero_error_counts": error})
            }
        }
        Which::Selftest(s) => {
            let r = selftest(&mut twin, &dev, &at, &s);
            json!({"homed": twin.homed(), "selftest": r.to_json()})
        }
    };
    out["backend"] = Value::from(twin.name());
    out["true_zero_counts"] = json!(truth);
    out["disabled"] = Value::from(twin.write(&[0.0; 3]).is_err());
    Ok(out)
}

/// Why a start-up procedure stopped: what, on which motor or sensor (1..3), in a sentence.
#[derive(Clone, Debug, PartialEq)]
pub struct StartupFault {
    /// A short name: `against_command`, `encoder_backwards`, `no_stop`, `span`, `halls`,
    /// `speed`, `reading`, `device`, `potentiometer`, `drift`, `no_index`, `no_motion`.
    pub kind: &'static str,
    pub motor: Option<usize>,
    pub message: String,
}

impl fmt::Display for StartupFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for StartupFault {}

impl StartupFault {
    fn new(kind: &'static str, motor: Option<usize>, message: impl Into<String>) -> StartupFault {
        StartupFault { kind, motor: motor.map(|m| m + 1), message: message.into() }
    }
}

/// Where a procedure runs: the clock (real time or simulated), and the operator's stop
/// (Ctrl-C), which ends it at zero torque.
#[derive(Clone, Debug)]
pub struct At {
    pub clock: Clock,
    pub stop: crate::session::Stop,
}

impl At {
    pub fn new(clock: &Clock) -> At {
        At { clock: clock.clone(), stop: crate::session::Stop::new() }
    }
}

/// A procedure's loop on a device: write the torque, wait a period, read; the velocity from a
/// 50 Hz filtered difference. Dropped, it leaves zero torque and the device disabled.
pub struct Procedure<'a, D: HapticDevice> {
    device: &'a mut D,
    clock: Clock,
    stop: crate::session::Stop,
    period: f64,
    realtime: bool,
    tick: u64,
    start_ns: u64,
    estimator: Estimator,
    velocity_config: VelocityConfig,
    quantum: f64,
    max_speed: f64,
    powered: bool,
    pub reading: JointReading,
    /// Filtered θ̇ (rad/s) and the procedure's time (s).
    pub velocity: [f64; 3],
    pub time: f64,
}

impl<'a, D: HapticDevice> Procedure<'a, D> {
    /// Take readings with the amplifiers off (no torque, no speed limit: the cranks do what
    /// an unpowered mechanism does).
    pub fn listen(device: &'a mut D, dev: &rcube_model::Device, at: &At, rate_hz: f64) -> Result<Procedure<'a, D>, StartupFault> {
        Procedure::open(device, dev, at, rate_hz, f64::INFINITY, false)
    }

    /// Enable the device and take a first reading. `max_speed` (rad/s) bounds every joint.
    pub fn start(
        device: &'a mut D,
        dev: &rcube_model::Device,
        at: &At,
        rate_hz: f64,
        max_speed: f64,
    ) -> Result<Procedure<'a, D>, StartupFault> {
        Procedure::open(device, dev, at, rate_hz, max_speed, true)
    }

    fn open(
        device: &'a mut D,
        dev: &rcube_model::Device,
        at: &At,
        rate_hz: f64,
        max_speed: f64,
        powered: bool,
    ) -> Result<Procedure<'a, D>, StartupFault> {
        let period = 1.0 / rate_hz;
        let quantum = dev.encoder_quantum;
        let velocity_config = VelocityConfig::Filtered { cutoff_hz: 50.0 };
        let estimator = velocity_config.estimator(period, quantum);
        let clock = &at.clock;
        let realtime = !clock.is_simulated();
        let t0 = clock.now();
        device.hands_off(true);
        device.begin();
        if powered {
            device.enable().map_err(|e| StartupFault::new("device", None, format!("the device refused to enable: {e}")))?;
        }
        let mut p = Procedure {
            device,
            clock: clock.clone(),
            stop: at.stop.clone(),
            period,
            realtime,
            tick: 0,
            start_ns: monotonic_ns(),
            estimator,
            velocity_config,
            quantum,
            max_speed,
            powered,
            reading: JointReading::default(),
            velocity: [0.0; 3],
            time: t0,
        };
        p.read()?;
        Ok(p)
    }

    fn read(&mut self) -> Result<(), StartupFault> {
        let r = self.device.read().map_err(|e| StartupFault::new("device", None, format!("the device failed: {e}")))?;
        if !r.time.is_finite() || r.theta.iter().chain(&r.pots).any(|x| !x.is_finite()) {
            return Err(StartupFault::new("reading", None, "a sensor reading is not finite"));
        }
        self.velocity = self.estimator.update(&r.theta, r.time);
        self.reading = r;
        if let Some(i) = (0..3).find(|&i| self.velocity[i].abs() > self.max_speed) {
            return Err(StartupFault::new(
                "speed",
                Some(i),
                format!(
                    "crank {} turns at {:.2} rad/s, past the {:.1} rad/s allowed",
                    i + 1,
                    self.velocity[i].abs(),
                    self.max_speed
                ),
            ));
        }
        Ok(())
    }

    /// Command `torque` (N·m) for one period, then read.
    pub fn step(&mut self, torque: [f64; 3]) -> Result<(), StartupFault> {
        if self.stop.requested() {
            return Err(StartupFault::new("stopped", None, "stopped by the operator: zero torque, device disabled"));
        }
        let torque = if torque.iter().all(|t| t.is_finite()) { torque } else { [0.0; 3] };
        if self.powered {
            self.device
                .write(&torque)
                .map_err(|e| StartupFault::new("device", None, format!("the device refused a torque: {e}")))?;
        }
        self.tick += 1;
        self.time += self.period;
        if self.realtime {
            let due = self.start_ns + (self.tick as f64 * self.period * 1e9) as u64;
            crate::rt::sleep_until(due, 0);
        } else {
            self.clock.set_ns((self.time * 1e9).round() as u64);
        }
        self.read()
    }

    /// Set the encoders' zero on the device, and read again: the velocity starts afresh from
    /// the angles it now reads (the step in θ is not a motion).
    pub fn set_zero(&mut self, zero: [i64; 3]) -> Result<(), StartupFault> {
        self.device.set_zero(zero);
        self.estimator = self.velocity_config.estimator(self.period, self.quantum);
        self.step([0.0; 3])
    }

    pub fn period(&self) -> f64 {
        self.period
    }

    pub fn device(&mut self) -> &mut D {
        self.device
    }
}

/// Bring the cranks (θ known) to the centre along a ramp at `speed` (rad/s), within `torque`
/// (N·m) beside the gravity compensation where `gravity` gives the model. A crank that does not
/// get there stops it, named: one that went the other way is wired against its command.
pub fn to_centre<D: HapticDevice>(
    p: &mut Procedure<D>,
    gravity: Option<&rcube_model::Device>,
    speed: f64,
    torque: f64,
) -> Result<(), StartupFault> {
    use rcube_model::{dynamics, Configuration, Vector3};
    let from = p.reading.theta;
    let start = p.time;
    let travel = from.iter().fold(0.0f64, |m, x| m.max(x.abs())) / speed;
    let mut integral = [0.0; 3];
    loop {
        let s = ((p.time - start) / travel.max(1e-3)).min(1.0);
        let target: [f64; 3] = std::array::from_fn(|i| from[i] * (1.0 - s));
        let g: [f64; 3] = match gravity {
            Some(dev) => {
                let z = Vector3::zeros();
                let c = Configuration::new(dev, &Vector3::from(p.reading.theta));
                dynamics::inverse_dynamics_at(dev, &c, &z, &z, &z, true).into()
            }
            None => [0.0; 3],
        };
        let tau: [f64; 3] = std::array::from_fn(|i| {
            let e = target[i] - p.reading.theta[i];
            integral[i] = (integral[i] + 5.0 * e * p.period()).clamp(-torque, torque);
            g[i] + (2.0 * e - 0.05 * p.velocity[i] + integral[i]).clamp(-torque, torque)
        });
        p.step(tau).map_err(|f| match f.motor {
            Some(m) if f.kind == "speed" => StartupFault::new(
                "against_command",
                Some(m - 1),
                format!("motor {m}: driven to the centre, its crank runs away ({:+.2} rad/s): motor {m} turns against its command, or its encoder counts backwards; device disabled", p.velocity[m - 1]),
            ),
            _ => f,
        })?;
        let there = (0..3).all(|i| p.reading.theta[i].abs() < 0.02 && p.velocity[i].abs() < 0.1);
        if s >= 1.0 && there {
            return Ok(());
        }
        if p.time - start > travel + 1.0 {
            let i = (0..3).max_by(|&a, &b| p.reading.theta[a].abs().total_cmp(&p.reading.theta[b].abs())).unwrap_or(0);
            let (now, was) = (p.reading.theta[i], from[i]);
            let (kind, why) = if now.abs() > was.abs() + 0.01 {
                (
                    "against_command",
                    format!("it went the other way: motor {} turns against its command, or its encoder counts backwards", i + 1),
                )
            } else {
                ("no_motion", format!("motor {} pushes it the wrong way into a stop, or gives no torque", i + 1))
            };
            return Err(StartupFault::new(
                kind,
                Some(i),
                format!(
                    "crank {} did not come to the centre (from {:.1}° it is at {:.1}°): {why}; device disabled",
                    i + 1,
                    was.to_degrees(),
                    now.to_degrees()
                ),
            ));
        }
    }
}

impl<D: HapticDevice> Drop for Procedure<'_, D> {
    fn drop(&mut self) {
        zero_and_disable(self.device);
        self.device.hands_off(false);
    }
}
