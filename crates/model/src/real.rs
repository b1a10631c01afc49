//! The scalar the closed form is written over: `f64` for one state, [`f64x4`] for four states
//! at once (the batched calls). Both use the same operations in the same order and the same
//! sine/cosine algorithm, so a state gives bit-identical results either way.
//!
//! `f64x4` is four plain `f64` lanes whose operations the compiler vectorises: with SSE2 (the
//! x86-64 baseline every build targets) as two halves, and as one AVX2 register inside the
//! kernels' AVX2 copies ([`Kernel`]), chosen at run time from the CPU's features. Only IEEE
//! operations that round the same way on every path are used (no fused multiply-add), so the
//! two copies give the same bits.

use std::fmt;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};
use std::sync::atomic::{AtomicU8, Ordering};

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

/// Four f64 lanes (lane k = state k of a batch).
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Default, PartialEq)]
#[repr(C, align(32))]
pub struct f64x4([f64; 4]);

impl f64x4 {
    pub const ZERO: f64x4 = f64x4([0.0; 4]);

    #[inline(always)]
    pub const fn new(lanes: [f64; 4]) -> f64x4 {
        f64x4(lanes)
    }
    #[inline(always)]
    pub const fn splat(x: f64) -> f64x4 {
        f64x4([x; 4])
    }
    #[inline(always)]
    pub fn as_array(&self) -> &[f64; 4] {
        &self.0
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> f64x4 {
        let a = self.0;
        f64x4([f(a[0]), f(a[1]), f(a[2]), f(a[3])])
    }
    #[inline(always)]
    fn zip(self, o: f64x4, f: impl Fn(f64, f64) -> f64) -> f64x4 {
        let (a, b) = (self.0, o.0);
        f64x4([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])])
    }
}

impl fmt::Debug for f64x4 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "f64x4({:?})", self.0)
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $atr:ident, $af:ident, $op:tt) => {
        impl $tr for f64x4 {
            type Output = f64x4;
            #[inline(always)]
            fn $f(self, o: f64x4) -> f64x4 {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl $atr for f64x4 {
            #[inline(always)]
            fn $af(&mut self, o: f64x4) {
                *self = *self $op o;
            }
        }
    };
}
lane_op!(Add, add, AddAssign, add_assign, +);
lane_op!(Sub, sub, SubAssign, sub_assign, -);
lane_op!(Mul, mul, MulAssign, mul_assign, *);
lane_op!(Div, div, DivAssign, div_assign, /);

impl Neg for f64x4 {
    type Output = f64x4;
    #[inline(always)]
    fn neg(self) -> f64x4 {
        self.map(|a| -a)
    }
}

impl Real for f64x4 {
    #[inline(always)]
    fn splat(x: f64) -> f64x4 {
        f64x4::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> f64x4 {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64x4, f64x4) {
        let a = self.0;
        let r = [sincos(a[0]), sincos(a[1]), sincos(a[2]), sincos(a[3])];
        (f64x4([r[0].0, r[1].0, r[2].0, r[3].0]), f64x4([r[0].1, r[1].1, r[2].1, r[3].1]))
    }
}

/// sin and cos of one angle, accurate to about an ulp: Agner Fog's vector class library's
/// algorithm (as the `wide` crate has it, whose x86-64 baseline build gives the same bits), with
/// multiplies and adds rounded separately. Written without branches or calls so that four of
/// them vectorise; the four-lane `sin_cos` is this per lane, so single-state and batched calls
/// agree to the bit. Past |x| = 2^52·π/2, where an f64 angle has no fraction left, it gives
/// (±0, 1).
#[inline(always)]
#[allow(clippy::excessive_precision)] // the coefficients as published; each rounds to its f64
pub fn sincos(x: f64) -> (f64, f64) {
    const P0S: f64 = -1.66666666666666307295E-1;
    const P1S: f64 = 8.33333333332211858878E-3;
    const P2S: f64 = -1.98412698295895385996E-4;
    const P3S: f64 = 2.75573136213857245213E-6;
    const P4S: f64 = -2.50507477628578072866E-8;
    const P5S: f64 = 1.58962301576546568060E-10;
    const P0C: f64 = 4.16666666666665929218E-2;
    const P1C: f64 = -1.38888888888730564116E-3;
    const P2C: f64 = 2.48015872888517045348E-5;
    const P3C: f64 = -2.75573141792967388112E-7;
    const P4C: f64 = 2.08757008419747316778E-9;
    const P5C: f64 = -1.13585365213876817300E-11;
    const DP1: f64 = 7.853981554508209228515625E-1 * 2.;
    const DP2: f64 = 7.94662735614792836714E-9 * 2.;
    const DP3: f64 = 3.06161699786838294307E-17 * 2.;
    const TWO_OVER_PI: f64 = 2.0 / std::f64::consts::PI;
    // 2^52: adding it rounds a smaller non-negative number to an integer (ties to even), which
    // then sits in the low bits of the sum's mantissa.
    const MAGIC: f64 = 4503599627370496.0;
    const SIGN: u64 = 1 << 63;

    // Branch-free: comparisons become all-ones/all-zeros masks and choices are taken by bits,
    // so that four of these vectorise.
    let mask = |b: bool| 0u64.wrapping_sub(b as u64);
    let pick = |m: u64, a: f64, b: f64| f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m));

    let xa = x.abs();
    let t = xa * TWO_OVER_PI;
    let shifted = t + MAGIC;
    let small = mask(t < MAGIC);
    let y = pick(small, shifted - MAGIC, t);
    // The quadrant's low bits (all that is used of it).
    let q = shifted.to_bits() & small;
    let r = xa - y * DP1;
    let r = r - y * DP2;
    let r = r - y * DP3;
    let r2 = r * r;
    let poly = |c0: f64, c1: f64, c2: f64, c3: f64, c4: f64, c5: f64| {
        let r4 = r2 * r2;
        let r8 = r4 * r4;
        (c3 * r2 + c2) * r4 + ((c5 * r2 + c4) * r8 + (c1 * r2 + c0))
    };
    let s = pick(small, (r * r2) * poly(P0S, P1S, P2S, P3S, P4S, P5S) + r, 0.0);
    let c = pick(small, (r2 * r2) * poly(P0C, P1C, P2C, P3C, P4C, P5C) + (1.0 - r2 * 0.5), 1.0);
    let swap = 0u64.wrapping_sub(q & 1);
    let sin = f64::from_bits(pick(swap, c, s).to_bits() ^ (((q << 62) ^ x.to_bits()) & SIGN));
    let cos = f64::from_bits(pick(swap, s, c).to_bits() ^ ((q.wrapping_add(1) & 2) << 62));
    let finite = mask(xa < f64::INFINITY);
    (pick(finite, sin, f64::NAN), pick(finite, cos, f64::NAN))
}

/// Which compiled copy of the four-lane kernels (`*_x4`) runs: the x86-64 baseline's (SSE2),
/// or the AVX2 copy where the CPU has AVX2. Both give the same bits; the AVX2 copy is 1.7×
/// as fast from Python (docs/BUILD.md). Chosen once from the CPU's features unless
/// [`Kernel::select`] says otherwise.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    Baseline,
    Avx2,
}

/// 0: not chosen yet; else 1 + the Kernel's index.
static SELECTED: AtomicU8 = AtomicU8::new(0);

impl Kernel {
    pub const ALL: [Kernel; 2] = [Kernel::Baseline, Kernel::Avx2];

    pub fn name(self) -> &'static str {
        match self {
            Kernel::Baseline => "baseline",
            Kernel::Avx2 => "avx2",
        }
    }

    pub fn from_name(name: &str) -> Option<Kernel> {
        Kernel::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The CPU features the copy is compiled for.
    pub fn features(self) -> &'static str {
        match self {
            Kernel::Baseline => "x86-64 (sse2)",
            Kernel::Avx2 => "x86-64 + avx2",
        }
    }

    /// Whether this CPU can run the copy.
    pub fn available(self) -> bool {
        match self {
            Kernel::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            Kernel::Avx2 => false,
        }
    }

    /// The fastest copy this CPU runs.
    pub fn best() -> Kernel {
        if Kernel::Avx2.available() {
            Kernel::Avx2
        } else {
            Kernel::Baseline
        }
    }

    /// The copy the `*_x4` kernels use now.
    #[inline]
    pub fn selected() -> Kernel {
        match SELECTED.load(Ordering::Relaxed) {
            1 => Kernel::Baseline,
            2 => Kernel::Avx2,
            _ => {
                let k = Kernel::best();
                SELECTED.store(k as u8 + 1, Ordering::Relaxed);
                k
            }
        }
    }

    /// Use this copy from now on (process-wide); refused where the CPU cannot run it.
    pub fn select(self) -> Result<(), String> {
        if !self.available() {
            return Err(format!("the {} kernels need a CPU with {}; this one has not", self.name(), self.features()));
        }
        SELECTED.store(self as u8 + 1, Ordering::Relaxed);
        Ok(())
    }
}

/// Calls the four-lane kernel `$body` (an `#[inline(always)]` function, whose callees are
/// inlined too) in the copy [`Kernel::selected`] names: the AVX2 copy is the same code
/// compiled inside a `#[target_feature(enable = "avx2")]` function.
macro_rules! dispatch_x4 {
    ($body:ident($($arg:ident: $ty:ty),*) -> $ret:ty) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            fn avx2($($arg: $ty),*) -> $ret {
                $body($($arg),*)
            }
            if $crate::real::Kernel::selected() == $crate::real::Kernel::Avx2 {
                // SAFETY: selected() is Avx2 only where the CPU has AVX2 (Kernel::select checks).
                return unsafe { avx2($($arg),*) };
            }
        }
        $body($($arg),*)
    }};
}
pub(crate) use dispatch_x4;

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
