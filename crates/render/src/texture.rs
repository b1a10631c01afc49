//! Orange-skin roughness: a height field h(u, v) on a flat face, an egg-crate of bumps of a
//! set wavelength and amplitude plus smooth value noise from a seed (deterministic: the same
//! seed gives the same surface on every run and machine). The proxy renders it: the force
//! follows the surface height under the proxy and its tilted normal, so stroking the surface
//! at speed s gives force ripples at s / wavelength.
//!
//! Heights are measured from the nominal surface along its outward normal and are never
//! positive: the tops of the bumps lie on the nominal surface, where the hand first meets
//! it, and the hollows between them are 2·amplitude (+ up to `noise`) below.
//!
//!   h(u, v) = a·((cos 2πu/λ + cos 2πv/λ)/2 − 1) + n·(η(u, v) − 1)/2
//!
//! with η ∈ [−1, 1] a quintic-interpolated value noise on a lattice of spacing λ. A stroke
//! along u sees a sinusoid of amplitude a/2 (peak to peak a) and period λ.

use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Texture {
    /// a (m).
    pub amplitude: f64,
    /// λ (m).
    pub wavelength: f64,
    /// n (m).
    pub noise: f64,
    pub seed: u64,
}

/// The height and its slopes at (u, v): (h, ∂h/∂u, ∂h/∂v), m and m/m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Height {
    pub h: f64,
    pub du: f64,
    pub dv: f64,
}

impl Texture {
    /// The deepest point of the surface below the nominal one (m).
    pub fn max_depth(&self) -> f64 {
        2.0 * self.amplitude + self.noise
    }

    #[inline]
    pub fn height(&self, u: f64, v: f64) -> Height {
        let w = 2.0 * PI / self.wavelength;
        let (su, cu) = (w * u).sin_cos();
        let (sv, cv) = (w * v).sin_cos();
        let a = self.amplitude;
        let mut h = Height { h: a * (0.5 * (cu + cv) - 1.0), du: -0.5 * a * w * su, dv: -0.5 * a * w * sv };
        if self.noise > 0.0 {
            let (eta, deu, dev) = value_noise(u / self.wavelength, v / self.wavelength, self.seed);
            let k = 0.5 * self.noise;
            h.h += k * (eta - 1.0);
            h.du += k * deu / self.wavelength;
            h.dv += k * dev / self.wavelength;
        }
        h
    }
}

/// splitmix64's finaliser.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The noise value at lattice node (i, j), uniform in [−1, 1].
#[inline]
fn node(i: i64, j: i64, seed: u64) -> f64 {
    let z = mix(seed.wrapping_add(0x9E37_79B9_7F4A_7C15) ^ (i as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93))
        ^ (j as u64).wrapping_mul(0xA076_1D64_78BD_642F);
    let z = mix(z);
    2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
}

/// Value noise in [−1, 1] at (x, y) in lattice units, with its partial derivatives; C2
/// (quintic fade), so the rendered normal is continuous.
#[inline]
fn value_noise(x: f64, y: f64, seed: u64) -> (f64, f64, f64) {
    let (fx, fy) = (x.floor(), y.floor());
    let (i, j) = (fx as i64, fy as i64);
    let (tx, ty) = (x - fx, y - fy);
    let fade = |t: f64| t * t * t * (t * (6.0 * t - 15.0) + 10.0);
    let dfade = |t: f64| 30.0 * t * t * (t - 1.0) * (t - 1.0);
    let (sx, sy) = (fade(tx), fade(ty));
    let (dsx, dsy) = (dfade(tx), dfade(ty));
    let a = node(i, j, seed);
    let b = node(i + 1, j, seed);
    let c = node(i, j + 1, seed);
    let d = node(i + 1, j + 1, seed);
    let k1 = b - a;
    let k2 = c - a;
    let k3 = a - b - c + d;
    let value = a + k1 * sx + k2 * sy + k3 * sx * sy;
    (value, dsx * (k1 + k3 * sy), dsy * (k2 + k3 * sx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slopes_match_finite_differences() {
        let t = Texture { amplitude: 2e-4, wavelength: 3e-3, noise: 1e-4, seed: 7 };
        let e = 1e-9;
        for k in 0..200 {
            let (u, v) = (k as f64 * 0.37e-3 - 0.03, k as f64 * 0.21e-3 + 0.01);
            let h = t.height(u, v);
            let du = (t.height(u + e, v).h - t.height(u - e, v).h) / (2.0 * e);
            let dv = (t.height(u, v + e).h - t.height(u, v - e).h) / (2.0 * e);
            assert!((h.du - du).abs() < 1e-5, "{k}: {} vs {du}", h.du);
            assert!((h.dv - dv).abs() < 1e-5, "{k}: {} vs {dv}", h.dv);
            assert!(h.h <= 1e-15 && h.h >= -t.max_depth() - 1e-15);
        }
    }
}
