//! Safety between the controller and the motors. Every tick: sensor sanity (non-finite,
//! stale, the clock, encoder steps against the acceleration bound and the hall states), a velocity threshold (latched, then damping or zero force), soft
//! walls at the workspace boundary, the watchdog on externally set forces (ramp to zero), the
//! start-up ramp, a force limit, per-motor torque limits by direction-preserving scaling, and
//! any NaN or inf → zero torque with a latched fault. Faults carry their cause and time.
//! Fixed-size state only: nothing here allocates.

pub mod encoder;
pub mod overrun;

use std::fmt;

use crate::device::{DeviceFault, JointReading};
pub use encoder::{acceleration_bound, EncoderMonitor};
pub use overrun::{Overrun, OverrunMonitor};
use rcube_model::thermal::{ThermalModel, Windings};

/// The safety layer's limits. Each setting's range is in its schema (`schemars` attributes,
/// checked by `crate::schema::validate`); the limits that depend on the device's ratings are
/// checked against them before a session (`session::plan`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Per-motor torque limit (N·m): torques are scaled as a vector to stay within it. A
    /// negative one would reverse the torque.
    #[schemars(transform = crate::schema::positive_items, extend("unit" = "N·m"))]
    pub max_torque: [f64; 3],
    /// Largest force applied to the hand (N); at most what the motors' peak torque gives at
    /// the handle.
    #[serde(with = "crate::config::nonfinite")]
    #[schemars(schema_with = "crate::schema::nonfinite", extend("exclusiveMinimum" = 0, "unit" = "N"))]
    pub max_force: f64,
    /// Handle speed that latches the velocity fault (m/s); at most the motors' top speed at
    /// the handle.
    #[serde(with = "crate::config::nonfinite")]
    #[schemars(schema_with = "crate::schema::nonfinite", extend("exclusiveMinimum" = 0, "unit" = "m/s"))]
    pub max_velocity: f64,
    /// Damping after a velocity fault (N·s/m); 0 for zero force.
    #[schemars(range(min = 0.0), extend("unit" = "N·s/m"))]
    pub velocity_fault_damping: f64,
    /// Soft walls start this far inside the workspace faces (m).
    #[schemars(range(min = 0.0), extend("unit" = "m"))]
    pub wall_margin: f64,
    /// Soft wall stiffness (N/m).
    #[schemars(range(min = 0.0), extend("unit" = "N/m"))]
    pub wall_stiffness: f64,
    /// Soft wall damping (N·s/m).
    #[schemars(range(min = 0.0), extend("unit" = "N·s/m"))]
    pub wall_damping: f64,
    /// An external force not updated for this long ramps to zero over `watchdog_ramp` (s).
    #[schemars(range(min = 0.0), extend("unit" = "s"))]
    pub watchdog_timeout: f64,
    /// The watchdog's ramp to zero (s).
    #[schemars(range(min = 0.0), extend("unit" = "s"))]
    pub watchdog_ramp: f64,
    /// The external force's ramp-in at start (s).
    #[schemars(range(min = 0.0), extend("unit" = "s"))]
    pub ramp_in: f64,
    /// At start the scene's force is off until it asks for at most this (N), then on in full
    /// (inf: ramp the scene in over `ramp_in`).
    #[serde(with = "crate::config::nonfinite")]
    #[schemars(schema_with = "crate::schema::nonfinite", range(min = 0.0), extend("unit" = "N"))]
    pub start_force: f64,
    /// Repeated sensor samples (same timestamp) tolerated before a fault.
    #[schemars(range(max = u32::MAX))]
    pub max_stale_readings: u32,
    /// An encoder step implying more joint acceleration than this is a fault, a jump or a
    /// sudden stop (rad/s²; the default is the model's, `acceleration_bound`).
    #[schemars(extend("exclusiveMinimum" = 0, "unit" = "rad/s²"))]
    pub max_joint_acceleration: f64,
    /// How far the encoder's angle may lie outside the state the motor's hall sensors report
    /// (hall states), for the halls' placement on the stator.
    #[schemars(range(max = 1.0), extend("exclusiveMinimum" = 0, "unit" = "hall states"))]
    pub hall_tolerance: f64,
    /// After an operator's stop (Ctrl-C, SIGTERM, SIGHUP): the force on the hand ramps to zero
    /// over `STOP_FORCE_RAMP`, gravity compensation is held this long (s) so that the handle
    /// does not drop out of a hand letting go, then ramps out over `stop_ramp`.
    #[schemars(range(min = 0.0), extend("unit" = "s"))]
    pub stop_hold: f64,
    /// The ramp-out of gravity compensation after a stop (s, at most `MAX_STOP_RAMP`).
    #[schemars(range(max = MAX_STOP_RAMP), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub stop_ramp: f64,
    /// The loop's timing is judged over this window (s): more than `overrun_fraction` of the
    /// release points missed over it is a latched fault.
    #[schemars(range(max = 60.0), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub overrun_window: f64,
    /// The share of a window's release points that may be missed.
    #[schemars(extend("exclusiveMinimum" = 0, "exclusiveMaximum" = 1))]
    pub overrun_fraction: f64,
    /// A stall of the loop longer than this is a fault (s).
    #[schemars(range(max = 1.0), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub max_stall: f64,
}

/// The largest believable leap of the sensor clock between two samples (s): longer than any
/// stall a running loop survives.
pub const MAX_CLOCK_JUMP: f64 = 1.0;

/// The force ramp of an operator's stop (s).
pub const STOP_FORCE_RAMP: f64 = 0.005;
/// The longest gravity-compensation ramp of a stop (s): a stop completes within about a second.
pub const MAX_STOP_RAMP: f64 = 0.5;

impl SafetyConfig {
    /// Every setting in range, by its schema, or the refusal naming it (keys relative to the
    /// safety table: `max_force`). A NaN limit would switch its check off (every comparison
    /// with NaN is false), and a negative torque limit would reverse the torque: neither may
    /// reach the loop.
    pub fn check(&self) -> Result<(), rcube_model::SettingError> {
        crate::schema::check(self)
    }

    /// Limits for a device: motor torques from its ratings when given: the peak where the
    /// device file has a thermal model (which then derates it as the windings heat), else the
    /// continuous rating.
    pub fn for_device(dev: &rcube_model::Device) -> SafetyConfig {
        let tmax = match (&dev.params.motors, &dev.params.thermal) {
            (Some(m), Some(_)) => m.peak_torque,
            (Some(m), None) => m.continuous_torque,
            (None, _) => 1.0,
        };
        SafetyConfig {
            max_torque: [tmax; 3],
            max_force: 4.0,
            max_velocity: 2.0,
            velocity_fault_damping: 5.0,
            wall_margin: 0.003,
            wall_stiffness: 800.0,
            wall_damping: 2.0,
            watchdog_timeout: 0.05,
            watchdog_ramp: 0.1,
            ramp_in: 0.2,
            start_force: 0.2,
            max_stale_readings: 5,
            max_joint_acceleration: acceleration_bound(dev),
            hall_tolerance: 0.25,
            stop_hold: 0.5,
            stop_ramp: 0.5,
            overrun_window: 0.5,
            overrun_fraction: 0.2,
            max_stall: 0.02,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    NonFiniteReading,
    NonFiniteForce,
    NonFiniteTorque,
    EncoderJump,
    StaleReadings,
    /// The sensor clock went backwards.
    TimeReversed,
    VelocityLimit,
    Watchdog,
    /// The loop was told to render a scene its table does not have.
    InvalidCommand,
    /// The sensor clock leapt forward by more than `MAX_CLOCK_JUMP`.
    ClockJump,
    /// An encoder's angle left the state its motor's hall sensors report.
    HallMismatch,
    /// The loop missed too many of its release points.
    Overrun,
    /// The loop stalled for longer than `max_stall`.
    LoopStall,
    Device(DeviceFault),
}

impl FaultKind {
    /// Every kind (a device fault stands for all of its causes: they share one bit).
    pub const ALL: [FaultKind; 14] = [
        FaultKind::NonFiniteReading,
        FaultKind::NonFiniteForce,
        FaultKind::NonFiniteTorque,
        FaultKind::EncoderJump,
        FaultKind::StaleReadings,
        FaultKind::TimeReversed,
        FaultKind::VelocityLimit,
        FaultKind::Watchdog,
        FaultKind::InvalidCommand,
        FaultKind::ClockJump,
        FaultKind::HallMismatch,
        FaultKind::Overrun,
        FaultKind::LoopStall,
        FaultKind::Device(DeviceFault::Disconnected),
    ];

    pub fn bit(self) -> u32 {
        match self {
            FaultKind::NonFiniteReading => 1,
            FaultKind::NonFiniteForce => 2,
            FaultKind::NonFiniteTorque => 4,
            FaultKind::EncoderJump => 8,
            FaultKind::StaleReadings => 16,
            FaultKind::VelocityLimit => 32,
            FaultKind::Watchdog => 64,
            FaultKind::Device(_) => 128,
            FaultKind::TimeReversed => 256,
            FaultKind::InvalidCommand => 512,
            FaultKind::ClockJump => 1024,
            FaultKind::HallMismatch => 2048,
            FaultKind::Overrun => 4096,
            FaultKind::LoopStall => 8192,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            FaultKind::NonFiniteReading => "non_finite_reading",
            FaultKind::NonFiniteForce => "non_finite_force",
            FaultKind::NonFiniteTorque => "non_finite_torque",
            FaultKind::EncoderJump => "encoder_jump",
            FaultKind::StaleReadings => "stale_readings",
            FaultKind::VelocityLimit => "velocity_limit",
            FaultKind::Watchdog => "watchdog",
            FaultKind::Device(_) => "device",
            FaultKind::TimeReversed => "time_reversed",
            FaultKind::InvalidCommand => "invalid_command",
            FaultKind::ClockJump => "clock_jump",
            FaultKind::HallMismatch => "hall_mismatch",
            FaultKind::Overrun => "overrun",
            FaultKind::LoopStall => "loop_stall",
        }
    }

    /// Whether the fault latches zero torque (until the session ends, or a client's `clear`
    /// where it may be cleared).
    pub fn zeroes_torque(self) -> bool {
        !matches!(self, FaultKind::VelocityLimit | FaultKind::Watchdog)
    }

    /// Whether a client may clear the fault and go on. Not the faults of the sensors, the
    /// clock or the drive (the device is no longer known to read and act right: restart it,
    /// and home it), nor a non-finite torque (the model failed): only those a cause outside
    /// the device raised and that are gone once it is.
    pub fn clearable(self) -> bool {
        matches!(
            self,
            FaultKind::VelocityLimit
                | FaultKind::Watchdog
                | FaultKind::NonFiniteForce
                | FaultKind::InvalidCommand
                | FaultKind::Overrun
                | FaultKind::LoopStall
        )
    }

    /// The kinds a set of fault bits holds.
    pub fn from_bits(bits: u32) -> impl Iterator<Item = FaultKind> {
        FaultKind::ALL.into_iter().filter(move |k| bits & k.bit() != 0)
    }
}

/// A fault: what, when (session time, s), on which motor if any, and the offending value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    pub kind: FaultKind,
    pub time: f64,
    pub motor: Option<usize>,
    pub value: f64,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.kind {
            FaultKind::NonFiniteReading => "a sensor reading is not finite: zero torque, latched".to_string(),
            FaultKind::NonFiniteForce => "the controller force is not finite: zero torque, latched".to_string(),
            FaultKind::NonFiniteTorque => "a torque is not finite: zero torque, latched".to_string(),
            FaultKind::EncoderJump => {
                format!(
                    "encoder step implies a joint acceleration of {:.3e} rad/s², beyond the bound: zero torque, latched",
                    self.value
                )
            }
            FaultKind::HallMismatch => {
                format!("encoder angle {:.2} hall states outside the state the halls report: zero torque, latched", self.value)
            }
            FaultKind::StaleReadings => format!("{} readings in a row repeat the same sample: zero torque, latched", self.value),
            FaultKind::TimeReversed => format!("the sensor clock went back by {:.6} s: zero torque, latched", self.value),
            FaultKind::VelocityLimit => format!("handle speed {:.3} m/s over the limit: damping only, latched", self.value),
            FaultKind::Watchdog => format!("external force not updated for {:.3} s: force ramps to zero", self.value),
            FaultKind::Overrun => {
                format!("the loop missed {:.1} % of its release points over the window: zero torque, latched", self.value * 100.0)
            }
            FaultKind::LoopStall => format!("the loop stalled for {:.1} ms: zero torque, latched", self.value * 1e3),
            FaultKind::InvalidCommand => format!("no scene {} in the session's table: zero torque, latched", self.value),
            FaultKind::ClockJump => format!("the sensor clock leapt forward by {:.3} s: zero torque, latched", self.value),
            FaultKind::Device(d) => format!("device fault: {d}: zero torque, latched"),
        };
        match self.motor {
            Some(m) => write!(f, "t = {:.6} s: motor {}: {what}", self.time, m + 1),
            None => write!(f, "t = {:.6} s: {what}", self.time),
        }
    }
}

const MAX_FAULTS: usize = 16;

/// How the scene's force starts (`Safety::limit_force`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum SceneStart {
    /// Ramped in over `ramp_in` from this time (s).
    Ramp(f64),
    /// On in full: its force was small when it engaged.
    Engaged,
}

/// The safety layer's state: latched faults and ramps.
#[derive(Clone, Debug)]
pub struct Safety {
    pub cfg: SafetyConfig,
    faults: [Option<Fault>; MAX_FAULTS],
    count: usize,
    bits: u32,
    /// The faults latched now: `bits` less those a `clear` lifted.
    latched: u32,
    zero_torque: bool,
    velocity_latched: bool,
    start: Option<f64>,
    /// How the scene's force started: None while it waits for a small force.
    scene_start: Option<SceneStart>,
    last_time: Option<f64>,
    stale: u32,
    last_seq: Option<(u64, f64)>,
    /// A teleoperation link's own watchdog (timeout, ramp; s) for this tick's external force.
    link_watchdog: Option<[f64; 2]>,
    /// The watchdog's scale and the time it was last set: after a timeout it comes back up
    /// over `watchdog_ramp`, not in one step, when updates resume.
    watchdog_scale: f64,
    watchdog_time: f64,
    torque_scaled: u64,
    force_limited: u64,
    /// Whether the last tick's force hit the force limit.
    limited_now: bool,
    /// The watchdog is in an episode (the external force has been quiet past the timeout).
    watchdog_tripped: bool,
    /// When an operator's stop began (session s).
    stop_at: Option<f64>,
    encoders: EncoderMonitor,
    timing: OverrunMonitor,
    /// The windings' thermal model, if the device has one, their estimated temperatures, the
    /// torque limits in force and the ticks the thermal derating cut a torque.
    thermal: Option<ThermalModel>,
    windings: Windings,
    limits: [f64; 3],
    thermal_limited: u64,
    thermal_now: bool,
    /// The device does not know its encoders' zero (not homed): no hall cross-check.
    unhomed: bool,
}

impl Safety {
    /// The safety layer for a device: its limits, its encoders' quantum, its joint stops and
    /// its hall states, if any.
    pub fn new(cfg: SafetyConfig, dev: &rcube_model::Device) -> Safety {
        let halls = dev.params.halls.as_ref().map(|h| (h.sector(), cfg.hall_tolerance));
        let encoders = EncoderMonitor::new(dev.encoder_quantum, cfg.max_joint_acceleration, halls)
            .with_stops(std::array::from_fn(|i| dev.legs[i].theta_max));
        let thermal = ThermalModel::of(dev);
        Safety {
            cfg,
            faults: [None; MAX_FAULTS],
            count: 0,
            bits: 0,
            latched: 0,
            zero_torque: false,
            velocity_latched: false,
            start: None,
            scene_start: None,
            last_time: None,
            stale: 0,
            last_seq: None,
            link_watchdog: None,
            watchdog_scale: 1.0,
            watchdog_time: 0.0,
            torque_scaled: 0,
            force_limited: 0,
            limited_now: false,
            watchdog_tripped: false,
            stop_at: None,
            encoders,
            timing: OverrunMonitor::new(1e-4),
            windings: Windings::at(thermal.as_ref().map_or(f64::NAN, |m| m.params.ambient)),
            limits: cfg.max_torque,
            thermal,
            thermal_limited: 0,
            thermal_now: false,
            unhomed: false,
        }
    }

    /// Whether the device knows its encoders' zero (the servo tells it every tick).
    pub fn set_homed(&mut self, homed: bool) {
        self.unhomed = !homed;
    }

    /// The windings' estimated temperatures (°C; NaN without a thermal model).
    pub fn winding_temp(&self) -> [f64; 3] {
        self.windings.temp
    }

    /// The per-motor torque limits in force at the last tick (N·m): `max_torque`, less where
    /// the thermal derating has lowered it.
    pub fn torque_limits(&self) -> [f64; 3] {
        self.limits
    }

    pub fn thermal_model(&self) -> Option<&ThermalModel> {
        self.thermal.as_ref()
    }

    /// Ticks whose torque the thermal derating cut, and whether the last tick's was.
    pub fn thermal_limited(&self) -> (u64, bool) {
        (self.thermal_limited, self.thermal_now)
    }

    /// The external force's own watchdog (timeout, ramp; s), as its sender asks: each is used
    /// only where it is tighter than the session's, and a value that is not a positive number
    /// is ignored.
    pub fn set_link_watchdog(&mut self, w: Option<[f64; 2]>) {
        self.link_watchdog = w;
    }

    /// The watchdog's timeout and ramp for the external force now (s).
    fn watchdog_times(&self) -> (f64, f64) {
        let (t, r) = (self.cfg.watchdog_timeout, self.cfg.watchdog_ramp);
        let tighter = |own: f64, link: f64| if link > 0.0 && link < own { link } else { own };
        match self.link_watchdog {
            Some([lt, lr]) => (tighter(t, lt), tighter(r, lr)),
            None => (t, r),
        }
    }

    /// The loop's period (s), for the timing supervision (the servo sets it from its rate).
    pub fn set_period(&mut self, period: f64) {
        self.timing.set_period(period);
    }

    /// The timing of a tick released at `scheduled` and begun `lateness` later (session s): a
    /// long stall or a sustained overrun latches zero torque.
    pub fn check_timing(&mut self, scheduled: f64, lateness: f64) {
        let c = &self.cfg;
        match self.timing.check(scheduled, lateness, c.overrun_window, c.overrun_fraction, c.max_stall) {
            Some(Overrun::Stall(s)) => self.raise(FaultKind::LoopStall, scheduled, None, s),
            Some(Overrun::Sustained(f)) => self.raise(FaultKind::Overrun, scheduled, None, f),
            None => {}
        }
    }

    /// Record a fault (once per kind) and latch its response.
    pub fn raise(&mut self, kind: FaultKind, time: f64, motor: Option<usize>, value: f64) {
        if kind.zeroes_torque() {
            self.zero_torque = true;
        }
        if kind == FaultKind::VelocityLimit {
            self.velocity_latched = true;
        }
        if self.latched & kind.bit() == 0 {
            self.record(Fault { kind, time, motor, value });
        }
        if kind != FaultKind::Watchdog {
            self.latched |= kind.bit();
        }
    }

    /// Keep a fault in the list (the first `MAX_FAULTS`) and set its bit.
    fn record(&mut self, f: Fault) {
        if self.count < MAX_FAULTS {
            self.faults[self.count] = Some(f);
            self.count += 1;
        }
        self.bits |= f.kind.bit();
    }

    pub fn faults(&self) -> impl Iterator<Item = &Fault> {
        self.faults[..self.count].iter().flatten()
    }

    pub fn fault_bits(&self) -> u32 {
        self.bits
    }

    /// The faults latched now.
    pub fn latched_bits(&self) -> u32 {
        self.latched
    }

    /// Whether the safety layer holds the device in FAULT: zero torque, or damping only.
    pub fn in_fault(&self) -> bool {
        self.zero_torque || self.velocity_latched
    }

    /// Start the force afresh at `time`, as at the session's start: the scene engages at a
    /// small force or ramps in, the external force ramps in, the watchdog forgets the last
    /// update. After a pause, a disable, an open presence switch or a clear.
    pub fn rearm(&mut self, time: f64) {
        self.start = Some(time);
        self.scene_start = None;
        self.last_seq = None;
        self.watchdog_scale = 1.0;
        self.watchdog_tripped = false;
    }

    /// Lift the latched faults at `time` if every one of them may be cleared, and rearm;
    /// otherwise change nothing and return the first that may not. A fault whose cause
    /// remains is raised again by the next tick's checks.
    pub fn clear(&mut self, time: f64) -> Result<(), FaultKind> {
        if let Some(k) = FaultKind::from_bits(self.latched).find(|k| !k.clearable()) {
            return Err(k);
        }
        self.latched = 0;
        self.zero_torque = false;
        self.velocity_latched = false;
        // The timing window is kept: a loop still missing its release points latches `overrun`
        // again at once, so a client clearing it over and over does not keep a slow scene on.
        self.rearm(time);
        Ok(())
    }

    pub fn torque_is_zeroed(&self) -> bool {
        self.zero_torque
    }

    /// Ticks whose torque was scaled down to the motor limits / whose force hit the limit.
    pub fn saturation_counts(&self) -> (u64, u64) {
        (self.torque_scaled, self.force_limited)
    }

    /// An operator asked to stop at `time`: the stop's ramps start (once).
    pub fn begin_stop(&mut self, time: f64) {
        self.stop_at.get_or_insert(time);
    }

    /// When the stop began, if one did.
    pub fn stop_time(&self) -> Option<f64> {
        self.stop_at
    }

    /// The stop's scale of the force on the hand: 1 down to 0 over `STOP_FORCE_RAMP`.
    fn stop_force_scale(&self, time: f64) -> f64 {
        self.stop_at.map_or(1.0, |t0| (1.0 - (time - t0) / STOP_FORCE_RAMP).clamp(0.0, 1.0))
    }

    /// The stop's scale of gravity compensation: 1 while held, then down to 0 over `stop_ramp`.
    pub fn gravity_scale(&self, time: f64) -> f64 {
        self.stop_at.map_or(1.0, |t0| (1.0 - (time - t0 - self.cfg.stop_hold) / self.cfg.stop_ramp).clamp(0.0, 1.0))
    }

    /// The stop is over: force and compensation at zero (the loop ends, the device is disabled).
    pub fn stop_finished(&self, time: f64) -> bool {
        self.stop_at.is_some_and(|t0| time - t0 >= (self.cfg.stop_hold + self.cfg.stop_ramp).max(STOP_FORCE_RAMP))
    }

    /// Whether the force limit cut the last force `limit_force` gave.
    pub fn force_limited_now(&self) -> bool {
        self.limited_now
    }

    /// Sensor checks on a new reading taken at `sampled` (device clock), checked at `time`
    /// (session clock, the time faults carry): finite, fresh, a believable clock, encoder steps
    /// within the acceleration bound and encoders within their hall states.
    pub fn check_reading(&mut self, time: f64, reading: &JointReading) {
        let JointReading { time: sampled, theta, pots, halls, .. } = reading;
        let sampled = *sampled;
        if self.start.is_none() {
            self.start = Some(time);
        }
        if !sampled.is_finite() || theta.iter().chain(pots.iter()).any(|x| !x.is_finite()) {
            self.raise(FaultKind::NonFiniteReading, time, None, f64::NAN);
            return;
        }
        if let Some(last) = self.last_time {
            if sampled < last {
                // Fresh-looking samples from a clock that stepped back would freeze the velocity
                // estimate (the filter ignores dt ≤ 0) without ever looking stale.
                self.raise(FaultKind::TimeReversed, time, None, last - sampled);
            }
            if sampled - last > MAX_CLOCK_JUMP {
                // Not a stall the loop lived through: a clock that cannot be believed.
                self.raise(FaultKind::ClockJump, time, None, sampled - last);
            }
        }
        if self.last_time == Some(sampled) {
            self.stale += 1;
            if self.stale > self.cfg.max_stale_readings {
                self.raise(FaultKind::StaleReadings, time, None, self.stale as f64);
            }
        } else {
            self.stale = 0;
        }
        // Before homing the encoders' angle is not the shaft's: the halls cannot be compared.
        let halls = if self.unhomed { None } else { *halls };
        for (kind, motor, value) in self.encoders.check(sampled, theta, halls).into_iter().flatten() {
            self.raise(kind, time, Some(motor), value);
        }
        self.last_time = Some(sampled);
    }

    /// The force to apply (device frame R, N) from the scene's force `scene` and the external
    /// force with its sequence number (R, N), the handle position `x_r` and velocity `v_r` (R),
    /// and the workspace `bounds` (R, [min, max]). Returns the force, the scene's scale and the
    /// external force's (its ramp-in and watchdog).
    ///
    /// At start-up a scene with objects and no spring-like field waits for a small force, as
    /// CHAI3D's tools do (`contact`): its force is off until the first tick it asks for at most
    /// `start_force`, and on in full from then. A proxy starts where the handle is, so that is
    /// usually the first tick: what matters is that the objects are not ramped. A scene with a
    /// field that has a stiffness (a spring to an anchor, a magnet), whose force may never be
    /// small, and the fields alone, ramp in over `ramp_in` instead: they pull a displaced
    /// handle back, gently.
    /// A ramp would not do: a wall growing under a hand already in it stores energy the hand
    /// never put in, and gives it back. Engaged at a small force, the step is at most
    /// `start_force` and the energy it stores at most start_force² / 2k. A hand pressing into a
    /// wall at the start is left alone until the handle is out of the wall. The external force
    /// ramps in over `ramp_in` in time, and its watchdog acts on it alone.
    #[allow(clippy::too_many_arguments)]
    pub fn limit_force(
        &mut self,
        time: f64,
        scene: [f64; 3],
        contact: bool,
        external: Option<([f64; 3], u64)>,
        x_r: &[f64; 3],
        v_r: &[f64; 3],
        bounds: &[[f64; 2]; 3],
    ) -> ([f64; 3], f64, f64) {
        self.limited_now = false;
        let ext = external.map_or([0.0; 3], |e| e.0);
        if scene.iter().chain(&ext).any(|x| !x.is_finite()) {
            self.raise(FaultKind::NonFiniteForce, time, None, f64::NAN);
        }
        if self.zero_torque {
            return ([0.0; 3], 0.0, 0.0);
        }
        let speed = norm(v_r);
        if speed > self.cfg.max_velocity {
            self.raise(FaultKind::VelocityLimit, time, None, speed);
        }
        let stop = self.stop_force_scale(time);
        if self.velocity_latched {
            let b = self.cfg.velocity_fault_damping;
            return (self.clamp_force(std::array::from_fn(|i| -b * v_r[i] * stop)), 0.0, 0.0);
        }
        let t0 = *self.start.get_or_insert(time);
        // How the scene's force starts, decided once: a ramp from now (a force field, or an
        // infinite start_force), or on in full at its first small force (overflow-safe).
        if self.scene_start.is_none() {
            if !contact || self.cfg.start_force.is_infinite() {
                self.scene_start = Some(SceneStart::Ramp(time));
            } else if over_limit(&scene, self.cfg.start_force).is_none() {
                self.scene_start = Some(SceneStart::Engaged);
            }
        }
        let mut ext_scale = if self.cfg.ramp_in > 0.0 { ((time - t0) / self.cfg.ramp_in).clamp(0.0, 1.0) } else { 1.0 };
        if let Some((_, seq)) = external {
            match self.last_seq {
                Some((s, _)) if s == seq => {}
                _ => self.last_seq = Some((seq, time)),
            }
            let (_, since) = self.last_seq.unwrap_or((seq, time));
            let quiet = time - since;
            let (timeout, ramp) = self.watchdog_times();
            let mut target = 1.0;
            if quiet > timeout {
                // Each episode is a fault of its own: the first tick past the timeout records it.
                if !self.watchdog_tripped {
                    self.watchdog_tripped = true;
                    self.record(Fault { kind: FaultKind::Watchdog, time, motor: None, value: quiet });
                }
                target = (1.0 - (quiet - timeout) / ramp.max(1e-9)).clamp(0.0, 1.0);
            }
            if quiet <= timeout {
                self.watchdog_tripped = false;
            }
            let rise = (time - self.watchdog_time).max(0.0) / ramp.max(1e-9);
            self.watchdog_scale = target.min(self.watchdog_scale + rise);
            self.watchdog_time = time;
            ext_scale *= self.watchdog_scale;
        }
        // (An infinite `start_force` ramps every scene in, as recordings of format 1 and before
        // did: a wall under the hand then gains energy.)
        let mut scale = match self.scene_start {
            Some(SceneStart::Ramp(from)) if self.cfg.ramp_in > 0.0 => ((time - from) / self.cfg.ramp_in).clamp(0.0, 1.0),
            Some(_) => 1.0,
            None => 0.0,
        };
        let mut f: [f64; 3] = std::array::from_fn(|i| scene[i] * scale + ext[i] * ext_scale);
        // Soft walls inside each face of the workspace cube.
        let m = self.cfg.wall_margin;
        for i in 0..3 {
            let lo = bounds[i][0] + m - x_r[i];
            let hi = x_r[i] - (bounds[i][1] - m);
            if lo > 0.0 {
                f[i] += self.cfg.wall_stiffness * lo - self.cfg.wall_damping * v_r[i].min(0.0);
            } else if hi > 0.0 {
                f[i] -= self.cfg.wall_stiffness * hi + self.cfg.wall_damping * v_r[i].max(0.0);
            }
        }
        if stop < 1.0 {
            // An operator's stop takes everything off the hand, the soft walls included.
            f = f.map(|x| x * stop);
            scale *= stop;
            ext_scale *= stop;
        }
        (self.clamp_force(f), scale, ext_scale)
    }

    /// The force limit, direction kept.
    /// The force limit, direction kept. Overflow-safe: a force whose squares overflow (a
    /// stiffness of 1e200) is scaled by its largest component first, so it is limited to
    /// `max_force`, never to zero.
    fn clamp_force(&mut self, f: [f64; 3]) -> [f64; 3] {
        match over_limit(&f, self.cfg.max_force) {
            Some(k) => {
                self.force_limited += 1;
                self.limited_now = true;
                f.map(|x| x * k)
            }
            None => f,
        }
    }

    /// The force on the hand with the feed-forward's share counted in (R, N): the limit holds
    /// for everything the device does to the hand that is not gravity compensation. Returns
    /// the scale it applied (1 within the limit).
    pub fn limit_total_force(&mut self, f: [f64; 3]) -> ([f64; 3], f64) {
        if f.iter().any(|x| !x.is_finite()) {
            return (f, 1.0); // the torque check latches the fault
        }
        match over_limit(&f, self.cfg.max_force) {
            Some(k) => {
                if !self.limited_now {
                    self.force_limited += 1;
                    self.limited_now = true;
                }
                (f.map(|x| x * k), k)
            }
            None => (f, 1.0),
        }
    }

    /// Motor torques within their limits by scaling the whole vector (its direction kept);
    /// anything non-finite, or a latched fault, gives zero torque.
    pub fn limit_torque(&mut self, time: f64, tau: [f64; 3]) -> ([f64; 3], f64) {
        self.limit_torque_holding(time, tau, [0.0; 3])
    }

    /// Motor torques within their limits, keeping the part `held` (the gravity compensation)
    /// whole and scaling the rest `tau − held`: a saturated command then pushes along its own
    /// direction and the handle is still held up. Where `held` alone is over a limit, the
    /// whole vector is scaled. Returns the torques and the scale of the rest.
    ///
    /// The limits are `max_torque`, lowered by the thermal derating as the windings heat: the
    /// estimate is brought to `time` first (the last torque held since it was written), and the
    /// torque returned is the one it heats with next.
    pub fn limit_torque_holding(&mut self, time: f64, tau: [f64; 3], held: [f64; 3]) -> ([f64; 3], f64) {
        let mut limits = self.cfg.max_torque;
        if let Some(m) = &self.thermal {
            self.windings.advance(m, time);
            for (lim, temp) in limits.iter_mut().zip(self.windings.temp) {
                *lim = lim.min(m.limit(temp));
            }
        }
        self.limits = limits;
        let (out, k) = self.scale_torque(time, tau, held, &limits);
        // The derating cut this tick's torque: a motor over a limit the derating lowered.
        self.thermal_now = k < 1.0 && (0..3).any(|i| limits[i] < self.cfg.max_torque[i] && tau[i].abs() > limits[i]);
        self.thermal_limited += u64::from(self.thermal_now);
        self.windings.written(out);
        (out, k)
    }

    fn scale_torque(&mut self, time: f64, tau: [f64; 3], held: [f64; 3], limits: &[f64; 3]) -> ([f64; 3], f64) {
        if tau.iter().any(|x| !x.is_finite()) {
            self.raise(FaultKind::NonFiniteTorque, time, None, f64::NAN);
        }
        if self.zero_torque {
            return ([0.0; 3], 0.0);
        }
        let rest: [f64; 3] = std::array::from_fn(|i| tau[i] - held[i]);
        let mut k: f64 = 1.0;
        let mut whole = false;
        for i in 0..3 {
            let lim = limits[i];
            if tau[i].abs() > lim {
                if held[i].abs() < lim && rest[i] != 0.0 {
                    // |held + k rest| = lim on the side rest pushes toward.
                    k = k.min((lim - held[i] * rest[i].signum()) / rest[i].abs());
                } else {
                    whole = true;
                }
            }
        }
        if whole {
            let k = tau.iter().zip(*limits).fold(1.0f64, |k, (t, lim)| if t.abs() > lim { k.min(lim / t.abs()) } else { k });
            self.torque_scaled += 1;
            return (tau.map(|x| x * k), k);
        }
        if k < 1.0 {
            self.torque_scaled += 1;
            return (std::array::from_fn(|i| held[i] + rest[i] * k), k);
        }
        (tau, 1.0)
    }
}

/// The scale that brings `f` to `max` when its norm is over it, None within. The plain sum of
/// squares where it is finite (the usual case, to the bit as before); scaled by the largest
/// component where the squares overflow.
fn over_limit(f: &[f64; 3], max: f64) -> Option<f64> {
    let n = norm(f);
    if n.is_finite() {
        return (n > max).then(|| max / n);
    }
    let m = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if !m.is_finite() {
        return None; // not finite: the fault checks zero the torque
    }
    let r = norm(&f.map(|x| x / m));
    Some((max / m) / r)
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
