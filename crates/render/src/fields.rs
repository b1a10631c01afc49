//! Force fields: forces from the handle's position and velocity alone, without a proxy.
//! World frame W relative to the workspace centre; N/m, N·s/m; the force is on the hand.
//!
//! The magnet and the line snap pull toward their point or line within `radius` with a tent
//! profile (CHAI3D's magnet): the pull grows as k·d up to d = radius/2, then falls to zero at
//! d = radius, so the force is continuous everywhere (no kick on entering the zone). The
//! virtual fixtures are springs that act only across their line, plane or curve, leaving the
//! hand free along it.
//!
//! A fixture with a release force R lets go when pulled off it: its spring pulls k·d up to
//! d_r = R/k, then falls linearly to zero at 2·d_r (no force step), where the fixture is
//! released and gives no force (nor damping) until the hand comes back within the capture
//! distance d_r/2 = R/(2k), where it takes hold again with a pull of R/2 toward it. Over a
//! release and a capture the hand does R²/k of work against the spring and gets R²/(8k)
//! back: the cycle is passive.

use super::curve::Curve;
use super::geometry::perp;

use nalgebra::Vector3;

#[derive(Clone, Debug, PartialEq)]
pub enum ForceField {
    /// F = −b v everywhere.
    Viscosity { damping: f64 },
    /// Pull toward `point` within `radius` (tent profile), with damping inside.
    Magnet { point: Vector3<f64>, radius: f64, stiffness: f64, damping: f64 },
    /// Pull toward the line through `point` along unit `direction` within `radius` (tent
    /// profile, across the line only), with damping across it inside.
    SnapLine { point: Vector3<f64>, direction: Vector3<f64>, radius: f64, stiffness: f64, damping: f64 },
    /// F = −k (x − anchor) − b v.
    Spring { anchor: Vector3<f64>, stiffness: f64, damping: f64 },
    /// Guide along the line through `point` along unit `direction`: a spring and damper
    /// across the line, free along it; let go past `release` (N), if any.
    FixtureLine { point: Vector3<f64>, direction: Vector3<f64>, stiffness: f64, damping: f64, release: Option<f64> },
    /// Guide in the plane through `point` with unit `normal`: a spring and damper along the
    /// normal, free in the plane; let go past `release` (N), if any.
    FixturePlane { point: Vector3<f64>, normal: Vector3<f64>, stiffness: f64, damping: f64, release: Option<f64> },
    /// Guide along `curve`: a spring toward its nearest point and a damper across its local
    /// tangent, free along it; let go past `release` (N), if any. Past an end, the spring
    /// pulls toward the end point.
    FixtureCurve { curve: Curve, stiffness: f64, damping: f64, release: Option<f64> },
}

/// A fixture's hold: whether it is released (a releasing fixture's state, `SceneState`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Hold {
    pub(crate) released: bool,
}

impl Hold {
    pub fn released(&self) -> bool {
        self.released
    }
}

/// The share of the spring k·e (e from the hand to the fixture, |e| = d, m) that a fixture
/// with release force R applies, updating its hold; 1 without a release.
#[inline]
fn held(hold: &mut Hold, d: f64, k: f64, release: Option<f64>) -> f64 {
    let Some(r) = release else { return 1.0 };
    let dr = r / k;
    if hold.released {
        if d > 0.5 * dr {
            return 0.0;
        }
        hold.released = false;
    }
    if d <= dr {
        1.0
    } else if d < 2.0 * dr {
        (2.0 * dr - d) / d
    } else {
        hold.released = true;
        0.0
    }
}

/// The tent profile's pull (N) at distance d for stiffness k within radius r.
#[inline]
pub fn tent(k: f64, d: f64, r: f64) -> f64 {
    if d >= r {
        0.0
    } else if d <= 0.5 * r {
        k * d
    } else {
        k * (r - d)
    }
}

impl ForceField {
    /// The `type` of the scene file.
    pub fn kind(&self) -> &'static str {
        match self {
            ForceField::Viscosity { .. } => "viscosity",
            ForceField::Magnet { .. } => "magnet",
            ForceField::SnapLine { .. } => "snap_line",
            ForceField::Spring { .. } => "spring",
            ForceField::FixtureLine { .. } => "fixture_line",
            ForceField::FixturePlane { .. } => "fixture_plane",
            ForceField::FixtureCurve { .. } => "fixture_curve",
        }
    }

    /// A fixture's release force (N), if it has one.
    pub fn release(&self) -> Option<f64> {
        match *self {
            ForceField::FixtureLine { release, .. }
            | ForceField::FixturePlane { release, .. }
            | ForceField::FixtureCurve { release, .. } => release,
            _ => None,
        }
    }

    /// Whether the field acts everywhere (rather than within a radius).
    pub fn is_global(&self) -> bool {
        !matches!(self, ForceField::Magnet { .. } | ForceField::SnapLine { .. })
    }

    /// Its stiffness and damping, for the passivity check (N/m, N·s/m).
    pub fn stiffness_damping(&self) -> (f64, f64) {
        match *self {
            ForceField::Viscosity { damping } => (0.0, damping),
            ForceField::Magnet { stiffness, damping, .. }
            | ForceField::SnapLine { stiffness, damping, .. }
            | ForceField::Spring { stiffness, damping, .. }
            | ForceField::FixtureLine { stiffness, damping, .. }
            | ForceField::FixturePlane { stiffness, damping, .. }
            | ForceField::FixtureCurve { stiffness, damping, .. } => (stiffness, damping),
        }
    }

    /// The force on the hand at x moving at v, a releasing fixture as held this tick (its
    /// state, kept from tick to tick, is `force_held`'s).
    #[inline]
    pub fn force(&self, x: Vector3<f64>, v: Vector3<f64>) -> Vector3<f64> {
        self.force_held(x, v, &mut Hold::default())
    }

    /// The force on the hand at x moving at v, with a releasing fixture's hold, which it
    /// updates (other fields ignore it).
    #[inline]
    pub fn force_held(&self, x: Vector3<f64>, v: Vector3<f64>, hold: &mut Hold) -> Vector3<f64> {
        match *self {
            ForceField::Viscosity { damping } => v * -damping,
            ForceField::Magnet { point, radius, stiffness, damping } => {
                let d = point - x;
                let r = d.norm();
                if r >= radius {
                    return Vector3::zeros();
                }
                let pull = if r > 0.0 { d * (tent(stiffness, r, radius) / r) } else { Vector3::zeros() };
                pull - v * damping
            }
            ForceField::SnapLine { point, direction, radius, stiffness, damping } => {
                let d = perp(point - x, direction);
                let r = d.norm();
                if r >= radius {
                    return Vector3::zeros();
                }
                let pull = if r > 0.0 { d * (tent(stiffness, r, radius) / r) } else { Vector3::zeros() };
                pull - perp(v, direction) * damping
            }
            ForceField::Spring { anchor, stiffness, damping } => (anchor - x) * stiffness - v * damping,
            ForceField::FixtureLine { point, direction, stiffness, damping, release } => {
                fixture(perp(point - x, direction), perp(v, direction), stiffness, damping, release, hold)
            }
            ForceField::FixturePlane { point, normal, stiffness, damping, release } => {
                let e = normal * (point - x).dot(&normal);
                fixture(e, normal * v.dot(&normal), stiffness, damping, release, hold)
            }
            ForceField::FixtureCurve { ref curve, stiffness, damping, release } => {
                let n = curve.nearest(x);
                fixture(n.point - x, perp(v, n.tangent), stiffness, damping, release, hold)
            }
        }
    }
}

/// A fixture's force: spring k·e toward it (e, m), damper on the velocity across it (m/s),
/// both off while released.
#[inline]
fn fixture(e: Vector3<f64>, v_across: Vector3<f64>, k: f64, b: f64, release: Option<f64>, hold: &mut Hold) -> Vector3<f64> {
    let share = held(hold, e.norm(), k, release);
    if hold.released {
        return Vector3::zeros();
    }
    e * (k * share) - v_across * b
}
