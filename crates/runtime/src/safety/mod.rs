//! Safety between the controller and the motors, a file per concern. Every tick: the sensor
//! checks (`sensors`: non-finite, stale, the clock; `encoder`: steps against the acceleration
//! bound and the hall states), the loop's timing (`overrun`), how force starts (`start`), the
//! watchdog on externally set forces (`watchdog`), a velocity threshold (latched, then damping
//! or zero force), soft walls, the force limit and the per-motor torque limits (`limits`),
//! lowered as the windings heat (`thermal`), an operator's stop (`stop`), and any NaN or inf →
//! zero torque with a latched fault (`faults`); and, from the model, whether each motor's
//! torque moves the handle the way it is commanded (`effect`). Settings are `config`. Fixed-size state only:
//! nothing here allocates.

pub mod config;
pub mod effect;
pub mod encoder;
pub mod faults;
pub mod limits;
pub mod overrun;
pub mod sensors;
pub mod start;
pub mod stop;
pub mod thermal;
pub mod watchdog;

pub use config::{SafetyConfig, MAX_STOP_RAMP};
pub use effect::EffectMonitor;
pub use encoder::{acceleration_bound, EncoderMonitor};
pub use faults::{Fault, FaultKind};
pub use overrun::{Overrun, OverrunMonitor};
pub use sensors::MAX_CLOCK_JUMP;
pub use stop::STOP_FORCE_RAMP;

use faults::Faults;
use limits::{norm, Limits};
use rcube_hal::JointReading;
use sensors::Sensors;
use start::Start;
use stop::OperatorStop;
use thermal::Thermal;
use watchdog::Watchdog;

/// The safety layer's state, each concern's part of it apart.
#[derive(Clone, Debug)]
pub struct Safety {
    pub cfg: SafetyConfig,
    faults: Faults,
    sensors: Sensors,
    timing: OverrunMonitor,
    start: Start,
    watchdog: Watchdog,
    stop: OperatorStop,
    limits: Limits,
    thermal: Thermal,
    effect: EffectMonitor,
}

impl Safety {
    /// The safety layer for a device: its limits, its encoders' quantum, its joint stops and
    /// its hall states, if any.
    pub fn new(cfg: SafetyConfig, dev: &rcube_model::Device) -> Safety {
        let halls = dev.params.halls.as_ref().map(|h| (h.sector(), cfg.hall_tolerance));
        let encoders = EncoderMonitor::new(dev.encoder_quantum, cfg.max_joint_acceleration, halls)
            .with_stops(std::array::from_fn(|i| dev.legs[i].theta_max));
        Safety {
            faults: Faults::default(),
            sensors: Sensors::new(encoders, cfg.max_stale_readings, Sensors::pot_bands(dev)),
            timing: OverrunMonitor::new(1e-4),
            start: Start::default(),
            watchdog: Watchdog::default(),
            stop: OperatorStop::default(),
            limits: Limits::default(),
            thermal: Thermal::new(dev, cfg.max_torque),
            effect: EffectMonitor::new(dev),
            cfg,
        }
    }

    // -- faults -------------------------------------------------------------------------------

    /// Record a fault (once per kind) and latch its response.
    pub fn raise(&mut self, kind: FaultKind, time: f64, motor: Option<usize>, value: f64) {
        self.faults.raise(kind, time, motor, value);
    }

    pub fn faults(&self) -> impl Iterator<Item = &Fault> {
        self.faults.iter()
    }

    pub fn fault_bits(&self) -> u32 {
        self.faults.bits
    }

    /// The faults latched now.
    pub fn latched_bits(&self) -> u32 {
        self.faults.latched
    }

    /// Whether the safety layer holds the device in FAULT: zero torque, or damping only.
    pub fn in_fault(&self) -> bool {
        self.faults.zero_torque || self.faults.velocity_latched
    }

    pub fn torque_is_zeroed(&self) -> bool {
        self.faults.zero_torque
    }

    /// Lift the latched faults at `time` if every one of them may be cleared, and rearm;
    /// otherwise change nothing and return the first that may not. A fault whose cause
    /// remains is raised again by the next tick's checks. The timing window is kept: a loop
    /// still missing its release points latches `overrun` again at once, so a client clearing
    /// it over and over does not keep a slow scene on.
    pub fn clear(&mut self, time: f64) -> Result<(), FaultKind> {
        self.faults.clear()?;
        self.rearm(time);
        Ok(())
    }

    // -- the sensors and the loop's timing --------------------------------------------------

    /// Whether the device knows its encoders' zero (the servo tells it every tick).
    pub fn set_homed(&mut self, homed: bool) {
        self.sensors.unhomed = !homed;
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

    /// Sensor checks on a new reading (`sensors`), checked at `time` (session clock, the time
    /// faults carry). The first reading starts the session's force.
    pub fn check_reading(&mut self, time: f64, reading: &JointReading) {
        if self.start.at.is_none() {
            self.start.at = Some(time);
        }
        self.sensors.check(&mut self.faults, time, reading);
    }

    /// The torque's effect on the motion measured (`effect`), at a reading of θ taken at
    /// `sampled` (device s), configuration `cfg`; checked at `time` (session s). Not before
    /// homing (θ is not the shafts'), nor once the torque is zeroed.
    pub fn check_effect(
        &mut self,
        time: f64,
        dev: &rcube_model::Device,
        cfg: &rcube_model::Configuration,
        sampled: f64,
        theta: &[f64; 3],
    ) {
        if self.sensors.unhomed || self.faults.zero_torque {
            return;
        }
        if let Some((motor, beta)) = self.effect.check(dev, cfg, sampled, theta) {
            self.raise(FaultKind::MotionAgainstCommand, time, Some(motor), beta);
        }
    }

    // -- start, watchdog, stop ------------------------------------------------------------------

    /// Start the force afresh at `time`, as at the session's start: the scene engages at a
    /// small force or ramps in, the external force ramps in, the watchdog forgets the last
    /// update. After a pause, a disable, an open presence switch or a clear.
    pub fn rearm(&mut self, time: f64) {
        self.start.rearm(time);
        self.watchdog.rearm();
    }

    /// The external force's own watchdog (timeout, ramp; s), as its sender asks: each is used
    /// only where it is tighter than the session's, and a value that is not a positive number
    /// is ignored.
    pub fn set_link_watchdog(&mut self, w: Option<[f64; 2]>) {
        self.watchdog.link = w;
    }

    /// An operator asked to stop at `time`: the stop's ramps start (once).
    pub fn begin_stop(&mut self, time: f64) {
        self.stop.at.get_or_insert(time);
    }

    /// When the stop began, if one did.
    pub fn stop_time(&self) -> Option<f64> {
        self.stop.at
    }

    /// The stop's scale of gravity compensation: 1 while held, then down to 0 over `stop_ramp`.
    pub fn gravity_scale(&self, time: f64) -> f64 {
        self.stop.gravity_scale(&self.cfg, time)
    }

    /// The stop is over: force and compensation at zero (the loop ends, the device is disabled).
    pub fn stop_finished(&self, time: f64) -> bool {
        self.stop.finished(&self.cfg, time)
    }

    // -- the force and the torque -----------------------------------------------------------

    /// The force to apply (device frame R, N) from the scene's force `scene` and the external
    /// force with its sequence number (R, N), the handle position `x_r` and velocity `v_r` (R),
    /// and the workspace `bounds` (R, [min, max]). Returns the force, the scene's scale and the
    /// external force's (its ramp-in and watchdog). `contact`: the scene waits for a small force
    /// at start (`start`).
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
        self.limits.limited_now = false;
        let ext = external.map_or([0.0; 3], |e| e.0);
        if scene.iter().chain(&ext).any(|x| !x.is_finite()) {
            self.raise(FaultKind::NonFiniteForce, time, None, f64::NAN);
        }
        if self.faults.zero_torque {
            return ([0.0; 3], 0.0, 0.0);
        }
        let speed = norm(v_r);
        if speed > self.cfg.max_velocity {
            self.raise(FaultKind::VelocityLimit, time, None, speed);
        }
        let stop = self.stop.force_scale(time);
        if self.faults.velocity_latched {
            let b = self.cfg.velocity_fault_damping;
            return (self.limits.clamp_force(&self.cfg, std::array::from_fn(|i| -b * v_r[i] * stop)), 0.0, 0.0);
        }
        let (mut scale, mut ext_scale) = self.start.scales(&self.cfg, time, &scene, contact);
        if let Some((_, seq)) = external {
            ext_scale *= self.watchdog.scale(&self.cfg, &mut self.faults, time, seq);
        }
        let mut f: [f64; 3] = std::array::from_fn(|i| scene[i] * scale + ext[i] * ext_scale);
        limits::soft_walls(&self.cfg, &mut f, x_r, v_r, bounds);
        if stop < 1.0 {
            // An operator's stop takes everything off the hand, the soft walls included.
            f = f.map(|x| x * stop);
            scale *= stop;
            ext_scale *= stop;
        }
        (self.limits.clamp_force(&self.cfg, f), scale, ext_scale)
    }

    /// The force on the hand with the feed-forward's share counted in (R, N): the limit holds
    /// for everything the device does to the hand that is not gravity compensation. Returns
    /// the scale it applied (1 within the limit).
    pub fn limit_total_force(&mut self, f: [f64; 3]) -> ([f64; 3], f64) {
        self.limits.total_force(&self.cfg, f)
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
    /// The limits are `max_torque`, lowered by the thermal derating as the windings heat
    /// (`thermal`); the torque returned is the one they heat with next.
    pub fn limit_torque_holding(&mut self, time: f64, tau: [f64; 3], held: [f64; 3]) -> ([f64; 3], f64) {
        let limits = self.thermal.limits_at(time, self.cfg.max_torque);
        if tau.iter().any(|x| !x.is_finite()) {
            self.raise(FaultKind::NonFiniteTorque, time, None, f64::NAN);
        }
        let (out, k) = if self.faults.zero_torque { ([0.0; 3], 0.0) } else { self.limits.scale_torque(tau, held, &limits) };
        self.thermal.written(out, tau, k, self.cfg.max_torque);
        self.effect.written(out, if self.faults.zero_torque { [0.0; 3] } else { held });
        (out, k)
    }

    // -- what the loop reports --------------------------------------------------------------

    /// Ticks whose torque was scaled down to the motor limits / whose force hit the limit.
    pub fn saturation_counts(&self) -> (u64, u64) {
        (self.limits.torque_scaled, self.limits.force_limited)
    }

    /// Whether the force limit cut the last force `limit_force` gave.
    pub fn force_limited_now(&self) -> bool {
        self.limits.limited_now
    }

    /// The windings' estimated temperatures (°C; NaN without a thermal model).
    pub fn winding_temp(&self) -> [f64; 3] {
        self.thermal.temp()
    }

    /// The per-motor torque limits in force at the last tick (N·m): `max_torque`, less where
    /// the thermal derating has lowered it.
    pub fn torque_limits(&self) -> [f64; 3] {
        self.thermal.limits
    }

    /// Ticks whose torque the thermal derating cut, and whether the last tick's was.
    pub fn thermal_limited(&self) -> (u64, bool) {
        (self.thermal.limited, self.thermal.now)
    }
}
