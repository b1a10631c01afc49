//! The servo loop. A tick is six stages over the loop's state (`stages`): sense (read the
//! sensors, check them) → estimate (kinematics, filtered velocity) → command (the scene's force
//! plus the external force) → limit (safety, τ = Jᵀ F + τ_g + feed-forward, the torque
//! limits) → actuate (write) → account (the run's figures, a telemetry record). No heap
//! allocation and no lock in a tick: parameters come through a triple buffer, records leave
//! through an SPSC ring. The runners (`runners`) drive the same tick in real time or stepped.
//!
//! Like MuJoCo's mjModel / mjData, `Servo` keeps what is constant for a run (the model, the
//! workspace bounds, the scene table) apart from what a tick changes (`LoopState`), and a
//! tick's intermediate values live in a `TickData`.
//!
//! A live session (`live`) adds a stage before the six: `apply` takes the scenes loaded for
//! it outside the loop and the client's operating mode and clear requests; `gate` decides
//! whether force reaches the hand this tick (enabled, and the presence switch closed where the
//! device has one). The tick then writes its latest state for the clients.

mod ripple;
mod runners;
mod stages;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rcube_model::{Device, Vector3};
use serde::{Deserialize, Serialize};

use crate::control::ControlParams;
use crate::device::{zero_and_disable, HapticDevice, JointReading};
use crate::live::link::{LiveLink, MAX_SCENES};
use crate::render::{Scene, SceneState};
use crate::safety::Safety;
use crate::telemetry::TickRecord;
use crate::velocity::{Estimator, VelocityConfig};

pub use ripple::Ripple;
pub use runners::{run_realtime, run_stepped, run_stepped_at, zero_on_panic, RunStats};
pub use stages::TickData;

/// The loop's own settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ServoConfig {
    /// The servo rate (Hz): below 100 Hz a haptic loop renders nothing stiff, above 100 kHz no
    /// device's sensors keep up.
    #[schemars(range(min = crate::session::plan::RATE_RANGE.0, max = crate::session::plan::RATE_RANGE.1), extend("unit" = "Hz"))]
    pub rate_hz: f64,
    /// The velocity estimator (`velocity`); a session takes its device's by default.
    pub velocity: VelocityConfig,
    /// Recordings before format 3: the cutoff of the filtered estimator they ran with (Hz).
    /// Given, it selects that estimator (and `velocity` must then be left out).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(extend("exclusiveMinimum" = 0, "unit" = "Hz"))]
    pub velocity_cutoff_hz: Option<f64>,
    /// The cutoff of the first-order low-pass on the feed-forward's θ̈ (Hz), a difference of
    /// filtered velocities: unfiltered it is mostly encoder noise (kilonewton-per-metre bursts
    /// on the hand). 50 Hz lags the paper's 7 Hz motion by 8°. None: unfiltered, as the
    /// recordings before this setting ran (a recording without it replays so).
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0, "unit" = "Hz"))]
    pub acceleration_cutoff_hz: Option<f64>,
}

/// The feed-forward's θ̈ low-pass (Hz).
pub const ACCELERATION_CUTOFF_HZ: f64 = 50.0;

impl Default for ServoConfig {
    fn default() -> Self {
        ServoConfig {
            rate_hz: 10_000.0,
            velocity: VelocityConfig::default(),
            velocity_cutoff_hz: None,
            acceleration_cutoff_hz: Some(ACCELERATION_CUTOFF_HZ),
        }
    }
}

impl ServoConfig {
    /// The estimator the loop runs: the legacy cutoff's filtered one where given.
    pub fn estimator(&self) -> VelocityConfig {
        match self.velocity_cutoff_hz {
            Some(cutoff_hz) => VelocityConfig::Filtered { cutoff_hz },
            None => self.velocity,
        }
    }
}

/// What the loop adds up over a run, on the real elapsed time between ticks.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Accounts {
    /// The largest force applied to the hand (N) and torque written (N·m).
    pub max_force: f64,
    pub max_torque: f64,
    /// The deepest penetration into a scene object (m).
    pub max_penetration: f64,
    /// ∫ F·v dt: the energy the device gave the hand (J), F applied after safety, over the
    /// handle's measured displacement by the trapezoid, Σ ½ (F_k + F_k+1)·Δx.
    pub energy_to_hand: f64,
    /// Time the force limit / the torque limits were acting (s), likewise.
    pub force_limited_s: f64,
    pub torque_limited_s: f64,
    /// Time the thermal derating cut a torque (s), and the hottest winding estimate (°C; NaN
    /// without a thermal model).
    pub thermal_limited_s: f64,
    pub max_winding_temp: f64,
    /// Telemetry records the ring had no room for.
    pub dropped_records: u64,
    /// The force's high-frequency part (`ripple`): RMS (N), None before the handle moved.
    pub force_ripple_rms: Option<f64>,
}

/// What a tick changes and the next one reads.
pub struct LoopState {
    pub safety: Safety,
    estimator: Estimator,
    ripple: Box<Ripple>,
    /// The filtered velocity and its sensor time, for θ̈.
    prev_dtheta: Option<([f64; 3], f64)>,
    /// The feed-forward's θ̈ (rad/s²) and the cutoff of its low-pass (Hz; None: unfiltered).
    ddtheta: [f64; 3],
    acceleration_cutoff: Option<f64>,
    last_reading: JointReading,
    /// The scenes' working state, sized for the largest (a tick does not allocate), and the
    /// table index it is bound to.
    scene_state: SceneState,
    bound: Option<usize>,
    /// The previous tick's start (session s), applied force (W, N) with the handle's position
    /// then (W, m), and limit flags, for the accounts.
    prev_start: Option<f64>,
    prev_force: (Vector3<f64>, Vector3<f64>),
    prev_limited: (bool, bool, bool),
    pub accounts: Accounts,
    tick: u64,
    /// CLOCK_MONOTONIC when the last torque was written (ns): the end of the tick's compute.
    written_ns: u64,
    /// Set from outside to stop (an operator's Ctrl-C, SIGTERM): the stop's ramps run, then
    /// the runners end.
    stop: Option<Arc<AtomicBool>>,
    /// The session time of the last tick.
    last_time: f64,
    /// Whether force reached the hand last tick (`stages::gate`): the first tick it does again
    /// starts it afresh.
    forces_on: bool,
    /// The device knows its encoders' zero: until then no torque at all.
    homed: bool,
    /// The last clear request handled, and the fault bit that refused it (0: cleared).
    cleared: u32,
    clear_refused: u32,
    /// The hold's spring anchor (W, absolute), moving toward its target.
    hold_anchor: Option<Vector3<f64>>,
    hold_moving: bool,
    /// The window of `LiveState::late_peak`: ticks in it and its greatest lateness so far;
    /// the last complete window's.
    late_window: (u32, f64),
    late_peak: f64,
    /// The external force's update last applied, and when its first tick wrote (ns).
    applied: (u64, u64),
    /// A live session's link: the latest state out, scenes in.
    live: Option<LiveLink>,
    /// Whether the last tick's parameters asked for gravity compensation.
    gravity_on: bool,
}

pub struct Servo<D: HapticDevice> {
    model: Arc<Device>,
    pub device: D,
    params: triple_buffer::Output<ControlParams>,
    ring: Option<rtrb::Producer<TickRecord>>,
    pub config: ServoConfig,
    /// The workspace cube in R ([min, max] per axis, m) and its centre in W.
    bounds: [[f64; 2]; 3],
    centre_w: Vector3<f64>,
    /// The scenes `ControlParams::scene` indexes, preloaded (a tick only indexes into them).
    scenes: Vec<Arc<Scene>>,
    pub state: LoopState,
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
        let bounds = model.workspace_bounds();
        let centre_w = model.c_wr * model.workspace_center();
        let mut safety = safety;
        safety.set_period(1.0 / config.rate_hz);
        let state = LoopState {
            safety,
            ripple: Box::new(Ripple::new(config.rate_hz)),
            estimator: config.estimator().estimator(1.0 / config.rate_hz, model.encoder_quantum),
            prev_dtheta: None,
            ddtheta: [0.0; 3],
            acceleration_cutoff: config.acceleration_cutoff_hz,
            last_reading: JointReading::default(),
            scene_state: SceneState::with_capacity(0),
            bound: None,
            prev_start: None,
            prev_force: (Vector3::zeros(), Vector3::zeros()),
            prev_limited: (false, false, false),
            accounts: Accounts { max_winding_temp: f64::NAN, ..Accounts::default() },
            tick: 0,
            written_ns: 0,
            stop: None,
            last_time: 0.0,
            forces_on: false,
            homed: true,
            cleared: 0,
            clear_refused: 0,
            hold_anchor: None,
            hold_moving: false,
            late_window: (0, 0.0),
            late_peak: 0.0,
            applied: (u64::MAX, 0),
            live: None,
            gravity_on: false,
        };
        Servo { model, device, params, ring, config, bounds, centre_w, scenes: Vec::new(), state }
    }

    /// The table of scenes that `ControlParams::scene` indexes (set before running).
    pub fn with_scenes(mut self, scenes: Vec<Arc<Scene>>) -> Servo<D> {
        let most = scenes.iter().map(|s| s.objects().len()).max().unwrap_or(0);
        self.state.scene_state = SceneState::with_capacity(most);
        self.scenes = scenes;
        self.state.bound = None;
        self
    }

    /// A live session's link; room is reserved for its scenes (a tick never grows the table).
    pub fn with_live(mut self, link: LiveLink) -> Servo<D> {
        self.scenes.reserve(MAX_SCENES.saturating_sub(self.scenes.len()));
        self.state.live = Some(link);
        self
    }

    /// The flag an operator's stop sets (`session::Stop`).
    pub fn with_stop(mut self, stop: Arc<AtomicBool>) -> Servo<D> {
        self.state.stop = Some(stop);
        self
    }

    /// An operator's stop has run its course: the runners end here.
    pub fn stop_finished(&self) -> bool {
        self.state.safety.stop_finished(self.state.last_time)
    }

    pub fn scenes(&self) -> &[Arc<Scene>] {
        &self.scenes
    }

    pub fn safety(&self) -> &Safety {
        &self.state.safety
    }

    pub fn accounts(&self) -> &Accounts {
        &self.state.accounts
    }

    pub fn period(&self) -> f64 {
        1.0 / self.config.rate_hz
    }

    /// One tick, started `lateness` (s) after its release point `scheduled` (session s). The
    /// record's compute time is filled in by the runner.
    pub fn tick(&mut self, scheduled: f64, lateness: f64) -> TickRecord {
        let params = *self.params.read();
        self.state.last_time = scheduled;
        let mut d = TickData::new(scheduled, lateness, params);
        stages::apply(&mut self.scenes, &mut self.state, &d);
        stages::sense(&mut self.device, &mut self.state, &mut d);
        stages::gate(&mut self.state, &mut d);
        stages::estimate(&self.model, self.centre_w, &mut self.state, &mut d);
        stages::command(&self.scenes, self.period(), &mut self.state, &mut d);
        stages::limit(&self.model, &self.bounds, self.period(), &mut self.state, &mut d);
        stages::actuate(&mut self.device, &mut self.state, &mut d);
        stages::account(&self.model, &mut self.state, &d)
    }

    /// Push a record to the recording thread; never blocks.
    #[inline]
    pub fn publish(&mut self, rec: TickRecord) {
        stages::show(&mut self.state, &rec);
        if let Some(ring) = self.ring.as_mut() {
            if ring.push(rec).is_err() {
                self.state.accounts.dropped_records += 1;
            }
        }
    }

    /// Push a record, waiting for room: for the stepped runner, which has no deadline to keep
    /// and whose telemetry must be complete (a deterministic run loses no record).
    pub fn publish_waiting(&mut self, mut rec: TickRecord) {
        stages::show(&mut self.state, &rec);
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

/// However the servo goes away (its run returned or failed, a panic unwound the thread that
/// owns it), the motors are left at zero torque and the amplifiers off.
impl<D: HapticDevice> Drop for Servo<D> {
    fn drop(&mut self) {
        zero_and_disable(&mut self.device);
    }
}
