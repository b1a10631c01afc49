//! The feed-forward torque for a motion the device drives the handle along (an ice slide's
//! `DesiredMotion`), from the model's inverse dynamics, as the paper's dynamic analysis
//! intends: at the measured configuration θ, the desired joint rates θ̇_d = J⁻¹ v and
//! θ̈_d = J⁻¹ (a − J̇ θ̇_d) (v, a in R), then τ_ff = M(θ) θ̈_d + h(θ, θ̇_d). Gravity is left
//! out (the servo adds τ_g on its own), and so is the force on the hand (the controller's).
//! No allocation.

use rcube_model::{dynamics, kinematics, Configuration, Device, Vector3};

use super::ice::DesiredMotion;

/// τ_ff (N·m per actuator) for `desired` (W) at the configuration `cfg`; zero where the
/// Jacobian is singular (outside any valid device's joint range).
pub fn feedforward_torque(dev: &Device, cfg: &Configuration, desired: &DesiredMotion) -> Vector3<f64> {
    let to_r = dev.c_wr.transpose();
    let v_r = to_r * desired.velocity;
    let a_r = to_r * desired.acceleration;
    let Ok(dth) = kinematics::joint_velocity(dev, &cfg.theta, &v_r) else { return Vector3::zeros() };
    let Ok(ddth) = kinematics::joint_acceleration(dev, &cfg.theta, &dth, &a_r) else { return Vector3::zeros() };
    dynamics::inverse_dynamics_at(dev, cfg, &dth, &ddth, &Vector3::zeros(), false)
}
