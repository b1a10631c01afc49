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

use super::vec3::{add, axpy, cross, norm, scale, sub, V3};

/// A unit quaternion [w, x, y, z].
pub type Quat = [f64; 4];
pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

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

#[inline]
pub fn q_rotate(q: Quat, v: V3) -> V3 {
    // v + 2w (u × v) + 2 u × (u × v), u the vector part.
    let u = [q[1], q[2], q[3]];
    let t = scale(cross(u, v), 2.0);
    add(axpy(v, q[0], t), cross(u, t))
}

#[inline]
pub fn q_conj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

#[inline]
pub fn q_mul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// q / |q|, or None for a quaternion that is not finite or too short to be a rotation.
pub fn q_unit(q: Quat) -> Option<Quat> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    (n.is_finite() && n > 1e-6).then(|| q.map(|c| c / n))
}

/// A turn by `angle` (rad) about the unit `axis`.
pub fn q_axis_angle(axis: V3, angle: f64) -> Quat {
    let (s, c) = (0.5 * angle).sin_cos();
    [c, s * axis[0], s * axis[1], s * axis[2]]
}

/// b on the same side of the 4-sphere as a (q and −q are one rotation).
#[inline]
fn aligned(a: Quat, b: Quat) -> Quat {
    if a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] < 0.0 {
        b.map(|c| -c)
    } else {
        b
    }
}

/// The rotation a share s of the way from a to b (normalised linear interpolation: no
/// trigonometry in a tick; its rate varies by under 1 % over turns of up to 20°).
#[inline]
pub fn q_nlerp(a: Quat, b: Quat, s: f64) -> Quat {
    let b = aligned(a, b);
    q_unit(std::array::from_fn(|i| a[i] + s * (b[i] - a[i]))).unwrap_or(b)
}

/// Where an object is: its pivot offset (m) and its rotation about the pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub offset: V3,
    pub rotation: Quat,
}

impl Default for Pose {
    fn default() -> Pose {
        Pose { offset: [0.0; 3], rotation: IDENTITY }
    }
}

impl Pose {
    /// A world point in the object's rest frame (as it was defined), about `pivot`.
    #[inline]
    pub fn to_rest(&self, pivot: V3, p: V3) -> V3 {
        add(pivot, q_rotate(q_conj(self.rotation), sub(sub(p, pivot), self.offset)))
    }

    #[inline]
    pub fn to_world(&self, pivot: V3, q: V3) -> V3 {
        add(add(pivot, self.offset), q_rotate(self.rotation, sub(q, pivot)))
    }

    #[inline]
    pub fn vec_to_rest(&self, v: V3) -> V3 {
        q_rotate(q_conj(self.rotation), v)
    }

    #[inline]
    pub fn vec_to_world(&self, v: V3) -> V3 {
        q_rotate(self.rotation, v)
    }
}

/// A pose as a rotation matrix about a pivot, for the transforms of one tick (a matrix is
/// built once and applied five times: cheaper than five quaternion rotations).
#[derive(Clone, Copy, Debug)]
pub struct Placed {
    /// The rows of R, the pivot (W, m) and where it is now (pivot + offset).
    r: [V3; 3],
    pivot: V3,
    moved: V3,
}

impl Placed {
    #[inline]
    pub fn new(pose: &Pose, pivot: V3) -> Placed {
        let [w, x, y, z] = pose.rotation;
        let r = [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ];
        Placed { r, pivot, moved: add(pivot, pose.offset) }
    }

    /// Rᵀ v and R v.
    #[inline]
    pub fn vec_to_rest(&self, v: V3) -> V3 {
        let r = &self.r;
        [
            r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
            r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
            r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
        ]
    }

    #[inline]
    pub fn vec_to_world(&self, v: V3) -> V3 {
        let r = &self.r;
        [super::vec3::dot(r[0], v), super::vec3::dot(r[1], v), super::vec3::dot(r[2], v)]
    }

    #[inline]
    pub fn to_rest(&self, p: V3) -> V3 {
        add(self.pivot, self.vec_to_rest(sub(p, self.moved)))
    }

    #[inline]
    pub fn to_world(&self, q: V3) -> V3 {
        add(self.moved, self.vec_to_world(sub(q, self.pivot)))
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
    Keyframes { times: Vec<f64>, offsets: Vec<V3>, axis: V3, angles: Vec<f64>, repeat: bool },
    /// offset(t) = amplitude · sin(2π t / period + phase) (m, s, rad).
    Periodic { amplitude: V3, period: f64, phase: f64 },
}

/// An object's motion: its path and the point it turns about (W, m; the plane's point, the
/// centre of a box or sphere, the centre of a mesh's bounding sphere).
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub path: Path,
    pub pivot: V3,
}

impl Path {
    /// The pose, velocity (m/s) and angular velocity (rad/s) of a scripted path at t (s);
    /// None for a driven one.
    #[inline]
    pub fn scripted(&self, t: f64) -> Option<(Pose, V3, V3)> {
        match self {
            Path::Driven { .. } => None,
            Path::Periodic { amplitude, period, phase } => {
                let w = 2.0 * std::f64::consts::PI / period;
                let (s, c) = (w * t + phase).sin_cos();
                Some((Pose { offset: scale(*amplitude, s), rotation: IDENTITY }, scale(*amplitude, w * c), [0.0; 3]))
            }
            Path::Keyframes { times, offsets, axis, angles, repeat } => {
                let last = times.len() - 1;
                let end = times[last];
                let t = if *repeat && end > 0.0 { t - end * (t / end).floor() } else { t.clamp(0.0, end) };
                // The segment [times[i], times[i+1]] holding t (a linear search: a few keyframes).
                let i = (0..last).find(|&i| t < times[i + 1]).unwrap_or(last.saturating_sub(1));
                if last == 0 {
                    let pose = Pose { offset: offsets[0], rotation: q_axis_angle(*axis, angles[0]) };
                    return Some((pose, [0.0; 3], [0.0; 3]));
                }
                let dt = times[i + 1] - times[i];
                let s = ((t - times[i]) / dt).clamp(0.0, 1.0);
                let offset = axpy(offsets[i], s, sub(offsets[i + 1], offsets[i]));
                let angle = angles[i] + s * (angles[i + 1] - angles[i]);
                let held = !*repeat && t >= end;
                let (v, w) = if held {
                    ([0.0; 3], [0.0; 3])
                } else {
                    (scale(sub(offsets[i + 1], offsets[i]), 1.0 / dt), scale(*axis, (angles[i + 1] - angles[i]) / dt))
                };
                let rotation = if angle == 0.0 { IDENTITY } else { q_axis_angle(*axis, angle) };
                Some((Pose { offset, rotation }, v, w))
            }
        }
    }

    /// The fastest the pivot moves and turns along the path (m/s, rad/s).
    pub fn peak_speeds(&self) -> (f64, f64) {
        match self {
            Path::Driven { max_speed, max_angular } => (*max_speed, *max_angular),
            Path::Periodic { amplitude, period, .. } => (norm(*amplitude) * 2.0 * std::f64::consts::PI / period, 0.0),
            Path::Keyframes { times, offsets, angles, .. } => {
                let mut peak = (0.0f64, 0.0f64);
                for i in 0..times.len().saturating_sub(1) {
                    let dt = times[i + 1] - times[i];
                    peak.0 = peak.0.max(norm(sub(offsets[i + 1], offsets[i])) / dt);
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
    pub offset: V3,
    pub rotation: Quat,
    pub velocity: V3,
}

impl PoseUpdate {
    /// The update with its rotation normalised, or what is wrong with it (within `max_speed`,
    /// m/s).
    pub fn checked(offset: V3, rotation: Option<Quat>, velocity: Option<V3>, max_speed: f64) -> Result<PoseUpdate, String> {
        if !offset.iter().all(|c| c.is_finite()) {
            return Err(format!("position {offset:?}: every coordinate must be a finite number"));
        }
        if norm(offset) > MAX_OFFSET {
            return Err(format!(
                "position: the object would be {:.3} m from where the scene puts it, more than {MAX_OFFSET} m",
                norm(offset)
            ));
        }
        let rotation = match rotation {
            None => IDENTITY,
            Some(q) => q_unit(q).ok_or_else(|| {
                format!("orientation {q:?}: a quaternion [w, x, y, z] of finite components, not zero, is needed")
            })?,
        };
        let velocity = velocity.unwrap_or([0.0; 3]);
        if !velocity.iter().all(|c| c.is_finite()) {
            return Err(format!("velocity {velocity:?}: every component must be a finite number"));
        }
        if norm(velocity) > max_speed {
            return Err(format!(
                "velocity {velocity:?} m/s: {:.3} m/s is faster than the object's {max_speed} m/s",
                norm(velocity)
            ));
        }
        Ok(PoseUpdate { offset, rotation, velocity })
    }
}

impl PoseUpdate {
    /// What `checked` accepts, without saying why not (the loop's own check: no allocation).
    pub fn is_sane(&self, max_speed: f64) -> bool {
        let q = self.rotation;
        let qn = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        self.offset.iter().chain(self.velocity.iter()).all(|c| c.is_finite())
            && norm(self.offset) <= MAX_OFFSET
            && norm(self.velocity) <= max_speed
            && (qn - 1.0).abs() < 1e-6
    }
}

/// A driven object's newest update, as the servo interpolates toward it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Target {
    /// The pose when it arrived, the pose it asks for and its velocity.
    from: Pose,
    to: Pose,
    velocity: V3,
    /// When it arrived (session s) and the interval since the one before (s).
    at: f64,
    interval: f64,
}

/// An object's motion in one tick: its pose and the velocities of its rigid motion.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionState {
    pub pose: Pose,
    /// Of the pivot (m/s) and the turn (rad/s), W.
    pub velocity: V3,
    pub angular: V3,
    /// The time of the last tick (None before the first) and the newest update.
    last: Option<f64>,
    target: Option<Target>,
    updates: u64,
}

impl MotionState {
    /// The velocity of the surface point at p (W, m/s).
    #[inline]
    pub fn velocity_at(&self, pivot: V3, p: V3) -> V3 {
        add(self.velocity, cross(self.angular, sub(p, add(pivot, self.offset()))))
    }

    #[inline]
    pub fn offset(&self) -> V3 {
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
        let mut step = sub(want, self.pose.offset);
        let d = norm(step);
        if d > max_speed * dt {
            step = scale(step, max_speed * dt / d);
        }
        // The turn toward the wanted rotation: 2 × the vector part of the difference is its
        // rotation vector to within a part in 10⁶ at the steps a tick takes.
        let q = self.pose.rotation;
        let d = q_mul(aligned(q, turn), q_conj(q));
        let r = [2.0 * d[1], 2.0 * d[2], 2.0 * d[3]];
        let a = norm(r);
        let (rotation, r) = if a > max_angular * dt {
            let r = scale(r, max_angular * dt / a);
            let dq = q_mul([0.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]], q);
            (q_unit(std::array::from_fn(|i| q[i] + dq[i])).unwrap_or(q), r)
        } else {
            (turn, r)
        };
        self.pose.offset = add(self.pose.offset, step);
        self.pose.rotation = rotation;
        self.velocity = scale(step, 1.0 / dt);
        self.angular = scale(r, 1.0 / dt);
    }
}

impl Target {
    /// The pose wanted at t: the target extrapolated with its velocity (for at most
    /// `EXTRAPOLATE_INTERVALS`), plus the difference between where the object was when the
    /// update arrived and the update's pose, fading to nothing over one interval. Updates that
    /// agree with their velocities are followed without delay; without velocities the object
    /// arrives at each pose one interval after it was sent.
    #[inline]
    fn wanted(&self, t: f64) -> (V3, Quat) {
        let since = (t - self.at).max(0.0);
        let s = (since / self.interval).min(1.0);
        let ahead = since.min(EXTRAPOLATE_INTERVALS * self.interval);
        let offset = add(axpy(self.to.offset, ahead, self.velocity), scale(sub(self.from.offset, self.to.offset), 1.0 - s));
        let turn = if s >= 1.0 { self.to.rotation } else { q_nlerp(self.from.rotation, self.to.rotation, s) };
        (offset, turn)
    }
}
