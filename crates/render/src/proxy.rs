//! The god-object (proxy) of Zilles and Salisbury, with Ruspini's constrained minimisation:
//! each tick the proxy moves from where it was toward the device point (the goal) and stops
//! on the first face its path enters (continuous collision: a thin object cannot be passed
//! through at any speed, since the whole path is tested, not the end point). The face joins
//! the active constraints (up to three, so the proxy can rest in an edge or a corner), the
//! goal is projected onto them, and the proxy moves on toward the projection, again stopping
//! at any face in the way. A constraint whose face the proxy has slid off (past a convex
//! edge) is dropped. The force is then k (proxy − device point): always out of the surface.
//!
//! Curved surfaces (the sphere) use the tangent plane at the contact as the constraint, with
//! the proxy put back on the surface after each step, so it slides over the surface and never
//! through the solid (where the slide provably ends at the surface point nearest the goal, it
//! goes there at once).
//!
//! Nothing here allocates: constraints live in a fixed array.

use super::geometry::{Crossing, Faces, LocalBox, Shape, Sphere, EPS_IN};
use nalgebra::Vector3;

/// At most this many faces hold the proxy at once (a corner).
pub const MAX_CONSTRAINTS: usize = 3;
/// Moves per tick: each stops at a face or reaches its target.
pub const MAX_STEPS: usize = 8;

/// A face holding the proxy: the half-space n·p ≥ offset.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Constraint {
    pub face: u32,
    pub normal: Vector3<f64>,
    pub offset: f64,
}

/// The active constraints.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Active {
    c: [Constraint; MAX_CONSTRAINTS],
    ids: [u32; MAX_CONSTRAINTS],
    n: usize,
}

impl Active {
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn constraints(&self) -> &[Constraint] {
        &self.c[..self.n]
    }

    #[inline]
    fn ids(&self) -> &[u32] {
        &self.ids[..self.n]
    }

    /// Add a face; false if the set is full.
    #[inline]
    fn push(&mut self, x: &Crossing) -> bool {
        if self.n == MAX_CONSTRAINTS {
            return false;
        }
        self.c[self.n] = Constraint { face: x.face, normal: x.normal, offset: x.offset };
        self.ids[self.n] = x.face;
        self.n += 1;
        true
    }

    /// Keep the constraints for which `keep` holds; returns how many were dropped.
    #[inline]
    fn retain(&mut self, mut keep: impl FnMut(&Constraint) -> bool) -> usize {
        let mut k = 0;
        for i in 0..self.n {
            if keep(&self.c[i]) {
                self.c[k] = self.c[i];
                self.ids[k] = self.ids[i];
                k += 1;
            }
        }
        let dropped = self.n - k;
        self.n = k;
        dropped
    }

    #[inline]
    fn feasible(&self, q: Vector3<f64>) -> bool {
        self.constraints().iter().all(|c| c.normal.dot(&q) >= c.offset - 1e-12)
    }

    /// The point nearest the goal on the free side of every active face: the small
    /// quadratic programme min |q − goal|² s.t. nᵢ·q ≥ dᵢ, solved by trying the goal, then
    /// each face, each pair (an edge line), the triple (a corner point), and keeping the
    /// candidate whose multipliers are all non-negative and which is feasible (the KKT point,
    /// unique). None if the constraints are degenerate to working precision.
    pub fn target(&self, goal: Vector3<f64>) -> Option<Vector3<f64>> {
        if self.feasible(goal) {
            return Some(goal);
        }
        let c = self.constraints();
        let r: [f64; MAX_CONSTRAINTS] =
            std::array::from_fn(|i| if i < self.n { c[i].offset - c[i].normal.dot(&goal) } else { 0.0 });
        for i in 0..self.n {
            if r[i] > 0.0 {
                let q = goal + c[i].normal * r[i];
                if self.feasible(q) {
                    return Some(q);
                }
            }
        }
        for i in 0..self.n {
            for j in i + 1..self.n {
                let g = c[i].normal.dot(&c[j].normal);
                let det = 1.0 - g * g;
                if det < 1e-10 {
                    continue;
                }
                let li = (r[i] - g * r[j]) / det;
                let lj = (r[j] - g * r[i]) / det;
                if li >= 0.0 && lj >= 0.0 {
                    let q = goal + c[i].normal * li + c[j].normal * lj;
                    if self.feasible(q) {
                        return Some(q);
                    }
                }
            }
        }
        if self.n == 3 {
            let (n0, n1, n2) = (c[0].normal, c[1].normal, c[2].normal);
            let (c12, c20, c01) = (n1.cross(&n2), n2.cross(&n0), n0.cross(&n1));
            let det = n0.dot(&c12);
            if det.abs() > 1e-6 {
                let q = (c12 * c[0].offset + c20 * c[1].offset + c01 * c[2].offset) * (1.0 / det);
                let e = q - goal;
                if e.dot(&c12) / det >= -1e-15 && e.dot(&c20) / det >= -1e-15 && e.dot(&c01) / det >= -1e-15 {
                    return Some(q);
                }
            }
        }
        None
    }
}

/// Where the proxy ended up this tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Walk {
    pub proxy: Vector3<f64>,
    /// Where its path first met a surface this tick (the friction anchor at first contact).
    pub first_hit: Option<Vector3<f64>>,
    /// Whether a surface holds the proxy away from the goal.
    pub contact: bool,
    /// The surface's outward normal at the proxy (the holding face's; zero without contact).
    pub normal: Vector3<f64>,
    /// The holding face (box: 2·axis + (0 for +, 1 for −); mesh: triangle index).
    pub face: u32,
    /// How many faces hold it (up to 3 in a corner; the sphere's tangent plane counts one).
    pub holding: usize,
}

/// The god-object step on a shape bounded by planar faces, from the proxy `start` toward
/// the device point `goal` (both in the faces' frame).
pub fn walk_faces<F: Faces>(faces: &F, start: Vector3<f64>, goal: Vector3<f64>) -> Walk {
    // Free space (the common case): nothing in the way.
    let Some(hit) = faces.first_crossing(start, goal, &[]) else {
        return Walk { proxy: goal, ..Walk::default() };
    };
    let mut p = hit.point;
    let mut act = Active::default();
    act.push(&hit);
    let first = Some(p);
    for _ in 1..MAX_STEPS {
        let Some(target) = act.target(goal) else { break };
        match faces.first_crossing(p, target, act.ids()) {
            Some(x) => {
                p = x.point;
                if !act.push(&x) {
                    break;
                }
            }
            None => {
                p = target;
                // Slid off a face past a convex edge: let go of it and go on toward the goal.
                if act.retain(|c| faces.on_face(c.face, p)) == 0 {
                    break;
                }
            }
        }
    }
    // The faces that hold the proxy: it is on them and the goal is behind them.
    act.retain(|c| c.normal.dot(&goal) < c.offset - EPS_IN && faces.on_face(c.face, p));
    let mut w = Walk { proxy: p, first_hit: first, contact: !act.is_empty(), holding: act.len(), ..Walk::default() };
    // The face most opposed to the penetration names the contact.
    let depth = p - goal;
    let mut best = f64::NEG_INFINITY;
    for c in act.constraints() {
        let s = c.normal.dot(&depth);
        if s > best {
            best = s;
            w.normal = c.normal;
            w.face = c.face;
        }
    }
    w
}

/// The proxy step on a sphere: into it along the path, then over its surface in tangent
/// plane steps toward the goal (each step put back on the surface).
pub fn walk_sphere(s: &Sphere, start: Vector3<f64>, goal: Vector3<f64>) -> Walk {
    let mut w = Walk { proxy: goal, ..Walk::default() };
    if !s.is_outside(start) {
        // Inside (the scene started with the handle in it): free until it leaves.
        return w;
    }
    let mut p = start;
    let mut on = (start - s.center).norm() <= s.radius + 1e-9;
    let mut first = None;
    for _ in 0..MAX_STEPS {
        if on {
            match surface_step(s, p, goal) {
                SurfaceStep::Leave => {
                    p = goal;
                    on = false;
                    break;
                }
                SurfaceStep::Settle(q) => {
                    p = q;
                    break;
                }
                SurfaceStep::Slide(q) => p = q,
            }
        } else {
            match s.entry(p, goal) {
                None => {
                    p = goal;
                    break;
                }
                Some((_, e)) => {
                    p = e;
                    on = true;
                    first.get_or_insert(e);
                }
            }
        }
    }
    w.proxy = p;
    w.first_hit = first;
    if on {
        let n = s.normal_at(p);
        if n.dot(&(goal - p)) < -EPS_IN {
            w.contact = true;
            w.normal = n;
            w.holding = 1;
        }
    }
    w
}

/// One step of a proxy on a sphere's surface toward the goal.
enum SurfaceStep {
    /// The goal is in front of the tangent plane: the straight path to it stays outside the
    /// (convex) sphere.
    Leave,
    /// The proxy comes to rest here.
    Settle(Vector3<f64>),
    /// It moves here and slides on.
    Slide(Vector3<f64>),
}

fn surface_step(s: &Sphere, p: Vector3<f64>, goal: Vector3<f64>) -> SurfaceStep {
    let n = s.normal_at(p);
    let e = n.dot(&(goal - p));
    if e >= 0.0 {
        return SurfaceStep::Leave;
    }
    let g = goal - s.center;
    if g.dot(&g) < s.radius * s.radius && g.dot(&n) > 0.0 {
        // The goal is inside and on the proxy's side of the centre: sliding over the surface
        // (never leaving it, the distance to the goal falling all the way) ends at the surface
        // point nearest the goal.
        return SurfaceStep::Settle(s.closest_point(goal));
    }
    // Otherwise (the goal deep past the centre, or outside behind the tangent plane) slide on
    // in a tangent-plane step.
    let next = s.closest_point(goal - n * e);
    if (next - p).norm() < EPS_IN {
        SurfaceStep::Settle(next)
    } else {
        SurfaceStep::Slide(next)
    }
}

/// The god-object step on any shape, in W.
pub fn walk(shape: &Shape, start: Vector3<f64>, goal: Vector3<f64>) -> Walk {
    match shape {
        Shape::Plane(p) => walk_faces(p, start, goal),
        Shape::Sphere(s) => walk_sphere(s, start, goal),
        Shape::Mesh(m) => walk_faces(m, start, goal),
        Shape::Box(b) => {
            let lb: LocalBox = b.local();
            let mut w = walk_faces(&lb, b.to_local(start), b.to_local(goal));
            w.proxy = b.to_world(w.proxy);
            w.first_hit = w.first_hit.map(|q| b.to_world(q));
            w.normal = b.vec_to_world(w.normal);
            w
        }
    }
}
