//! The curve a `fixture_curve` guides the hand along: a polyline through the given points, or
//! a centripetal Catmull-Rom spline through them sampled at load into a fine polyline, so that
//! a tick only searches segments (W relative to the workspace centre, m).
//!
//! The nearest point is searched over every segment, pruned by chunks of `CHUNK` segments
//! whose bounding sphere cannot hold a nearer point: exact (the nearest segment wins at a
//! corner), stateless and allocation-free. At a vertex the hand is nearest to (the outside of
//! a corner), the local tangent turns from one segment's to the next with the hand's bearing,
//! so that the damping across the curve does not jump there either.

use super::geometry::unit;

use nalgebra::Vector3;
use rcube_model::units::MM;

/// The most segments a curve may have after sampling: a tick's worst case searches them all.
pub const MAX_SEGMENTS: usize = 4096;
/// A spline's samples are at most this far apart along it (m): the sampled polyline stays
/// within about 0.01 mm of the spline where it bends on a 3 mm radius.
pub const SPLINE_STEP: f64 = 0.5 * MM;
/// Consecutive points closer than this (m) make a segment without a direction.
pub const MIN_SEGMENT: f64 = 1e-3 * MM;
/// Segments per chunk of the pruned search.
pub const CHUNK: usize = 32;

/// Why the points make no curve.
#[derive(Clone, Debug, PartialEq)]
pub enum CurveError {
    TooFewPoints {
        points: usize,
    },
    NonFinite {
        index: usize,
        point: Vector3<f64>,
    },
    /// `points[index]` is within `MIN_SEGMENT` of `points[index - 1]`.
    Repeated {
        index: usize,
        point: Vector3<f64>,
        gap: f64,
    },
    TooManySegments {
        points: usize,
        segments: usize,
        spline: bool,
    },
}

/// One segment: start `a`, unit tangent `t`, length `len` (m).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Segment {
    a: Vector3<f64>,
    t: Vector3<f64>,
    len: f64,
}

/// A bounding sphere of up to `CHUNK` consecutive segments (m).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Chunk {
    centre: Vector3<f64>,
    radius: f64,
}

/// The nearest point of a curve to the hand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    /// On the curve (W, m).
    pub point: Vector3<f64>,
    /// The local unit tangent there.
    pub tangent: Vector3<f64>,
    /// Its segment.
    pub segment: usize,
}

/// A validated curve, with its search structure.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    points: Vec<Vector3<f64>>,
    spline: bool,
    vertices: Vec<Vector3<f64>>,
    segments: Vec<Segment>,
    chunks: Vec<Chunk>,
}

impl Curve {
    /// The polyline through `points` (m), or with `spline` the Catmull-Rom spline through them.
    pub fn new(points: Vec<Vector3<f64>>, spline: bool) -> Result<Curve, CurveError> {
        check_points(&points)?;
        if !spline && points.len() - 1 > MAX_SEGMENTS {
            return Err(CurveError::TooManySegments { points: points.len(), segments: points.len() - 1, spline });
        }
        let vertices = if spline { sample_spline(&points)? } else { points.clone() };
        let segments: Vec<Segment> = vertices
            .windows(2)
            .map(|w| {
                let d = w[1] - w[0];
                let len = d.norm();
                Segment { a: w[0], t: d * (1.0 / len), len }
            })
            .collect();
        let chunks = (0..segments.len().div_ceil(CHUNK))
            .map(|c| bound(&vertices[c * CHUNK..=((c + 1) * CHUNK).min(segments.len())]))
            .collect();
        Ok(Curve { points, spline, vertices, segments, chunks })
    }

    /// The points given (m).
    pub fn points(&self) -> &[Vector3<f64>] {
        &self.points
    }

    pub fn is_spline(&self) -> bool {
        self.spline
    }

    /// The polyline searched: the points, or the spline's samples (m).
    pub fn vertices(&self) -> &[Vector3<f64>] {
        &self.vertices
    }

    pub fn segments(&self) -> usize {
        self.segments.len()
    }

    /// The point of the curve nearest to x, with the local tangent there.
    #[inline]
    pub fn nearest(&self, x: Vector3<f64>) -> Nearest {
        // Seed with the chunk whose farthest point is nearest, then visit only chunks that may
        // hold a nearer point.
        let seed = self.seed_chunk(x);
        let (mut best, mut d2) = self.scan(seed, x, (0, 0.0), f64::INFINITY);
        for (c, chunk) in self.chunks.iter().enumerate() {
            let lb = (x - chunk.centre).norm() - chunk.radius;
            if c != seed && (lb <= 0.0 || lb * lb < d2) {
                (best, d2) = self.scan(c, x, best, d2);
            }
        }
        let (i, s) = best;
        let seg = &self.segments[i];
        let point = seg.a + seg.t * s;
        Nearest { point, tangent: self.tangent_at(i, s, x, point), segment: i }
    }

    fn seed_chunk(&self, x: Vector3<f64>) -> usize {
        let mut seed = 0;
        let mut ub = f64::INFINITY;
        for (c, chunk) in self.chunks.iter().enumerate() {
            let u = (x - chunk.centre).norm() + chunk.radius;
            if u < ub {
                (seed, ub) = (c, u);
            }
        }
        seed
    }

    /// The nearest of chunk `c`'s segments if nearer than `d2` (m²): (segment, arc length).
    #[inline]
    fn scan(&self, c: usize, x: Vector3<f64>, mut best: (usize, f64), mut d2: f64) -> ((usize, f64), f64) {
        let start = c * CHUNK;
        let end = (start + CHUNK).min(self.segments.len());
        for (i, seg) in self.segments[start..end].iter().enumerate() {
            let s = (x - seg.a).dot(&seg.t).clamp(0.0, seg.len);
            let e = x - (seg.a + seg.t * s);
            let q = e.dot(&e);
            if q < d2 {
                (best, d2) = ((start + i, s), q);
            }
        }
        (best, d2)
    }

    /// The tangent at arc length s of segment i: the segment's inside it; at an inner vertex,
    /// turning from the incoming to the outgoing segment's as the hand's bearing from the
    /// vertex sweeps the corner's outside (continuous there).
    fn tangent_at(&self, i: usize, s: f64, x: Vector3<f64>, p: Vector3<f64>) -> Vector3<f64> {
        let seg = &self.segments[i];
        let (ta, tb) = if s <= 0.0 && i > 0 {
            (self.segments[i - 1].t, seg.t)
        } else if s >= seg.len && i + 1 < self.segments.len() {
            (seg.t, self.segments[i + 1].t)
        } else {
            return seg.t;
        };
        let u = x - p;
        let (a, b) = (u.dot(&ta).max(0.0), (-u.dot(&tb)).max(0.0));
        let w = if a + b > 0.0 { a / (a + b) } else { 0.5 };
        unit(ta * (1.0 - w) + tb * w).unwrap_or(tb)
    }
}

fn check_points(points: &[Vector3<f64>]) -> Result<(), CurveError> {
    if points.len() < 2 {
        return Err(CurveError::TooFewPoints { points: points.len() });
    }
    if let Some(index) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(CurveError::NonFinite { index, point: points[index] });
    }
    for index in 1..points.len() {
        let gap = (points[index] - points[index - 1]).norm();
        if gap < MIN_SEGMENT {
            return Err(CurveError::Repeated { index, point: points[index], gap });
        }
    }
    Ok(())
}

/// A sphere around `points` (m): the centre of their box, the farthest one's distance.
fn bound(points: &[Vector3<f64>]) -> Chunk {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre = (lo + hi) * 0.5;
    let radius = points.iter().map(|p| (*p - centre).norm()).fold(0.0, f64::max);
    // A little slack for the rounding of the distances compared against it.
    Chunk { centre, radius: radius * (1.0 + 1e-12) + 1e-12 }
}

/// The spline through `points` sampled every `SPLINE_STEP` or less, an even number of samples a
/// span (so a symmetric span's middle is a vertex).
fn sample_spline(points: &[Vector3<f64>]) -> Result<Vec<Vector3<f64>>, CurveError> {
    let n = points.len();
    // Phantom end points continue the end segments straight.
    let at = |i: isize| -> Vector3<f64> {
        if i < 0 {
            points[0] * 2.0 - points[1]
        } else if i as usize >= n {
            points[n - 1] * 2.0 - points[n - 2]
        } else {
            points[i as usize]
        }
    };
    let spans: Vec<[Vector3<f64>; 4]> = (0..n as isize - 1).map(|i| [at(i - 1), at(i), at(i + 1), at(i + 2)]).collect();
    let steps: Vec<usize> = spans.iter().map(|p| 2 * (span_length(p) / (2.0 * SPLINE_STEP)).ceil().max(1.0) as usize).collect();
    let segments: usize = steps.iter().sum();
    if segments > MAX_SEGMENTS {
        return Err(CurveError::TooManySegments { points: n, segments, spline: true });
    }
    let mut out = Vec::with_capacity(segments + 1);
    out.push(points[0]);
    for (p, &m) in spans.iter().zip(&steps) {
        out.extend((1..m).map(|j| catmull_rom(p, j as f64 / m as f64)));
        out.push(p[2]);
    }
    Ok(out)
}

/// A span's length (m), from a fine polyline over it.
fn span_length(p: &[Vector3<f64>; 4]) -> f64 {
    let fine = 64;
    (0..fine).map(|j| (catmull_rom(p, (j + 1) as f64 / fine as f64) - catmull_rom(p, j as f64 / fine as f64)).norm()).sum()
}

/// The centripetal (α = 1/2) Catmull-Rom span from p[1] to p[2] at u in [0, 1] (Barry and
/// Goldman's pyramid): no cusp or self-intersection within a span.
fn catmull_rom(p: &[Vector3<f64>; 4], u: f64) -> Vector3<f64> {
    let knot = |a: Vector3<f64>, b: Vector3<f64>| (b - a).norm().sqrt();
    let t0 = 0.0;
    let t1 = t0 + knot(p[0], p[1]);
    let t2 = t1 + knot(p[1], p[2]);
    let t3 = t2 + knot(p[2], p[3]);
    let t = t1 + u * (t2 - t1);
    let mix = |a: Vector3<f64>, b: Vector3<f64>, ta: f64, tb: f64| a * ((tb - t) / (tb - ta)) + b * ((t - ta) / (tb - ta));
    let a1 = mix(p[0], p[1], t0, t1);
    let a2 = mix(p[1], p[2], t1, t2);
    let a3 = mix(p[2], p[3], t2, t3);
    let b1 = mix(a1, a2, t0, t2);
    let b2 = mix(a2, a3, t1, t3);
    mix(b1, b2, t1, t2)
}
