//! Per-configuration working data (like MuJoCo's mjData for one θ): the sines and cosines,
//! the wrist point and each leg's plane solution, computed once and shared by the statics,
//! dynamics and body poses. Plain values on the stack.

use nalgebra::Vector3;

use crate::device::Device;
use crate::error::ModelError;
use crate::leg::LegPlane;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Configuration {
    pub theta: Vector3<f64>,
    pub sin: [f64; 3],
    pub cos: [f64; 3],
    /// Wrist point W_r in R (m).
    pub wrist: Vector3<f64>,
    /// Leg i's plane solution, coordinates along (U_{i+1}, U_{i+2}).
    pub legs: [LegPlane; 3],
}

impl Configuration {
    /// One sine/cosine pair and one square root per leg. Where a leg cannot be assembled
    /// (far outside the workspace), its plane holds NaN; `check` reports it.
    #[inline]
    pub fn new(dev: &Device, theta: &Vector3<f64>) -> Configuration {
        let p = &dev.params.legs;
        // libm's sincos shares one argument reduction between the sine and the cosine.
        let (s0, c0) = libm::sincos(theta[0]);
        let (s1, c1) = libm::sincos(theta[1]);
        let (s2, c2) = libm::sincos(theta[2]);
        let sin = [s0, s1, s2];
        let cos = [c0, c1, c2];
        let wrist = Vector3::new(p[0].s + p[0].l1 * s0, p[1].s + p[1].l1 * s1, p[2].s + p[2].l1 * s2);
        // Written out per leg so that every index is a constant.
        let k = &dev.legs;
        let legs = [
            LegPlane::new(&p[0], &k[0], c0, wrist[1], wrist[2]),
            LegPlane::new(&p[1], &k[1], c1, wrist[2], wrist[0]),
            LegPlane::new(&p[2], &k[2], c2, wrist[0], wrist[1]),
        ];
        Configuration { theta: *theta, sin, cos, wrist, legs }
    }

    /// An error naming the leg if one cannot be assembled at this θ.
    pub fn check(&self, dev: &Device) -> Result<(), ModelError> {
        for (i, leg) in self.legs.iter().enumerate() {
            if !(leg.sin_a2 > 0.0) {
                let (lo, hi) = dev.singular_radii(i);
                let d = (leg.p5 - leg.p3).norm();
                return Err(ModelError::LegOutOfReach { leg: i + 1, dist_mm: d * 1e3, lo_mm: lo * 1e3, hi_mm: hi * 1e3 });
            }
        }
        Ok(())
    }
}
