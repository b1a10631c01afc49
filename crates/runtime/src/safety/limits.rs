//! The limits: soft walls inside the workspace faces, the force limit (direction kept), and
//! the motor torque limits by direction-preserving scaling that keeps the gravity
//! compensation whole. Overflow-safe throughout: a force whose squares overflow is limited to
//! `max_force`, never to zero.

use super::config::SafetyConfig;

/// How often the limits acted: ticks whose torque was scaled to the motor limits, whose force
/// hit the force limit, and whether the last tick's did.
#[derive(Clone, Debug, Default)]
pub struct Limits {
    pub torque_scaled: u64,
    pub force_limited: u64,
    pub limited_now: bool,
}

/// Soft walls inside each face of the workspace cube (`bounds`, R, [min, max]): a spring and
/// a damper pushing the handle at `x_r` (moving at `v_r`) back in.
pub fn soft_walls(cfg: &SafetyConfig, f: &mut [f64; 3], x_r: &[f64; 3], v_r: &[f64; 3], bounds: &[[f64; 2]; 3]) {
    let m = cfg.wall_margin;
    for i in 0..3 {
        let lo = bounds[i][0] + m - x_r[i];
        let hi = x_r[i] - (bounds[i][1] - m);
        if lo > 0.0 {
            f[i] += cfg.wall_stiffness * lo - cfg.wall_damping * v_r[i].min(0.0);
        } else if hi > 0.0 {
            f[i] -= cfg.wall_stiffness * hi + cfg.wall_damping * v_r[i].max(0.0);
        }
    }
}

impl Limits {
    /// The force limit, direction kept.
    pub fn clamp_force(&mut self, cfg: &SafetyConfig, f: [f64; 3]) -> [f64; 3] {
        match over_limit(&f, cfg.max_force) {
            Some(k) => {
                self.force_limited += 1;
                self.limited_now = true;
                f.map(|x| x * k)
            }
            None => f,
        }
    }

    /// The force on the hand with the feed-forward's share counted in (R, N), and the scale
    /// applied (1 within the limit).
    pub fn total_force(&mut self, cfg: &SafetyConfig, f: [f64; 3]) -> ([f64; 3], f64) {
        if f.iter().any(|x| !x.is_finite()) {
            return (f, 1.0); // the torque check latches the fault
        }
        match over_limit(&f, cfg.max_force) {
            Some(k) => {
                if !self.limited_now {
                    self.force_limited += 1;
                    self.limited_now = true;
                }
                (f.map(|x| x * k), k)
            }
            None => (f, 1.0),
        }
    }

    /// `tau` within `limits`, keeping `held` whole and scaling the rest `tau − held`; where
    /// `held` alone is over a limit, the whole vector is scaled. The torques and the scale.
    pub fn scale_torque(&mut self, tau: [f64; 3], held: [f64; 3], limits: &[f64; 3]) -> ([f64; 3], f64) {
        let rest: [f64; 3] = std::array::from_fn(|i| tau[i] - held[i]);
        let mut k: f64 = 1.0;
        let mut whole = false;
        for i in 0..3 {
            let lim = limits[i];
            if tau[i].abs() > lim {
                if held[i].abs() < lim && rest[i] != 0.0 {
                    // |held + k rest| = lim on the side rest pushes toward.
                    k = k.min((lim - held[i] * rest[i].signum()) / rest[i].abs());
                } else {
                    whole = true;
                }
            }
        }
        if whole {
            let k = tau.iter().zip(*limits).fold(1.0f64, |k, (t, lim)| if t.abs() > lim { k.min(lim / t.abs()) } else { k });
            self.torque_scaled += 1;
            return (tau.map(|x| x * k), k);
        }
        if k < 1.0 {
            self.torque_scaled += 1;
            return (std::array::from_fn(|i| held[i] + rest[i] * k), k);
        }
        (tau, 1.0)
    }
}

/// The scale that brings `f` to `max` when its norm is over it, None within. The plain sum of
/// squares where it is finite (the usual case, to the bit as before); scaled by the largest
/// component where the squares overflow.
pub fn over_limit(f: &[f64; 3], max: f64) -> Option<f64> {
    let n = norm(f);
    if n.is_finite() {
        return (n > max).then(|| max / n);
    }
    let m = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if !m.is_finite() {
        return None; // not finite: the fault checks zero the torque
    }
    let r = norm(&f.map(|x| x / m));
    Some((max / m) / r)
}

pub fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
