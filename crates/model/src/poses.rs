//! The pose of every body at θ (R frame), for drawings, the viewer and the MuJoCo model.
//! Body frames: cranks (u_i, U_a, u_i × U_a) at their pivots; coupler (U_i, U_a, U_n) at the
//! crank tip; leg links (e, n, U_i) at their proximal joints; platform = R at W_r.

use nalgebra::{Matrix3, Vector3};

use crate::configuration::Configuration;
use crate::device::Device;
use crate::frames::triad;
use crate::leg::V2;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Columns: the body's axes in R.
    pub rotation: Matrix3<f64>,
    /// The body frame's origin in R (m).
    pub position: Vector3<f64>,
    /// The body's centre of mass in R (m).
    pub com: Vector3<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegBodies {
    pub crank: Pose,
    pub coupler: Pose,
    pub crank3: Pose,
    pub link4: Pose,
    pub link5: Pose,
}

/// Joint centres of one leg (R frame, m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegPoints {
    /// Actuator shaft: crank i1 pivot at S_i U_i.
    pub pivot: Vector3<f64>,
    pub tip: Vector3<f64>,
    /// Second crank i3 pivot at (S_i − l_i2) U_i and its tip.
    pub crank3_pivot: Vector3<f64>,
    pub crank3_tip: Vector3<f64>,
    pub p3: Vector3<f64>,
    pub p4: Vector3<f64>,
    pub p5: Vector3<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyPoses {
    pub legs: [LegBodies; 3],
    pub points: [LegPoints; 3],
    pub platform: Pose,
}

fn axis(k: usize) -> Vector3<f64> {
    Vector3::from_fn(|r, _| if r == k { 1.0 } else { 0.0 })
}

/// A point of leg i's plane at height `along` on U_i, in R.
fn lift(i: usize, along: f64, v: V2) -> Vector3<f64> {
    let (_, a, n) = triad(i);
    let mut x = Vector3::zeros();
    x[i] = along;
    x[a] = v.x;
    x[n] = v.y;
    x
}

pub fn body_poses_at(dev: &Device, cfg: &Configuration) -> BodyPoses {
    let mut legs = [None; 3];
    let mut points = [None; 3];
    for i in 0..3 {
        let (_, a, n) = triad(i);
        let l = &dev.params.legs[i];
        let (ui, ua, un) = (axis(i), axis(a), axis(n));
        let u = cfg.sin[i] * ui + cfg.cos[i] * un;
        let crank_rot = Matrix3::from_columns(&[u, ua, u.cross(&ua)]);
        let pivot = l.s * ui;
        let pivot3 = (l.s - l.l2) * ui;
        let tip = pivot + l.l1 * u;
        let lp = &cfg.legs[i];
        let w = cfg.wrist[i];
        let link_rot = |e: V2, nn: V2| Matrix3::from_columns(&[lift(i, 0.0, e), lift(i, 0.0, nn), ui]);
        let p3 = lift(i, w, lp.p3);
        let p4 = lift(i, w, lp.p4);
        legs[i] = Some(LegBodies {
            crank: Pose { rotation: crank_rot, position: pivot, com: pivot + l.lm1 * u },
            coupler: Pose { rotation: Matrix3::from_columns(&[ui, ua, un]), position: tip, com: tip },
            crank3: Pose { rotation: crank_rot, position: pivot3, com: pivot3 + l.lm3 * u },
            link4: Pose { rotation: link_rot(lp.e4, lp.n4), position: p3, com: lift(i, w, lp.p3 + lp.r4) },
            link5: Pose { rotation: link_rot(lp.e5, lp.n5), position: p4, com: lift(i, w, lp.p4 + lp.r5) },
        });
        points[i] =
            Some(LegPoints { pivot, tip, crank3_pivot: pivot3, crank3_tip: pivot3 + l.l1 * u, p3, p4, p5: lift(i, w, lp.p5) });
    }
    BodyPoses {
        legs: legs.map(Option::unwrap),
        points: points.map(Option::unwrap),
        platform: Pose { rotation: Matrix3::identity(), position: cfg.wrist, com: cfg.wrist },
    }
}

pub fn body_poses(dev: &Device, theta: &Vector3<f64>) -> BodyPoses {
    body_poses_at(dev, &Configuration::new(dev, theta))
}

/// Leg angles (α_i1, α_i2) of the three legs (rad), MODEL.md §3.
pub fn leg_angles(dev: &Device, theta: &Vector3<f64>) -> [(f64, f64); 3] {
    Configuration::new(dev, theta).legs.map(|lp| lp.angles())
}
