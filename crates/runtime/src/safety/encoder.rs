//! Encoder plausibility, judged from the counts themselves rather than the sample's timestamp,
//! so that a count that freezes (a broken cable, the commonest encoder failure) or glitches is
//! caught as surely as a stale sample. Two independent checks:
//!
//! - **The acceleration bound.** Over three samples, the step predicted from the previous one
//!   and the step measured differ by at most what the mechanism's fastest acceleration and the
//!   encoder's quantum allow. A jump and a sudden stop (a count that freezes while the handle
//!   moves) both break it. Scaled by the elapsed times, it lets a stalled loop's long step pass.
//! - **The hall cross-check.** The BLDC motors' hall sensors report which of 6 p states per
//!   turn the rotor is in; the encoder's angle must lie in that state. This catches a freeze at
//!   low speed and a slow drift, which the acceleration bound cannot see.
//!
//! Fixed-size state only: nothing here allocates.

use rcube_model::sensors::hall_offset;
use rcube_model::{dynamics, Configuration, Device, Vector3};

use super::FaultKind;

/// The push of a hand the acceleration bound allows for (N): a firm push on a desktop device
/// (the twin's arm at its full reach pushes about as hard).
pub const HAND_FORCE: f64 = 50.0;
/// Margin on the bound for the velocity-product terms h(θ, θ̇) and the model's error.
pub const ACCELERATION_MARGIN: f64 = 1.5;
/// Grid points per joint over which the bound is taken.
const GRID: usize = 7;
/// Within this of a joint stop (rad) the acceleration bound is not applied to that joint: a
/// mechanical stop decelerates the shaft faster than any motor can (the hall check still runs).
pub const STOP_BAND: f64 = 0.01;
/// How far past a stop a shaft can be pressed (rad): beyond it a reading is no motion at all.
pub const STOP_OVERSHOOT: f64 = 0.05;

/// The fastest joint acceleration the mechanism can reach (rad/s²): the three motors at peak
/// torque (the continuous rating, or 1 N·m, without a `[motors]` table), gravity and a hand
/// pushing with `HAND_FORCE`, through the smallest eigenvalue of M(θ) (eq. 22), the largest over
/// a grid of the joint range, times `ACCELERATION_MARGIN`.
pub fn acceleration_bound(dev: &Device) -> f64 {
    let peak = dev.params.motors.as_ref().map_or(1.0, |m| m.peak_torque);
    let zero = Vector3::zeros();
    let mut worst: f64 = 0.0;
    for n in 0..GRID * GRID * GRID {
        let th = Vector3::from_fn(|i, _| {
            let k = (n / GRID.pow(i as u32)) % GRID;
            dev.legs[i].theta_max * (2.0 * k as f64 / (GRID - 1) as f64 - 1.0)
        });
        let cfg = Configuration::new(dev, &th);
        let lambda = dynamics::mass_matrix_at(dev, &cfg).symmetric_eigenvalues().min();
        let gravity = dynamics::inverse_dynamics_at(dev, &cfg, &zero, &zero, &zero, true).norm();
        // ‖Jᵀ F‖ ≤ max_i l_i1 cos θ_i ‖F‖, J diagonal (eq. 4).
        let hand = (0..3).map(|i| dev.params.legs[i].l1 * cfg.cos[i]).fold(0.0, f64::max) * HAND_FORCE;
        worst = worst.max((3f64.sqrt() * peak + gravity + hand) / lambda);
    }
    worst * ACCELERATION_MARGIN
}

/// What a reading broke: the fault, the motor (0-based) and the offending value (the implied
/// acceleration in rad/s², or the offset from the hall state in states).
pub type EncoderFault = (FaultKind, usize, f64);

/// The checks' state: the last two samples.
#[derive(Clone, Debug)]
pub struct EncoderMonitor {
    quantum: f64,
    max_acceleration: f64,
    /// The width of a hall state (rad) and the offset tolerated (states); None: no halls.
    halls: Option<(f64, f64)>,
    /// The joint stops, ±θ_iT/2 (rad; infinite where unknown).
    stops: [f64; 3],
    /// The previous two samples (time, θ), the older first.
    history: [Option<(f64, [f64; 3])>; 2],
}

impl EncoderMonitor {
    /// `quantum` (rad per count), the acceleration bound (rad/s²), and the hall state width
    /// (rad) with the offset tolerated (states) where the motors have halls.
    pub fn new(quantum: f64, max_acceleration: f64, halls: Option<(f64, f64)>) -> EncoderMonitor {
        EncoderMonitor { quantum, max_acceleration, halls, stops: [f64::INFINITY; 3], history: [None, None] }
    }

    /// The joint stops (rad), near which the acceleration bound does not apply.
    pub fn with_stops(self, stops: [f64; 3]) -> EncoderMonitor {
        EncoderMonitor { stops, ..self }
    }

    /// Check a reading of θ sampled at `sampled` (device s) with the hall states, if any; up to
    /// one fault per check. A repeated sample (the staleness check's business) and a clock that
    /// went back (the time check's) are not judged: the history restarts after the latter.
    pub fn check(&mut self, sampled: f64, theta: &[f64; 3], halls: Option<[u8; 3]>) -> [Option<EncoderFault>; 2] {
        let mut out = [None, None];
        if let (Some((sector, tolerance)), Some(h)) = (self.halls, halls) {
            // The encoder's own quantum is tolerated on top of the halls' placement.
            let allowed = tolerance + self.quantum / sector;
            out[1] = (0..3)
                .map(|i| (i, hall_offset(sector, theta[i], h[i])))
                .find(|&(_, d)| d > allowed)
                .map(|(i, d)| (FaultKind::HallMismatch, i, d));
        }
        match self.history {
            [_, Some((t1, _))] if sampled == t1 => return out,
            [_, Some((t1, _))] if sampled < t1 => {
                self.history = [None, Some((sampled, *theta))];
                return out;
            }
            [Some((t0, th0)), Some((t1, th1))] => {
                // r = θ2 − θ1 − ρ (θ1 − θ0), ρ = Δ2/Δ1: zero for a constant velocity. The counts'
                // rounding moves it by at most q (1 + ρ), an acceleration a by ½ a Δ2 (Δ2 + Δ1).
                let (d1, d2) = (t1 - t0, sampled - t1);
                let rho = d2 / d1;
                let span = 0.5 * d2 * (d2 + d1);
                let allowed = self.quantum * (1.0 + rho) + self.max_acceleration * span;
                // At a stop: this sample and the one before both in the band about it (a glitch
                // that lands there from elsewhere, or past it, is judged like any other step).
                let at_stop = |x: f64, i: usize| (self.stops[i] - STOP_BAND..=self.stops[i] + STOP_OVERSHOOT).contains(&x.abs());
                let free = |i: usize| !(at_stop(theta[i], i) && at_stop(th1[i], i));
                out[0] = (0..3)
                    .filter(|&i| free(i))
                    .map(|i| (i, (theta[i] - th1[i] - rho * (th1[i] - th0[i])).abs()))
                    .find(|&(_, r)| r > allowed)
                    .map(|(i, r)| (FaultKind::EncoderJump, i, r / span));
            }
            _ => {}
        }
        self.history = [self.history[1], Some((sampled, *theta))];
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_velocity_passes_and_a_jump_or_a_freeze_does_not() {
        let q = 1e-4;
        let mut m = EncoderMonitor::new(q, 1e4, None);
        let quantised = |x: f64| (x / q).round() * q;
        for k in 0..100 {
            let t = k as f64 * 1e-4;
            assert_eq!(m.check(t, &[quantised(5.0 * t), 0.0, 0.0], None), [None, None], "tick {k}");
        }
        // A 5-count jump: far beyond the bound.
        let f = m.check(100e-4, &[quantised(5.0 * 100e-4) + 5.0 * q, 0.0, 0.0], None)[0].unwrap();
        assert_eq!((f.0, f.1), (FaultKind::EncoderJump, 0));
        // A freeze at 5 rad/s (5 counts a tick): the predicted step is missing.
        let mut m = EncoderMonitor::new(q, 1e4, None);
        for k in 0..10 {
            m.check(k as f64 * 1e-4, &[quantised(5.0 * k as f64 * 1e-4), 0.0, 0.0], None);
        }
        assert!(m.check(10e-4, &[quantised(5.0 * 9e-4), 0.0, 0.0], None)[0].is_some());
    }
}
