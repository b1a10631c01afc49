//! The state keys' messages from a live session's latest state. Stamps are CLOCK_REALTIME at
//! the tick that wrote the torque (ROS 2's convention), from the monotonic clock the loop
//! keeps and one offset sampled at the service's start.

use rcube_model::Device;
use rcube_runtime::live::LiveState;
use rcube_runtime::safety::FaultKind;

use crate::msgs::*;

/// CLOCK_REALTIME − CLOCK_MONOTONIC (s), sampled once.
pub fn realtime_offset() -> f64 {
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64());
    now - rcube_runtime::hal::clock::monotonic_ns() as f64 * 1e-9
}

fn header(stamp: Time, frame: &str) -> Header {
    Header { stamp, frame_id: frame.to_string() }
}

/// The stamp of the tick the state is from.
pub fn stamp(st: &LiveState, offset: f64) -> Time {
    Time::from_secs(st.written_ns as f64 * 1e-9 + offset)
}

pub fn measured_cp(st: &LiveState, t: Time) -> PoseStamped {
    let q = st.rec.quat; // (w, x, y, z)
    PoseStamped {
        header: header(t, "world"),
        pose: Pose { position: st.rec.pos_w.into(), orientation: Quaternion { x: q[1], y: q[2], z: q[3], w: q[0] } },
    }
}

pub fn measured_cv(st: &LiveState, t: Time) -> TwistStamped {
    TwistStamped { header: header(t, "world"), twist: Twist { linear: st.rec.vel_w.into(), angular: Vector3::default() } }
}

pub fn measured_cf(st: &LiveState, t: Time) -> WrenchStamped {
    WrenchStamped { header: header(t, "world"), wrench: Wrench { force: st.rec.force_w.into(), torque: Vector3::default() } }
}

pub const JOINT_NAMES: [&str; 3] = ["theta1", "theta2", "theta3"];

pub fn measured_js(st: &LiveState, t: Time) -> JointState {
    JointState {
        header: header(t, ""),
        name: JOINT_NAMES.map(String::from).to_vec(),
        position: st.rec.theta.to_vec(),
        velocity: st.rec.dtheta.to_vec(),
        effort: st.rec.torque.to_vec(),
    }
}

pub fn operating_state(st: &LiveState, t: Time) -> OperatingState {
    OperatingState {
        header: header(t, ""),
        state: st.operating_state().name().to_string(),
        is_homed: st.homed,
        is_busy: st.hold_moving,
        faults: FaultKind::from_bits(st.rec.latched_faults).map(|k| k.name().to_string()).collect(),
    }
}

pub const MOTOR_NAMES: [&str; 3] = ["motor1", "motor2", "motor3"];

pub fn motor_thermal(dev: &Device, st: &LiveState, t: Time) -> MotorThermal {
    MotorThermal {
        header: header(t, ""),
        name: MOTOR_NAMES.map(String::from).to_vec(),
        winding_temperature: st.rec.winding_temp.to_vec(),
        torque_limit: st.rec.torque_limit.to_vec(),
        max_winding: dev.params.thermal.as_ref().map_or(f64::NAN, |th| th.max_winding),
    }
}

/// The handle's buttons in order (1 pressed), and the presence switch last where there is one.
pub fn buttons(dev: &Device, st: &LiveState, t: Time) -> Joy {
    let n = dev.params.inputs.as_ref().map_or(0, |i| i.buttons);
    let mut b: Vec<i32> = (0..n).map(|k| ((st.rec.buttons >> k) & 1) as i32).collect();
    if st.rec.presence >= 0 {
        b.push(st.rec.presence as i32);
    }
    Joy { header: header(t, ""), axes: Vec::new(), buttons: b }
}

/// The most `view` messages a second: a 3D view redraws at 60 Hz at best.
pub const VIEW_HZ: f64 = 60.0;

/// Every k-th state published goes to the views too: VIEW_HZ at most.
pub fn view_every(publish_hz: f64) -> u64 {
    (publish_hz / VIEW_HZ).ceil().max(1.0) as u64
}
