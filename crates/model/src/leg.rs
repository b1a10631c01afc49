//! One leg's planar RRR chain (links i4, i5 between p_i3 on the coupler and p_i5 on the
//! platform), in the leg's plane normal to U_i with coordinates along (U_a, U_n) (MODEL.md §3).
//! Position closed form with one square root; velocities and accelerations from the loop
//! closure d = l4 e4 + l5 e5 differentiated once and twice; reaction forces by Newton-Euler
//! (the paper's eqs. 11-13 for gravity, 23-25 for motion). Written over `Real`, so that the
//! same code evaluates one state (f64) or four (f64x4).

use crate::device::{LegConstants, LegParams};
use crate::real::Real;
pub use crate::real::{cross, perp, V2};

/// Leg i's configuration in its plane. Positions are absolute components along (U_a, U_n).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegPlane<T = f64> {
    pub p3: V2<T>,
    pub p4: V2<T>,
    pub p5: V2<T>,
    /// Unit directions of links i4, i5 and their normals n = U_i × e.
    pub e4: V2<T>,
    pub n4: V2<T>,
    pub e5: V2<T>,
    pub n5: V2<T>,
    /// cos α_i2, sin α_i2 (α_i2 ∈ (0, π), the spec's elbow branch).
    pub cos_a2: T,
    pub sin_a2: T,
    /// Centres of mass relative to p_i3 (link i4) and to p_i4 (link i5).
    pub r4: V2<T>,
    pub r5: V2<T>,
    /// 1/(l4 sin α2) and 1/(l5 sin α2): the gains from end velocities to link rates.
    pub g4: T,
    pub g5: T,
}

impl<T: Real> LegPlane<T> {
    /// From cos θ_i (moves p_i3 along U_n) and the wrist point's components along U_a and U_n.
    /// Outside the leg's reach (|d| out of (|l4 − l5|, l4 + l5)) the result holds NaN.
    #[inline(always)]
    pub fn new(l: &LegParams, k: &LegConstants, cos_theta: T, w_a: T, w_n: T) -> LegPlane<T> {
        let c = T::splat;
        let p3 = V2::new(c(l.coupler_joint[0]), c(l.l1) * cos_theta + c(l.coupler_joint[1]));
        let p5 = V2::new(w_a + c(l.platform_joint[0]), w_n + c(l.platform_joint[1]));
        let d = p5 - p3;
        let d2 = d.norm_squared();
        let cos_a2 = (d2 - c(l.l4 * l.l4) - c(l.l5 * l.l5)) * c(k.inv_2l4l5);
        let sin_a2 = (c(1.0) - cos_a2 * cos_a2).sqrt();
        // One division gives both 1/|d|² and 1/sin α2.
        let inv = c(1.0) / (d2 * sin_a2);
        let (inv_d2, inv_s2) = (inv * sin_a2, inv * d2);
        // e4 is d/|d| turned back by β = atan2(l5 sin α2, l4 + l5 cos α2); since
        // |(l4 + l5 cos α2, l5 sin α2)| = |d|, no second root is needed.
        let (kc, ks) = (c(l.l4) + c(l.l5) * cos_a2, c(l.l5) * sin_a2);
        let e4 = V2::new(kc * d.x + ks * d.y, kc * d.y - ks * d.x) * inv_d2;
        let p4 = p3 + e4 * c(l.l4);
        let e5 = (p5 - p4) * c(k.inv_l5);
        let (n4, n5) = (perp(e4), perp(e5));
        LegPlane {
            p3,
            p4,
            p5,
            e4,
            n4,
            e5,
            n5,
            cos_a2,
            sin_a2,
            r4: e4 * c(l.lm4[0]) + n4 * c(l.lm4[1]),
            r5: e5 * c(l.lm5[0]) + n5 * c(l.lm5[1]),
            g4: c(k.inv_l4) * inv_s2,
            g5: c(k.inv_l5) * inv_s2,
        }
    }

    /// Link angular velocities (ω4 = α̇1, ω5 = α̇1 + α̇2) from the end velocities:
    /// v5 − v3 = l4 ω4 n4 + l5 ω5 n5, projected on e5 and e4.
    #[inline(always)]
    pub fn rates(&self, v3: V2<T>, v5: V2<T>) -> (T, T) {
        let vr = v5 - v3;
        (vr.dot(&self.e5) * self.g4, -(vr.dot(&self.e4) * self.g5))
    }

    /// Forces on the leg at p_i3 (from the coupler) and p_i5 (from the platform) that move it
    /// with end accelerations a3, a5 and link rates w4, w5 against in-plane gravity `g`.
    /// Moments about p_i4 (link i5) and p_i3 (link i4), the paper's eqs. (11)-(12) / (23)-(24),
    /// give R5; the leg's force balance, eq. (13) / (25), gives R3.
    #[inline(always)]
    pub fn reactions(&self, l: &LegParams, a3: V2<T>, a5: V2<T>, w4: T, w5: T, g: V2<T>) -> (V2<T>, V2<T>) {
        let c = T::splat;
        // Angular accelerations from the loop closure differentiated twice.
        let b = (a5 - a3) + self.e4 * (c(l.l4) * w4 * w4) + self.e5 * (c(l.l5) * w5 * w5);
        let dw4 = b.dot(&self.e5) * self.g4;
        let dw5 = -(b.dot(&self.e4) * self.g5);
        let a_c4 = a3 + perp(self.r4) * dw4 - self.r4 * (w4 * w4);
        let a_p4 = a3 + (self.n4 * dw4 - self.e4 * (w4 * w4)) * c(l.l4);
        let a_c5 = a_p4 + perp(self.r5) * dw5 - self.r5 * (w5 * w5);
        let f4 = (a_c4 - g) * c(l.m4);
        let f5 = (a_c5 - g) * c(l.m5);
        let m5 = cross(self.r5, f5) + c(l.i5) * dw5; // l5 e5 × R5 = m5
        let m4 = cross(self.r4, f4) + c(l.l4) * cross(self.e4, f5) + c(l.i4) * dw4; // l4 e4 × R5 = m4
        let r5 = self.e5 * (m4 * self.g4) - self.e4 * (m5 * self.g5);
        (f4 + f5 - r5, r5)
    }
}

impl LegPlane<f64> {
    /// α_i1 (direction of link i4 from U_a towards U_n, in (−π, π]) and α_i2 (elbow angle).
    pub fn angles(&self) -> (f64, f64) {
        (self.e4.y.atan2(self.e4.x), self.sin_a2.atan2(self.cos_a2))
    }
}
