//! The passive serial spherical wrist (MODEL.md §3b): potentiometer readings → joint angles →
//! handle orientation. Its axes meet at W_r; the platform does not rotate, so the handle's
//! orientation in W is R_handle = R_a0(q4) · R_a1(q5) · R_a2(q6) (prototype: z, y, x).

use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};

use crate::device::Device;

/// q = gain · (reading − offset), per joint (rad).
pub fn joint_angles(dev: &Device, readings: &Vector3<f64>) -> Vector3<f64> {
    let w = &dev.params.wrist;
    Vector3::from_fn(|j, _| w.gain[j] * (readings[j] - w.offset[j]))
}

/// The readings that give joint angles q (inverse of `joint_angles`).
pub fn readings(dev: &Device, q: &Vector3<f64>) -> Vector3<f64> {
    let w = &dev.params.wrist;
    Vector3::from_fn(|j, _| q[j] / w.gain[j] + w.offset[j])
}

/// Handle orientation in W from the joint angles; the identity at q = 0.
pub fn handle_rotation(dev: &Device, q: &Vector3<f64>) -> Matrix3<f64> {
    let axes = &dev.params.wrist.axes;
    let r = |j: usize| Rotation3::from_axis_angle(&Unit::new_unchecked(axes[j].unit()), q[j]);
    (r(0) * r(1) * r(2)).into_inner()
}

/// The same as a unit quaternion (w, x, y, z), w ≥ 0.
pub fn handle_quaternion(dev: &Device, q: &Vector3<f64>) -> [f64; 4] {
    let rot = Rotation3::from_matrix_unchecked(handle_rotation(dev, q));
    let uq = UnitQuaternion::from_rotation_matrix(&rot);
    let (w, v) = (uq.w, uq.imag());
    let s = if w < 0.0 { -1.0 } else { 1.0 };
    [s * w, s * v.x, s * v.y, s * v.z]
}
