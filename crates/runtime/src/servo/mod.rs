//! The servo loop, laid out as MuJoCo's pipeline: a constant [`LoopModel`] (the device, the
//! loop's settings, the workspace) and the [`LoopData`] the ticks change (safety, the run's
//! course, the estimator, the scene table and its state, the accounts, a live session's side),
//! with the tick's own working values in [`TickData`] (`data`). A tick is nine stages of one
//! shape, `(model, data, device)` (`stages`): apply (a live session's scene installs and
//! clear requests) → sense (read the sensors, check them) → gate (whether force may reach the
//! hand) → estimate (kinematics, the filtered velocity, θ̈) → command (the scene's force plus
//! the external force) → limit (safety on the force, τ_g) → torque (τ = Jᵀ F + τ_g +
//! feed-forward within the motor limits) → actuate (write) → account (the run's figures); then
//! its record, and a live session's latest state (`show`). No heap allocation and no lock in
//! a tick: parameters come through a triple buffer, records leave through an SPSC ring, scenes
//! arrive through the servo's ports (`ports`, `latest`). The runners (`runners`) drive the
//! same tick in real time or stepped.

pub mod data;
pub mod latest;
pub mod ports;
mod ripple;
mod runners;
pub mod stages;
mod stop;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rcube_model::Device;
use serde::{Deserialize, Serialize};

use crate::control::ControlParams;
use crate::safety::Safety;
use crate::telemetry::TickRecord;
use crate::velocity::VelocityConfig;
use data::{LoopData, LoopModel};
use ports::{LiveLink, MAX_SCENES};
use rcube_hal::{zero_and_disable, HapticDevice};
use rcube_render::{Scene, SceneState};

pub use data::TickData;
pub use ripple::Ripple;
pub use runners::{run_realtime, run_stepped, run_stepped_at, zero_on_panic, RunStats};
pub use stop::Stop;

/// The loop's own settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ServoConfig {
    /// The servo rate (Hz): below 100 Hz a haptic loop renders nothing stiff, above 100 kHz no
    /// device's sensors keep up.
    #[schemars(range(min = RATE_RANGE.0, max = RATE_RANGE.1), extend("unit" = "Hz"))]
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

/// The servo rates a session may run at (Hz): a haptic loop below 100 Hz renders nothing
/// stiff, and above 100 kHz no device's sensors keep up.
pub const RATE_RANGE: (f64, f64) = (100.0, 100_000.0);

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

pub struct Servo<D: HapticDevice> {
    /// What is constant for the run (mjModel).
    pub model: LoopModel,
    pub device: D,
    params: triple_buffer::Output<ControlParams>,
    ring: Option<rtrb::Producer<TickRecord>>,
    /// What the ticks change (mjData).
    pub data: LoopData,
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
        let model = LoopModel::new(model, config);
        let mut safety = safety;
        safety.set_period(model.period);
        let data = LoopData::new(&model, safety);
        Servo { model, device, params, ring, data }
    }

    /// The table of scenes that `ControlParams::scene` indexes (set before running).
    pub fn with_scenes(mut self, scenes: Vec<Arc<Scene>>) -> Servo<D> {
        let most = scenes.iter().map(|s| s.objects().len()).max().unwrap_or(0);
        let sc = &mut self.data.scene;
        sc.state = SceneState::with_capacity(most);
        sc.table = scenes;
        sc.bound = None;
        self
    }

    /// A live session's link; room is reserved for its scenes (a tick never grows the table).
    pub fn with_live(mut self, link: LiveLink) -> Servo<D> {
        let table = &mut self.data.scene.table;
        table.reserve(MAX_SCENES.saturating_sub(table.len()));
        self.data.live.link = Some(link);
        self
    }

    /// The flag an operator's stop sets (`Stop`).
    pub fn with_stop(mut self, stop: Arc<AtomicBool>) -> Servo<D> {
        self.data.run.stop = Some(stop);
        self
    }

    /// An operator's stop has run its course: the runners end here.
    pub fn stop_finished(&self) -> bool {
        self.data.safety.stop_finished(self.data.run.last_time)
    }

    pub fn scenes(&self) -> &[Arc<Scene>] {
        &self.data.scene.table
    }

    pub fn safety(&self) -> &Safety {
        &self.data.safety
    }

    pub fn accounts(&self) -> &Accounts {
        &self.data.account.accounts
    }

    pub fn config(&self) -> &ServoConfig {
        &self.model.config
    }

    pub fn period(&self) -> f64 {
        self.model.period
    }

    /// CLOCK_MONOTONIC when the last tick wrote its torque (ns).
    pub fn written_ns(&self) -> u64 {
        self.data.run.written_ns
    }

    /// One tick, started `lateness` (s) after its release point `scheduled` (session s): its
    /// stages in order, then its record, whose compute time the runner fills in.
    pub fn tick(&mut self, scheduled: f64, lateness: f64) -> TickRecord {
        let params = *self.params.read();
        self.data.run.last_time = scheduled;
        self.data.tick = TickData::new(scheduled, lateness, params);
        for stage in stages::stages::<D>() {
            stage(&self.model, &mut self.data, &mut self.device);
        }
        stages::record(&self.model, &mut self.data)
    }

    /// Push a record to the recording thread; never blocks.
    #[inline]
    pub fn publish(&mut self, rec: TickRecord) {
        stages::show(&mut self.data, &rec);
        if let Some(ring) = self.ring.as_mut() {
            if ring.push(rec).is_err() {
                self.data.account.accounts.dropped_records += 1;
            }
        }
    }

    /// Push a record, waiting for room: for the stepped runner, which has no deadline to keep
    /// and whose telemetry must be complete (a deterministic run loses no record).
    pub fn publish_waiting(&mut self, mut rec: TickRecord) {
        stages::show(&mut self.data, &rec);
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
