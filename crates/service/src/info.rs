//! The `info` and `model` queryables' answers: JSON with a `format_version`, documented in
//! docs/SERVICE.md. `info` is what CHAI3D's cHapticDeviceInfo gives and more (the stiffness the
//! device renders passively, from the report's passivity condition); `model` is what Force
//! Dimension's users asked for: the mass matrix, the Jacobian and the apparent mass at the hand,
//! at the current pose.

use rcube_model::{dynamics, kinematics, Device, Matrix3, Vector3};
use rcube_runtime::live::{LiveSession, LiveState};
use rcube_runtime::render::passivity;
use serde_json::{json, Value};

use crate::keys::KEYS;
use crate::msgs::{MOTOR_THERMAL_MSG, OPERATING_STATE_MSG};

pub const INFO_FORMAT: u32 = 1;
pub const MODEL_FORMAT: u32 = 1;

/// The `state_command` values.
pub const STATE_COMMANDS: [&str; 8] =
    ["enable", "disable", "pause", "resume", "clear", "release", "gravity_compensation_on", "gravity_compensation_off"];

fn rows(m: &Matrix3<f64>) -> Value {
    json!((0..3).map(|i| (0..3).map(|j| m[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>())
}

pub struct InfoArgs<'a> {
    pub name: &'a str,
    pub publish_hz: f64,
    pub lease_timeout: f64,
    pub telemetry: bool,
    pub backend: &'a str,
    pub measured_stiffness: Option<f64>,
}

pub fn info(live: &LiveSession, a: &InfoArgs) -> Value {
    let dev = live.device();
    let l = &live.limits;
    let centre = dev.c_wr * dev.workspace_center();
    let b = passivity::handle_damping(dev);
    let k = |rate: f64| b.map(|b| passivity::k_max(b, 0.0, rate));
    let inputs = dev.params.inputs.as_ref();
    let cfg = live.safety();
    json!({
        "format_version": INFO_FORMAT,
        "name": a.name,
        "device": dev.params.name,
        "backend": a.backend,
        // The device file the service runs on, for a client to build the same model (views).
        "device_toml": rcube_model::device_file::to_toml_string(&dev.params),
        "view_hz": a.publish_hz / crate::publish::view_every(a.publish_hz) as f64,
        "servo_rate_hz": l.rate_hz,
        "publish_hz": a.publish_hz,
        "telemetry": a.telemetry,
        "frames": {
            "world": "W: z up against gravity; every key's frame unless it says otherwise",
            "device": "R: the device's own frame, x_R = C_WR^T x_W",
            "c_wr": rows(&dev.c_wr),
        },
        "workspace": {
            "centre_w_m": [centre[0], centre[1], centre[2]],
            "cube_r_m": l.bounds_r,
        },
        "limits": {
            "max_force_n": l.max_force,
            "max_torque_nm": cfg.max_torque,
            "max_velocity_m_s": cfg.max_velocity,
            "watchdog_timeout_s": cfg.watchdog_timeout,
            "watchdog_ramp_s": cfg.watchdog_ramp,
            "absurd_force_n": rcube_runtime::live::ABSURD_FORCE_FACTOR * l.max_force,
        },
        "stiffness_passive_n_per_m": {
            "device_damping_n_s_per_m": b,
            "at_servo_rate": k(l.rate_hz),
            "at_publish_rate": k(a.publish_hz),
            "condition": "Colgate and Schenkel: K < 2 b / T for a spring with no virtual damping",
            "measured_stable_at_servo_rate": a.measured_stiffness,
            "measured": if a.measured_stiffness.is_some() {
                "the measured Z-width (rcube zwidth) on the twin, with the hand: the largest wall stiffness rendered stably"
            } else {
                "not measured: run rcube zwidth (its map is cached per device file)"
            },
        },
        "hold": {
            "stiffness_n_per_m": rcube_runtime::live::HOLD_STIFFNESS,
            "damping_n_s_per_m": rcube_runtime::live::HOLD_DAMPING,
            "speed_m_s": rcube_runtime::live::HOLD_SPEED,
        },
        "buttons": inputs.map_or(0, |i| i.buttons),
        "presence_switch": inputs.is_some_and(|i| i.presence_switch),
        "lease_timeout_s": a.lease_timeout,
        "state_commands": STATE_COMMANDS,
        "keys": KEYS.iter().map(|k| json!({
            "key": crate::keys::key(a.name, k.suffix), "role": k.role.name(), "type": k.ty, "frame": k.frame, "doc": k.doc,
        })).collect::<Vec<_>>(),
        "message_definitions": {
            "rcube_msgs/msg/OperatingState": OPERATING_STATE_MSG,
            "rcube_msgs/msg/MotorThermal": MOTOR_THERMAL_MSG,
        },
    })
}

/// The model at the state's pose: M(θ) (joint space, kg·m²), J (θ̇ → wrist velocity in R, and
/// in W), and the apparent mass at the hand Λ = J⁻ᵀ M J⁻¹ (R, and C Λ Cᵀ in W, kg).
pub fn model(dev: &Device, st: &LiveState) -> Value {
    let th = Vector3::from(st.rec.theta);
    let m = dynamics::mass_matrix(dev, &th);
    let j = kinematics::jacobian(dev, &th);
    let jw = dev.c_wr * j;
    let lambda = j.try_inverse().map(|ji| ji.transpose() * m * ji);
    let z = Vector3::zeros();
    let g = dynamics::inverse_dynamics(dev, &th, &z, &z, &z, true);
    json!({
        "format_version": MODEL_FORMAT,
        "tick": st.rec.tick,
        "time_s": st.rec.time,
        "theta_rad": st.rec.theta,
        "mass_matrix_kg_m2": rows(&m),
        "jacobian_r_m": rows(&j),
        "jacobian_w_m": rows(&jw),
        "apparent_mass_r_kg": lambda.as_ref().map(rows),
        "apparent_mass_w_kg": lambda.map(|l| rows(&(dev.c_wr * l * dev.c_wr.transpose()))),
        "gravity_torque_nm": [g[0], g[1], g[2]],
    })
}
