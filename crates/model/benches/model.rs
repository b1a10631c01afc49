//! Single-state timings of the model on the prototype, cycling through 1024 pre-generated
//! random states uniform over the workspace (θ_i in ±θ_max, |θ̇| ≤ 10 rad/s, |θ̈| ≤ 1000 rad/s²,
//! |F_i| ≤ 10 N), so that no input is a constant the optimiser can fold.
//! Goal: dynamics::inverse_dynamics ≤ 150 ns per call.
//!
//!   cargo bench -p rcube-model --bench model -- --warm-up-time 1 --measurement-time 3

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use rcube_model::{dynamics, kinematics, statics, Configuration, Device, Vector3};

const N: usize = 1024;

/// splitmix64, uniform in [−r, r).
struct Rng(u64);
impl Rng {
    fn sym(&mut self, r: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        r * (2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0)
    }
}

struct State {
    theta: Vector3<f64>,
    dtheta: Vector3<f64>,
    ddtheta: Vector3<f64>,
    force: Vector3<f64>,
    tau: Vector3<f64>,
    wrist: Vector3<f64>,
}

fn states(dev: &Device) -> Vec<State> {
    let mut rng = Rng(0x5eed);
    (0..N)
        .map(|_| {
            let theta = Vector3::from_fn(|i, _| rng.sym(dev.legs[i].theta_max));
            let dtheta = Vector3::from_fn(|_, _| rng.sym(10.0));
            let ddtheta = Vector3::from_fn(|_, _| rng.sym(1000.0));
            let force = Vector3::from_fn(|_, _| rng.sym(10.0));
            let tau = dynamics::inverse_dynamics(dev, &theta, &dtheta, &ddtheta, &force, true);
            let wrist = kinematics::forward(dev, &theta);
            State { theta, dtheta, ddtheta, force, tau, wrist }
        })
        .collect()
}

/// Benchmark `f` on the states in turn, one call per iteration.
fn cycle<O>(c: &mut Criterion, name: &str, st: &[State], mut f: impl FnMut(&State) -> O) {
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & (N - 1);
            f(black_box(&st[k]))
        })
    });
}

fn bench(c: &mut Criterion) {
    let dev = Device::prototype();
    let d = &dev;
    let st = states(d);
    let cfgs: Vec<Configuration> = st.iter().map(|s| Configuration::new(d, &s.theta)).collect();

    cycle(c, "inverse_dynamics", &st, |s| dynamics::inverse_dynamics(d, &s.theta, &s.dtheta, &s.ddtheta, &s.force, true));
    cycle(c, "inverse_dynamics (no gravity, F = 0)", &st, |s| {
        dynamics::inverse_dynamics(d, &s.theta, &s.dtheta, &s.ddtheta, &Vector3::zeros(), false)
    });
    let mut k = 0usize;
    c.bench_function("inverse_dynamics_at (configuration given)", |b| {
        b.iter(|| {
            k = (k + 1) & (N - 1);
            let s = black_box(&st[k]);
            dynamics::inverse_dynamics_at(d, black_box(&cfgs[k]), &s.dtheta, &s.ddtheta, &s.force, true)
        })
    });
    cycle(c, "Configuration::new", &st, |s| Configuration::new(d, &s.theta));
    cycle(c, "mass_matrix", &st, |s| dynamics::mass_matrix(d, &s.theta));
    cycle(c, "gravity_torque", &st, |s| statics::gravity_torque(d, &s.theta));
    cycle(c, "forward_dynamics", &st, |s| dynamics::forward_dynamics(d, &s.theta, &s.dtheta, &s.tau, &s.force, true));
    cycle(c, "kinematics::inverse", &st, |s| kinematics::inverse(d, &s.wrist));
}

criterion_group!(benches, bench);
criterion_main!(benches);
