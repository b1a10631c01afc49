//! Start-up on the twin: homing finds an unknown encoder offset (drawn from a seed, as an
//! incremental encoder's power-up count is) to within a count, at the stops or at an index
//! pulse; a session homes first, or writes no torque unhomed; the self-test passes a healthy
//! twin and names the motor or sensor of each miswiring, leaving the device disabled.

use std::sync::Arc;

use crate::common;

use common::{prototype, stepped};
use rcube_model::{device_file, Device};
use rcube_runtime::hal::{DeviceFault, HapticDevice};
use rcube_runtime::startup::{home, selftest, At, HomingConfig, SelftestConfig};
use rcube_runtime::twin::Wiring;
use rcube_runtime::{Clock, Twin, TwinConfig};

fn twin(dev: &Arc<Device>, cfg: TwinConfig) -> (Twin, Clock) {
    let clock = Clock::simulated();
    (Twin::new(dev.clone(), cfg, clock.clone()), clock)
}

/// A twin whose encoders count from an offset drawn from `seed`, its cranks at power-up
/// somewhere in their range (drawn from it too).
fn seeded(seed: u64) -> TwinConfig {
    let mut rng = common::SplitMix64(seed);
    let initial_theta = std::array::from_fn(|_| (2.0 * rng.unit() - 1.0) * 0.9);
    TwinConfig { unknown_zero_seed: Some(seed), initial_theta, ..TwinConfig::default() }
}

#[test]
fn homing_finds_every_cranks_zero_within_a_count_in_under_five_seconds() {
    let dev = prototype();
    for seed in [1, 7, 42, 2026] {
        let (mut t, clock) = twin(&dev, seeded(seed));
        let truth = t.encoder_offset();
        assert!(!t.homed());
        // Unhomed, θ is counted from where the cranks were at power-up: off by the offset.
        assert!(truth.iter().any(|c| c.abs() > 100), "seed {seed}: offset {truth:?}");
        let r = home(&mut t, &dev, &At::new(&clock), &HomingConfig::default()).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert!(t.homed());
        for (i, (z, t)) in r.zero.iter().zip(truth).enumerate() {
            assert!((z - t).abs() <= 1, "seed {seed}, crank {}: {z} against {t}", i + 1);
        }
        assert!(r.duration < 5.0, "seed {seed}: {} s", r.duration);
        assert!(r.hall_transitions > 50 && r.hall_worst < 0.1, "{r:?}");
        // The readings are the shafts' angles now, and the cranks are back at the centre.
        let reading = t.read().unwrap();
        let real = t.truth().theta;
        let q = dev.encoder_quantum;
        for i in 0..3 {
            assert!((reading.theta[i] - real[i]).abs() <= 1.5 * q, "seed {seed}: {:?} against {real:?}", reading.theta);
            assert!(real[i].abs() < 0.03, "seed {seed}: left at {real:?}");
        }
        // Left at zero torque, disabled.
        assert_eq!(t.write(&[0.1; 3]), Err(DeviceFault::NotEnabled));
    }
}

#[test]
fn homing_at_an_index_pulse_finds_the_zero_to_the_count() {
    let text = rcube_model::PROTOTYPE_TOML.replace("counts_per_turn = 20000", "counts_per_turn = 20000\nindex_deg = 12.5");
    let dev = Arc::new(device_file::from_toml_str(&text, "index.toml").unwrap());
    let (mut t, clock) = twin(&dev, seeded(5));
    let truth = t.encoder_offset();
    let r = home(&mut t, &dev, &At::new(&clock), &HomingConfig::default()).unwrap();
    assert_eq!(r.method, "index");
    assert_eq!(r.zero, truth);
    assert!(r.duration < 5.0, "{} s", r.duration);
}

#[test]
fn a_session_homes_first_or_writes_no_torque_unhomed() {
    // The hand's script begins with the session: homing runs with the handle free.
    let push = || TwinConfig { hand: rcube_runtime::HandScript::parse("push").unwrap(), ..seeded(3) };
    let out = stepped(1.0, 1000.0, |c| c.scene = "spring".into(), push());
    let s = &out.summary;
    assert_eq!(s["homed"], true);
    assert_eq!(s["homing"]["method"], "stops");
    assert!(s["homing"]["duration_s"].as_f64().unwrap() < 5.0);
    // Its zero was not known: the self-test ran after homing, and passed.
    assert_eq!(s["selftest"]["passed"], true, "{}", s["selftest"]);
    assert!(s["selftest"]["homing"].is_null(), "homed already: {}", s["selftest"]);
    // The session's clock began again after homing: its ticks run from 0.
    assert_eq!(out.telemetry[0].scheduled, 0.0);
    assert!(out.telemetry.iter().any(|r| r.torque != [0.0; 3]));
    assert!(s["faults"].as_array().unwrap().is_empty(), "{}", s["faults"]);
    // Homing off: not one torque, and the summary and warnings say why.
    let out = stepped(0.5, 1000.0, |c| (c.scene, c.homing) = ("spring".into(), None), push());
    assert_eq!(out.summary["homed"], false);
    assert!(out.telemetry.iter().all(|r| r.torque == [0.0; 3]));
    assert!(out.warnings.iter().any(|w| w.contains("homing is off")), "{:?}", out.warnings);
    // Its halls do not match the encoders' arbitrary zero: that is not a fault before homing.
    assert!(out.summary["faults"].as_array().unwrap().is_empty(), "{}", out.summary["faults"]);
}

#[test]
fn the_self_test_passes_a_healthy_twin_homed_or_not() {
    let dev = prototype();
    for cfg in [TwinConfig::default(), seeded(11)] {
        let (mut t, clock) = twin(&dev, cfg);
        let r = selftest(&mut t, &dev, &At::new(&clock), &SelftestConfig::default());
        assert!(r.passed(), "{:#?}", r.checks);
        let names: Vec<_> = r.checks.iter().map(|c| c.name).collect();
        assert_eq!(names.iter().filter(|n| **n == "potentiometer").count(), 3);
        assert_eq!(names.iter().filter(|n| **n == "motor_direction").count(), 3);
        assert!(names.contains(&"gravity_hold"));
        assert_eq!(names.contains(&"homing"), r.homing.is_some());
        assert_eq!(t.write(&[0.1; 3]), Err(DeviceFault::NotEnabled));
    }
}

#[test]
fn each_miswiring_is_named_and_the_device_left_disabled() {
    let dev = prototype();
    let cases: [(Wiring, &str, usize, &str); 4] = [
        (Wiring { reversed_motor: Some(2), ..Wiring::default() }, "against_command", 2, "motor 2 turns against its command"),
        (Wiring { swapped_encoder: Some(1), ..Wiring::default() }, "encoder_backwards", 1, "encoder 1 counts backwards"),
        (Wiring { dead_pot: Some(3), ..Wiring::default() }, "potentiometer", 3, "potentiometer 3"),
        (Wiring { dead_pot: Some(1), reversed_motor: Some(3), ..Wiring::default() }, "potentiometer", 1, "potentiometer 1"),
    ];
    for (wiring, kind, unit, says) in cases {
        let (mut t, clock) = twin(&dev, TwinConfig { wiring, ..seeded(9) });
        let r = selftest(&mut t, &dev, &At::new(&clock), &SelftestConfig::default());
        assert!(!r.passed(), "{wiring:?} passed");
        let failed = r.checks.iter().find(|c| !c.passed).unwrap();
        assert_eq!((failed.name, failed.unit), (kind, Some(unit)), "{wiring:?}: {}", failed.message);
        assert!(failed.message.contains(says), "{wiring:?}: {}", failed.message);
        assert_eq!(t.write(&[0.1; 3]), Err(DeviceFault::NotEnabled), "{wiring:?}");
        // Stopped at the speed limit (5 rad/s, filtered), so no crank was flung: the twin's own
        // speed is near it at most.
        let limit = SelftestConfig::default().homing.max_speed;
        assert!(t.truth().dtheta.iter().all(|v| v.abs() < 1.5 * limit), "{wiring:?}: {:?}", t.truth().dtheta);
    }
    // With the zero known (no homing to catch it), the pulses find a reversed motor too.
    let (mut t, clock) =
        twin(&dev, TwinConfig { wiring: Wiring { reversed_motor: Some(1), ..Wiring::default() }, ..TwinConfig::default() });
    let r = selftest(&mut t, &dev, &At::new(&clock), &SelftestConfig::default());
    let failed = r.checks.iter().find(|c| !c.passed).expect("a reversed motor fails");
    assert!(["against_command", "no_motion"].contains(&failed.name) && failed.unit == Some(1), "{failed:?}");
    assert!(failed.message.contains("motor 1"), "{}", failed.message);
}

#[test]
fn a_session_on_a_miswired_twin_runs_the_self_test_first_and_is_refused() {
    let cases: [(Wiring, &str, usize); 3] = [
        (Wiring { reversed_motor: Some(2), ..Wiring::default() }, "motor 2", 2),
        (Wiring { swapped_encoder: Some(3), ..Wiring::default() }, "encoder 3", 3),
        (Wiring { dead_pot: Some(1), ..Wiring::default() }, "potentiometer 1", 1),
    ];
    for (wiring, says, unit) in cases {
        let dev = prototype();
        let mut cfg = rcube_runtime::session::SessionConfig::new(&dev);
        (cfg.realtime, cfg.duration, cfg.scene) = (None, 0.5, "wall".into());
        cfg.backend = rcube_runtime::session::BackendConfig::twin(TwinConfig { wiring, ..TwinConfig::default() });
        match rcube_runtime::session::run(dev.clone(), cfg.clone()) {
            Err(rcube_runtime::RuntimeError::Startup(f)) => {
                assert_eq!(f.motor, Some(unit), "{wiring:?}: {f:?}");
                assert!(
                    f.message.starts_with("the self-test before the session failed: ") && f.message.contains(says),
                    "{}",
                    f.message
                );
            }
            other => panic!("{wiring:?}: {:?}", other.map(|o| o.summary)),
        }
        // Waived, the session runs, and the run-time checks catch what they can.
        cfg.startup_checks = rcube_runtime::session::StartupChecks::Waived;
        let out = rcube_runtime::session::run(dev, cfg).expect("waived: runs");
        assert!(out.warnings.iter().any(|w| w.contains("startup_checks is waived")), "{:?}", out.warnings);
        assert!(out.summary["selftest"].is_null());
        let kinds: Vec<_> = out.faults.iter().map(|f| (f.kind.name(), f.motor)).collect();
        let expect = match (wiring.reversed_motor, wiring.dead_pot) {
            (Some(m), _) => Some(("motion_against_command", m - 1)),
            (_, Some(p)) => Some(("dead_potentiometer", p - 1)),
            // An encoder counting backwards, the hand off the handle and no force: the loop's
            // checks see nothing wrong (the self-test does).
            _ => None,
        };
        if let Some((kind, motor)) = expect {
            assert!(kinds.first() == Some(&(kind, Some(motor))), "{wiring:?}: {kinds:?}");
        }
    }
}
