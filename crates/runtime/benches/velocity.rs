//! The velocity estimators' cost per tick (three joints), on the motions that cost each most:
//! at rest (the FOAW's longest windows), a slow ramp (a count every few ticks) and a 10 Hz
//! sine of 2 mm at the handle, all through the prototype's encoder quantum at 10 kHz.

use criterion::{criterion_group, criterion_main, Criterion};
use rcube_runtime::velocity::VelocityConfig;
use std::hint::black_box;

const RATE: f64 = 10_000.0;
const Q: f64 = std::f64::consts::TAU / 20_000.0;
const N: usize = 4096;

fn motion(kind: &str) -> Vec<[f64; 3]> {
    (0..N)
        .map(|k| {
            let t = k as f64 / RATE;
            let x = match kind {
                "rest" => 0.1,
                "ramp" => 0.3 * t,
                _ => 0.002 / 0.065 * (std::f64::consts::TAU * 10.0 * t).sin(),
            };
            let q = (x / Q).round() * Q;
            [q, 0.5 * q, -q]
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    for cfg in VelocityConfig::all_defaults() {
        for kind in ["rest", "ramp", "sine"] {
            let theta = motion(kind);
            let mut e = cfg.estimator(1.0 / RATE, Q);
            let mut k = 0usize;
            c.bench_function(&format!("velocity {} {kind}", cfg.method()), |b| {
                b.iter(|| {
                    k += 1;
                    black_box(e.update(&theta[k % N], k as f64 / RATE))
                })
            });
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
