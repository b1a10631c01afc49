//! The servo loop. One tick: read → kinematics and filtered velocity → controller force →
//! τ = Jᵀ F + gravity compensation (+ optional dynamic feed-forward) → safety → write, then a
//! telemetry record into the SPSC ring (never blocking: a full ring counts a drop). No heap
//! allocation and no lock in a tick: parameters come through a triple buffer.
//! Two runners drive the same tick: real time (absolute deadlines on CLOCK_MONOTONIC) and
//! stepped (a simulated clock, deterministic).

use std::sync::Arc;

use rcube_model::{dynamics, wrist, Configuration, Device, Vector3};

use crate::clock::{monotonic_ns, Clock};
use crate::control::ControlParams;
use crate::device::{HapticDevice, JointReading};
use crate::filter::VelocityFilter;
use crate::render::{self, Scene, SceneState};
use crate::rt::{self, RealTime, RtPolicy, Schedule, MAX_SPIN_SHARE};
use crate::safety::{FaultKind, Safety};
use crate::telemetry::{Histogram, TickRecord};

/// The loop's own settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoConfig {
    pub rate_hz: f64,
    /// Low-pass cutoff of the velocity estimate (Hz).
    pub velocity_cutoff_hz: f64,
}

impl Default for ServoConfig {
    fn default() -> Self {
        ServoConfig { rate_hz: 10_000.0, velocity_cutoff_hz: 300.0 }
    }
}

pub struct Servo<D: HapticDevice> {
    model: Arc<Device>,
    pub device: D,
    params: triple_buffer::Output<ControlParams>,
    ring: Option<rtrb::Producer<TickRecord>>,
    pub safety: Safety,
    filter: VelocityFilter,
    prev_dtheta: Option<([f64; 3], f64)>,
    bounds: [[f64; 2]; 3],
    centre_w: Vector3<f64>,
    pub config: ServoConfig,
    tick: u64,
    last_reading: JointReading,
    /// Telemetry records the ring had no room for.
    pub dropped_records: u64,
    pub max_force: f64,
    pub max_torque: f64,
    /// The scenes `Field::Scene(i)` renders, preloaded (a tick only indexes into them).
    scenes: Vec<Arc<Scene>>,
    /// Their working state, sized for the largest (a tick does not allocate).
    scene_state: SceneState,
    /// The table index the state is bound to (None: not rendering a scene).
    bound: Option<usize>,
    /// The deepest penetration into a scene object (m).
    pub max_penetration: f64,
    /// ∫ F·v dt: the energy the device gave the hand (J), F applied after safety.
    pub energy_to_hand: f64,
    /// CLOCK_MONOTONIC when the last tick's torque was written (ns): the end of its compute time.
    written_ns: u64,
}

impl<D: HapticDevice> Servo<D> {
    pub fn new(
        model: Arc<Device>,
        device: D,
        params: triple_buffer::Output<ControlParams>,
        ring: Option<rtrb::Producer<TickRecord>>,
        safety: Safety,
        config: ServoConfig,
    ) -> Servo<D> {
        let bounds = std::array::from_fn(|i| {
            let l = &model.params.legs[i];
            let h = l.l1 * model.legs[i].theta_max.sin();
            [l.s - h, l.s + h]
        });
        let centre_w = model.c_wr * model.workspace_center();
        Servo {
            filter: VelocityFilter::new(config.velocity_cutoff_hz),
            model,
            device,
            params,
            ring,
            safety,
            prev_dtheta: None,
            bounds,
            centre_w,
            config,
            tick: 0,
            last_reading: JointReading::default(),
            dropped_records: 0,
            max_force: 0.0,
            max_torque: 0.0,
            scenes: Vec::new(),
            scene_state: SceneState::with_capacity(0),
            bound: None,
            max_penetration: 0.0,
            energy_to_hand: 0.0,
            written_ns: 0,
        }
    }

    /// The table of scenes that `Field::Scene(i)` indexes (set before running).
    pub fn with_scenes(mut self, scenes: Vec<Arc<Scene>>) -> Servo<D> {
        let most = scenes.iter().map(|s| s.objects().len()).max().unwrap_or(0);
        self.scene_state = SceneState::with_capacity(most);
        self.scenes = scenes;
        self.bound = None;
        self
    }

    pub fn scenes(&self) -> &[Arc<Scene>] {
        &self.scenes
    }

    pub fn period(&self) -> f64 {
        1.0 / self.config.rate_hz
    }

    /// One tick. `scheduled` and `lateness` are the runner's (s); the record's compute time is
    /// filled in by the runner.
    pub fn tick(&mut self, scheduled: f64, lateness: f64) -> TickRecord {
        let reading = match self.device.read() {
            Ok(r) => r,
            Err(e) => {
                self.safety.raise(FaultKind::Device(e), scheduled, None, 0.0);
                self.last_reading
            }
        };
        self.last_reading = reading;
        // Faults and ramps run on the session clock; the velocity filter on the sensor's.
        let t = scheduled;
        self.safety.check_reading(t, reading.time, &reading.theta, &reading.pots);
        let dev = &*self.model;
        let th = Vector3::from(reading.theta);
        let dth = self.filter.update(&reading.theta, reading.time);
        let params = *self.params.read();
        let cfg = Configuration::new(dev, &th);
        let jd = Vector3::from_fn(|i, _| dev.params.legs[i].l1 * cfg.cos[i]);
        let v_r = jd.component_mul(&Vector3::from(dth));
        let x_w = dev.c_wr * cfg.wrist;
        let v_w = dev.c_wr * v_r;
        let rel: [f64; 3] = (x_w - self.centre_w).into();
        let mut desired = None;
        let f_cmd_w = match params.field.scene_index() {
            Some(i) if i < self.scenes.len() => {
                let scene = &*self.scenes[i];
                if self.bound != Some(i) {
                    // A scene (re)entered starts afresh: no stale proxy from an earlier visit.
                    self.scene_state.bind(scene);
                    self.bound = Some(i);
                }
                let r = render::render(scene, &mut self.scene_state, rel, v_w.into(), t);
                if r.penetration.is_finite() && r.penetration > self.max_penetration {
                    self.max_penetration = r.penetration;
                }
                desired = r.desired;
                r.force
            }
            Some(_) => {
                self.bound = None;
                [0.0; 3]
            }
            None => {
                self.bound = None;
                params.field.force(&rel, &v_w.into())
            }
        };
        let f_cmd_r: [f64; 3] = (dev.c_wr.transpose() * Vector3::from(f_cmd_w)).into();
        let (f_r, force_scale) =
            self.safety.limit_force(t, f_cmd_r, &cfg.wrist.into(), &v_r.into(), &self.bounds, params.field.external_seq());
        // τ = Jᵀ F (eq. 7) + τ_g (eq. 18) + the feed-forward: optionally M θ̈ + h of the measured
        // motion, and an ice slide's drive. The feed-forward moves the handle, so it obeys what
        // limits the force: the ramps scale it and a velocity fault or a latched fault (scale 0)
        // drops it. Gravity compensation only holds the mechanism up and stays.
        let zero = Vector3::zeros();
        let mut comp =
            if params.gravity_compensation { dynamics::inverse_dynamics_at(dev, &cfg, &zero, &zero, &zero, true) } else { zero };
        if force_scale > 0.0 {
            let mut ff = zero;
            if params.feedforward {
                // θ̈ from successive filtered velocities, over at least one period: catch-up ticks
                // microseconds apart after a stall must not turn one count into a huge θ̈.
                let ddth = match self.prev_dtheta {
                    Some((p, t0)) if reading.time > t0 => {
                        let dt = (reading.time - t0).max(self.period());
                        Vector3::from_fn(|i, _| (dth[i] - p[i]) / dt)
                    }
                    _ => zero,
                };
                ff = dynamics::inverse_dynamics_at(dev, &cfg, &Vector3::from(dth), &ddth, &zero, false);
            }
            if let Some(d) = &desired {
                ff += Vector3::from(render::feedforward_torque(dev, &cfg, d));
            }
            comp += ff * force_scale;
        }
        self.prev_dtheta = Some((dth, reading.time));
        let tau_req: [f64; 3] = (jd.component_mul(&Vector3::from(f_r)) + comp).into();
        let (tau, torque_scale) = self.safety.limit_torque(t, tau_req);
        if let Err(e) = self.device.write(&tau) {
            self.safety.raise(FaultKind::Device(e), t, None, 0.0);
            let _ = self.device.write(&[0.0; 3]);
        }
        self.written_ns = monotonic_ns();
        // What reaches the hand: the torque beyond what holds and moves the mechanism.
        let tau_g =
            if params.gravity_compensation { comp } else { dynamics::inverse_dynamics_at(dev, &cfg, &zero, &zero, &zero, true) };
        let f_applied_r = (Vector3::from(tau) - tau_g).component_div(&jd);
        let f_applied_w = dev.c_wr * f_applied_r;
        let fnorm = f_applied_w.norm();
        if fnorm.is_finite() && fnorm > self.max_force {
            self.max_force = fnorm;
        }
        // Power into the hand: the applied force along the handle's (filtered) velocity.
        let power = f_applied_w.dot(&v_w);
        if power.is_finite() {
            self.energy_to_hand += power / self.config.rate_hz;
        }
        for x in tau {
            if x.abs() > self.max_torque {
                self.max_torque = x.abs();
            }
        }
        let q = wrist::joint_angles(dev, &Vector3::from(reading.pots));
        let rec = TickRecord {
            tick: self.tick,
            scheduled,
            lateness,
            compute: 0.0,
            time: reading.time,
            counts: reading.counts,
            theta: reading.theta,
            dtheta: dth,
            pos_w: x_w.into(),
            vel_w: v_w.into(),
            force_cmd_w: f_cmd_w,
            force_w: f_applied_w.into(),
            torque: tau,
            pots: reading.pots,
            wrist_q: q.into(),
            quat: wrist::handle_quaternion(dev, &q),
            force_scale,
            torque_scale,
            fault_bits: self.safety.fault_bits(),
        };
        self.tick += 1;
        rec
    }

    /// Push a record to the recording thread; never blocks.
    #[inline]
    pub fn publish(&mut self, rec: TickRecord) {
        if let Some(ring) = self.ring.as_mut() {
            if ring.push(rec).is_err() {
                self.dropped_records += 1;
            }
        }
    }

    /// Push a record, waiting for room: for the stepped runner, which has no deadline to keep
    /// and whose telemetry must be complete (a deterministic run loses no record).
    pub fn publish_waiting(&mut self, mut rec: TickRecord) {
        if let Some(ring) = self.ring.as_mut() {
            loop {
                match ring.push(rec) {
                    Ok(()) => return,
                    Err(rtrb::PushError::Full(r)) => {
                        rec = r;
                        std::thread::yield_now();
                    }
                }
            }
        }
    }
}

/// Timing of a run.
#[derive(Clone, Debug)]
pub struct RunStats {
    pub ticks: u64,
    pub wall_time: f64,
    /// Start lateness against the absolute schedule (s).
    pub lateness: Histogram,
    /// Tick start to torque written (s).
    pub compute: Histogram,
    /// Ticks that started more than one period late.
    pub deadline_misses: u64,
    /// Release points passed over after a stall (`Overrun::Skip`): no tick ran for them.
    pub skipped: u64,
    pub rt_policy: RtPolicy,
    /// The final spin of each wait that the run used (s; 0 on a simulated clock).
    pub spin: f64,
}

/// Run the `ticks` release points t_k = k T of an absolute schedule on CLOCK_MONOTONIC (from
/// the clock's start), on the calling thread: one tick each, except those `Overrun::Skip`
/// passes over after a stall (counted in `skipped`). `between` runs after each tick (off the
/// critical path): the session uses it to apply scheduled parameter changes.
pub fn run_realtime<D: HapticDevice>(
    servo: &mut Servo<D>,
    clock: &Clock,
    ticks: u64,
    opts: RealTime,
    mut between: impl FnMut(u64, f64),
) -> RunStats {
    let (policy, guard) = rt::request(&opts);
    let period_ns = (1e9 / servo.config.rate_hz).round() as u64;
    let spin_ns = ((opts.spin.max(0.0) * 1e9) as u64).min((period_ns as f64 * MAX_SPIN_SHARE) as u64);
    let start = clock.start_ns();
    let mut lateness = Histogram::new();
    let mut compute = Histogram::new();
    servo.device.begin();
    let t_begin = monotonic_ns();
    let mut schedule = Schedule::new(start, t_begin, period_ns, ticks);
    while let Some(due) = schedule.next() {
        rt::sleep_until(due, spin_ns);
        let begun = monotonic_ns();
        let late = schedule.begin(due, begun) as f64 * 1e-9;
        let scheduled = (due - start) as f64 * 1e-9;
        let mut rec = servo.tick(scheduled, late);
        rec.compute = servo.written_ns.saturating_sub(begun) as f64 * 1e-9;
        lateness.add(late);
        compute.add(rec.compute);
        servo.publish(rec);
        between(schedule.ran - 1, scheduled);
        schedule.end(monotonic_ns(), opts.overrun);
    }
    let wall = (monotonic_ns() - t_begin) as f64 * 1e-9;
    drop(guard);
    RunStats {
        ticks: schedule.ran,
        wall_time: wall,
        lateness,
        compute,
        deadline_misses: schedule.misses,
        skipped: schedule.skipped,
        rt_policy: policy,
        spin: spin_ns as f64 * 1e-9,
    }
}

/// Run a runner on the servo; should it panic, write zero torque and disable the device before
/// reporting the panic as an error: a crashed loop must not leave the motors driven.
pub fn zero_on_panic<D: HapticDevice, T>(servo: &mut Servo<D>, run: impl FnOnce(&mut Servo<D>) -> T) -> Result<T, String> {
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(&mut *servo)));
    if r.is_err() {
        let _ = servo.device.write(&[0.0; 3]);
        servo.device.disable();
    }
    r.map_err(|_| "the servo loop panicked: zero torque written, device disabled".to_string())
}

/// Run `ticks` ticks on a simulated clock: t_k = k T exactly, no sleeping, deterministic.
/// Compute times are measured for the statistics but kept out of the records.
pub fn run_stepped<D: HapticDevice>(servo: &mut Servo<D>, clock: &Clock, ticks: u64, between: impl FnMut(u64, f64)) -> RunStats {
    let period_ns = 1e9 / servo.config.rate_hz;
    stepped(servo, clock, ticks, |k| (k as f64 * period_ns).round() as u64 as f64 * 1e-9, between)
}

/// Run one tick at each of the session times `times` (s) on a simulated clock: the stepped
/// playback of a real-time recording follows its recorded schedule, gaps after stalls
/// included, so that the time-driven parts of the loop (ramps, watchdog) replay exactly.
pub fn run_stepped_at<D: HapticDevice>(
    servo: &mut Servo<D>,
    clock: &Clock,
    times: &[f64],
    between: impl FnMut(u64, f64),
) -> RunStats {
    stepped(servo, clock, times.len() as u64, |k| times[k as usize], between)
}

fn stepped<D: HapticDevice>(
    servo: &mut Servo<D>,
    clock: &Clock,
    ticks: u64,
    time_of: impl Fn(u64) -> f64,
    mut between: impl FnMut(u64, f64),
) -> RunStats {
    let mut compute = Histogram::new();
    clock.set_ns(0);
    servo.device.begin();
    let t_begin = monotonic_ns();
    for k in 0..ticks {
        let t = time_of(k);
        clock.set_ns((t * 1e9).round() as u64);
        let begun = monotonic_ns();
        let rec = servo.tick(t, 0.0);
        compute.add(servo.written_ns.saturating_sub(begun) as f64 * 1e-9);
        servo.publish_waiting(rec);
        between(k, t);
    }
    let wall = (monotonic_ns() - t_begin) as f64 * 1e-9;
    let mut lateness = Histogram::new();
    lateness.add(0.0);
    RunStats {
        ticks,
        wall_time: wall,
        lateness,
        compute,
        deadline_misses: 0,
        skipped: 0,
        spin: 0.0,
        rt_policy: RtPolicy { policy: "stepped (simulated clock)".into(), fifo: false, memory_locked: false, latency_qos: false },
    }
}
