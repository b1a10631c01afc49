//! Shared helpers of the model crate's integration tests: a small deterministic PRNG
//! (splitmix64, no `rand` dependency), random workspace states and test devices.

#![allow(dead_code)]

use rcube_model::{Device, Vector3, PROTOTYPE_TOML};

/// splitmix64 (Steele, Lea, Flood 2014): deterministic, seedable, good enough for sampling.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1), 53 random bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform in [−r, r).
    pub fn sym(&mut self, r: f64) -> f64 {
        self.uniform(-r, r)
    }
    pub fn sym3(&mut self, r: f64) -> Vector3<f64> {
        Vector3::new(self.sym(r), self.sym(r), self.sym(r))
    }
}

/// Limits of the random states (the brief's workspace sampling).
pub const MAX_RATE: f64 = 10.0; // rad/s
pub const MAX_ACC: f64 = 1000.0; // rad/s²
pub const MAX_FORCE: f64 = 10.0; // N

/// One random state uniform over the workspace: θ_i in ±θ_max,i, |θ̇| ≤ 10 rad/s,
/// |θ̈| ≤ 1000 rad/s², |F_i| ≤ 10 N.
#[derive(Clone, Copy, Debug)]
pub struct State {
    pub theta: Vector3<f64>,
    pub dtheta: Vector3<f64>,
    pub ddtheta: Vector3<f64>,
    pub force: Vector3<f64>,
}

pub fn random_theta(dev: &Device, rng: &mut Rng) -> Vector3<f64> {
    Vector3::from_fn(|i, _| rng.sym(dev.legs[i].theta_max))
}

pub fn random_state(dev: &Device, rng: &mut Rng) -> State {
    State { theta: random_theta(dev, rng), dtheta: rng.sym3(MAX_RATE), ddtheta: rng.sym3(MAX_ACC), force: rng.sym3(MAX_FORCE) }
}

/// A device whose three legs all differ (per-leg tables over [leg]), so that any index mix-up
/// between a leg and its neighbours (U_a, U_n) shows; on a tilted base so g(R) is not ∝ (1,1,1).
pub fn asymmetric_toml() -> String {
    let mut t = PROTOTYPE_TOML.replace("alpha_deg = 0.0", "alpha_deg = 17.0").replace("beta_deg = 45.0", "beta_deg = 38.0");
    assert_ne!(t, PROTOTYPE_TOML);
    t.push_str(
        r#"
[leg1]
i4_kg_mm2 = 52.0
lm1_mm = 16.5
m2_g = 50.0

[leg2]
s_mm = 240.0
m4_g = 60.0
l4_mm = 100.0
lm5_mm = [70.0, -5.0]
coupler_joint_mm = [35.0, 125.0]
i1_kg_mm2 = 31.0

[leg3]
l1_mm = 70.0
l3_mm = 70.0
workspace_mm = 110.0
m5_g = 70.0
i5_kg_mm2 = 150.0
platform_joint_mm = [-50.0, -60.0]
lm4_mm = [40.0, 10.0]
rotor_kg_mm2 = 120.0
"#,
    );
    t
}

pub fn asymmetric() -> Device {
    Device::from_toml_str(&asymmetric_toml(), "asymmetric.toml").expect("the asymmetric test device is valid")
}

/// The prototype's parameters on another base orientation (g(R) no longer ∝ (1, 1, 1)).
pub fn reoriented(alpha: f64, beta: f64, gamma: f64) -> Device {
    let mut p = Device::prototype().params;
    p.base.alpha = alpha;
    p.base.beta = beta;
    p.base.gamma = gamma;
    Device::new(p).expect("a base orientation does not change the leg band")
}

/// Infinity norm.
pub fn inf(v: &Vector3<f64>) -> f64 {
    v.amax()
}

/// 8th-order central difference of f at x with step h (error −h⁸ f⁽⁹⁾/630).
pub fn d8<T, F>(f: F, x: f64, h: f64) -> T
where
    F: Fn(f64) -> T,
    T: std::ops::Sub<Output = T> + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
{
    let c = [4.0 / 5.0, -1.0 / 5.0, 4.0 / 105.0, -1.0 / 280.0];
    let mut acc = (f(x + h) - f(x - h)) * c[0];
    for (k, ck) in c.iter().enumerate().skip(1) {
        let s = (k + 1) as f64 * h;
        acc = acc + (f(x + s) - f(x - s)) * *ck;
    }
    acc * (1.0 / h)
}
