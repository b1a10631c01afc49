//! The slip effect on ice (the paper's motivating example): a near-frictionless surface that,
//! once the user presses past a set normal force, lets go: the device drives the handle along
//! the surface by a set length with a smooth displacement profile (minimum jerk over at least
//! 1/7 s, within the hand's 7 Hz bandwidth), pulling it to a moving target with a stiff
//! tangential spring, while exposing the target's velocity and acceleration so that the servo
//! can add the model's inverse dynamics as feed-forward.
//!
//! A state machine per object: armed → (normal force ≥ threshold) → slipping (the profile)
//! → releasing (the spring fades out over `RELEASE_TIME` at the end point) → released
//! (plain ice) → re-armed when the handle leaves the surface.

use super::geometry::{perp, unit};

use nalgebra::Vector3;

/// The spring fades out over this time after the profile ends (s).
pub const RELEASE_TIME: f64 = 0.05;
/// The shortest slide the hand can follow: 1/7 s (the hand's 7 Hz bandwidth).
pub const MIN_DURATION: f64 = 1.0 / 7.0;
/// The longest slide (m): well inside the workspace, whose side is about 120 mm.
pub const MAX_SLIDE: f64 = 0.05;
/// The largest peak acceleration of a slide (m/s²); a minimum-jerk move of length L over T
/// peaks at 10/√3 L/T². A hand relaxed on the handle follows a few m/s² (the shipped ice: 0.9).
pub const MAX_ACCELERATION: f64 = 10.0;
/// 10/√3: the peak acceleration of a minimum-jerk move of unit length and duration.
pub const PEAK_ACCELERATION: f64 = 5.773502691896258;

/// The slide starts only if its direction keeps at least this fraction of its length in the
/// surface's tangent plane (it is projected there).
pub const MIN_TANGENTIAL: f64 = 0.5;

/// An `[object.ice]` table, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ice {
    /// Normal force that sets the slip off (N).
    pub threshold: f64,
    /// Length of the slide (m).
    pub slide: f64,
    /// Its duration (s).
    pub duration: f64,
    /// Direction in W (unit); projected onto the surface at the contact.
    pub direction: Vector3<f64>,
    /// The spring that pulls the handle to the sliding target (N/m, N·s/m).
    pub stiffness: f64,
    pub damping: f64,
}

/// Where an ice surface is in its cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IcePhase {
    #[default]
    Armed,
    Slipping,
    Releasing,
    Released,
}

/// The motion the device is driving the handle along (W relative to the workspace centre):
/// for the servo's feed-forward, θ̈_d from the acceleration through the inverse kinematics,
/// then τ_ff = M(θ) θ̈_d + h(θ, θ̇_d).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DesiredMotion {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub acceleration: Vector3<f64>,
    /// The object driving it.
    pub object: usize,
    /// 0 at the start of the slide, 1 at its end.
    pub progress: f64,
}

/// Minimum-jerk displacement 10τ³ − 15τ⁴ + 6τ⁵ over τ ∈ [0, 1] and its first two
/// derivatives with respect to τ; zero speed and acceleration at both ends.
#[inline]
pub fn min_jerk(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let t2 = t * t;
    let t3 = t2 * t;
    (t3 * (10.0 + t * (-15.0 + 6.0 * t)), 30.0 * t2 * (1.0 - t) * (1.0 - t), 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t))
}

/// The state of one object's ice.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IceState {
    pub phase: IcePhase,
    /// When the slide started (s), where the handle was, along which unit direction, and
    /// the surface normal then.
    pub t0: f64,
    pub start: Vector3<f64>,
    pub dir: Vector3<f64>,
    pub normal: Vector3<f64>,
}

impl IceState {
    /// Whether the ice is driving the handle (friction is off meanwhile).
    #[inline]
    pub fn drives(&self) -> bool {
        matches!(self.phase, IcePhase::Slipping | IcePhase::Releasing)
    }

    /// One tick: the phase change for this contact state and the spring force (W, N).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        spec: &Ice,
        object: usize,
        touching: bool,
        normal_force: f64,
        normal: Vector3<f64>,
        x: Vector3<f64>,
        v: Vector3<f64>,
        t: f64,
    ) -> (Vector3<f64>, Option<DesiredMotion>) {
        if self.phase == IcePhase::Armed && touching && normal_force >= spec.threshold {
            let d = perp(spec.direction, normal);
            if d.norm() >= MIN_TANGENTIAL {
                *self = IceState { phase: IcePhase::Slipping, t0: t, start: x, dir: unit(d).unwrap_or(d), normal };
            }
        }
        if self.phase == IcePhase::Slipping && t - self.t0 >= spec.duration {
            self.phase = IcePhase::Releasing;
        }
        if self.phase == IcePhase::Releasing && t - self.t0 >= spec.duration + RELEASE_TIME {
            self.phase = IcePhase::Released;
        }
        if self.phase == IcePhase::Released && !touching {
            self.phase = IcePhase::Armed;
        }
        match self.phase {
            IcePhase::Armed | IcePhase::Released => (Vector3::zeros(), None),
            IcePhase::Slipping => {
                let tau = ((t - self.t0) / spec.duration).clamp(0.0, 1.0);
                let (s, ds, dds) = min_jerk(tau);
                let l = spec.slide;
                let d = spec.duration;
                let position = self.start + self.dir * (l * s);
                let velocity = self.dir * (l * ds / d);
                let acceleration = self.dir * (l * dds / (d * d));
                let f = self.spring(spec, position, velocity, x, v, 1.0);
                (f, Some(DesiredMotion { position, velocity, acceleration, object, progress: tau }))
            }
            IcePhase::Releasing => {
                let r = 1.0 - (t - self.t0 - spec.duration) / RELEASE_TIME;
                let end = self.start + self.dir * spec.slide;
                (self.spring(spec, end, Vector3::zeros(), x, v, r.clamp(0.0, 1.0)), None)
            }
        }
    }

    /// The tangential spring and damper to the target (the normal is the wall's business).
    #[inline]
    fn spring(
        &self,
        spec: &Ice,
        target: Vector3<f64>,
        target_v: Vector3<f64>,
        x: Vector3<f64>,
        v: Vector3<f64>,
        gain: f64,
    ) -> Vector3<f64> {
        let e = perp(target - x, self.normal);
        let de = perp(target_v - v, self.normal);
        (e * spec.stiffness + de * spec.damping) * gain
    }
}
