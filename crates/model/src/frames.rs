//! Frames (MODEL.md §1): the world frame W (z up) and the device frame R the mechanism is built
//! in, v(W) = C(W,R) v(R); gravity in R from the base orientation, eq. (9).

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::device::BaseParams;

/// C(W,R) = R_z(α) · R_y(−γ) · R_x(β). The prototype has β = 45°, γ = atan(1/√2), α = 0, which
/// makes g(R) = −(g/√3)(1, 1, 1).
pub fn c_wr(base: &BaseParams) -> Matrix3<f64> {
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), base.alpha);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), -base.gamma);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), base.beta);
    (rz * ry * rx).into_inner()
}

/// Leg i's triad indices (i, a, n) = (i, i+1, i+2) mod 3, so that U_a × U_n = U_i (§3).
#[inline(always)]
pub const fn triad(i: usize) -> (usize, usize, usize) {
    (i, (i + 1) % 3, (i + 2) % 3)
}
