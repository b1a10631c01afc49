//! The loop's model and data, as MuJoCo's mjModel and mjData: [`LoopModel`] is what is
//! constant for a run, [`LoopData`] what the ticks change, grouped by the stage that owns
//! each part, with the tick's own working values in [`TickData`]. Every stage is a plain
//! function `(model, data, device)` (`stages`).

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rcube_hal::JointReading;
use rcube_model::{Device, Vector3};
use rcube_render::{DesiredMotion, Scene, SceneState};

use super::ports::LiveLink;
use super::ripple::Ripple;
use super::{Accounts, ServoConfig};
use crate::control::ControlParams;
use crate::safety::Safety;
use crate::velocity::Estimator;
use rcube_model::Configuration;

/// What is constant for a run: the device, the loop's settings, its period, the workspace.
pub struct LoopModel {
    pub device: Arc<Device>,
    pub config: ServoConfig,
    /// 1 / rate (s).
    pub period: f64,
    /// The workspace cube in R ([min, max] per axis, m) and its centre in W.
    pub bounds: [[f64; 2]; 3],
    pub centre_w: Vector3<f64>,
}

impl LoopModel {
    pub fn new(device: Arc<Device>, config: ServoConfig) -> LoopModel {
        let bounds = device.workspace_bounds();
        let centre_w = device.c_wr * device.workspace_center();
        LoopModel { period: 1.0 / config.rate_hz, bounds, centre_w, config, device }
    }
}

/// The run's course: the tick count, the last reading, the operator's stop, whether force
/// reaches the hand and the encoders' zero is known.
pub struct RunData {
    pub tick: u64,
    /// The session time of the last tick.
    pub last_time: f64,
    pub last_reading: JointReading,
    /// Set from outside to stop (an operator's Ctrl-C, SIGTERM): the stop's ramps run, then
    /// the runners end.
    pub stop: Option<Arc<AtomicBool>>,
    /// Whether force reached the hand last tick (`stages::gate`): the first tick it does again
    /// starts it afresh.
    pub forces_on: bool,
    /// The device knows its encoders' zero: until then no torque at all.
    pub homed: bool,
    /// CLOCK_MONOTONIC when the last torque was written (ns): the end of the tick's compute.
    pub written_ns: u64,
}

/// The estimate stage's state: the velocity estimator, and θ̈ from successive velocities.
pub struct EstimateData {
    pub estimator: Estimator,
    /// The filtered velocity and its sensor time, for θ̈.
    pub prev_dtheta: Option<([f64; 3], f64)>,
    /// θ̈ through its low-pass (rad/s²).
    pub ddtheta: [f64; 3],
}

/// The scene table and its rendering state. A live session's `apply` stage installs scenes
/// into the table between ticks; a tick only indexes into it.
pub struct SceneData {
    /// The scenes `ControlParams::scene` indexes.
    pub table: Vec<Arc<Scene>>,
    /// The scenes' working state, sized for the largest (a tick does not allocate), and the
    /// table index it is bound to.
    pub state: SceneState,
    pub bound: Option<usize>,
    /// The hold's spring anchor (W, absolute), moving toward its target.
    pub hold_anchor: Option<Vector3<f64>>,
    pub hold_moving: bool,
}

/// The account stage's memory of the previous tick, for the run's figures.
pub struct AccountData {
    pub accounts: Accounts,
    pub ripple: Box<Ripple>,
    /// The previous tick's start (session s), applied force (W, N) with the handle's position
    /// then (W, m), and limit flags (force, torque, thermal).
    pub prev_start: Option<f64>,
    pub prev_force: (Vector3<f64>, Vector3<f64>),
    pub prev_limited: (bool, bool, bool),
}

/// A live session's side of the loop: its ports, the requests it handled, what its clients see.
pub struct LiveData {
    /// The ports (the latest state out, scenes and poses in); None outside a live session.
    pub link: Option<LiveLink>,
    /// The last clear request handled, and the fault bit that refused it (0: cleared).
    pub cleared: u32,
    pub clear_refused: u32,
    /// The window of `LiveState::late_peak`: ticks in it and its greatest lateness so far;
    /// the last complete window's.
    pub late_window: (u32, f64),
    pub late_peak: f64,
    /// The external force's update last applied, and when its first tick wrote (ns).
    pub applied: (u64, u64),
    /// Whether the last tick's parameters asked for gravity compensation.
    pub gravity_on: bool,
    /// The external force applied last tick (W, N), the last hand-over seen, and the blend
    /// under way from it (the force it starts from, W, and when, session s).
    pub external_w: [f64; 3],
    pub takeover: u32,
    pub blend: Option<([f64; 3], f64)>,
}

/// What the ticks change and the next one reads.
pub struct LoopData {
    pub safety: Safety,
    pub run: RunData,
    pub estimate: EstimateData,
    pub scene: SceneData,
    pub account: AccountData,
    pub live: LiveData,
    /// The tick under way.
    pub tick: TickData,
}

impl LoopData {
    pub fn new(m: &LoopModel, safety: Safety) -> LoopData {
        LoopData {
            safety,
            run: RunData {
                tick: 0,
                last_time: 0.0,
                last_reading: JointReading::default(),
                stop: None,
                forces_on: false,
                homed: true,
                written_ns: 0,
            },
            estimate: EstimateData {
                estimator: m.config.estimator().estimator(m.period, m.device.encoder_quantum),
                prev_dtheta: None,
                ddtheta: [0.0; 3],
            },
            scene: SceneData {
                table: Vec::new(),
                state: SceneState::with_capacity(0),
                bound: None,
                hold_anchor: None,
                hold_moving: false,
            },
            account: AccountData {
                accounts: Accounts { max_winding_temp: f64::NAN, ..Accounts::default() },
                ripple: Box::new(Ripple::new(m.config.rate_hz)),
                prev_start: None,
                prev_force: (Vector3::zeros(), Vector3::zeros()),
                prev_limited: (false, false, false),
            },
            live: LiveData {
                link: None,
                cleared: 0,
                clear_refused: 0,
                late_window: (0, 0.0),
                late_peak: 0.0,
                applied: (u64::MAX, 0),
                gravity_on: false,
                external_w: [0.0; 3],
                takeover: 0,
                blend: None,
            },
            tick: TickData::new(0.0, 0.0, ControlParams::default()),
        }
    }
}

/// A tick's working data: what each stage computes for the ones after it.
#[derive(Clone, Copy)]
pub struct TickData {
    /// The release point (session s) and how late the tick began (s).
    pub scheduled: f64,
    pub lateness: f64,
    pub params: ControlParams,
    pub reading: JointReading,
    /// The external force this tick, a hand-over's blend applied (W, N).
    pub external_w: Option<[f64; 3]>,
    /// The configuration at the measured θ, and J = diag(l_i1 cos θ_i) (eq. 4).
    pub cfg: Option<Configuration>,
    pub jd: Vector3<f64>,
    /// Filtered θ̇ (rad/s) and θ̈ (rad/s², zero before two velocities); handle velocity in R
    /// and W; position in W, and relative to the workspace centre (m).
    pub dtheta: [f64; 3],
    pub ddtheta: Vector3<f64>,
    pub v_r: Vector3<f64>,
    pub v_w: Vector3<f64>,
    pub x_w: Vector3<f64>,
    pub rel: Vector3<f64>,
    /// The commanded force (W): the scene's and the external force's sum; the scene's alone;
    /// and the motion an ice slide drives the handle along.
    pub force_cmd_w: [f64; 3],
    pub force_scene_w: [f64; 3],
    /// The scene waits for a small force at start: it has objects to touch, and no field with
    /// a stiffness.
    pub contact: bool,
    pub desired: Option<DesiredMotion>,
    /// The deepest contact's proxy (W, absolute, m; the handle without contact), its
    /// penetration (m) and how many objects the handle touches, for the views.
    pub proxy_w: [f64; 3],
    pub penetration: f64,
    pub contacts: u32,
    /// The force limited by safety (R, N), for the torque stage.
    pub force_r: [f64; 3],
    /// Safety's scales of the scene's force and the external force (ramps, watchdog), and of the
    /// torque (motor limits).
    pub force_scale: f64,
    pub external_scale: f64,
    pub torque_scale: f64,
    /// The gravity compensation τ_g (zero when off), and the torque written (N·m).
    pub tau_g: Vector3<f64>,
    pub torque: [f64; 3],
    /// The force applied to the hand after safety (W, N), from the torque written.
    pub force_w: Vector3<f64>,
    /// Whether force may reach the hand this tick (`gate`); whether nothing at all is written
    /// (disabled, or not homed).
    pub forces_on: bool,
    pub silent: bool,
}

impl TickData {
    pub fn new(scheduled: f64, lateness: f64, params: ControlParams) -> TickData {
        TickData {
            scheduled,
            lateness,
            params,
            reading: JointReading::default(),
            external_w: None,
            cfg: None,
            jd: Vector3::zeros(),
            dtheta: [0.0; 3],
            ddtheta: Vector3::zeros(),
            v_r: Vector3::zeros(),
            v_w: Vector3::zeros(),
            x_w: Vector3::zeros(),
            rel: Vector3::zeros(),
            force_cmd_w: [0.0; 3],
            force_scene_w: [0.0; 3],
            contact: false,
            desired: None,
            proxy_w: [f64::NAN; 3],
            penetration: 0.0,
            contacts: 0,
            force_r: [0.0; 3],
            force_scale: 0.0,
            external_scale: 0.0,
            torque_scale: 0.0,
            tau_g: Vector3::zeros(),
            torque: [0.0; 3],
            force_w: Vector3::zeros(),
            forces_on: true,
            silent: false,
        }
    }

    pub fn cfg(&self) -> &Configuration {
        self.cfg.as_ref().expect("estimate runs before the stages that use the configuration")
    }
}
