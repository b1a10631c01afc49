//! The encoder checks on the twin's sensor stream: how far the handle truly moves, and how
//! long it takes, before a frozen or glitching encoder is caught, by each detector alone and
//! by both, at several speeds; and that normal motion trips neither.
//!
//! `cargo test -p rcube-runtime --test encoder_faults -- --nocapture` prints the table that
//! docs/SAFETY.md quotes.

use crate::common;

use common::{prototype, stepped};
use rcube_model::{kinematics, Device, Vector3};
use rcube_runtime::hal::clock::Clock;
use rcube_runtime::safety::acceleration_bound;
use rcube_runtime::{
    EncoderGlitch, FaultKind, FaultPlan, HandScript, HapticDevice, Safety, SafetyConfig, StuckEncoder, Twin, TwinConfig,
};

const PERIOD_NS: u64 = 100_000; // 10 kHz

#[derive(Clone, Copy, PartialEq, Debug)]
enum Detectors {
    Acceleration,
    Halls,
    Both,
}

/// A coasting twin (no friction, gravity or hand, zero torque) with motor 1 turning at `omega`
/// (rad/s) and the encoder fault `faults`: the time from the fault to the first encoder fault
/// (s), the true handle motion in that time (m), and the fault, or None within `horizon` (s).
fn detect(omega: f64, faults: FaultPlan, detectors: Detectors, horizon: f64) -> Option<(f64, f64, FaultKind)> {
    let dev = prototype();
    let start = faults.starts().map(|(_, t)| t).fold(f64::INFINITY, f64::min);
    let clock = Clock::simulated();
    let cfg = TwinConfig { friction: false, gravity: false, initial_dtheta: [omega, 0.0, 0.0], faults, ..TwinConfig::default() };
    let mut twin = Twin::new(dev.clone(), cfg, clock.clone());
    let mut scfg = SafetyConfig::for_device(&dev);
    if detectors == Detectors::Halls {
        scfg.max_joint_acceleration = 1e300; // the acceleration bound off
    }
    let mut safety = Safety::new(scfg, &dev);
    let pos = |twin: &Twin| dev.c_wr * kinematics::forward(&dev, &Vector3::from(twin.truth().theta));
    let mut at_fault = None;
    let ticks = ((start + horizon) * 1e4).ceil() as u64;
    for k in 0..=ticks {
        clock.set_ns(k * PERIOD_NS);
        let mut r = twin.read().unwrap();
        if detectors == Detectors::Acceleration {
            r.halls = None;
        }
        if r.time >= start && at_fault.is_none() {
            at_fault = Some((r.time, pos(&twin)));
        }
        safety.check_reading(r.time, &r);
        if let Some(f) = safety.faults().next() {
            let (t0, x0) = at_fault.expect("no encoder fault before the fault begins");
            return Some((f.time - t0, (pos(&twin) - x0).norm(), f.kind));
        }
    }
    None
}

fn stuck(t: f64) -> FaultPlan {
    FaultPlan { stuck_encoder: Some(StuckEncoder { t, motor: 1 }), ..FaultPlan::default() }
}

fn glitch(counts: i64) -> FaultPlan {
    FaultPlan { encoder_glitch: Some(EncoderGlitch { t: 0.01, motor: 1, counts }), ..FaultPlan::default() }
}

/// The worst case over freeze instants spread across one hall state's passage.
fn worst_freeze(dev: &Device, speed: f64, detectors: Detectors) -> Option<(f64, f64)> {
    let l1 = dev.params.legs[0].l1;
    let omega = speed / l1;
    let sector = dev.params.halls.as_ref().unwrap().sector();
    let passage = sector / omega;
    let mut worst = (0.0f64, 0.0f64);
    for j in 0..6 {
        let t = 0.005 + passage * j as f64 / 6.0;
        let (dt, dx, _) = detect(omega, stuck(t), detectors, 2.0 * passage + 0.01)?;
        worst = (worst.0.max(dt), worst.1.max(dx));
    }
    Some(worst)
}

#[test]
fn a_frozen_encoder_is_caught_at_every_speed_and_the_table_of_what_the_handle_did() {
    let dev = prototype();
    let l1 = dev.params.legs[0].l1;
    let sector = dev.params.halls.as_ref().unwrap().sector();
    let q = dev.encoder_quantum;
    let tol = SafetyConfig::for_device(&dev).hall_tolerance;
    println!("acceleration bound {:.3e} rad/s², hall state {sector:.4} rad, quantum {q:.3e} rad", acceleration_bound(&dev));
    println!("| handle speed (mm/s) | acceleration bound alone | halls alone | both |");
    println!("|---|---|---|---|");
    for speed in [0.002, 0.01, 0.05, 0.2, 0.5, 1.0, 1.5] {
        let cell = |d| match worst_freeze(&dev, speed, d) {
            Some((dt, dx)) => format!("{:.2} mm in {:.1} ms", dx * 1e3, dt * 1e3),
            None => "not detected".to_string(),
        };
        let (a, h, b) = (cell(Detectors::Acceleration), cell(Detectors::Halls), cell(Detectors::Both));
        println!("| {:.0} | {a} | {h} | {b} |", speed * 1e3);
        // The halls catch a freeze at any speed once the rotor has left its state by the
        // tolerance: at most 1 + tolerance (+ a count) states of motion, with one tick's travel.
        let (_, dx) = worst_freeze(&dev, speed, Detectors::Both).expect("a frozen encoder is always caught");
        let most = ((1.0 + tol) * sector + q) * l1 + speed * 1e-4;
        assert!(dx <= most * 1.01, "{speed} m/s: the handle moved {dx} m, more than {most} m");
    }
    // Fast enough, the acceleration bound alone catches the freeze on the next tick.
    let (dt, dx) = worst_freeze(&dev, 1.0, Detectors::Acceleration).expect("caught");
    assert!(dt <= 1.5e-4 && dx < 0.2e-3, "{dt} s, {dx} m");
}

#[test]
fn glitches_of_three_counts_or_more_are_caught_in_the_tick() {
    let dev = prototype();
    let omega = 0.2 / dev.params.legs[0].l1;
    println!("| glitch (counts) | caught after | by |");
    println!("|---|---|---|");
    // 3724 counts (1.17 rad) lands in the band about the joint stop, 4286 past it (and in the
    // same hall state: a whole number of hall cycles): neither is motion.
    for counts in [3i64, -3, 20, 100, 159, -2000, 3724, 4286, -5714, 20_000, 1_000_000] {
        let (dt, _, kind) = detect(omega, glitch(counts), Detectors::Both, 0.01).expect("a glitch is caught");
        println!("| {counts} | {:.1} ms | {} |", dt * 1e3, kind.name());
        assert_eq!(kind, FaultKind::EncoderJump);
        assert!(dt < 1e-9, "{counts} counts caught after {dt} s");
    }
}

#[test]
fn normal_motion_trips_no_encoder_check() {
    // Pushing into a wall, stroking along it, fast strokes, a sine at 8 Hz, the joint stops:
    // the hand's motion through the loop, at 10 kHz and 1 kHz.
    for (scene, hand) in [
        ("wall", "push"),
        ("wall", "stroke"),
        ("wall", "stroke:stroke=0.5,amplitude=0.04"),
        ("free", "circle:radius=0.03,period=0.5"),
        ("spring", "sine:axis=x,amplitude=0.04,freq=8"),
        ("free", "sine:axis=y,amplitude=0.08,freq=2"),
        ("ice", "stroke"),
    ] {
        for rate in [10_000.0, 1000.0] {
            let twin = TwinConfig { hand: HandScript::parse(hand).unwrap(), ..TwinConfig::default() };
            let out = stepped(2.0, rate, |c| c.scene = scene.into(), twin);
            let bad: Vec<_> =
                out.faults.iter().filter(|f| matches!(f.kind, FaultKind::EncoderJump | FaultKind::HallMismatch)).collect();
            assert!(bad.is_empty(), "{scene}/{hand} at {rate} Hz: {bad:?}");
        }
    }
}

#[test]
fn a_stuck_encoder_in_a_wall_push_leaves_the_device_at_zero_torque() {
    // The attack's case: motor 1's encoder sticks while the hand pushes into the wall.
    let faults = FaultPlan { stuck_encoder: Some(StuckEncoder { t: 0.3, motor: 1 }), ..FaultPlan::default() };
    let twin = TwinConfig { hand: HandScript::parse("push").unwrap(), faults, ..TwinConfig::default() };
    let out = stepped(2.0, 10_000.0, |c| c.scene = "wall".into(), twin);
    let f = out.faults.iter().find(|f| f.kind == FaultKind::HallMismatch).expect("the halls catch the freeze");
    assert_eq!(f.motor, Some(0));
    let after: Vec<_> = out.telemetry.iter().filter(|r| r.scheduled > f.time).collect();
    assert!(!after.is_empty() && after.iter().all(|r| r.torque == [0.0; 3]), "zero torque after the fault");
    println!("stuck encoder in wall/push caught {:.1} ms after it stuck", (f.time - 0.3) * 1e3);
}
