//! The twin's physics through the loop: gravity compensation holds the handle, without it the
//! handle falls, and a frictionless twin under zero torque conserves energy.

use crate::common;

use std::sync::Arc;

use common::{prototype, stepped};
use rcube_model::{kinematics, Device, Vector3};
use rcube_runtime::hal::clock::Clock;
use rcube_runtime::{HapticDevice, Twin, TwinConfig};

fn wrist_w(dev: &Device, th: [f64; 3]) -> Vector3<f64> {
    dev.c_wr * kinematics::forward(dev, &Vector3::from(th))
}

#[test]
fn gravity_compensation_holds_the_free_handle() {
    let out = stepped(5.0, 1000.0, |_| {}, TwinConfig::default());
    let dev = prototype();
    let start = wrist_w(&dev, [0.0; 3]);
    let theta = out.vector3("theta").unwrap();
    let drift = (wrist_w(&dev, theta) - start).norm();
    assert!(drift < 1e-4, "drift {drift} m in 5 s");
    assert!(out.faults.is_empty(), "{:?}", out.faults);
}

#[test]
fn gravity_compensation_holds_a_frictionless_handle_off_the_centre() {
    // Off the centre the encoder's quantisation leaves the compensation slightly off, and
    // nothing but the compensation holds a frictionless handle.
    let start = [0.31, -0.27, 0.18];
    let twin = TwinConfig { friction: false, initial_theta: start, ..TwinConfig::default() };
    let out = stepped(5.0, 10_000.0, |_| {}, twin);
    let dev = prototype();
    let drift = (wrist_w(&dev, out.vector3("theta").unwrap()) - wrist_w(&dev, start)).norm();
    assert!(drift > 0.0 && drift < 1e-4, "drift {drift} m in 5 s");
}

#[test]
fn without_gravity_compensation_the_handle_falls() {
    let out = stepped(1.0, 1000.0, |c| c.gravity_compensation = false, TwinConfig::default());
    let dev = prototype();
    let dz = wrist_w(&dev, out.vector3("theta").unwrap())[2] - wrist_w(&dev, [0.0; 3])[2];
    assert!(dz < -0.02, "the handle moved {dz} m along z(W)");
}

#[test]
fn frictionless_twin_conserves_energy() {
    let dev = Arc::new(Device::prototype());
    let clock = Clock::simulated();
    let cfg = TwinConfig {
        friction: false,
        initial_dtheta: [1.0, -0.7, 0.4],
        initial_theta: [0.2, -0.1, 0.3],
        ..TwinConfig::default()
    };
    let mut twin = Twin::new(dev, cfg, clock.clone());
    twin.enable().unwrap();
    let e0 = twin.energy();
    let mut worst: f64 = 0.0;
    for k in 1..=1000u64 {
        clock.set_ns(k * 100_000); // 0.1 s in 0.1 ms reads, clear of the joint stops
        twin.read().unwrap();
        worst = worst.max((twin.energy() - e0).abs());
    }
    let truth = twin.truth();
    assert!(truth.theta.iter().all(|t| t.abs() < 1.0), "{:?}", truth.theta);
    println!("energy drift {worst:.3e} J over 0.1 s (E0 = {e0:.6} J)");
    // RK4 at 50 µs steps: the drift is near rounding level (the figure: make bench).
    assert!(worst < 1e-9 * e0.abs(), "energy drift {worst:e} J");
}
