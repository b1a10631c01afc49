//! Closed-chain dynamics by the paper's two-part method (§5), closed form:
//! a Lagrangian part (eq. 22) for the platform, the legs' translation along U_i, the
//! parallelograms and the rotors, and a Newton-Euler part (eqs. 23-25) for the legs' motion in
//! their planes, summed per eq. (26):
//!
//!   τ = M(θ) θ̈ + h(θ, θ̇) + τ_g(θ) + J(θ)ᵀ F      (MODEL.md §5, F on the hand)
//!
//! Each body rotates about an axis of fixed direction (U_a for the cranks, U_i for the leg
//! links), so no gyroscopic term arises and both parts are exact.

use nalgebra::{Matrix3, Vector3};

use crate::configuration::Configuration;
use crate::device::Device;
use crate::frames::triad;
use crate::leg::{perp, LegPlane, V2};
pub use crate::real::f64x4;
use crate::real::{dispatch_x4, Real};
use crate::statics::{add_leg_forces, gravity_parts_at, GravityParts};

/// End velocities and accelerations of leg i in its plane: p_i3 moves along U_n with
/// l_i1 cos θ_i, p_i5 with the wrist point's U_a and U_n components.
#[inline(always)]
fn leg_ends(
    dev: &Device,
    cfg: &Configuration,
    i: usize,
    wd: &[f64; 3],
    wdd: &[f64; 3],
    dth: &Vector3<f64>,
    ddth: &Vector3<f64>,
) -> (V2, V2, V2, V2) {
    let (_, a, n) = triad(i);
    let l1 = dev.params.legs[i].l1;
    let (s, c) = (cfg.sin[i], cfg.cos[i]);
    let v3 = V2::new(0.0, -l1 * s * dth[i]);
    let a3 = V2::new(0.0, -l1 * (s * ddth[i] + c * dth[i] * dth[i]));
    (v3, V2::new(wd[a], wd[n]), a3, V2::new(wdd[a], wdd[n]))
}

/// Wrist velocity and acceleration along each U_i (eq. 3 and its derivative).
#[inline(always)]
fn wrist_rates(dev: &Device, cfg: &Configuration, dth: &Vector3<f64>, ddth: &Vector3<f64>) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let mut jd = [0.0; 3];
    let mut wd = [0.0; 3];
    let mut wdd = [0.0; 3];
    for i in 0..3 {
        let l1 = dev.params.legs[i].l1;
        jd[i] = l1 * cfg.cos[i];
        wd[i] = jd[i] * dth[i];
        wdd[i] = jd[i] * ddth[i] - l1 * cfg.sin[i] * dth[i] * dth[i];
    }
    (jd, wd, wdd)
}

/// Leg I's whole contribution to the fused inverse dynamics (I a constant, so that every
/// index is known at compile time), over any `Real`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn fused_leg<T: Real, const I: usize>(
    dev: &Device,
    sin: &[T; 3],
    leg: &LegPlane<T>,
    g: &[T; 3],
    rates: &([T; 3], [T; 3], [T; 3]),
    dth: &[T; 3],
    ddth: &[T; 3],
    force: &[T; 3],
    tau: &mut [T; 3],
) {
    let (_, a, n) = triad(I);
    let c = T::splat;
    let (jd, wd, wdd) = rates;
    let (l, k) = (&dev.params.legs[I], &dev.legs[I]);
    let s = sin[I];
    let cs = jd[I] * c(1.0 / l.l1);
    // Eq. (22): (GTM + m_i4 + m_i5) l1² (θ̈ cos² − θ̇² cos sin) + shaft inertias · θ̈;
    // eqs. (7)-(8): J_ii (F_i − (GTM + m_i4 + m_i5) g_i); eq. (17), general gravity.
    tau[I] += jd[I] * (c(k.normal_mass) * (wdd[I] - g[I]) + force[I]) + c(k.shaft_inertia) * ddth[I]
        - c(k.parallelogram_moment) * (g[I] * cs - g[n] * s);
    // Eqs. (23)-(25) with the in-plane gravity of eqs. (10)-(13) in the same loads.
    let l1 = c(l.l1);
    let v3 = V2::new(c(0.0), -(l1 * s * dth[I]));
    let a3 = V2::new(c(0.0), -(l1 * (s * ddth[I] + cs * dth[I] * dth[I])));
    let (w4, w5) = leg.rates(v3, V2::new(wd[a], wd[n]));
    let (r3, r5) = leg.reactions(l, a3, V2::new(wdd[a], wdd[n]), w4, w5, V2::new(g[a], g[n]));
    // Eq. (14): p_i3 moves along U_n with l_i1 cos θ_i, p_i5 with the wrist's U_a, U_n parts.
    tau[I] -= l1 * s * r3.y;
    tau[a] += jd[a] * r5.x;
    tau[n] += jd[n] * r5.y;
}

/// The fused inverse dynamics over any `Real`: one pass over the three legs.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn fused<T: Real>(
    dev: &Device,
    sin: &[T; 3],
    cos: &[T; 3],
    legs: &[LegPlane<T>; 3],
    dth: &[T; 3],
    ddth: &[T; 3],
    force: &[T; 3],
    gravity: bool,
) -> [T; 3] {
    let c = T::splat;
    let gr = dev.gravity_r;
    let g = if gravity { [c(gr[0]), c(gr[1]), c(gr[2])] } else { [c(0.0); 3] };
    let mut jd = [c(0.0); 3];
    let mut wd = [c(0.0); 3];
    let mut wdd = [c(0.0); 3];
    for i in 0..3 {
        let l1 = c(dev.params.legs[i].l1);
        jd[i] = l1 * cos[i];
        wd[i] = jd[i] * dth[i];
        wdd[i] = jd[i] * ddth[i] - l1 * sin[i] * dth[i] * dth[i];
    }
    let rates = (jd, wd, wdd);
    let mut tau = [c(0.0); 3];
    fused_leg::<T, 0>(dev, sin, &legs[0], &g, &rates, dth, ddth, force, &mut tau);
    fused_leg::<T, 1>(dev, sin, &legs[1], &g, &rates, dth, ddth, force, &mut tau);
    fused_leg::<T, 2>(dev, sin, &legs[2], &g, &rates, dth, ddth, force, &mut tau);
    tau
}

/// Full inverse dynamics at a configuration, all parts fused in one pass over the legs.
/// `gravity = false` drops τ_g. No allocation, one square root per leg (in `Configuration`).
#[inline]
pub fn inverse_dynamics_at(
    dev: &Device,
    cfg: &Configuration,
    dth: &Vector3<f64>,
    ddth: &Vector3<f64>,
    force: &Vector3<f64>,
    gravity: bool,
) -> Vector3<f64> {
    let arr = |v: &Vector3<f64>| [v[0], v[1], v[2]];
    fused(dev, &cfg.sin, &cfg.cos, &cfg.legs, &arr(dth), &arr(ddth), &arr(force), gravity).into()
}

/// Inverse dynamics of four states at once (lane k of each argument is state k): the batched
/// calls' kernel, in the copy `Kernel::selected()` names. Bit-identical to `inverse_dynamics`
/// state by state.
pub fn inverse_dynamics_x4(
    dev: &Device,
    theta: &[f64x4; 3],
    dth: &[f64x4; 3],
    ddth: &[f64x4; 3],
    force: &[f64x4; 3],
    gravity: bool,
) -> [f64x4; 3] {
    dispatch_x4!(inverse_dynamics_lanes(dev: &Device, theta: &[f64x4; 3], dth: &[f64x4; 3], ddth: &[f64x4; 3], force: &[f64x4; 3], gravity: bool) -> [f64x4; 3])
}

#[inline(always)]
fn inverse_dynamics_lanes(
    dev: &Device,
    theta: &[f64x4; 3],
    dth: &[f64x4; 3],
    ddth: &[f64x4; 3],
    force: &[f64x4; 3],
    gravity: bool,
) -> [f64x4; 3] {
    let lanes = Configuration::lanes(dev, theta);
    fused(dev, &lanes.sin, &lanes.cos, &lanes.legs, dth, ddth, force, gravity)
}

/// τ = M θ̈ + h + τ_g + Jᵀ F at θ (R frame, N·m). F is the force the device applies to the hand.
#[inline]
pub fn inverse_dynamics(
    dev: &Device,
    theta: &Vector3<f64>,
    dth: &Vector3<f64>,
    ddth: &Vector3<f64>,
    force: &Vector3<f64>,
    gravity: bool,
) -> Vector3<f64> {
    inverse_dynamics_at(dev, &Configuration::new(dev, theta), dth, ddth, force, gravity)
}

/// Inverse dynamics split as the paper sums it in eq. (26).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueParts {
    /// T_di1, eq. (22): platform, legs along U_i, parallelograms, rotors (inertial only).
    pub lagrangian: Vector3<f64>,
    /// T_di2: the legs' in-plane motion, eqs. (23)-(25) mapped by eq. (14).
    pub newton_euler: Vector3<f64>,
    /// τ_g, eq. (18) with F = 0, and its split by source.
    pub gravity: GravityParts,
    /// Jᵀ F, eq. (7).
    pub task: Vector3<f64>,
    /// The sum, eq. (26).
    pub total: Vector3<f64>,
}

pub fn inverse_dynamics_parts(
    dev: &Device,
    theta: &Vector3<f64>,
    dth: &Vector3<f64>,
    ddth: &Vector3<f64>,
    force: &Vector3<f64>,
    gravity: bool,
) -> TorqueParts {
    let cfg = Configuration::new(dev, theta);
    let (jd, wd, wdd) = wrist_rates(dev, &cfg, dth, ddth);
    let mut lag = Vector3::zeros();
    let mut ne = Vector3::zeros();
    for i in 0..3 {
        let (l, k) = (&dev.params.legs[i], &dev.legs[i]);
        lag[i] = k.normal_mass * jd[i] * wdd[i] + k.shaft_inertia * ddth[i];
        let (v3, v5, a3, a5) = leg_ends(dev, &cfg, i, &wd, &wdd, dth, ddth);
        let lp = &cfg.legs[i];
        let (w4, w5) = lp.rates(v3, v5);
        let (r3, r5) = lp.reactions(l, a3, a5, w4, w5, V2::zeros());
        add_leg_forces(dev, &cfg, i, r3, r5, &mut ne);
    }
    let grav = if gravity {
        gravity_parts_at(dev, &cfg)
    } else {
        let z = Vector3::zeros();
        GravityParts { platform_and_legs_normal: z, legs_in_plane: z, parallelograms: z, total: z }
    };
    let task = Vector3::from_fn(|i, _| jd[i] * force[i]);
    TorqueParts { lagrangian: lag, newton_euler: ne, gravity: grav, task, total: lag + ne + grav.total + task }
}

/// The joint-space mass matrix M(θ) of the whole closed chain, rotors included, assembled
/// from each body's velocity Jacobian: diagonal from eq. (22)'s kinetic energy plus, per leg,
/// Σ m Jcᵀ Jc + I jωᵀ jω of links i4 and i5 in the leg's plane.
pub fn mass_matrix_at(dev: &Device, cfg: &Configuration) -> Matrix3<f64> {
    let m = mass_matrix_lanes(dev, &cfg.sin, &cfg.cos, &cfg.legs);
    Matrix3::from_fn(|r, c| m[r][c])
}

/// M(θ) of four states at once (lane k is state k), rows of columns: bit-identical to
/// `mass_matrix` state by state.
pub fn mass_matrix_x4(dev: &Device, theta: &[f64x4; 3]) -> [[f64x4; 3]; 3] {
    dispatch_x4!(mass_matrix_x4_lanes(dev: &Device, theta: &[f64x4; 3]) -> [[f64x4; 3]; 3])
}

#[inline(always)]
fn mass_matrix_x4_lanes(dev: &Device, theta: &[f64x4; 3]) -> [[f64x4; 3]; 3] {
    let lanes = Configuration::lanes(dev, theta);
    mass_matrix_lanes(dev, &lanes.sin, &lanes.cos, &lanes.legs)
}

#[inline(always)]
fn mass_matrix_lanes<T: Real>(dev: &Device, sin: &[T; 3], cos: &[T; 3], legs: &[LegPlane<T>; 3]) -> [[T; 3]; 3] {
    let c = T::splat;
    let p = &dev.params.legs;
    let mut m = [[c(0.0); 3]; 3];
    for i in 0..3 {
        let jd = c(p[i].l1) * cos[i];
        m[i][i] += c(dev.legs[i].normal_mass) * jd * jd + c(dev.legs[i].shaft_inertia);
    }
    for i in 0..3 {
        let (_, a, n) = triad(i);
        let (l, lp) = (&p[i], &legs[i]);
        // Leg inputs (θ̇_i, θ̇_a, θ̇_n) move the ends: v3 = (0, k3 θ̇_i), v5 = (ka θ̇_a, kn θ̇_n).
        let k3 = -(c(l.l1) * sin[i]);
        let ka = c(p[a].l1) * cos[a];
        let kn = c(p[n].l1) * cos[n];
        // Columns: end-velocity directions per input; link rates from `LegPlane::rates`.
        let zero = V2::new(c(0.0), c(0.0));
        let v3 = [V2::new(c(0.0), k3), zero, zero];
        let v5 = [zero, V2::new(ka, c(0.0)), V2::new(c(0.0), kn)];
        let mut jc4 = [zero; 3];
        let mut jc5 = [zero; 3];
        let mut jw4 = [c(0.0); 3];
        let mut jw5 = [c(0.0); 3];
        for q in 0..3 {
            let (w4, w5) = lp.rates(v3[q], v5[q]);
            jw4[q] = w4;
            jw5[q] = w5;
            jc4[q] = v3[q] + perp(lp.r4) * w4;
            jc5[q] = v3[q] + lp.n4 * (w4 * c(l.l4)) + perp(lp.r5) * w5;
        }
        let idx = [i, a, n];
        for r in 0..3 {
            for k in 0..3 {
                m[idx[r]][idx[k]] += c(l.m4) * jc4[r].dot(&jc4[k])
                    + c(l.m5) * jc5[r].dot(&jc5[k])
                    + c(l.i4) * jw4[r] * jw4[k]
                    + c(l.i5) * jw5[r] * jw5[k];
            }
        }
    }
    m
}

pub fn mass_matrix(dev: &Device, theta: &Vector3<f64>) -> Matrix3<f64> {
    mass_matrix_at(dev, &Configuration::new(dev, theta))
}

/// h(θ, θ̇): Coriolis and centrifugal torques (inverse dynamics at θ̈ = 0, no gravity, no F).
pub fn bias(dev: &Device, theta: &Vector3<f64>, dth: &Vector3<f64>) -> Vector3<f64> {
    let z = Vector3::zeros();
    inverse_dynamics(dev, theta, dth, &z, &z, false)
}

/// Kinetic energy ½ θ̇ᵀ M θ̇ (J).
pub fn kinetic_energy(dev: &Device, theta: &Vector3<f64>, dth: &Vector3<f64>) -> f64 {
    0.5 * dth.dot(&(mass_matrix(dev, theta) * dth))
}

/// Potential energy V = −Σ m_b g·x_b over every body's centre of mass, zero at O (J).
pub fn potential_energy(dev: &Device, theta: &Vector3<f64>) -> f64 {
    let cfg = Configuration::new(dev, theta);
    let g = dev.gravity_r;
    let mut mgx = dev.params.platform_mass * g.dot(&cfg.wrist);
    for i in 0..3 {
        let (_, a, n) = triad(i);
        let l = &dev.params.legs[i];
        let (s, c) = (cfg.sin[i], cfg.cos[i]);
        // Parallelogram: cranks about their pivots, coupler with the crank tip (U_i, U_n parts).
        let along = l.m1 * (l.s + l.lm1 * s) + l.m2 * (l.s + l.l1 * s) + l.m3 * (l.s - l.l2 + l.lm3 * s);
        let normal = (l.m1 * l.lm1 + l.m2 * l.l1 + l.m3 * l.lm3) * c;
        mgx += g[i] * along + g[n] * normal;
        // Leg links: along U_i with the wrist, in plane at their centres of mass.
        let lp = &cfg.legs[i];
        let c4 = lp.p3 + lp.r4;
        let c5 = lp.p4 + lp.r5;
        mgx += (l.m4 + l.m5) * g[i] * cfg.wrist[i] + g[a] * (l.m4 * c4.x + l.m5 * c5.x) + g[n] * (l.m4 * c4.y + l.m5 * c5.y);
    }
    -mgx
}

/// Forward dynamics θ̈ = M⁻¹ (τ − h − τ_g − Jᵀ F), closed form (3×3 Cholesky). F is the force
/// the device applies to the hand, so the hand pushes the device with −F. NaN if M is not
/// positive definite (a leg that cannot be assembled).
pub fn forward_dynamics(
    dev: &Device,
    theta: &Vector3<f64>,
    dth: &Vector3<f64>,
    tau: &Vector3<f64>,
    force: &Vector3<f64>,
    gravity: bool,
) -> Vector3<f64> {
    let cfg = Configuration::new(dev, theta);
    let arr = |v: &Vector3<f64>| [v[0], v[1], v[2]];
    let h = fused(dev, &cfg.sin, &cfg.cos, &cfg.legs, &arr(dth), &[0.0; 3], &arr(force), gravity);
    let m = mass_matrix_lanes(dev, &cfg.sin, &cfg.cos, &cfg.legs);
    cholesky_solve(&m, &std::array::from_fn(|i| tau[i] - h[i])).into()
}

/// Forward dynamics of four states at once (lane k is state k): bit-identical to
/// `forward_dynamics` state by state.
pub fn forward_dynamics_x4(
    dev: &Device,
    theta: &[f64x4; 3],
    dth: &[f64x4; 3],
    tau: &[f64x4; 3],
    force: &[f64x4; 3],
    gravity: bool,
) -> [f64x4; 3] {
    dispatch_x4!(forward_dynamics_lanes(dev: &Device, theta: &[f64x4; 3], dth: &[f64x4; 3], tau: &[f64x4; 3], force: &[f64x4; 3], gravity: bool) -> [f64x4; 3])
}

#[inline(always)]
fn forward_dynamics_lanes(
    dev: &Device,
    theta: &[f64x4; 3],
    dth: &[f64x4; 3],
    tau: &[f64x4; 3],
    force: &[f64x4; 3],
    gravity: bool,
) -> [f64x4; 3] {
    let lanes = Configuration::lanes(dev, theta);
    let h = fused(dev, &lanes.sin, &lanes.cos, &lanes.legs, dth, &[f64x4::ZERO; 3], force, gravity);
    let m = mass_matrix_lanes(dev, &lanes.sin, &lanes.cos, &lanes.legs);
    cholesky_solve(&m, &std::array::from_fn(|i| tau[i] - h[i]))
}

/// x with M x = b for a symmetric positive definite 3×3 M (lower triangle read), by the
/// closed-form Cholesky factor M = L Lᵀ; NaN where M is not positive definite (the square root
/// of a negative pivot).
#[inline(always)]
fn cholesky_solve<T: Real>(m: &[[T; 3]; 3], b: &[T; 3]) -> [T; 3] {
    let l00 = m[0][0].sqrt();
    let l10 = m[1][0] / l00;
    let l20 = m[2][0] / l00;
    let l11 = (m[1][1] - l10 * l10).sqrt();
    let l21 = (m[2][1] - l20 * l10) / l11;
    let l22 = (m[2][2] - l20 * l20 - l21 * l21).sqrt();
    // L y = b, then Lᵀ x = y.
    let y0 = b[0] / l00;
    let y1 = (b[1] - l10 * y0) / l11;
    let y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    let x2 = y2 / l22;
    let x1 = (y1 - l21 * x2) / l11;
    let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
    [x0, x1, x2]
}
