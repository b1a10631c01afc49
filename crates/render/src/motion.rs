//! Moving objects: a rigid motion of an object relative to the pose it was defined in (an
//! offset of its pivot and a rotation about it). The object's proxy and friction anchor live
//! in its rest frame, so the surface carries them: the walk from the stored proxy to the
//! device point seen from the object is the handle's relative path, tested continuously, and
//! an object moving past the handle cannot tunnel (`contact::render_object`).
//!
//! A motion is scripted (keyframes, a sine: a function of session time) or driven: pose
//! updates arrive at an application's rate and the servo interpolates between them
//! (`MotionState::drive`, `advance`). Each tick's motion is limited to the object's speed
//! limits, so an implausible jump is spread over ticks rather than kick the hand.

use nalgebra::{Matrix3, Quaternion, Rotation3, Unit, UnitQuaternion, Vector3};

/// The fastest any object may move: its pivot (m/s) and its turn (rad/s, 2 turns a second).
pub const MAX_SPEED: f64 = 2.0;
pub const MAX_ANGULAR: f64 = 4.0 * std::f64::consts::PI;
/// How far an object's pivot may be offset from where it was defined (m): well past the
/// workspace, well short of what loses precision.
pub const MAX_OFFSET: f64 = 1.0;
/// The interval assumed before a driven object's second update, and the range a measured one
/// is held to (s): an application at 1 kHz up to one at 10 Hz.
pub const FIRST_INTERVAL: f64 = 0.01;
pub const MIN_INTERVAL: f64 = 1e-3;
pub const MAX_INTERVAL: f64 = 0.1;
/// A driven pose is extrapolated with its update's velocity for at most this many intervals.
pub const EXTRAPOLATE_INTERVALS: f64 = 2.0;

/// |q|, its components summed in the order w, x, y, z (nalgebra's `norm` sums x, y, z, w: it
/// rounds differently).
#[inline]
fn q_norm(q: &Quaternion<f64>) -> f64 {
    (q.w * q.w + q.i * q.i + q.j * q.j + q.k * q.k).sqrt()
}

/// q / |q|, or None for a quaternion that is not finite or too short to be a rotation.
pub fn q_unit(q: Quaternion<f64>) -> Option<UnitQuaternion<f64>> {
    let n = q_norm(&q);
    (n.is_finite() && n > 1e-6).then(|| UnitQuaternion::new_unchecked(q / n))
}

/// A turn by `angle` (rad) about the unit `axis`.
pub fn q_axis_angle(axis: Vector3<f64>, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), angle)
}

/// b on the same side of the 4-sphere as a (q and −q are one rotation).
#[inline]
fn aligned(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    if a.w * b.w + a.i * b.i + a.j * b.j + a.k * b.k < 0.0 {
        UnitQuaternion::new_unchecked(-b.into_inner())
    } else {
        *b
    }
}

/// The rotation a share s of the way from a to b (normalised linear interpolation: no
/// trigonometry in a tick; its rate varies by under 1 % over turns of up to 20°). Unlike
/// nalgebra's `nlerp`, b is first put on a's side of the 4-sphere (the shorter way round).
#[inline]
pub fn q_nlerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, s: f64) -> UnitQuaternion<f64> {
    let b = aligned(a, b);
    let (qa, qb) = (a.into_inner(), b.into_inner());
    q_unit(qa + (qb - qa) * s).unwrap_or(b)
}

/// Where an object is: its pivot offset (m) and its rotation about the pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub offset: Vector3<f64>,
    pub rotation: UnitQuaternion<f64>,
}

impl Default for Pose {
    fn default() -> Pose {
        Pose { offset: Vector3::zeros(), rotation: UnitQuaternion::identity() }
    }
}

impl Pose {
    /// A world point in the object's rest frame (as it was defined), about `pivot`.
    #[inline]
    pub fn to_rest(&self, pivot: Vector3<f64>, p: Vector3<f64>) -> Vector3<f64> {
        pivot + self.rotation.inverse_transform_vector(&(p - pivot - self.offset))
    }

    #[inline]
    pub fn to_world(&self, pivot: Vector3<f64>, q: Vector3<f64>) -> Vector3<f64> {
        pivot + self.offset + self.rotation * (q - pivot)
    }

    #[inline]
    pub fn vec_to_rest(&self, v: Vector3<f64>) -> Vector3<f64> {
        self.rotation.inverse_transform_vector(&v)
    }

    #[inline]
    pub fn vec_to_world(&self, v: Vector3<f64>) -> Vector3<f64> {
        self.rotation * v
    }
}

/// A pose as a rotation matrix about a pivot, for the transforms of one tick (a matrix is
/// built once and applied five times: cheaper than five quaternion rotations).
#[derive(Clone, Copy, Debug)]
pub struct Placed {
    /// R, the pivot (W, m) and where it is now (pivot + offset).
    r: Rotation3<f64>,
    pivot: Vector3<f64>,
    moved: Vector3<f64>,
}

impl Placed {
    /// The matrix is 1 − 2(y² + z²), 2(xy − wz), ... (nalgebra's `to_rotation_matrix` computes
    /// the diagonal as w² + x² − y² − z², which rounds differently).
    #[inline]
    pub fn new(pose: &Pose, pivot: Vector3<f64>) -> Placed {
        let q = pose.rotation;
        let (w, x, y, z) = (q.w, q.i, q.j, q.k);
        #[rustfmt::skip]
        let r = Matrix3::new(
            1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
            2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
            2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y),
        );
        Placed { r: Rotation3::from_matrix_unchecked(r), pivot, moved: pivot + pose.offset }
    }

    /// Rᵀ v and R v.
    #[inline]
    pub fn vec_to_rest(&self, v: Vector3<f64>) -> Vector3<f64> {
        self.r.inverse_transform_vector(&v)
    }

    #[inline]
    pub fn vec_to_world(&self, v: Vector3<f64>) -> Vector3<f64> {
        self.r * v
    }

    #[inline]
    pub fn to_rest(&self, p: Vector3<f64>) -> Vector3<f64> {
        self.pivot + self.vec_to_rest(p - self.moved)
    }

    #[inline]
    pub fn to_world(&self, q: Vector3<f64>) -> Vector3<f64> {
        self.moved + self.vec_to_world(q - self.pivot)
    }
}

/// How an object moves (the scene's description; the state is `MotionState`).
#[derive(Clone, Debug, PartialEq)]
pub enum Path {
    /// Pose updates from the application (the live session's `move_object`), within these
    /// limits (m/s, rad/s).
    Driven { max_speed: f64, max_angular: f64 },
    /// Straight between keyframes: at `times` (s, increasing, the first 0) the pivot offset
    /// `offsets` (m) and the turn `angles` (rad) about the unit `axis`; repeated with the last
    /// time as the period, or held at the last keyframe.
    Keyframes { times: Vec<f64>, offsets: Vec<Vector3<f64>>, axis: Vector3<f64>, angles: Vec<f64>, repeat: bool },
    /// offset(t) = amplitude · sin(2π t / period + phase) (m, s, rad).
    Periodic { amplitude: Vector3<f64>, period: f64, phase: f64 },
}

/// An object's motion: its path and the point it turns about (W, m; the plane's point, the
/// centre of a box or sphere, the centre of a mesh's bounding sphere).
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub path: Path,
    pub pivot: Vector3<f64>,
}

impl Path {
    /// The pose, velocity (m/s) and angular velocity (rad/s) of a scripted path at t (s);
    /// None for a driven one.
    #[inline]
    pub fn scripted(&self, t: f64) -> Option<(Pose, Vector3<f64>, Vector3<f64>)> {
        match self {
            Path::Driven { .. } => None,
            Path::Periodic { amplitude, period, phase } => {
                let w = 2.0 * std::f64::consts::PI / period;
                let (s, c) = (w * t + phase).sin_cos();
                Some((
                    Pose { offset: *amplitude * s, rotation: UnitQuaternion::identity() },
                    *amplitude * (w * c),
                    Vector3::zeros(),
                ))
            }
            Path::Keyframes { times, offsets, axis, angles, repeat } => {
                let last = times.len() - 1;
                let end = times[last];
                let t = if *repeat && end > 0.0 { t - end * (t / end).floor() } else { t.clamp(0.0, end) };
                // The segment [times[i], times[i+1]] holding t (a linear search: a few keyframes).
                let i = (0..last).find(|&i| t < times[i + 1]).unwrap_or(last.saturating_sub(1));
                if last == 0 {
                    let pose = Pose { offset: offsets[0], rotation: q_axis_angle(*axis, angles[0]) };
                    return Some((pose, Vector3::zeros(), Vector3::zeros()));
                }
                let dt = times[i + 1] - times[i];
                let s = ((t - times[i]) / dt).clamp(0.0, 1.0);
                let offset = offsets[i] + (offsets[i + 1] - offsets[i]) * s;
                let angle = angles[i] + s * (angles[i + 1] - angles[i]);
                let held = !*repeat && t >= end;
                let (v, w) = if held {
                    (Vector3::zeros(), Vector3::zeros())
                } else {
                    ((offsets[i + 1] - offsets[i]) * (1.0 / dt), *axis * ((angles[i + 1] - angles[i]) / dt))
                };
                let rotation = if angle == 0.0 { UnitQuaternion::identity() } else { q_axis_angle(*axis, angle) };
                Some((Pose { offset, rotation }, v, w))
            }
        }
    }

    /// The fastest the pivot moves and turns along the path (m/s, rad/s).
    pub fn peak_speeds(&self) -> (f64, f64) {
        match self {
            Path::Driven { max_speed, max_angular } => (*max_speed, *max_angular),
            Path::Periodic { amplitude, period, .. } => (amplitude.norm() * 2.0 * std::f64::consts::PI / period, 0.0),
            Path::Keyframes { times, offsets, angles, .. } => {
                let mut peak = (0.0f64, 0.0f64);
                for i in 0..times.len().saturating_sub(1) {
                    let dt = times[i + 1] - times[i];
                    peak.0 = peak.0.max((offsets[i + 1] - offsets[i]).norm() / dt);
                    peak.1 = peak.1.max((angles[i + 1] - angles[i]).abs() / dt);
                }
                peak
            }
        }
    }
}

/// One pose update for a driven object: where it should be (pivot offset, m; rotation) and,
/// optionally, how fast it moves there (m/s), to extrapolate with until the next update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseUpdate {
    pub offset: Vector3<f64>,
    pub rotation: UnitQuaternion<f64>,
    pub velocity: Vector3<f64>,
}

impl PoseUpdate {
    /// The update with its rotation normalised, or what is wrong with it (within `max_speed`,
    /// m/s).
    pub fn checked(
        offset: Vector3<f64>,
        rotation: Option<Quaternion<f64>>,
        velocity: Option<Vector3<f64>>,
        max_speed: f64,
    ) -> Result<PoseUpdate, String> {
        if !offset.iter().all(|c| c.is_finite()) {
            return Err(format!("position {:?}: every coordinate must be a finite number", offset.as_slice()));
        }
        if offset.norm() > MAX_OFFSET {
            return Err(format!(
                "position: the object would be {:.3} m from where the scene puts it, more than {MAX_OFFSET} m",
                offset.norm()
            ));
        }
        let rotation = match rotation {
            None => UnitQuaternion::identity(),
            Some(q) => q_unit(q).ok_or_else(|| {
                format!(
                    "orientation {:?}: a quaternion [w, x, y, z] of finite components, not zero, is needed",
                    [q.w, q.i, q.j, q.k]
                )
            })?,
        };
        let velocity = velocity.unwrap_or(Vector3::zeros());
        if !velocity.iter().all(|c| c.is_finite()) {
            return Err(format!("velocity {:?}: every component must be a finite number", velocity.as_slice()));
        }
        if velocity.norm() > max_speed {
            return Err(format!(
                "velocity {:?} m/s: {:.3} m/s is faster than the object's {max_speed} m/s",
                velocity.as_slice(),
                velocity.norm()
            ));
        }
        Ok(PoseUpdate { offset, rotation, velocity })
    }
}

impl PoseUpdate {
    /// What `checked` accepts, without saying why not (the loop's own check: no allocation).
    pub fn is_sane(&self, max_speed: f64) -> bool {
        let qn = q_norm(self.rotation.quaternion());
        self.offset.iter().chain(self.velocity.iter()).all(|c| c.is_finite())
            && self.offset.norm() <= MAX_OFFSET
            && self.velocity.norm() <= max_speed
            && (qn - 1.0).abs() < 1e-6
    }
}

/// A driven object's newest update, as the servo interpolates toward it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Target {
    /// The pose when it arrived, the pose it asks for and its velocity.
    from: Pose,
    to: Pose,
    velocity: Vector3<f64>,
    /// When it arrived (session s) and the interval since the one before (s).
    at: f64,
    interval: f64,
}

/// An object's motion in one tick: its pose and the velocities of its rigid motion.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionState {
    pub pose: Pose,
    /// Of the pivot (m/s) and the turn (rad/s), W.
    pub velocity: Vector3<f64>,
    pub angular: Vector3<f64>,
    /// The time of the last tick (None before the first) and the newest update.
    last: Option<f64>,
    target: Option<Target>,
    updates: u64,
}

impl MotionState {
    /// The velocity of the surface point at p (W, m/s).
    #[inline]
    pub fn velocity_at(&self, pivot: Vector3<f64>, p: Vector3<f64>) -> Vector3<f64> {
        self.velocity + self.angular.cross(&(p - (pivot + self.offset())))
    }

    #[inline]
    pub fn offset(&self) -> Vector3<f64> {
        self.pose.offset
    }

    /// How many updates have arrived since the scene (re)started.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// A pose update arrived at t (s): from here the servo moves toward it, arriving one update
    /// interval later (the interval measured between the last two updates). It starts from
    /// where the last update's motion puts the object at t, so that a regular stream is
    /// followed exactly (the speed limit may hold the object back from it, never ahead).
    pub fn drive(&mut self, u: &PoseUpdate, t: f64) {
        let (from, interval) = match self.target {
            Some(old) => {
                let (offset, rotation) = old.wanted(t);
                (Pose { offset, rotation }, (t - old.at).clamp(MIN_INTERVAL, MAX_INTERVAL))
            }
            None => (self.pose, FIRST_INTERVAL),
        };
        self.target =
            Some(Target { from, to: Pose { offset: u.offset, rotation: u.rotation }, velocity: u.velocity, at: t, interval });
        self.updates += 1;
    }

    /// Move to the pose at tick time t (s).
    #[inline]
    pub fn advance(&mut self, path: &Path, t: f64) {
        if let Some((pose, v, w)) = path.scripted(t) {
            self.pose = pose;
            self.velocity = v;
            self.angular = w;
            self.last = Some(t);
            return;
        }
        let Path::Driven { max_speed, max_angular } = *path else { return };
        let dt = self.last.map_or(0.0, |l| (t - l).clamp(0.0, MAX_INTERVAL));
        self.last = Some(t);
        let Some(g) = self.target else { return };
        if dt <= 0.0 {
            return;
        }
        let (want, turn) = g.wanted(t);
        // The step toward the wanted pose, within the speed limits.
        let mut step = want - self.pose.offset;
        let d = step.norm();
        if d > max_speed * dt {
            step *= max_speed * dt / d;
        }
        // The turn toward the wanted rotation: 2 × the vector part of the difference is its
        // rotation vector to within a part in 10⁶ at the steps a tick takes.
        let q = self.pose.rotation;
        let d = aligned(&q, &turn).into_inner() * q.conjugate().into_inner();
        let r = d.imag() * 2.0;
        let a = r.norm();
        let (rotation, r) = if a > max_angular * dt {
            let r = r * (max_angular * dt / a);
            let dq = Quaternion::from_imag(r * 0.5) * q.into_inner();
            (q_unit(q.into_inner() + dq).unwrap_or(q), r)
        } else {
            (turn, r)
        };
        self.pose.offset += step;
        self.pose.rotation = rotation;
        self.velocity = step * (1.0 / dt);
        self.angular = r * (1.0 / dt);
    }
}

impl Target {
    /// The pose wanted at t: the target extrapolated with its velocity (for at most
    /// `EXTRAPOLATE_INTERVALS`), plus the difference between where the object was when the
    /// update arrived and the update's pose, fading to nothing over one interval. Updates that
    /// agree with their velocities are followed without delay; without velocities the object
    /// arrives at each pose one interval after it was sent.
    #[inline]
    fn wanted(&self, t: f64) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let since = (t - self.at).max(0.0);
        let s = (since / self.interval).min(1.0);
        let ahead = since.min(EXTRAPOLATE_INTERVALS * self.interval);
        let offset = self.to.offset + self.velocity * ahead + (self.from.offset - self.to.offset) * (1.0 - s);
        let turn = if s >= 1.0 { self.to.rotation } else { q_nlerp(&self.from.rotation, &self.to.rotation, s) };
        (offset, turn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn turns() -> Vec<UnitQuaternion<f64>> {
        (0..500)
            .map(|k| {
                let k = k as f64;
                let axis = Vector3::new((0.7 * k).sin(), (1.3 * k).cos(), 0.5 + (0.3 * k).sin());
                q_axis_angle(axis / axis.norm(), 0.37 * k - 90.0)
            })
            .collect()
    }

    /// The tick's transforms round as the written-out products they were recorded with: R v as
    /// row · v, Rᵀ v as column · v, each sum left to right (nalgebra's matrix-vector products
    /// must not reorder them), and the quaternion product as Hamilton's, term by term.
    #[test]
    fn the_tick_s_rotations_round_as_written_out() {
        let q = turns();
        for (i, w) in q.windows(2).enumerate() {
            let v = Vector3::new(0.01 * i as f64 - 2.0, (i as f64).sin(), -3e-3 * (i as f64).cos());
            let p = Placed::new(&Pose { offset: Vector3::zeros(), rotation: w[0] }, Vector3::zeros());
            let r = p.r.matrix();
            let row: [f64; 3] = std::array::from_fn(|j| r[(j, 0)] * v[0] + r[(j, 1)] * v[1] + r[(j, 2)] * v[2]);
            let col: [f64; 3] = std::array::from_fn(|j| r[(0, j)] * v[0] + r[(1, j)] * v[1] + r[(2, j)] * v[2]);
            assert_eq!(p.vec_to_world(v).map(f64::to_bits), Vector3::from(row).map(f64::to_bits));
            assert_eq!(p.vec_to_rest(v).map(f64::to_bits), Vector3::from(col).map(f64::to_bits));
            let (a, b) = (w[0].into_inner(), w[1].into_inner());
            let hamilton = [
                a.w * b.w - a.i * b.i - a.j * b.j - a.k * b.k,
                a.w * b.i + a.i * b.w + a.j * b.k - a.k * b.j,
                a.w * b.j - a.i * b.k + a.j * b.w + a.k * b.i,
                a.w * b.k + a.i * b.j - a.j * b.i + a.k * b.w,
            ];
            let ab = a * b;
            assert_eq!([ab.w, ab.i, ab.j, ab.k].map(f64::to_bits), hamilton.map(f64::to_bits));
            // And the rotation the matrix stands for is the quaternion's.
            assert!((p.vec_to_world(v) - w[0] * v).norm() <= 1e-14 * v.norm().max(1.0));
        }
    }
}
