//! Kinematics of the R-CUBE (paper eqs. 1-4). Each actuator moves the wrist point along its
//! own axis only: W_ri = S_i + l_i1 sin θ_i, so the Jacobian is diagonal.

use nalgebra::{Matrix3, Vector3};

use crate::device::Device;
use crate::error::ModelError;
use crate::real::sincos;

/// Forward kinematics: wrist point W_r in R (m). Defined for any θ (eq. 1's W_ri).
#[inline]
pub fn forward(dev: &Device, theta: &Vector3<f64>) -> Vector3<f64> {
    // The same sine as `Configuration::new`, so that both give the same wrist point to the bit.
    let p = &dev.params.legs;
    Vector3::from_fn(|i, _| p[i].s + p[i].l1 * sincos(theta[i]).0)
}

/// Inverse kinematics, eq. (4): θ_i = asin((W_ri − S_i)/l_i1). A point outside the workspace
/// cube, which the mechanical limits ±θ_iT/2 bound, is an error naming the point and the axis.
pub fn inverse(dev: &Device, p: &Vector3<f64>) -> Result<Vector3<f64>, ModelError> {
    let mut theta = Vector3::zeros();
    for i in 0..3 {
        if !p[i].is_finite() {
            return Err(ModelError::NotFinite { what: "wrist point", value: p[i] });
        }
        let l = &dev.params.legs[i];
        let half = dev.legs[i].half_side;
        let x = p[i] - l.s;
        // A few ulps of slack, so that FK of a joint limit maps back onto it.
        if x.abs() > half * (1.0 + 1e-12) + 1e-15 {
            return Err(ModelError::OutsideWorkspace {
                axis: i + 1,
                x_mm: p[0] * 1e3,
                y_mm: p[1] * 1e3,
                z_mm: p[2] * 1e3,
                value_mm: p[i] * 1e3,
                lo_mm: (l.s - half) * 1e3,
                hi_mm: (l.s + half) * 1e3,
                limit_deg: dev.legs[i].theta_max.to_degrees(),
            });
        }
        theta[i] = (x / l.l1).clamp(-1.0, 1.0).asin();
    }
    Ok(theta)
}

/// Diagonal of J(θ) = ∂W_r/∂θ = diag(l_i1 cos θ_i), eq. (3).
#[inline]
pub fn jacobian_diag(dev: &Device, theta: &Vector3<f64>) -> Vector3<f64> {
    let p = &dev.params.legs;
    Vector3::from_fn(|i, _| p[i].l1 * sincos(theta[i]).1)
}

/// J(θ) as a matrix (R frame): Ẇ_r = J θ̇.
#[inline]
pub fn jacobian(dev: &Device, theta: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_diagonal(&jacobian_diag(dev, theta))
}

/// Ẇ_r = J θ̇ (eq. 3).
#[inline]
pub fn cartesian_velocity(dev: &Device, theta: &Vector3<f64>, dtheta: &Vector3<f64>) -> Vector3<f64> {
    jacobian_diag(dev, theta).component_mul(dtheta)
}

/// |cos θ_i| below which the Jacobian counts as singular (θ_i within ~1e-12 rad of ±90°,
/// far outside any valid device's joint limits).
const SINGULAR_COS: f64 = 1e-12;

/// θ̇_i = Ẇ_ri / (l_i1 cos θ_i) (eq. 4, whose extracted text shows the fraction upside down).
pub fn joint_velocity(dev: &Device, theta: &Vector3<f64>, v: &Vector3<f64>) -> Result<Vector3<f64>, ModelError> {
    let j = jacobian_diag(dev, theta);
    for i in 0..3 {
        if j[i].abs() <= SINGULAR_COS * dev.params.legs[i].l1 {
            return Err(ModelError::Singular { axis: i + 1 });
        }
    }
    Ok(v.component_div(&j))
}

/// Ẅ_ri = l_i1 (cos θ_i θ̈_i − sin θ_i θ̇_i²).
#[inline]
pub fn cartesian_acceleration(dev: &Device, theta: &Vector3<f64>, dtheta: &Vector3<f64>, ddtheta: &Vector3<f64>) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        let (s, c) = sincos(theta[i]);
        dev.params.legs[i].l1 * (c * ddtheta[i] - s * dtheta[i] * dtheta[i])
    })
}

/// θ̈_i = (Ẅ_ri + l_i1 sin θ_i θ̇_i²) / (l_i1 cos θ_i).
pub fn joint_acceleration(
    dev: &Device,
    theta: &Vector3<f64>,
    dtheta: &Vector3<f64>,
    a: &Vector3<f64>,
) -> Result<Vector3<f64>, ModelError> {
    let mut out = Vector3::zeros();
    for i in 0..3 {
        let (s, c) = sincos(theta[i]);
        let l1 = dev.params.legs[i].l1;
        if c.abs() <= SINGULAR_COS {
            return Err(ModelError::Singular { axis: i + 1 });
        }
        out[i] = (a[i] + l1 * s * dtheta[i] * dtheta[i]) / (l1 * c);
    }
    Ok(out)
}

/// Whether θ is within the mechanical joint limits ±θ_iT/2.
pub fn within_limits(dev: &Device, theta: &Vector3<f64>) -> bool {
    (0..3).all(|i| theta[i].abs() <= dev.legs[i].theta_max * (1.0 + 1e-12))
}

/// The eight workspace corners, eq. (1): Σ (S_i ± l_i1 sin(θ_iT/2)) U_i, in R (m). Corner k
/// takes the minus sign on axis i where bit i of k is 0.
pub fn workspace_corners(dev: &Device) -> [Vector3<f64>; 8] {
    std::array::from_fn(|k| {
        Vector3::from_fn(|i, _| {
            let l = &dev.params.legs[i];
            let h = dev.legs[i].half_side;
            if (k >> i) & 1 == 1 {
                l.s + h
            } else {
                l.s - h
            }
        })
    })
}

/// Eq. (2): the crank length giving a workspace side `side` for a total sweep `theta_total`.
pub fn link_length(side: f64, theta_total: f64) -> f64 {
    side / (2.0 * (theta_total / 2.0).sin())
}

/// Eq. (2) inverted: the total sweep θ_T a crank of length `l1` needs for a side `side`.
/// NaN when `side > 2 l1` (unreachable).
pub fn total_sweep(side: f64, l1: f64) -> f64 {
    2.0 * (side / (2.0 * l1)).asin()
}
