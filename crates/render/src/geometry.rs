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

use super::vec3::{self, add, cross, dot, lerp, norm, scale, sub, unit, V3};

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
    pub point: V3,
    pub face: u32,
    /// The face's outward unit normal and plane offset (n·p = offset on the face).
    pub normal: V3,
    pub offset: f64,
}

/// A shape bounded by planar faces, as the god-object sees it.
pub trait Faces {
    /// The first face the segment a → b enters (from its outer side), skipping `exclude`.
    fn first_crossing(&self, a: V3, b: V3, exclude: &[u32]) -> Option<Crossing>;
    /// Whether p lies within face `face`'s outline (p is taken to be on its plane).
    fn on_face(&self, face: u32, p: V3) -> bool;
}

/// Where the segment a → b crosses the plane n·p = d from the outer side, if it does.
#[inline]
pub fn plane_crossing(n: V3, d: f64, a: V3, b: V3) -> Option<(f64, V3)> {
    let sa = dot(n, a) - d;
    let sb = dot(n, b) - d;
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
    pub point: V3,
    pub normal: V3,
    /// n·point.
    pub offset: f64,
}

impl Plane {
    /// `normal` need not be unit; None if it is zero or not finite.
    pub fn new(point: V3, normal: V3) -> Option<Plane> {
        let n = unit(normal)?;
        Some(Plane { point, normal: n, offset: dot(n, point) })
    }

    pub fn signed_distance(&self, p: V3) -> f64 {
        dot(self.normal, p) - self.offset
    }

    pub fn closest_point(&self, p: V3) -> V3 {
        vec3::axpy(p, -self.signed_distance(p), self.normal)
    }
}

impl Faces for Plane {
    #[inline]
    fn first_crossing(&self, a: V3, b: V3, exclude: &[u32]) -> Option<Crossing> {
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
    fn on_face(&self, _face: u32, _p: V3) -> bool {
        true
    }
}

// ---------------------------------------------------------------------------------------
// Sphere

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: V3,
    pub radius: f64,
}

impl Sphere {
    pub fn signed_distance(&self, p: V3) -> f64 {
        norm(sub(p, self.center)) - self.radius
    }

    /// The surface point nearest p (any point of the surface for p at the centre).
    pub fn closest_point(&self, p: V3) -> V3 {
        let d = unit(sub(p, self.center)).unwrap_or([0.0, 0.0, 1.0]);
        vec3::axpy(self.center, self.radius, d)
    }

    /// The outward unit normal at a surface point.
    #[inline]
    pub fn normal_at(&self, p: V3) -> V3 {
        unit(sub(p, self.center)).unwrap_or([0.0, 0.0, 1.0])
    }

    /// Whether p is on the surface or outside (within the `EPS_ON` tolerance).
    #[inline]
    pub fn is_outside(&self, p: V3) -> bool {
        let m = sub(p, self.center);
        let r = self.radius - EPS_ON;
        dot(m, m) >= r * r
    }

    /// Where the segment a → b (a on or outside the sphere) first enters it, going deeper
    /// than `EPS_IN` inside; the point is put exactly on the surface.
    pub fn entry(&self, a: V3, b: V3) -> Option<(f64, V3)> {
        if !self.is_outside(a) {
            return None;
        }
        let d = sub(b, a);
        let m = sub(a, self.center);
        let aa = dot(d, d);
        let bb = dot(m, d);
        if aa <= 0.0 || bb >= 0.0 {
            return None;
        }
        let deepest = vec3::axpy(m, (-bb / aa).min(1.0), d);
        let ri = self.radius - EPS_IN;
        if dot(deepest, deepest) >= ri * ri {
            return None;
        }
        let cc = dot(m, m) - self.radius * self.radius;
        let t = if cc <= 0.0 {
            0.0
        } else {
            let disc = (bb * bb - aa * cc).max(0.0);
            ((-bb - disc.sqrt()) / aa).clamp(0.0, 1.0)
        };
        Some((t, self.closest_point(vec3::axpy(a, t, d))))
    }
}

// ---------------------------------------------------------------------------------------
// Box

/// A box with edges along x, y, z of W turned by `angle` about z(W) through its centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    pub center: V3,
    /// Half the edge lengths along the box's own axes (m).
    pub half: V3,
    /// Turn about z(W) (rad), and its cosine and sine.
    pub angle: f64,
    pub cos: f64,
    pub sin: f64,
}

impl Cuboid {
    pub fn new(center: V3, size: V3, angle: f64) -> Cuboid {
        let (sin, cos) = angle.sin_cos();
        Cuboid { center, half: scale(size, 0.5), angle, cos, sin }
    }

    /// A vector of W in the box's frame.
    #[inline]
    pub fn vec_to_local(&self, v: V3) -> V3 {
        [self.cos * v[0] + self.sin * v[1], -self.sin * v[0] + self.cos * v[1], v[2]]
    }

    /// A vector of the box's frame in W.
    #[inline]
    pub fn vec_to_world(&self, v: V3) -> V3 {
        [self.cos * v[0] - self.sin * v[1], self.sin * v[0] + self.cos * v[1], v[2]]
    }

    #[inline]
    pub fn to_local(&self, p: V3) -> V3 {
        self.vec_to_local(sub(p, self.center))
    }

    #[inline]
    pub fn to_world(&self, q: V3) -> V3 {
        add(self.center, self.vec_to_world(q))
    }

    /// The faces in the box's own frame (face 2a: +axis a, face 2a+1: −axis a).
    #[inline]
    pub fn local(&self) -> LocalBox {
        LocalBox { half: self.half }
    }

    pub fn signed_distance(&self, p: V3) -> f64 {
        let q = self.to_local(p);
        let d: V3 = std::array::from_fn(|i| q[i].abs() - self.half[i]);
        let outside = norm(d.map(|x| x.max(0.0)));
        let inside = d[0].max(d[1]).max(d[2]).min(0.0);
        outside + inside
    }

    pub fn closest_point(&self, p: V3) -> V3 {
        let q = self.to_local(p);
        let h = self.half;
        let inside = (0..3).all(|i| q[i].abs() <= h[i]);
        let mut c: V3 = std::array::from_fn(|i| q[i].clamp(-h[i], h[i]));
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
    pub half: V3,
}

impl LocalBox {
    #[inline]
    pub fn normal(f: u32) -> V3 {
        let mut n = [0.0; 3];
        n[(f / 2) as usize] = if f.is_multiple_of(2) { 1.0 } else { -1.0 };
        n
    }
}

impl Faces for LocalBox {
    #[inline]
    fn first_crossing(&self, a: V3, b: V3, exclude: &[u32]) -> Option<Crossing> {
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
    fn on_face(&self, face: u32, p: V3) -> bool {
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
    pub normal: V3,
    pub offset: f64,
    /// In-plane unit normals of the edges (v0→v1, v1→v2, v2→v0), pointing inside, and
    /// their offsets: p is inside when edge_n[k]·p ≥ edge_d[k].
    edge_n: [V3; 3],
    edge_d: [f64; 3],
    pub area: f64,
}

impl Triangle {
    /// None for a degenerate triangle (zero area).
    pub fn new(v: [u32; 3], p: [V3; 3]) -> Option<Triangle> {
        let c = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        let area = 0.5 * norm(c);
        let longest = (0..3).map(|k| norm(sub(p[(k + 1) % 3], p[k]))).fold(0.0, f64::max);
        // Zero area, or so thin that its normal is not defined to working precision.
        if area.is_nan() || area <= 1e-12 * longest * longest {
            return None;
        }
        let n = scale(c, 0.5 / area);
        let mut edge_n = [[0.0; 3]; 3];
        let mut edge_d = [0.0; 3];
        for k in 0..3 {
            let e = sub(p[(k + 1) % 3], p[k]);
            edge_n[k] = unit(cross(n, e))?;
            edge_d[k] = dot(edge_n[k], p[k]);
        }
        Some(Triangle { v, normal: n, offset: dot(n, p[0]), edge_n, edge_d, area })
    }

    #[inline]
    pub fn contains(&self, p: V3) -> bool {
        (0..3).all(|k| dot(self.edge_n[k], p) >= self.edge_d[k] - EPS_EDGE)
    }
}

/// A triangle mesh: a closed one bounds a solid, an open one is a one-sided shell. Each
/// triangle is solid behind its normal (counter-clockwise vertices seen from outside).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<V3>,
    pub triangles: Vec<Triangle>,
    /// A sphere holding every vertex: segments that miss it skip the triangle tests.
    pub bound_center: V3,
    pub bound_radius: f64,
    /// The triangles' hierarchy of boxes: the segment query visits O(log n) of them.
    bvh: super::bvh::Bvh,
    /// The most triangles a query visited over sampled segments at load (the tick's budget).
    pub worst_visits: usize,
}

/// Why a mesh cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    IndexOutOfRange { triangle: usize, index: u32 },
    Degenerate { triangle: usize, area: f64 },
}

impl Mesh {
    pub fn new(vertices: Vec<V3>, triangles: &[[u32; 3]]) -> Result<Mesh, MeshError> {
        let mut tris = Vec::with_capacity(triangles.len());
        for (k, t) in triangles.iter().enumerate() {
            if let Some(&bad) = t.iter().find(|&&i| i as usize >= vertices.len()) {
                return Err(MeshError::IndexOutOfRange { triangle: k, index: bad });
            }
            let p = t.map(|i| vertices[i as usize]);
            let area = 0.5 * norm(cross(sub(p[1], p[0]), sub(p[2], p[0])));
            tris.push(Triangle::new(*t, p).ok_or(MeshError::Degenerate { triangle: k, area })?);
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for t in &tris {
            for &i in &t.v {
                let p = vertices[i as usize];
                for a in 0..3 {
                    lo[a] = lo[a].min(p[a]);
                    hi[a] = hi[a].max(p[a]);
                }
            }
        }
        let c = if tris.is_empty() { [0.0; 3] } else { lerp(lo, hi, 0.5) };
        let r = tris.iter().flat_map(|t| t.v.iter()).map(|&i| norm(sub(vertices[i as usize], c))).fold(0.0, f64::max);
        let corners: Vec<[V3; 3]> = tris.iter().map(|t| t.v.map(|i| vertices[i as usize])).collect();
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
    pub fn winding_number(&self, p: V3) -> f64 {
        let mut total = 0.0;
        for t in &self.triangles {
            let [a, b, c] = t.v.map(|i| sub(self.vertices[i as usize], p));
            let (la, lb, lc) = (norm(a), norm(b), norm(c));
            let num = dot(a, cross(b, c));
            let den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
            total += 2.0 * num.atan2(den);
        }
        total / (4.0 * std::f64::consts::PI)
    }

    /// The nearest point of the surface, and the triangle it lies on.
    pub fn closest_point(&self, p: V3) -> Option<(V3, usize)> {
        let mut best: Option<(V3, usize, f64)> = None;
        for (k, t) in self.triangles.iter().enumerate() {
            let q = closest_on_triangle(p, t.v.map(|i| self.vertices[i as usize]));
            let d = norm(sub(p, q));
            if best.is_none_or(|b| d < b.2) {
                best = Some((q, k, d));
            }
        }
        best.map(|(q, k, _)| (q, k))
    }

    /// Distance to the surface, negative inside (inside: winding number above 1/2).
    pub fn signed_distance(&self, p: V3) -> f64 {
        let d = self.closest_point(p).map(|(q, _)| norm(sub(p, q))).unwrap_or(f64::INFINITY);
        if self.winding_number(p) > 0.5 {
            -d
        } else {
            d
        }
    }

    /// Whether the segment a → b comes within the bounding sphere.
    #[inline]
    fn near(&self, a: V3, b: V3) -> bool {
        let d = sub(b, a);
        let m = sub(self.bound_center, a);
        let dd = dot(d, d);
        let t = if dd > 0.0 { (dot(m, d) / dd).clamp(0.0, 1.0) } else { 0.0 };
        let e = vec3::axpy(m, -t, d);
        dot(e, e) <= self.bound_radius * self.bound_radius
    }
}

impl Mesh {
    /// The crossing of triangle k by a → b, if it is nearer than `best` (on a tie in t, the
    /// lower index wins, as in a scan in index order).
    #[inline]
    fn crossing(&self, k: u32, a: V3, b: V3, exclude: &[u32], best: Option<Crossing>) -> Option<Crossing> {
        let tri = &self.triangles[k as usize];
        let (t, c) = plane_crossing(tri.normal, tri.offset, a, b)?;
        if best.is_some_and(|x| x.t < t || (x.t == t && x.face < k)) || exclude.contains(&k) || !tri.contains(c) {
            return None;
        }
        Some(Crossing { t, point: c, face: k, normal: tri.normal, offset: tri.offset })
    }

    /// `first_crossing` by testing every triangle in turn: what the hierarchy's answer equals
    /// (for the tests and the benchmark).
    pub fn first_crossing_scan(&self, a: V3, b: V3, exclude: &[u32]) -> Option<Crossing> {
        let mut best = None;
        for k in 0..self.triangles.len() as u32 {
            best = self.crossing(k, a, b, exclude, best).or(best);
        }
        best
    }
}

impl Faces for Mesh {
    fn first_crossing(&self, a: V3, b: V3, exclude: &[u32]) -> Option<Crossing> {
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
    fn on_face(&self, face: u32, p: V3) -> bool {
        self.triangles[face as usize].contains(p)
    }
}

/// The point of triangle (a, b, c) nearest p (Ericson, Real-Time Collision Detection, 5.1.5).
pub fn closest_on_triangle(p: V3, [a, b, c]: [V3; 3]) -> V3 {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return vec3::axpy(a, d1 / (d1 - d3), ab);
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return vec3::axpy(a, d2 / (d2 - d6), ac);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return vec3::axpy(b, (d4 - d3) / ((d4 - d3) + (d5 - d6)), sub(c, b));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    add(a, add(scale(ab, v), scale(ac, w)))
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
    pub fn signed_distance(&self, p: V3) -> f64 {
        match self {
            Shape::Plane(s) => s.signed_distance(p),
            Shape::Box(s) => s.signed_distance(p),
            Shape::Sphere(s) => s.signed_distance(p),
            Shape::Mesh(s) => s.signed_distance(p),
        }
    }

    /// The nearest surface point.
    pub fn closest_point(&self, p: V3) -> V3 {
        match self {
            Shape::Plane(s) => s.closest_point(p),
            Shape::Box(s) => s.closest_point(p),
            Shape::Sphere(s) => s.closest_point(p),
            Shape::Mesh(s) => s.closest_point(p).map(|(q, _)| q).unwrap_or(p),
        }
    }
}
