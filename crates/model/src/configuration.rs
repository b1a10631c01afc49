//! Per-configuration working data (like MuJoCo's mjData for one θ): the sines and cosines,
//! the wrist point and each leg's plane solution, computed once and shared by the statics,
//! dynamics and body poses. Plain values on the stack.

use nalgebra::Vector3;

use crate::device::Device;
use crate::error::ModelError;
use crate::leg::LegPlane;
use crate::real::Real;

/// The per-θ data over any `Real` scalar.
#[derive(Clone, Copy, Debug)]
pub struct Lanes<T> {
    pub sin: [T; 3],
    pub cos: [T; 3],
    pub wrist: [T; 3],
    pub legs: [LegPlane<T>; 3],
}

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
        let c = Configuration::lanes(dev, &[theta[0], theta[1], theta[2]]);
        Configuration { theta: *theta, sin: c.sin, cos: c.cos, wrist: Vector3::from(c.wrist), legs: c.legs }
    }

    /// The same data over any `Real` (four states at once for the batched calls).
    #[inline(always)]
    pub fn lanes<T: Real>(dev: &Device, theta: &[T; 3]) -> Lanes<T> {
        let p = &dev.params.legs;
        let k = &dev.legs;
        let (s0, c0) = theta[0].sin_cos();
        let (s1, c1) = theta[1].sin_cos();
        let (s2, c2) = theta[2].sin_cos();
        let w = |i: usize, s: T| T::splat(p[i].s) + T::splat(p[i].l1) * s;
        let wrist = [w(0, s0), w(1, s1), w(2, s2)];
        // Written out per leg so that every index is a constant.
        let legs = [
            LegPlane::new(&p[0], &k[0], c0, wrist[1], wrist[2]),
            LegPlane::new(&p[1], &k[1], c1, wrist[2], wrist[0]),
            LegPlane::new(&p[2], &k[2], c2, wrist[0], wrist[1]),
        ];
        Lanes { sin: [s0, s1, s2], cos: [c0, c1, c2], wrist, legs }
    }

    /// An error naming the leg if one cannot be assembled at this θ.
    pub fn check(&self, dev: &Device) -> Result<(), ModelError> {
        for (i, leg) in self.legs.iter().enumerate() {
            if leg.sin_a2.is_nan() || leg.sin_a2 <= 0.0 {
                let (lo, hi) = dev.singular_radii(i);
                let d = (leg.p5 - leg.p3).norm();
                return Err(ModelError::LegOutOfReach { leg: i + 1, dist_mm: d * 1e3, lo_mm: lo * 1e3, hi_mm: hi * 1e3 });
            }
        }
        Ok(())
    }
}
