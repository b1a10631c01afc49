//! Force fields: forces from the handle's position and velocity alone, without a proxy.
//! World frame W relative to the workspace centre; N/m, N·s/m; the force is on the hand.
//!
//! The magnet and the line snap pull toward their point or line within `radius` with a tent
//! profile (CHAI3D's magnet): the pull grows as k·d up to d = radius/2, then falls to zero at
//! d = radius, so the force is continuous everywhere (no kick on entering the zone). The
//! virtual fixtures are springs that act only across their line or plane, leaving the hand
//! free along it.

use super::vec3::{axpy, dot, norm, perp, scale, sub, V3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ForceField {
    /// F = −b v everywhere.
    Viscosity { damping: f64 },
    /// Pull toward `point` within `radius` (tent profile), with damping inside.
    Magnet { point: V3, radius: f64, stiffness: f64, damping: f64 },
    /// Pull toward the line through `point` along unit `direction` within `radius` (tent
    /// profile, across the line only), with damping across it inside.
    SnapLine { point: V3, direction: V3, radius: f64, stiffness: f64, damping: f64 },
    /// F = −k (x − anchor) − b v.
    Spring { anchor: V3, stiffness: f64, damping: f64 },
    /// Guide along the line through `point` along unit `direction`: a spring and damper
    /// across the line, free along it.
    FixtureLine { point: V3, direction: V3, stiffness: f64, damping: f64 },
    /// Guide in the plane through `point` with unit `normal`: a spring and damper along the
    /// normal, free in the plane.
    FixturePlane { point: V3, normal: V3, stiffness: f64, damping: f64 },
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
            | ForceField::FixturePlane { stiffness, damping, .. } => (stiffness, damping),
        }
    }

    /// The force on the hand at x moving at v.
    #[inline]
    pub fn force(&self, x: V3, v: V3) -> V3 {
        match *self {
            ForceField::Viscosity { damping } => scale(v, -damping),
            ForceField::Magnet { point, radius, stiffness, damping } => {
                let d = sub(point, x);
                let r = norm(d);
                if r >= radius {
                    return [0.0; 3];
                }
                let pull = if r > 0.0 { scale(d, tent(stiffness, r, radius) / r) } else { [0.0; 3] };
                axpy(pull, -damping, v)
            }
            ForceField::SnapLine { point, direction, radius, stiffness, damping } => {
                let d = perp(sub(point, x), direction);
                let r = norm(d);
                if r >= radius {
                    return [0.0; 3];
                }
                let pull = if r > 0.0 { scale(d, tent(stiffness, r, radius) / r) } else { [0.0; 3] };
                axpy(pull, -damping, perp(v, direction))
            }
            ForceField::Spring { anchor, stiffness, damping } => axpy(scale(sub(anchor, x), stiffness), -damping, v),
            ForceField::FixtureLine { point, direction, stiffness, damping } => {
                axpy(scale(perp(sub(point, x), direction), stiffness), -damping, perp(v, direction))
            }
            ForceField::FixturePlane { point, normal, stiffness, damping } => {
                let e = dot(sub(point, x), normal);
                scale(normal, stiffness * e - damping * dot(v, normal))
            }
        }
    }
}
