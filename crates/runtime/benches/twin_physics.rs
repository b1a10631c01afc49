//! The twin's physics figures (stepped sessions on the prototype), printed by `make bench` (the tests assert the bounds; this prints
//! the numbers): the free handle's drift under gravity compensation, its fall without it, and
//! the energy a frictionless twin under zero torque keeps, at the default RK4 step and at half
//! of it (RK4's error falls by 2^4 = 16 when the step halves).

use std::sync::Arc;

use rcube_model::{dynamics, kinematics, Device, Vector3};
use rcube_runtime::hal::clock::Clock;
use rcube_runtime::session::{self, BackendConfig, SessionConfig};
use rcube_runtime::{HapticDevice, Twin, TwinConfig};

fn wrist_w(dev: &Device, th: [f64; 3]) -> Vector3<f64> {
    dev.c_wr * kinematics::forward(dev, &Vector3::from(th))
}

/// How far the handle moved in `duration` s of a stepped session at 10 kHz on the free scene,
/// from rest at joint angles `start`.
fn displacement(dev: &Arc<Device>, duration: f64, gravity_compensation: bool, friction: bool, start: [f64; 3]) -> Vector3<f64> {
    let mut cfg = SessionConfig::new(dev);
    cfg.duration = duration;
    cfg.realtime = None;
    cfg.gravity_compensation = gravity_compensation;
    cfg.backend = BackendConfig::twin(TwinConfig { friction, initial_theta: start, ..TwinConfig::default() });
    let out = session::run(dev.clone(), cfg).expect("the session runs");
    wrist_w(dev, out.vector3("theta").expect("a twin session")) - wrist_w(dev, start)
}

/// Largest |E(t) − E(0)| of a frictionless twin under zero torque, read every 100 µs, relative to
/// its initial kinetic energy (the potential energy's zero is arbitrary). E = T + V, V only when
/// the twin has gravity.
fn energy_drift(dev: &Arc<Device>, duration: f64, max_step: f64, gravity: bool, dtheta: [f64; 3]) -> f64 {
    let clock = Clock::simulated();
    let cfg = TwinConfig {
        friction: false,
        gravity,
        max_step,
        initial_theta: [0.2, -0.1, 0.3],
        initial_dtheta: dtheta,
        ..TwinConfig::default()
    };
    let mut twin = Twin::new(dev.clone(), cfg, clock.clone());
    twin.enable().expect("the twin enables");
    let energy = |twin: &Twin| {
        let s = twin.truth();
        let (th, dth) = (Vector3::from(s.theta), Vector3::from(s.dtheta));
        let t = dynamics::kinetic_energy(dev, &th, &dth);
        (t, if gravity { t + dynamics::potential_energy(dev, &th) } else { t })
    };
    let (t0, e0) = energy(&twin);
    let mut worst: f64 = 0.0;
    for k in 1..=(duration / 1e-4).round() as u64 {
        clock.set_ns(k * 100_000);
        twin.read().expect("the twin reads");
        worst = worst.max((energy(&twin).1 - e0).abs());
    }
    let th = twin.truth().theta;
    assert!(th.iter().zip(&dev.legs).all(|(t, leg)| t.abs() < leg.theta_max), "the motion reached a joint stop: {th:?}");
    worst / t0
}

fn main() {
    let dev = Arc::new(Device::prototype());
    println!("== the twin's physics (stepped, prototype, friction on unless said)");
    // Off the centre the encoder's quantisation leaves the compensation slightly off.
    let off = [0.31, -0.27, 0.18];
    for (friction, name) in [(true, "with friction"), (false, "frictionless")] {
        for (start, at) in [([0.0; 3], "from the centre"), (off, "from θ = (0.31, −0.27, 0.18) rad")] {
            let d = displacement(&dev, 5.0, true, friction, start);
            println!("free handle, gravity compensated, {name}, {at}, 5 s: drift {:.3e} mm (goal < 0.1 mm)", d.norm() * 1e3);
        }
    }
    let d = displacement(&dev, 1.0, false, true, [0.0; 3]);
    println!("free handle, no gravity compensation, 1 s: moved {:.1} mm along z(W) (it falls)", d[2] * 1e3);
    for (step, name) in [(50e-6, "50 µs (default)"), (25e-6, "25 µs")] {
        let g = energy_drift(&dev, 0.1, step, true, [1.0, -0.7, 0.4]);
        let c = energy_drift(&dev, 1.0, step, false, [0.3, -0.2, 0.1]);
        println!(
            "frictionless, zero torque, RK4 step {name}: largest energy change / initial kinetic energy \
             {g:.2e} over 0.1 s with gravity, {c:.2e} over 1 s coasting without it"
        );
    }
}
