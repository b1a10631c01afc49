//! Quasi-static force mapping and gravity compensation (paper §4, eqs. 5-18), for any gravity
//! direction (the device file's base orientation). τ_g holds the mechanism still against
//! gravity: τ_g = ∂V/∂θ (MODEL.md §5).

use nalgebra::Vector3;

use crate::configuration::Configuration;
use crate::device::Device;
use crate::frames::triad;
use crate::leg::V2;

/// Eq. (7): τ_i = F_i l_i1 cos θ_i, F the force the device applies to the hand (R frame).
#[inline]
pub fn task_torque(dev: &Device, theta: &Vector3<f64>, force: &Vector3<f64>) -> Vector3<f64> {
    crate::kinematics::jacobian_diag(dev, theta).component_mul(force)
}

/// The gravity torque split by the paper's sources.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GravityParts {
    /// Platform (GTM) and each leg's links carried along U_i: −(GTM + m_i4 + m_i5) g_i l_i1 cos θ_i
    /// (eq. 8 through eq. 7).
    pub platform_and_legs_normal: Vector3<f64>,
    /// The legs' links in their planes: reactions of eqs. (10)-(13) mapped by eq. (14).
    pub legs_in_plane: Vector3<f64>,
    /// The parallelogram links, eq. (17) in its general form
    /// −(m_i1 l_mi1 + m_i2 l_i1 + m_i3 l_mi3)(g_i cos θ_i − g_n sin θ_i).
    pub parallelograms: Vector3<f64>,
    /// Eq. (18) with F = 0: the sum.
    pub total: Vector3<f64>,
}

/// Adds leg i's in-plane support forces R3 (at p_i3) and R5 (at p_i5) to τ by virtual work:
/// p_i3 moves along U_n with l_i1 cos θ_i, p_i5 with the wrist's U_a and U_n components
/// (eq. 14, e.g. T_l1 ∝ l_11 cos θ_1 (F_35a + F_25n) + l_11 sin θ_1 F_13n).
#[inline(always)]
pub(crate) fn add_leg_forces(dev: &Device, cfg: &Configuration, i: usize, r3: V2, r5: V2, tau: &mut Vector3<f64>) {
    let (_, a, n) = triad(i);
    let p = &dev.params.legs;
    tau[i] -= p[i].l1 * cfg.sin[i] * r3.y;
    tau[a] += p[a].l1 * cfg.cos[a] * r5.x;
    tau[n] += p[n].l1 * cfg.cos[n] * r5.y;
}

pub fn gravity_parts_at(dev: &Device, cfg: &Configuration) -> GravityParts {
    let g = dev.gravity_r;
    let mut normal = Vector3::zeros();
    let mut in_plane = Vector3::zeros();
    let mut para = Vector3::zeros();
    for i in 0..3 {
        let (_, a, n) = triad(i);
        let (l, k) = (&dev.params.legs[i], &dev.legs[i]);
        let (s, c) = (cfg.sin[i], cfg.cos[i]);
        normal[i] = -k.normal_mass * g[i] * l.l1 * c;
        para[i] = -k.parallelogram_moment * (g[i] * c - g[n] * s);
        let (r3, r5) = cfg.legs[i].reactions(l, V2::zeros(), V2::zeros(), 0.0, 0.0, V2::new(g[a], g[n]));
        add_leg_forces(dev, cfg, i, r3, r5, &mut in_plane);
    }
    GravityParts {
        platform_and_legs_normal: normal,
        legs_in_plane: in_plane,
        parallelograms: para,
        total: normal + in_plane + para,
    }
}

/// Gravity torque split by source at θ.
pub fn gravity_parts(dev: &Device, theta: &Vector3<f64>) -> GravityParts {
    gravity_parts_at(dev, &Configuration::new(dev, theta))
}

/// Eq. (18) with F = 0: the torque that holds the mechanism still against gravity.
pub fn gravity_torque(dev: &Device, theta: &Vector3<f64>) -> Vector3<f64> {
    gravity_parts(dev, theta).total
}

/// Eq. (18): quasi-static torque to render F at the wrist point and hold the mechanism,
/// τ = τ_g(θ) + J(θ)ᵀ F.
pub fn static_torque(dev: &Device, theta: &Vector3<f64>, force: &Vector3<f64>) -> Vector3<f64> {
    gravity_torque(dev, theta) + task_torque(dev, theta, force)
}
