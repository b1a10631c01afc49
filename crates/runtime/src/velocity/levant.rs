//! Levant's robust exact differentiator of first order (the super-twisting algorithm; Levant,
//! Automatica 1998, IJC 2003): for a signal whose second derivative is bounded by L,
//!   ż₀ = z₁ − λ₁ L^½ |z₀ − θ|^½ sign(z₀ − θ),   ż₁ = −λ₀ L sign(z₀ − θ),
//! with λ₁ = 1.5, λ₀ = 1.1. It converges in finite time without a model of the motion; with
//! a measurement error ε its velocity error is of order (L ε)^½, so the encoder's quantum sets
//! a floor that a larger L (faster motion allowed) raises.
//!
//! Discretised implicitly (Brogliato, Polyakov & Efimov, IEEE TAC 2020): explicit Euler makes
//! the sliding variable chatter across zero at every step, and with the sign alternating the
//! integral term stops converging (a ramp of 0.5 rad/s read as 0.3). The implicit step solves
//! for the new s = z₀ − θ with the sign set-valued at zero, in closed form.

const LAMBDA1: f64 = 1.5;
const LAMBDA0: f64 = 1.1;

#[derive(Clone, Copy, Debug)]
pub struct Levant {
    lipschitz: f64,
    z0: [f64; 3],
    z1: [f64; 3],
    last: Option<f64>,
}

impl Levant {
    pub fn new(lipschitz: f64) -> Levant {
        Levant { lipschitz, z0: [0.0; 3], z1: [0.0; 3], last: None }
    }

    #[inline]
    pub fn update(&mut self, theta: &[f64; 3], time: f64) -> [f64; 3] {
        let Some(t0) = self.last else {
            self.z0 = *theta;
            self.last = Some(time);
            return self.z1;
        };
        let h = time - t0;
        if h <= 0.0 {
            return self.z1;
        }
        self.last = Some(time);
        let l = self.lipschitz;
        let a = h * LAMBDA1 * l.sqrt();
        let jump = h * h * LAMBDA0 * l;
        #[allow(clippy::needless_range_loop)] // j indexes the state and the reading alike
        for j in 0..3 {
            // s⁺ + a |s⁺|^½ sign s⁺ + jump · sign s⁺ = w, with w the explicit prediction of s.
            let w = self.z0[j] - theta[j] + h * self.z1[j];
            if w.abs() <= jump {
                // s⁺ = 0, sign s⁺ = w / jump ∈ [−1, 1].
                self.z0[j] = theta[j];
                self.z1[j] -= w / h;
            } else {
                let c = jump - w.abs();
                let r = 0.5 * (-a + (a * a - 4.0 * c).sqrt());
                self.z0[j] = theta[j] + w.signum() * r * r;
                self.z1[j] -= h * LAMBDA0 * l * w.signum();
            }
        }
        self.z1
    }

    pub fn velocity(&self) -> [f64; 3] {
        self.z1
    }
}
