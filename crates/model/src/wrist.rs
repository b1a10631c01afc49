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

/// A potentiometer calibration fitted from known poses: per joint, the least-squares line
/// q = gain · (reading − offset) through the (reading, angle) pairs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    pub gain: [f64; 3],
    pub offset: [f64; 3],
    /// RMS residual of each joint's fit (rad).
    pub rms_residual: [f64; 3],
}

/// Fit gains and offsets from `readings[k]` taken at known joint angles `angles[k]` (rad).
/// Needs at least two poses with different readings on every joint.
pub fn calibrate(readings: &[[f64; 3]], angles: &[[f64; 3]]) -> Result<Calibration, String> {
    if readings.len() != angles.len() {
        return Err(format!("{} readings but {} known poses", readings.len(), angles.len()));
    }
    if readings.len() < 2 {
        return Err(format!("a calibration needs at least 2 known poses, got {}", readings.len()));
    }
    let n = readings.len() as f64;
    let mut cal = Calibration { gain: [0.0; 3], offset: [0.0; 3], rms_residual: [0.0; 3] };
    for j in 0..3 {
        let (mut sr, mut sq, mut srr, mut srq) = (0.0, 0.0, 0.0, 0.0);
        for (r, q) in readings.iter().zip(angles) {
            if !(r[j].is_finite() && q[j].is_finite()) {
                return Err(format!("joint {}: a reading or an angle is not finite", j + 4));
            }
            sr += r[j];
            sq += q[j];
            srr += r[j] * r[j];
            srq += r[j] * q[j];
        }
        let var = srr - sr * sr / n;
        if var <= 1e-12 * srr.max(1.0) {
            return Err(format!("joint {}: the poses give the same reading, so its gain cannot be fitted", j + 4));
        }
        // q = a r + b with a = gain, b = −gain · offset.
        let a = (srq - sr * sq / n) / var;
        let b = (sq - a * sr) / n;
        if a == 0.0 {
            return Err(format!("joint {}: the fitted gain is zero", j + 4));
        }
        cal.gain[j] = a;
        cal.offset[j] = -b / a;
        let ss: f64 = readings.iter().zip(angles).map(|(r, q)| (a * r[j] + b - q[j]).powi(2)).sum();
        cal.rms_residual[j] = (ss / n).sqrt();
    }
    Ok(cal)
}
