//! The scripted hand that holds the twin's handle: a target trajectory in the world frame,
//! relative to the workspace centre, and the user's arm impedance that couples it to the
//! handle (a mass moving with the handle, a spring and a damper to the target).

use std::fmt;

use serde::{Deserialize, Serialize};

/// The arm's impedance. Defaults: a relaxed grip on a desktop device (hand and forearm about
/// 0.25 kg at the handle, 300 N/m, 4 N·s/m; within the ranges reported for human arms).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ArmImpedance {
    /// The hand and forearm's mass at the handle (kg).
    #[schemars(range(min = 0.0), extend("unit" = "kg"))]
    pub mass: f64,
    /// The arm's spring to the hand's target (N/m).
    #[schemars(range(min = 0.0), extend("unit" = "N/m"))]
    pub stiffness: f64,
    /// The arm's damper to the target (N·s/m).
    #[schemars(range(min = 0.0), extend("unit" = "N·s/m"))]
    pub damping: f64,
}

impl Default for ArmImpedance {
    fn default() -> Self {
        ArmImpedance { mass: 0.25, stiffness: 300.0, damping: 4.0 }
    }
}

/// How far from the workspace centre a hand target may be (m).
pub const MAX_REACH: f64 = 0.1;
/// The fastest periodic hand motion (Hz).
pub const MAX_FREQ: f64 = 20.0;
/// The fastest a hand's target moves between two rows of a CSV hand (m/s): a hand's quickest
/// flick; 90 mm in a millisecond is a file's error, not a hand.
pub const MAX_SPEED: f64 = 5.0;

/// A hand target trajectory (world frame, metres, relative to the workspace centre).
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// No hand on the handle.
    Free,
    /// The hand holds the handle at the centre.
    Hold,
    /// Down along −z(W) by `depth` over `move_time`, a steady press for `hold_time`, back up.
    Push { depth: f64, move_time: f64, hold_time: f64 },
    /// Down by `depth`, then along x(W) to +`amplitude`, to −`amplitude` and back to 0 over
    /// `stroke_time` while pressing, then back up.
    Stroke { depth: f64, move_time: f64, amplitude: f64, stroke_time: f64 },
    /// A circle of `radius` in the horizontal plane, one turn per `period` (radius eased in).
    Circle { radius: f64, period: f64 },
    /// A sinusoid along `axis` (unit, world) of `amplitude` and `freq` (Hz).
    Sine { axis: [f64; 3], amplitude: f64, freq: f64 },
    /// Timed positions, linearly interpolated (held at the ends).
    Csv { t: Vec<f64>, p: Vec<[f64; 3]> },
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct HandScriptError(pub String);

/// The canonical spec of the motion, which `HandScript::parse` reads back to the same motion (lengths in m,
/// times in s, every parameter written); a CSV script says how many rows it has.
impl fmt::Display for Motion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Motion::Free => write!(f, "free"),
            Motion::Hold => write!(f, "hold"),
            Motion::Push { depth, move_time, hold_time } => write!(f, "push:depth={depth},move={move_time},hold={hold_time}"),
            Motion::Stroke { depth, move_time, amplitude, stroke_time } => {
                write!(f, "stroke:depth={depth},move={move_time},amplitude={amplitude},stroke={stroke_time}")
            }
            Motion::Circle { radius, period } => write!(f, "circle:radius={radius},period={period}"),
            Motion::Sine { axis, amplitude, freq } => {
                let name = ["x", "y", "z"][axis.iter().position(|a| *a == 1.0).unwrap_or(0)];
                write!(f, "sine:axis={name},amplitude={amplitude},freq={freq}")
            }
            Motion::Csv { t, .. } => write!(f, "csv ({} rows)", t.len()),
        }
    }
}

/// (1 − cos πs)/2 for s in [0, 1] and its derivative: a move with zero speed at both ends.
fn ease(s: f64) -> (f64, f64) {
    let s = s.clamp(0.0, 1.0);
    let pi = std::f64::consts::PI;
    (0.5 * (1.0 - (pi * s).cos()), 0.5 * pi * (pi * s).sin())
}

impl Motion {
    pub const NAMES: [&'static str; 7] = ["free", "hold", "push", "stroke", "circle", "sine", "FILE.csv"];

    /// The motion `name` with its `key=value` arguments (`spec` names it in messages).
    pub(crate) fn parse(name: &str, args: &[(String, String)], spec: &str) -> Result<Motion, HandScriptError> {
        let mut kv = args.to_vec();
        // The sine's axis is a word, not a number: take it first.
        let axis_name = match kv.iter().position(|(k, _)| k == "axis") {
            Some(i) if name == "sine" => kv.remove(i).1,
            _ => "x".into(),
        };
        // `take` borrows the list until the script is built.
        let script = {
            let mut take = |key: &str, default: f64| -> Result<f64, HandScriptError> {
                match kv.iter().position(|(k, _)| k == key) {
                    None => Ok(default),
                    Some(i) => {
                        let (_, v) = kv.remove(i);
                        let x: f64 =
                            v.parse().map_err(|_| HandScriptError(format!("hand script {spec:?}: {key}={v} is not a number")))?;
                        if !x.is_finite() {
                            return Err(HandScriptError(format!("hand script {spec:?}: {key}={v} is not finite")));
                        }
                        Ok(x)
                    }
                }
            };
            match name {
                "free" => Motion::Free,
                "hold" => Motion::Hold,
                "push" => {
                    Motion::Push { depth: take("depth", 0.015)?, move_time: take("move", 1.0)?, hold_time: take("hold", 2.0)? }
                }
                "stroke" => Motion::Stroke {
                    depth: take("depth", 0.015)?,
                    move_time: take("move", 1.0)?,
                    amplitude: take("amplitude", 0.03)?,
                    stroke_time: take("stroke", 4.0)?,
                },
                "circle" => Motion::Circle { radius: take("radius", 0.02)?, period: take("period", 2.0)? },
                "sine" => {
                    let axis = match axis_name.as_str() {
                        "x" => [1.0, 0.0, 0.0],
                        "y" => [0.0, 1.0, 0.0],
                        "z" => [0.0, 0.0, 1.0],
                        other => {
                            return Err(HandScriptError(format!("hand script {spec:?}: axis={other} must be x, y or z (world)")))
                        }
                    };
                    Motion::Sine { axis, amplitude: take("amplitude", 0.02)?, freq: take("freq", 1.0)? }
                }
                other => {
                    return Err(HandScriptError(format!(
                        "unknown hand script {other:?}: use one of {}",
                        Motion::NAMES.join(", ")
                    )))
                }
            }
        };
        if let Some((k, _)) = kv.first() {
            return Err(HandScriptError(format!("hand script {spec:?}: unknown parameter {k:?}")));
        }
        script.check()?;
        Ok(script)
    }

    /// Times positive; and a hand that stays near the handle: targets within `MAX_REACH` of
    /// the centre (the workspace is about ±60 mm) and motions no faster than `MAX_FREQ` (a
    /// hand's voluntary bandwidth is under 10 Hz).
    fn check(&self) -> Result<(), HandScriptError> {
        let bad = |what: &str| Err(HandScriptError(format!("hand script: {what} must be positive")));
        let far = |what: &str, x: f64| {
            if x.abs() <= MAX_REACH {
                Ok(())
            } else {
                Err(HandScriptError(format!("hand script: {what} = {x} m: must be within ±{MAX_REACH} m of the centre")))
            }
        };
        match self {
            Motion::Push { move_time, hold_time, .. } if *move_time <= 0.0 || *hold_time < 0.0 => bad("move/hold time"),
            Motion::Stroke { move_time, stroke_time, .. } if *move_time <= 0.0 || *stroke_time <= 0.0 => bad("move/stroke time"),
            Motion::Circle { period, .. } if *period <= 0.0 => bad("period"),
            Motion::Sine { freq, .. } if *freq <= 0.0 => bad("freq"),
            Motion::Push { depth, .. } => far("depth", *depth),
            Motion::Stroke { depth, amplitude, .. } => far("depth", *depth).and(far("amplitude", *amplitude)),
            Motion::Circle { radius, period } if 1.0 / period > MAX_FREQ => Err(HandScriptError(format!(
                "hand script: period = {period} s: a hand circles at most {MAX_FREQ} times a second"
            ))),
            Motion::Circle { radius, .. } => far("radius", *radius),
            Motion::Sine { freq, .. } if *freq > MAX_FREQ => {
                Err(HandScriptError(format!("hand script: freq = {freq} Hz: must be at most {MAX_FREQ} Hz")))
            }
            Motion::Sine { amplitude, .. } => far("amplitude", *amplitude),
            Motion::Csv { p, .. } => p.iter().flatten().try_for_each(|x| far("a CSV position", *x)),
            Motion::Free | Motion::Hold => Ok(()),
        }
    }

    /// A CSV script from its rows: times increasing, positions finite (m, s).
    pub(crate) fn from_rows(t: Vec<f64>, p: Vec<[f64; 3]>, origin: &str) -> Result<Motion, HandScriptError> {
        if t.is_empty() {
            return Err(HandScriptError(format!("{origin}: no rows t,x,y,z")));
        }
        if t.len() != p.len() {
            return Err(HandScriptError(format!("{origin}: {} times but {} positions", t.len(), p.len())));
        }
        let finite = t.iter().chain(p.iter().flatten()).all(|x| x.is_finite());
        if !finite || t.windows(2).any(|w| w[1] <= w[0]) {
            return Err(HandScriptError(format!("{origin}: rows t,x,y,z must be finite with t increasing")));
        }
        let script = Motion::Csv { t, p };
        script.check().map_err(|e| HandScriptError(format!("{origin}: {}", e.0)))?;
        let Motion::Csv { t, p } = &script else { unreachable!("built as a CSV motion") };
        if let Some(k) = (1..t.len()).find(|&k| {
            let d = (0..3).map(|i| (p[k][i] - p[k - 1][i]).powi(2)).sum::<f64>().sqrt();
            d > MAX_SPEED * (t[k] - t[k - 1])
        }) {
            let d = (0..3).map(|i| (p[k][i] - p[k - 1][i]).powi(2)).sum::<f64>().sqrt();
            return Err(HandScriptError(format!(
                "{origin}: row {} moves the hand {:.1} mm in {:.4} s ({:.1} m/s): a hand moves at most {MAX_SPEED} m/s",
                k + 1,
                d * 1e3,
                t[k] - t[k - 1],
                d / (t[k] - t[k - 1])
            )));
        }
        Ok(script)
    }

    /// Target position and velocity at time t (world frame, relative to the workspace
    /// centre), or None when no hand holds the handle.
    pub fn target(&self, t: f64) -> Option<([f64; 3], [f64; 3])> {
        let down = |depth: f64, s: f64, rate: f64| -> ([f64; 3], [f64; 3]) {
            let (e, de) = ease(s);
            ([0.0, 0.0, -depth * e], [0.0, 0.0, -depth * de * rate])
        };
        Some(match self {
            Motion::Free => return None,
            Motion::Hold => ([0.0; 3], [0.0; 3]),
            Motion::Push { depth, move_time, hold_time } => {
                let (m, h) = (*move_time, *hold_time);
                if t < m {
                    down(*depth, t / m, 1.0 / m)
                } else if t < m + h {
                    ([0.0, 0.0, -depth], [0.0; 3])
                } else {
                    let (p, v) = down(*depth, 1.0 - (t - m - h) / m, 1.0 / m);
                    (p, [-v[0], -v[1], -v[2]])
                }
            }
            Motion::Stroke { depth, move_time, amplitude, stroke_time } => {
                let (m, s) = (*move_time, *stroke_time);
                if t < m {
                    down(*depth, t / m, 1.0 / m)
                } else if t < m + s {
                    let w = 2.0 * std::f64::consts::PI / s;
                    let u = t - m;
                    ([amplitude * (w * u).sin(), 0.0, -depth], [amplitude * w * (w * u).cos(), 0.0, 0.0])
                } else {
                    let (p, v) = down(*depth, 1.0 - (t - m - s) / m, 1.0 / m);
                    (p, [-v[0], -v[1], -v[2]])
                }
            }
            Motion::Circle { radius, period } => {
                let w = 2.0 * std::f64::consts::PI / period;
                let (e, de) = ease(t / period);
                let (r, dr) = (radius * e, radius * de / period);
                let (s, c) = (w * t).sin_cos();
                ([r * c, r * s, 0.0], [dr * c - r * w * s, dr * s + r * w * c, 0.0])
            }
            Motion::Sine { axis, amplitude, freq } => {
                let w = 2.0 * std::f64::consts::PI * freq;
                let (x, v) = (amplitude * (w * t).sin(), amplitude * w * (w * t).cos());
                (axis.map(|a| a * x), axis.map(|a| a * v))
            }
            Motion::Csv { t: ts, p } => {
                let n = ts.len();
                if t <= ts[0] || n == 1 {
                    (p[0], [0.0; 3])
                } else if t >= ts[n - 1] {
                    (p[n - 1], [0.0; 3])
                } else {
                    let k = ts.partition_point(|&x| x <= t) - 1;
                    let s = (t - ts[k]) / (ts[k + 1] - ts[k]);
                    let dt = ts[k + 1] - ts[k];
                    let pos = std::array::from_fn(|i| p[k][i] + s * (p[k + 1][i] - p[k][i]));
                    let vel = std::array::from_fn(|i| (p[k + 1][i] - p[k][i]) / dt);
                    (pos, vel)
                }
            }
        })
    }
}
