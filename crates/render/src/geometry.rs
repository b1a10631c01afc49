//! The shapes a scene is built from, in the world frame W relative to the workspace centre
//! (m): a plane, a sphere, a box (axis-aligned in W, optionally turned about z) and a
//! triangle mesh. For the proxy they answer two questions: where a segment first enters the
//! shape through one of its faces (continuous collision, so no speed tunnels through), and
//! whether a point still lies on a given face. For tests and tools they also give closest
//! points and signed distances.
//!
//! Surfaces are one-sided: a face only stops motion from its outer side (along its normal)
//! to its inner side. A point inside a shape moves out freely; this is what lets a scene be
//! swapped in while the handle is inside an object without a jolt.

use nalgebra::Vector3;

/// a / |a| (a scaled by the reciprocal of its length), or None for a vector too short to have
/// a direction.
#[inline]
pub fn unit(a: Vector3<f64>) -> Option<Vector3<f64>> {
    let n = a.norm();
    if n > 1e-300 && n.is_finite() {
        Some(a * (1.0 / n))
    } else {
        None
    }
}

/// The component of a perpendicular to the unit vector n.
#[inline]
pub fn perp(a: Vector3<f64>, n: Vector3<f64>) -> Vector3<f64> {
    a - n * a.dot(&n)
}

/// a + t (b − a): exact at t = 0 (nalgebra's `lerp`, a (1 − t) + b t, rounds otherwise).
#[inline]
pub fn lerp(a: Vector3<f64>, b: Vector3<f64>, t: f64) -> Vector3<f64> {
    a + (b - a) * t
}

/// Two unit vectors (e_u, e_v) completing the unit normal n to a right-handed frame
/// (e_u, e_v, n). For n = +z(W) they are x(W) and y(W); the choice is fixed per normal, so a
/// texture laid on a plane keeps its orientation.
pub fn tangent_frame(n: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if n.y.abs() < 0.9 { Vector3::y() } else { Vector3::z() };
    let eu = unit(helper.cross(&n)).unwrap_or(Vector3::x());
    let ev = n.cross(&eu);
    (eu, ev)
}

/// A proxy this close behind a face (m) still counts as on it: the tolerance that keeps
/// rounding from letting a proxy resting on a surface slip through it.
pub const EPS_ON: f64 = 1e-9;
/// A segment must end this far behind a face (m) to cross it: motion along a face (and a
/// coplanar neighbour face) is not a crossing. It bounds how far a proxy can sit inside.
pub const EPS_IN: f64 = 1e-10;
/// Faces are widened by this much at their edges (m), so that a segment through a shared
/// edge or vertex of a mesh always hits one of the faces meeting there.
pub const EPS_EDGE: f64 = 1e-9;

/// A segment's first entry through a face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Parameter along the segment, 0..1.
    pub t: f64,
    pub point: Vector3<f64>,
    pub face: u32,
    /// The face's outward unit normal and plane offset (n·p = offset on the face).
    pub normal: Vector3<f64>,
    pub offset: f64,
}

/// A shape bounded by planar faces, as the god-object sees it.
pub trait Faces {
    /// The first face the segment a → b enters (from its outer side), skipping `exclude`.
    fn first_crossing(&self, a: Vector3<f64>, b: Vector3<f64>, exclude: &[u32]) -> Option<Crossing>;
    /// Whether p lies within face `face`'s outline (p is taken to be on its plane).
    fn on_face(&self, face: u32, p: Vector3<f64>) -> bool;
}

/// Where the segment a → b crosses the plane n·p = d from the outer side, if it does.
#[inline]
pub fn plane_crossing(n: Vector3<f64>, d: f64, a: Vector3<f64>, b: Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
    let sa = n.dot(&a) - d;
    let sb = n.dot(&b) - d;
    if sa >= -EPS_ON && sb < -EPS_IN && sb < sa {
        let t = if sa > 0.0 { sa / (sa - sb) } else { 0.0 };
        Some((t, lerp(a, b, t)))
    } else {
        None
    }
}

// ---------------------------------------------------------------------------------------
// Plane

/// An infinite plane through `point` with outward unit `normal`: the half-space behind it
/// is solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
    /// n·point.
    pub offset: f64,
}

impl Plane {
    /// `normal` need not be unit; None if it is zero or not finite.
    pub fn new(point: Vector3<f64>, normal: Vector3<f64>) -> Option<Plane> {
        let n = unit(normal)?;
        Some(Plane { point, normal: n, offset: n.dot(&point) })
    }

    pub fn signed_distance(&self, p: Vector3<f64>) -> f64 {
        self.normal.dot(&p) - self.offset
    }

    pub fn closest_point(&self, p: Vector3<f64>) -> Vector3<f64> {
        p - self.normal * self.signed_distance(p)
    }
}

impl Faces for Plane {
    #[inline]
    fn first_crossing(&self, a: Vector3<f64>, b: Vector3<f64>, exclude: &[u32]) -> Option<Crossing> {
        if exclude.contains(&0) {
            return None;
        }
        plane_crossing(self.normal, self.offset, a, b).map(|(t, point)| Crossing {
            t,
            point,
            face: 0,
            normal: self.normal,
            offset: self.offset,
        })
    }

    #[inline]
    fn on_face(&self, _face: u32, _p: Vector3<f64>) -> bool {
        true
    }
}

// ---------------------------------------------------------------------------------------
// Sphere

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vector3<f64>,
    pub radius: f64,
}

impl Sphere {
    pub fn signed_distance(&self, p: Vector3<f64>) -> f64 {
        (p - self.center).norm() - self.radius
    }

    /// The surface point nearest p (any point of the surface for p at the centre).
    pub fn closest_point(&self, p: Vector3<f64>) -> Vector3<f64> {
        let d = unit(p - self.center).unwrap_or(Vector3::z());
        self.center + d * self.radius
    }

    /// The outward unit normal at a surface point.
    #[inline]
    pub fn normal_at(&self, p: Vector3<f64>) -> Vector3<f64> {
        unit(p - self.center).unwrap_or(Vector3::z())
    }

    /// Whether p is on the surface or outside (within the `EPS_ON` tolerance).
    #[inline]
    pub fn is_outside(&self, p: Vector3<f64>) -> bool {
        let m = p - self.center;
        let r = self.radius - EPS_ON;
        m.dot(&m) >= r * r
    }

    /// Where the segment a → b (a on or outside the sphere) first enters it, going deeper
    /// than `EPS_IN` inside; the point is put exactly on the surface.
    pub fn entry(&self, a: Vector3<f64>, b: Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
        if !self.is_outside(a) {
            return None;
        }
        let d = b - a;
        let m = a - self.center;
        let aa = d.dot(&d);
        let bb = m.dot(&d);
        if aa <= 0.0 || bb >= 0.0 {
            return None;
        }
        let deepest = m + d * (-bb / aa).min(1.0);
        let ri = self.radius - EPS_IN;
        if deepest.dot(&deepest) >= ri * ri {
            return None;
        }
        let cc = m.dot(&m) - self.radius * self.radius;
        let t = if cc <= 0.0 {
            0.0
        } else {
            let disc = (bb * bb - aa * cc).max(0.0);
            ((-bb - disc.sqrt()) / aa).clamp(0.0, 1.0)
        };
        Some((t, self.closest_point(a + d * t)))
    }
}

// ---------------------------------------------------------------------------------------
// Box

/// A box with edges along x, y, z of W turned by `angle` about z(W) through its centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    pub center: Vector3<f64>,
    /// Half the edge lengths along the box's own axes (m).
    pub half: Vector3<f64>,
    /// Turn about z(W) (rad), and its cosine and sine.
    pub angle: f64,
    pub cos: f64,
    pub sin: f64,
}

impl Cuboid {
    pub fn new(center: Vector3<f64>, size: Vector3<f64>, angle: f64) -> Cuboid {
        let (sin, cos) = angle.sin_cos();
        Cuboid { center, half: size * 0.5, angle, cos, sin }
    }

    /// A vector of W in the box's frame.
    #[inline]
    pub fn vec_to_local(&self, v: Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.cos * v.x + self.sin * v.y, -self.sin * v.x + self.cos * v.y, v.z)
    }

    /// A vector of the box's frame in W.
    #[inline]
    pub fn vec_to_world(&self, v: Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.cos * v.x - self.sin * v.y, self.sin * v.x + self.cos * v.y, v.z)
    }

    #[inline]
    pub fn to_local(&self, p: Vector3<f64>) -> Vector3<f64> {
        self.vec_to_local(p - self.center)
    }

    #[inline]
    pub fn to_world(&self, q: Vector3<f64>) -> Vector3<f64> {
        self.center + self.vec_to_world(q)
    }

    /// The faces in the box's own frame (face 2a: +axis a, face 2a+1: −axis a).
    #[inline]
    pub fn local(&self) -> LocalBox {
        LocalBox { half: self.half }
    }

    pub fn signed_distance(&self, p: Vector3<f64>) -> f64 {
        let q = self.to_local(p);
        let d = q.abs() - self.half;
        let outside = d.map(|x| x.max(0.0)).norm();
        let inside = d[0].max(d[1]).max(d[2]).min(0.0);
        outside + inside
    }

    pub fn closest_point(&self, p: Vector3<f64>) -> Vector3<f64> {
        let q = self.to_local(p);
        let h = self.half;
        let inside = (0..3).all(|i| q[i].abs() <= h[i]);
        let mut c = Vector3::from_fn(|i, _| q[i].clamp(-h[i], h[i]));
        if inside {
            // Onto the nearest face.
            let mut best = 0;
            for i in 1..3 {
                if h[i] - q[i].abs() < h[best] - q[best].abs() {
                    best = i;
                }
            }
            c[best] = if q[best] >= 0.0 { h[best] } else { -h[best] };
        }
        self.to_world(c)
    }
}

/// A box centred at the origin of its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalBox {
    pub half: Vector3<f64>,
}

impl LocalBox {
    #[inline]
    pub fn normal(f: u32) -> Vector3<f64> {
        let mut n = Vector3::zeros();
        n[(f / 2) as usize] = if f.is_multiple_of(2) { 1.0 } else { -1.0 };
        n
    }
}

impl Faces for LocalBox {
    #[inline]
    fn first_crossing(&self, a: Vector3<f64>, b: Vector3<f64>, exclude: &[u32]) -> Option<Crossing> {
        let mut best: Option<Crossing> = None;
        for f in 0..6u32 {
            if exclude.contains(&f) {
                continue;
            }
            let axis = (f / 2) as usize;
            let sign = if f.is_multiple_of(2) { 1.0 } else { -1.0 };
            let h = self.half[axis];
            let sa = sign * a[axis] - h;
            let sb = sign * b[axis] - h;
            if !(sa >= -EPS_ON && sb < -EPS_IN && sb < sa) {
                continue;
            }
            let t = if sa > 0.0 { sa / (sa - sb) } else { 0.0 };
            if best.is_some_and(|c| c.t <= t) {
                continue;
            }
            let mut c = lerp(a, b, t);
            if sa > 0.0 {
                c[axis] = sign * h;
            }
            if self.on_face(f, c) {
                best = Some(Crossing { t, point: c, face: f, normal: LocalBox::normal(f), offset: h });
            }
        }
        best
    }

    #[inline]
    fn on_face(&self, face: u32, p: Vector3<f64>) -> bool {
        let axis = (face / 2) as usize;
        (0..3).all(|j| j == axis || p[j].abs() <= self.half[j] + EPS_EDGE)
    }
}

// ---------------------------------------------------------------------------------------
// Mesh

/// One triangle of a mesh with what the crossing test needs, precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// Vertex indices, counter-clockwise seen from outside.
    pub v: [u32; 3],
    pub normal: Vector3<f64>,
    pub offset: f64,
    /// In-plane unit normals of the edges (v0→v1, v1→v2, v2→v0), pointing inside, and
    /// their offsets: p is inside when edge_n[k]·p ≥ edge_d[k].
    edge_n: [Vector3<f64>; 3],
    edge_d: [f64; 3],
    pub area: f64,
}

impl Triangle {
    /// None for a degenerate triangle (zero area).
    pub fn new(v: [u32; 3], p: [Vector3<f64>; 3]) -> Option<Triangle> {
        let c = (p[1] - p[0]).cross(&(p[2] - p[0]));
        let area = 0.5 * c.norm();
        let longest = (0..3).map(|k| (p[(k + 1) % 3] - p[k]).norm()).fold(0.0, f64::max);
        // Zero area, or so thin that its normal is not defined to working precision.
        if area.is_nan() || area <= 1e-12 * longest * longest {
            return None;
        }
        let n = c * (0.5 / area);
        let mut edge_n = [Vector3::zeros(); 3];
        let mut edge_d = [0.0; 3];
        for k in 0..3 {
            let e = p[(k + 1) % 3] - p[k];
            edge_n[k] = unit(n.cross(&e))?;
            edge_d[k] = edge_n[k].dot(&p[k]);
        }
        Some(Triangle { v, normal: n, offset: n.dot(&p[0]), edge_n, edge_d, area })
    }

    #[inline]
    pub fn contains(&self, p: Vector3<f64>) -> bool {
        (0..3).all(|k| self.edge_n[k].dot(&p) >= self.edge_d[k] - EPS_EDGE)
    }
}

/// A triangle mesh: a closed one bounds a solid, an open one is a one-sided shell. Each
/// triangle is solid behind its normal (counter-clockwise vertices seen from outside).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Vector3<f64>>,
    pub triangles: Vec<Triangle>,
    /// A sphere holding every vertex: segments that miss it skip the triangle tests.
    pub bound_center: Vector3<f64>,
    pub bound_radius: f64,
    /// The triangles' hierarchy of boxes: the segment query visits O(log n) of them.
    bvh: super::bvh::Bvh,
    /// The most triangles a query visited over sampled segments at load (the tick's budget).
    pub worst_visits: usize,
}

/// Why a mesh cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    /// No triangle at all: nothing to touch, and no surface to bound.
    Empty,
    IndexOutOfRange {
        triangle: usize,
        index: u32,
    },
    Degenerate {
        triangle: usize,
        area: f64,
    },
}

impl Mesh {
    pub fn new(vertices: Vec<Vector3<f64>>, triangles: &[[u32; 3]]) -> Result<Mesh, MeshError> {
        if triangles.is_empty() {
            return Err(MeshError::Empty);
        }
        let mut tris = Vec::with_capacity(triangles.len());
        for (k, t) in triangles.iter().enumerate() {
            if let Some(&bad) = t.iter().find(|&&i| i as usize >= vertices.len()) {
                return Err(MeshError::IndexOutOfRange { triangle: k, index: bad });
            }
            let p = t.map(|i| vertices[i as usize]);
            let area = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
            tris.push(Triangle::new(*t, p).ok_or(MeshError::Degenerate { triangle: k, area })?);
        }
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for t in &tris {
            for &i in &t.v {
                let p = vertices[i as usize];
                for a in 0..3 {
                    lo[a] = lo[a].min(p[a]);
                    hi[a] = hi[a].max(p[a]);
                }
            }
        }
        let c = if tris.is_empty() { Vector3::zeros() } else { lerp(lo, hi, 0.5) };
        let r = tris.iter().flat_map(|t| t.v.iter()).map(|&i| (vertices[i as usize] - c).norm()).fold(0.0, f64::max);
        let corners: Vec<[Vector3<f64>; 3]> = tris.iter().map(|t| t.v.map(|i| vertices[i as usize])).collect();
        let bvh = super::bvh::Bvh::new(&corners);
        let worst_visits = bvh.worst_visits(&corners, 512);
        Ok(Mesh {
            vertices,
            triangles: tris,
            bound_center: c,
            bound_radius: r * (1.0 + 1e-9) + 2.0 * EPS_EDGE,
            bvh,
            worst_visits,
        })
    }

    /// Whether every edge is shared by exactly two triangles running it in opposite
    /// directions (a closed, consistently wound surface).
    pub fn is_closed(&self) -> bool {
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(3 * self.triangles.len());
        for t in &self.triangles {
            for k in 0..3 {
                edges.push((t.v[k], t.v[(k + 1) % 3]));
            }
        }
        edges.sort_unstable();
        if edges.windows(2).any(|w| w[0] == w[1]) {
            return false;
        }
        edges.iter().all(|&(a, b)| edges.binary_search(&(b, a)).is_ok())
    }

    /// Generalised winding number of the surface about p (1 inside a closed outward-wound
    /// mesh, 0 outside).
    pub fn winding_number(&self, p: Vector3<f64>) -> f64 {
        let mut total = 0.0;
        for t in &self.triangles {
            let [a, b, c] = t.v.map(|i| self.vertices[i as usize] - p);
            let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
            let num = a.dot(&b.cross(&c));
            let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
            total += 2.0 * num.atan2(den);
        }
        total / (4.0 * std::f64::consts::PI)
    }

    /// The nearest point of the surface, and the triangle it lies on.
    pub fn closest_point(&self, p: Vector3<f64>) -> Option<(Vector3<f64>, usize)> {
        let mut best: Option<(Vector3<f64>, usize, f64)> = None;
        for (k, t) in self.triangles.iter().enumerate() {
            let q = closest_on_triangle(p, t.v.map(|i| self.vertices[i as usize]));
            let d = (p - q).norm();
            if best.is_none_or(|b| d < b.2) {
                best = Some((q, k, d));
            }
        }
        best.map(|(q, k, _)| (q, k))
    }

    /// Distance to the surface, negative inside (inside: winding number above 1/2).
    pub fn signed_distance(&self, p: Vector3<f64>) -> f64 {
        let d = self.closest_point(p).map(|(q, _)| (p - q).norm()).unwrap_or(f64::INFINITY);
        if self.winding_number(p) > 0.5 {
            -d
        } else {
            d
        }
    }

    /// Whether the segment a → b comes within the bounding sphere.
    #[inline]
    fn near(&self, a: Vector3<f64>, b: Vector3<f64>) -> bool {
        let d = b - a;
        let m = self.bound_center - a;
        let dd = d.dot(&d);
        let t = if dd > 0.0 { (m.dot(&d) / dd).clamp(0.0, 1.0) } else { 0.0 };
        let e = m - d * t;
        e.dot(&e) <= self.bound_radius * self.bound_radius
    }
}

impl Mesh {
    /// The crossing of triangle k by a → b, if it is nearer than `best` (on a tie in t, the
    /// lower index wins, as in a scan in index order).
    #[inline]
    fn crossing(&self, k: u32, a: Vector3<f64>, b: Vector3<f64>, exclude: &[u32], best: Option<Crossing>) -> Option<Crossing> {
        let tri = &self.triangles[k as usize];
        let (t, c) = plane_crossing(tri.normal, tri.offset, a, b)?;
        if best.is_some_and(|x| x.t < t || (x.t == t && x.face < k)) || exclude.contains(&k) || !tri.contains(c) {
            return None;
        }
        Some(Crossing { t, point: c, face: k, normal: tri.normal, offset: tri.offset })
    }

    /// `first_crossing` by testing every triangle in turn: what the hierarchy's answer equals
    /// (for the tests and the benchmark).
    pub fn first_crossing_scan(&self, a: Vector3<f64>, b: Vector3<f64>, exclude: &[u32]) -> Option<Crossing> {
        let mut best = None;
        for k in 0..self.triangles.len() as u32 {
            best = self.crossing(k, a, b, exclude, best).or(best);
        }
        best
    }
}

impl Faces for Mesh {
    fn first_crossing(&self, a: Vector3<f64>, b: Vector3<f64>, exclude: &[u32]) -> Option<Crossing> {
        if !self.near(a, b) {
            return None;
        }
        let best = std::cell::Cell::new(None::<Crossing>);
        self.bvh.visit(
            a,
            b,
            || best.get().map_or(f64::INFINITY, |x| x.t),
            |k| {
                if let Some(c) = self.crossing(k, a, b, exclude, best.get()) {
                    best.set(Some(c));
                }
            },
        );
        best.get()
    }

    #[inline]
    fn on_face(&self, face: u32, p: Vector3<f64>) -> bool {
        self.triangles[face as usize].contains(p)
    }
}

/// The point of triangle (a, b, c) nearest p (Ericson, Real-Time Collision Detection, 5.1.5).
pub fn closest_on_triangle(p: Vector3<f64>, [a, b, c]: [Vector3<f64>; 3]) -> Vector3<f64> {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    a + (ab * v + ac * w)
}

// ---------------------------------------------------------------------------------------

/// One object's geometry.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Plane(Plane),
    Box(Cuboid),
    Sphere(Sphere),
    Mesh(Mesh),
}

impl Shape {
    /// The `type` of the scene file.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Plane(_) => "plane",
            Shape::Box(_) => "box",
            Shape::Sphere(_) => "sphere",
            Shape::Mesh(_) => "mesh",
        }
    }

    /// Distance from the surface, negative inside (for a mesh: inside a closed surface).
    pub fn signed_distance(&self, p: Vector3<f64>) -> f64 {
        match self {
            Shape::Plane(s) => s.signed_distance(p),
            Shape::Box(s) => s.signed_distance(p),
            Shape::Sphere(s) => s.signed_distance(p),
            Shape::Mesh(s) => s.signed_distance(p),
        }
    }

    /// The nearest surface point.
    pub fn closest_point(&self, p: Vector3<f64>) -> Vector3<f64> {
        match self {
            Shape::Plane(s) => s.closest_point(p),
            Shape::Box(s) => s.closest_point(p),
            Shape::Sphere(s) => s.closest_point(p),
            Shape::Mesh(s) => s.closest_point(p).map(|(q, _)| q).unwrap_or(p),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Spread values of every sign and many magnitudes, the same every run.
    fn samples(n: usize) -> Vec<Vector3<f64>> {
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((s % 7) as i32 - 3)
        };
        (0..n).map(|_| Vector3::new(next(), next(), next())).collect()
    }

    /// The rendering's results are compared bit for bit with recorded sessions: nalgebra's
    /// products on 3-vectors must keep the left-to-right sums and products they were recorded
    /// with (a + b + c for a dot product, y z' − z y' ... for a cross product).
    #[test]
    fn nalgebra_s_vector_products_round_as_written_out() {
        let v = samples(2001);
        for w in v.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert_eq!(a.dot(&b).to_bits(), (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).to_bits(), "{a:?}·{b:?}");
            let c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
            assert_eq!(a.cross(&b).map(f64::to_bits), Vector3::from(c).map(f64::to_bits), "{a:?}×{b:?}");
            assert_eq!(a.norm().to_bits(), (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt().to_bits(), "|{a:?}|");
            let u = unit(a).unwrap();
            let n = a.norm();
            assert_eq!(u.map(f64::to_bits), Vector3::new(a[0] * (1.0 / n), a[1] * (1.0 / n), a[2] * (1.0 / n)).map(f64::to_bits));
        }
    }
}
