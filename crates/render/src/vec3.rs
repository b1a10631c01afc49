//! Small helpers on `[f64; 3]`: the rendering code works on plain arrays (no allocation, no
//! dependency), positions in metres.

pub type V3 = [f64; 3];

#[inline]
pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// a + s b
#[inline]
pub fn axpy(a: V3, s: f64, b: V3) -> V3 {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

#[inline]
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[inline]
pub fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// a / |a|, or None for a vector too short to have a direction.
#[inline]
pub fn unit(a: V3) -> Option<V3> {
    let n = norm(a);
    if n > 1e-300 && n.is_finite() {
        Some(scale(a, 1.0 / n))
    } else {
        None
    }
}

/// The component of a perpendicular to the unit vector n.
#[inline]
pub fn perp(a: V3, n: V3) -> V3 {
    axpy(a, -dot(a, n), n)
}

#[inline]
pub fn lerp(a: V3, b: V3, t: f64) -> V3 {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])]
}

/// Two unit vectors (e_u, e_v) completing the unit normal n to a right-handed frame
/// (e_u, e_v, n). For n = +z(W) they are x(W) and y(W); the choice is fixed per normal, so a
/// texture laid on a plane keeps its orientation.
pub fn tangent_frame(n: V3) -> (V3, V3) {
    let helper = if n[1].abs() < 0.9 { [0.0, 1.0, 0.0] } else { [0.0, 0.0, 1.0] };
    let eu = unit(cross(helper, n)).unwrap_or([1.0, 0.0, 0.0]);
    let ev = cross(n, eu);
    (eu, ev)
}
