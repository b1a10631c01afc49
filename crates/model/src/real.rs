//! The scalar the closed form is written over: `f64` for one state, `wide::f64x4` for four
//! states at once (the batched calls). Both use the same operations in the same order and the
//! same sine/cosine algorithm, so a state gives bit-identical results either way.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

use wide::f64x4;

pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    /// (sin x, cos x) with one shared argument reduction.
    fn sin_cos(self) -> (Self, Self);
}

impl Real for f64 {
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        sincos(self)
    }
}

impl Real for f64x4 {
    #[inline(always)]
    fn splat(x: f64) -> f64x4 {
        f64x4::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> f64x4 {
        f64x4::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64x4, f64x4) {
        f64x4::sin_cos(self)
    }
}

/// sin and cos of one angle by the same algorithm as the four-lane version (accurate to
/// about an ulp), so that single-state and batched calls agree to the bit.
#[inline]
pub fn sincos(x: f64) -> (f64, f64) {
    let (s, c) = f64x4::splat(x).sin_cos();
    (s.as_array()[0], c.as_array()[0])
}

/// A vector in a leg's plane, components along (U_a, U_n).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V2<T = f64> {
    pub x: T,
    pub y: T,
}

impl<T: Real> V2<T> {
    #[inline(always)]
    pub fn new(x: T, y: T) -> V2<T> {
        V2 { x, y }
    }
    #[inline(always)]
    pub fn zeros() -> V2<T> {
        V2 { x: T::splat(0.0), y: T::splat(0.0) }
    }
    #[inline(always)]
    pub fn dot(&self, o: &V2<T>) -> T {
        self.x * o.x + self.y * o.y
    }
    #[inline(always)]
    pub fn norm_squared(&self) -> T {
        self.dot(self)
    }
    #[inline(always)]
    pub fn norm(&self) -> T {
        self.norm_squared().sqrt()
    }
}

impl V2<f64> {
    /// The larger absolute component.
    pub fn amax(&self) -> f64 {
        self.x.abs().max(self.y.abs())
    }
}

impl<T: Real> Add for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn add(self, o: V2<T>) -> V2<T> {
        V2 { x: self.x + o.x, y: self.y + o.y }
    }
}

impl<T: Real> Sub for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn sub(self, o: V2<T>) -> V2<T> {
        V2 { x: self.x - o.x, y: self.y - o.y }
    }
}

impl<T: Real> Neg for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn neg(self) -> V2<T> {
        V2 { x: -self.x, y: -self.y }
    }
}

impl<T: Real> Mul<T> for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn mul(self, k: T) -> V2<T> {
        V2 { x: self.x * k, y: self.y * k }
    }
}

impl Mul<V2<f64>> for f64 {
    type Output = V2<f64>;
    #[inline(always)]
    fn mul(self, v: V2<f64>) -> V2<f64> {
        v * self
    }
}

impl Mul<V2<f64x4>> for f64x4 {
    type Output = V2<f64x4>;
    #[inline(always)]
    fn mul(self, v: V2<f64x4>) -> V2<f64x4> {
        v * self
    }
}

/// U_i × v for v in the leg plane: rotates by +90° from U_a towards U_n.
#[inline(always)]
pub fn perp<T: Real>(v: V2<T>) -> V2<T> {
    V2 { x: -v.y, y: v.x }
}

/// The planar cross product (moment about U_i).
#[inline(always)]
pub fn cross<T: Real>(a: V2<T>, b: V2<T>) -> T {
    a.x * b.y - a.y * b.x
}
