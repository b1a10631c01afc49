//! A constant-acceleration tracker (the α-β-γ filter: the steady state of a Kalman filter on
//! the model θ⃛ = 0 with the encoder's angle as the measurement). Each sample it predicts the
//! angle, velocity and acceleration one interval on, then corrects them by gains times the
//! innovation. A third-order tracker follows a constant acceleration without error, so at
//! 10 Hz it lags by a fraction of a degree, and its velocity rolls off as 1/f² above its
//! bandwidth, where the encoder's quantisation noise lives.
//!
//! The gains place the closed loop's poles, in discrete time at the servo rate, at
//! z = exp(s T) for the continuous poles s = −ω and s = ω (−ζ ± j √(1 − ζ²)): ω = 2π × the
//! bandwidth. ζ = 0.6 is the compromise measured in docs/RUNTIME.md (a lower ζ cuts the noise
//! more but peaks the gain near the bandwidth).

use nalgebra::{Complex, Matrix3, Vector3};

/// The damping ratio of the tracker's complex poles.
pub const ZETA: f64 = 0.6;

#[derive(Clone, Copy, Debug)]
pub struct Tracker {
    /// Gains on the innovation for the angle, velocity and acceleration.
    gain: Vector3<f64>,
    /// Per joint: angle, velocity, acceleration.
    state: [Vector3<f64>; 3],
    last: Option<f64>,
    /// The nominal interval (s): a gap of more than `GAP` of them restarts from the reading.
    period: f64,
}

/// Intervals after which the tracker starts again at the reading (a stall of the sensor).
const GAP: f64 = 20.0;

impl Tracker {
    pub fn new(bandwidth_hz: f64, period: f64) -> Tracker {
        Tracker { gain: gains(bandwidth_hz, period), state: [Vector3::zeros(); 3], last: None, period }
    }

    #[inline]
    pub fn update(&mut self, theta: &[f64; 3], time: f64) -> [f64; 3] {
        let dt = match self.last {
            Some(t0) => time - t0,
            None => f64::INFINITY,
        };
        if dt <= 0.0 {
            return self.velocity();
        }
        self.last = Some(time);
        if dt > GAP * self.period {
            #[allow(clippy::needless_range_loop)] // j indexes the state and the reading alike
            for j in 0..3 {
                self.state[j] = Vector3::new(theta[j], self.state[j][1], 0.0);
            }
            return self.velocity();
        }
        let f = transition(dt);
        #[allow(clippy::needless_range_loop)] // j indexes the state and the reading alike
        for j in 0..3 {
            let p = f * self.state[j];
            self.state[j] = p + self.gain * (theta[j] - p[0]);
        }
        self.velocity()
    }

    #[inline]
    pub fn velocity(&self) -> [f64; 3] {
        [self.state[0][1], self.state[1][1], self.state[2][1]]
    }
}

/// The motion over dt at constant acceleration.
#[inline]
fn transition(dt: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0)
}

/// The closed loop of one sample: s ← (I − k h) F s + k θ, with h = [1 0 0].
fn closed_loop(k: &Vector3<f64>, period: f64) -> Matrix3<f64> {
    let f = transition(period);
    let mut khf = Matrix3::zeros();
    for r in 0..3 {
        for c in 0..3 {
            khf[(r, c)] = k[r] * f[(0, c)];
        }
    }
    f - khf
}

/// The coefficients [a₂, a₁, a₀] of z³ + a₂ z² + a₁ z + a₀, the characteristic polynomial.
fn char_poly(a: &Matrix3<f64>) -> Vector3<f64> {
    let tr = a.trace();
    Vector3::new(-tr, 0.5 * (tr * tr - (a * a).trace()), -a.determinant())
}

/// The gains that put the closed loop's poles where the module says. The polynomial's
/// coefficients are affine in the gains (the closed loop is F less a rank-one term), so three
/// evaluations and a 3 × 3 solve give them.
pub fn gains(bandwidth_hz: f64, period: f64) -> Vector3<f64> {
    let w = std::f64::consts::TAU * bandwidth_hz;
    let zr = (-w * period).exp();
    let r = (-ZETA * w * period).exp();
    let c = (w * period * (1.0 - ZETA * ZETA).sqrt()).cos();
    // (z − zr)(z² − 2 r c z + r²)
    let want = Vector3::new(-zr - 2.0 * r * c, r * r + 2.0 * r * c * zr, -zr * r * r);
    let c0 = char_poly(&closed_loop(&Vector3::zeros(), period));
    let m = Matrix3::from_columns(&[0, 1, 2].map(|i| char_poly(&closed_loop(&Vector3::ith(i, 1.0), period)) - c0));
    m.try_inverse().map(|mi| mi * (want - c0)).unwrap_or_else(Vector3::zeros)
}

/// The tracker's velocity per angle at z = e^{jωT}: e₂ᵀ (I − A z⁻¹)⁻¹ k.
pub fn response(bandwidth_hz: f64, period: f64, omega: f64) -> Complex<f64> {
    let k = gains(bandwidth_hz, period);
    let a = closed_loop(&k, period).map(|x| Complex::new(x, 0.0));
    let zinv = Complex::from_polar(1.0, -omega * period);
    let m = Matrix3::<Complex<f64>>::identity() - a * zinv;
    let kc = k.map(|x| Complex::new(x, 0.0));
    m.lu().solve(&kc).map(|s| s[1]).unwrap_or(Complex::new(f64::NAN, f64::NAN))
}
