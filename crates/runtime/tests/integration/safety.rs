//! Each safety behaviour on its own (the `Safety` layer), then through the loop with the twin's
//! injected faults.

use crate::common;

use common::{prototype, reading, stepped};
use rcube_runtime::safety::{FaultKind, Safety, SafetyConfig};
use rcube_runtime::session;
use rcube_runtime::{DroppedTicks, EncoderGlitch, FaultPlan, HandScript, SessionConfig, StuckEncoder, TwinConfig};

fn config() -> SafetyConfig {
    SafetyConfig::for_device(&rcube_model::Device::prototype())
}

const BOUNDS: [[f64; 2]; 3] = [[0.173, 0.293]; 3];
const CENTRE: [f64; 3] = [0.233; 3];

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[test]
fn torque_limits_scale_the_whole_vector_keeping_its_direction() {
    let mut s = Safety::new(config(), &prototype());
    let lim = s.cfg.max_torque[0];
    let tau = [3.0 * lim, -1.5 * lim, 0.2 * lim];
    let (out, k) = s.limit_torque(0.0, tau);
    assert!((out[0] - lim).abs() < 1e-15, "{out:?}");
    assert!((k - 1.0 / 3.0).abs() < 1e-15);
    for i in 0..3 {
        assert!((out[i] / tau[i] - k).abs() < 1e-15, "direction changed: {out:?}");
        assert!(out[i].abs() <= lim * (1.0 + 1e-15));
    }
    let (same, k1) = s.limit_torque(0.0, [0.1, -0.1, 0.05]);
    assert_eq!((same, k1), ([0.1, -0.1, 0.05], 1.0));
    assert_eq!(s.saturation_counts().0, 1);
}

#[test]
fn force_limit_keeps_the_direction() {
    // Engaged from the first tick, whatever the force (the start-up wait is tested below).
    let mut s = Safety::new(SafetyConfig { ramp_in: 0.0, start_force: 1e9, ..config() }, &prototype());
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    let (f, _, _) = s.limit_force(1.0, [30.0, -40.0, 0.0], true, None, &CENTRE, &[0.0; 3], &BOUNDS);
    assert!((norm(&f) - s.cfg.max_force).abs() < 1e-12);
    assert!((f[0] / f[1] - 30.0 / -40.0).abs() < 1e-12);
}

#[test]
fn a_scene_with_objects_waits_for_a_small_force_and_fields_and_the_external_force_ramp_in() {
    let mut s = Safety::new(config(), &prototype());
    let (ramp, small) = (s.cfg.ramp_in, s.cfg.start_force);
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    let scene = |s: &mut Safety, t: f64, fx: f64| s.limit_force(t, [fx, 0.0, 0.0], true, None, &CENTRE, &[0.0; 3], &BOUNDS).0[0];
    // A hand pressing into a wall at the start: nothing, however long, until the force is small.
    assert_eq!(scene(&mut s, 0.0, 1.0), 0.0);
    assert_eq!(scene(&mut s, 1.0, 1.0), 0.0);
    assert_eq!(scene(&mut s, 1.0001, 0.5 * small), 0.5 * small);
    assert_eq!(scene(&mut s, 1.0002, 1.0), 1.0, "engaged: on in full");
    // A force field alone (no objects) ramps in over ramp_in: it pulls a displaced handle back.
    let mut s = Safety::new(config(), &prototype());
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    let field = |s: &mut Safety, t: f64| s.limit_force(t, [1.0, 0.0, 0.0], false, None, &CENTRE, &[0.0; 3], &BOUNDS).0[0];
    assert_eq!(field(&mut s, 0.0), 0.0);
    assert!((field(&mut s, ramp / 2.0) - 0.5).abs() < 1e-12);
    assert_eq!(field(&mut s, 2.0 * ramp), 1.0);
    // The external force ramps in over ramp_in.
    let mut s = Safety::new(config(), &prototype());
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    // (A new sequence number each time: the watchdog sees a fresh command.)
    let ext =
        |s: &mut Safety, t: f64, seq| s.limit_force(t, [0.0; 3], true, Some(([1.0, 0.0, 0.0], seq)), &CENTRE, &[0.0; 3], &BOUNDS);
    assert_eq!(ext(&mut s, 0.0, 1).0[0], 0.0);
    let (f, _, k) = ext(&mut s, ramp / 2.0, 2);
    assert!((f[0] - 0.5).abs() < 1e-12 && (k - 0.5).abs() < 1e-12);
}

#[test]
fn velocity_threshold_latches_damping() {
    let mut s = Safety::new(SafetyConfig { ramp_in: 0.0, ..config() }, &prototype());
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    let fast = [s.cfg.max_velocity * 1.5, 0.0, 0.0];
    let (f, scale, _) = s.limit_force(0.1, [0.5, 0.5, 0.5], true, None, &CENTRE, &fast, &BOUNDS);
    assert_eq!(scale, 0.0);
    assert!(f[0] < 0.0 && f[1] == 0.0 && f[2] == 0.0, "damping against the motion: {f:?}");
    // latched: slow again, still damping only
    let slow = [0.01, 0.0, 0.0];
    let (f, _, _) = s.limit_force(0.2, [0.5, 0.5, 0.5], true, None, &CENTRE, &slow, &BOUNDS);
    assert!((f[0] + s.cfg.velocity_fault_damping * 0.01).abs() < 1e-12 && f[1] == 0.0);
    let fault = s.faults().next().unwrap();
    assert_eq!(fault.kind, FaultKind::VelocityLimit);
    assert!((fault.time - 0.1).abs() < 1e-15 && (fault.value - fast[0]).abs() < 1e-12);
    assert!(fault.to_string().contains("t = 0.100000 s") && fault.to_string().contains("damping only"));
}

#[test]
fn soft_walls_push_inwards_near_the_faces() {
    let mut s = Safety::new(SafetyConfig { ramp_in: 0.0, ..config() }, &prototype());
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    let m = s.cfg.wall_margin;
    let x = [0.173 + m - 0.001, 0.233, 0.293 - m + 0.002];
    let (f, _, _) = s.limit_force(1.0, [0.0; 3], true, None, &x, &[0.0; 3], &BOUNDS);
    assert!((f[0] - s.cfg.wall_stiffness * 0.001).abs() < 1e-9, "{f:?}");
    assert_eq!(f[1], 0.0);
    assert!((f[2] + s.cfg.wall_stiffness * 0.002).abs() < 1e-9, "{f:?}");
}

#[test]
fn watchdog_ramps_a_stale_external_force_to_zero() {
    let mut s = Safety::new(SafetyConfig { ramp_in: 0.0, ..config() }, &prototype());
    let (tmo, ramp) = (s.cfg.watchdog_timeout, s.cfg.watchdog_ramp);
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    let mut at =
        |t: f64, seq: u64| s.limit_force(t, [0.0; 3], true, Some(([1.0, 0.0, 0.0], seq)), &CENTRE, &[0.0; 3], &BOUNDS).0[0];
    assert_eq!(at(0.0, 1), 1.0);
    assert_eq!(at(0.5 * tmo, 2), 1.0); // updated
    assert_eq!(at(1.4 * tmo, 2), 1.0); // quiet for 0.9 timeout: still full
    let mid = at(0.5 * tmo + tmo + 0.5 * ramp, 2);
    assert!((mid - 0.5).abs() < 1e-9, "half way down the ramp: {mid}");
    let t0 = 0.5 * tmo + tmo + 2.0 * ramp;
    assert_eq!(at(t0, 2), 0.0);
    // Updates resume: the force comes back over the ramp, not in one step.
    let back = at(t0 + 0.25 * ramp, 3);
    assert!((back - 0.25).abs() < 1e-9, "a quarter of the way back up: {back}");
    assert_eq!(at(t0 + 1.5 * ramp, 4), 1.0);
    assert!(s.faults().any(|f| f.kind == FaultKind::Watchdog));
}

#[test]
fn a_sensor_clock_that_goes_back_is_a_fault() {
    let mut s = Safety::new(config(), &prototype());
    s.check_reading(0.0, &reading(1.0, &[0.0; 3], &[2.5; 3]));
    s.check_reading(1e-4, &reading(1.0001, &[0.0; 3], &[2.5; 3]));
    assert!(!s.torque_is_zeroed());
    s.check_reading(2e-4, &reading(0.9, &[0.0; 3], &[2.5; 3]));
    let f = s.faults().next().expect("a fault");
    assert_eq!(f.kind, FaultKind::TimeReversed);
    assert!((f.value - 0.1001).abs() < 1e-9, "{f}");
    assert_eq!(s.limit_torque(2e-4, [0.1; 3]).0, [0.0; 3], "zero torque");
}

#[test]
fn settings_out_of_range_are_refused_by_name() {
    assert_eq!(config().check(), Ok(()));
    let no_limit = SafetyConfig { max_force: f64::INFINITY, max_velocity: f64::INFINITY, ..config() };
    assert_eq!(no_limit.check(), Ok(()), "an infinite force or speed limit is no limit");
    let bad = [
        (SafetyConfig { max_torque: [0.6, -0.6, 0.6], ..config() }, "max_torque[1] = -0.6: more than 0 N·m"),
        // (JSON has no NaN or infinity: a setting that takes none shows it as null.)
        (SafetyConfig { max_torque: [f64::NAN, 0.6, 0.6], ..config() }, "max_torque[0] = null: must be a finite number"),
        (SafetyConfig { max_force: f64::NAN, ..config() }, "max_force = NaN: more than 0 N"),
        (SafetyConfig { max_velocity: 0.0, ..config() }, "max_velocity = 0: more than 0 m/s"),
        (SafetyConfig { wall_stiffness: -1.0, ..config() }, "wall_stiffness = -1: at least 0 and at most 5000 N/m"),
        (SafetyConfig { watchdog_timeout: 1e9, ..config() }, "watchdog_timeout = 1e9: at least 0 and at most 0.5 s"),
        (SafetyConfig { stop_hold: 1e9, ..config() }, "stop_hold = 1e9: at least 0 and at most 2 s"),
        (SafetyConfig { ramp_in: f64::INFINITY, ..config() }, "ramp_in = null: must be a finite number"),
    ];
    for (cfg, message) in bad {
        let e = cfg.check().unwrap_err();
        assert_eq!(e.to_string(), message);
    }
    // A session refuses them before anything runs, as it does a bad filter cutoff or twin step.
    let dev = common::prototype();
    let mut cfg = session::SessionConfig::new(&dev);
    cfg.safety.max_torque[2] = -1.0;
    let refused = |cfg| session::run(dev.clone(), cfg).err().expect("refused").to_string();
    assert_eq!(refused(cfg), "safety.max_torque[2] = -1: more than 0 N·m");
    let mut cfg = session::SessionConfig::new(&dev);
    cfg.servo.velocity_cutoff_hz = Some(0.0);
    assert_eq!(refused(cfg), "servo.velocity_cutoff_hz = 0: more than 0 Hz");
    let mut cfg = session::SessionConfig::new(&dev);
    cfg.backend = session::BackendConfig::twin(TwinConfig { max_step: 0.0, ..TwinConfig::default() });
    assert_eq!(refused(cfg), "backend.twin.max_step = 0: more than 0 s");
}

#[test]
fn non_finite_anything_zeroes_the_torque_and_latches() {
    let mut s = Safety::new(config(), &prototype());
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    let _ = s.limit_force(0.1, [f64::NAN, 0.0, 0.0], true, None, &CENTRE, &[0.0; 3], &BOUNDS);
    assert!(s.torque_is_zeroed());
    assert_eq!(s.limit_torque(0.1, [0.1, 0.1, 0.1]).0, [0.0; 3]);
    let mut s = Safety::new(config(), &prototype());
    assert_eq!(s.limit_torque(0.0, [0.1, f64::INFINITY, 0.0]).0, [0.0; 3]);
    assert_eq!(s.limit_torque(1.0, [0.1, 0.1, 0.1]).0, [0.0; 3], "latched");
    let mut s = Safety::new(config(), &prototype());
    s.check_reading(0.0, &reading(0.0, &[0.0, f64::NAN, 0.0], &[2.5; 3]));
    assert!(s.faults().any(|f| f.kind == FaultKind::NonFiniteReading));
    assert_eq!(s.limit_torque(0.0, [0.1, 0.1, 0.1]).0, [0.0; 3]);
}

#[test]
fn stale_and_jumping_encoders_are_faults() {
    let mut s = Safety::new(config(), &prototype());
    for _ in 0..=s.cfg.max_stale_readings {
        s.check_reading(1.0, &reading(1.0, &[0.0; 3], &[2.5; 3]));
    }
    assert!(!s.torque_is_zeroed(), "within the tolerance");
    s.check_reading(1.0, &reading(1.0, &[0.0; 3], &[2.5; 3]));
    assert!(s.faults().any(|f| f.kind == FaultKind::StaleReadings));
    let mut s = Safety::new(config(), &prototype());
    // The acceleration bound judges a step against the one before it: three samples.
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    s.check_reading(1e-4, &reading(1e-4, &[0.0; 3], &[2.5; 3]));
    s.check_reading(2e-4, &reading(2e-4, &[0.0, 0.2, 0.0], &[2.5; 3]));
    let f = s.faults().next().unwrap();
    assert_eq!((f.kind, f.motor), (FaultKind::EncoderJump, Some(1)));
    assert!(s.torque_is_zeroed());
}

// Through the loop, with the twin's injected faults.

fn spring(c: &mut SessionConfig) {
    c.scene = "spring".into();
}

#[test]
fn an_encoder_glitch_stops_the_motors() {
    let faults = FaultPlan { encoder_glitch: Some(EncoderGlitch { t: 0.3, motor: 2, counts: 2000 }), ..FaultPlan::default() };
    let out = stepped(
        0.6,
        2000.0,
        spring,
        TwinConfig { faults, hand: HandScript::from(rcube_runtime::twin::Motion::Hold), ..TwinConfig::default() },
    );
    let f = &out.faults[0];
    assert_eq!((f.kind, f.motor), (FaultKind::EncoderJump, Some(1)));
    assert!((f.time - 0.3).abs() < 1e-3, "{f}");
    for r in out.telemetry.iter().filter(|r| r.time > 0.3 + 1e-9) {
        assert_eq!(r.torque, [0.0; 3], "tick {}", r.tick);
    }
}

#[test]
fn a_stuck_encoder_keeps_the_force_bounded() {
    let faults = FaultPlan { stuck_encoder: Some(StuckEncoder { t: 0.2, motor: 1 }), ..FaultPlan::default() };
    let twin =
        TwinConfig { faults, hand: HandScript::parse("sine:axis=x,amplitude=0.02,freq=1").unwrap(), ..TwinConfig::default() };
    let out = stepped(1.0, 2000.0, spring, twin);
    let cfg = SafetyConfig::for_device(&rcube_model::Device::prototype());
    for r in &out.telemetry {
        assert!(norm(&r.force_cmd_w) < 1e3);
        assert!(r.torque.iter().all(|t| t.abs() <= cfg.max_torque[0] * (1.0 + 1e-12)));
    }
    let stuck: Vec<i64> = out.telemetry.iter().filter(|r| r.time > 0.21).map(|r| r.counts[0]).collect();
    assert!(stuck.windows(2).all(|w| w[0] == w[1]), "the encoder stays stuck");
}

#[test]
fn dropped_ticks_are_stale_readings() {
    let faults = FaultPlan { dropped_ticks: Some(DroppedTicks { t: 0.25, count: 20 }), ..FaultPlan::default() };
    let out = stepped(0.5, 2000.0, spring, TwinConfig { faults, ..TwinConfig::default() });
    let f = out.faults.iter().find(|f| f.kind == FaultKind::StaleReadings).expect("a stale-readings fault");
    assert!(f.time >= 0.25 && f.time < 0.26, "{f}");
    assert!(out.telemetry.iter().filter(|r| r.tick as f64 / 2000.0 > 0.27).all(|r| r.torque == [0.0; 3]));
}

#[test]
fn a_saturating_controller_is_held_to_the_limits() {
    let stiff = |c: &mut SessionConfig| {
        c.scene = "spring".into();
        (c.anchor, c.stiffness, c.damping) = (Some([0.05, 0.0, 0.0]), Some(1e6), Some(0.0));
        // Engaged at once: the spring asks for its huge force from the first tick (ramped in
        // over no time, rather than waiting for a small force).
        (c.safety.start_force, c.safety.ramp_in) = (f64::INFINITY, 0.0);
    };
    let out = stepped(
        0.5,
        2000.0,
        stiff,
        TwinConfig { hand: HandScript::from(rcube_runtime::twin::Motion::Hold), ..TwinConfig::default() },
    );
    let cfg = SafetyConfig::for_device(&rcube_model::Device::prototype());
    let mut limited = 0;
    for r in &out.telemetry {
        assert!(r.torque.iter().all(|t| t.abs() <= cfg.max_torque[0] * (1.0 + 1e-12)), "{:?}", r.torque);
        assert!(norm(&r.force_w) <= cfg.max_force + 0.5, "{:?}", r.force_w);
        if norm(&r.force_cmd_w) > cfg.max_force {
            limited += 1;
        }
    }
    assert!(limited > 100);
    assert!(out.summary["force_limited_ticks"].as_u64().unwrap() > 0);
}

#[test]
fn after_a_velocity_fault_only_gravity_compensation_and_damping_remain() {
    // The measured-motion feed-forward (M θ̈ + h) moves the handle: a velocity fault must drop it
    // with the force, leaving τ = τ_g + Jᵀ(−b v).
    let dev = common::prototype();
    let mut cfg = session::SessionConfig::new(&dev);
    cfg.duration = 1.0;
    cfg.servo.rate_hz = 2000.0;
    cfg.realtime = None;
    cfg.keep_telemetry = true;
    spring(&mut cfg);
    cfg.feedforward = true;
    cfg.safety = SafetyConfig { max_velocity: 0.05, ..config() };
    let hand = HandScript::parse("sine:axis=x,amplitude=0.02,freq=2").unwrap();
    cfg.backend = session::BackendConfig::twin(TwinConfig { hand, ..TwinConfig::default() });
    let out = session::run(dev.clone(), cfg.clone()).unwrap();
    let f = out.faults.iter().find(|f| f.kind == FaultKind::VelocityLimit).expect("a velocity fault");
    let b = cfg.safety.velocity_fault_damping;
    let mut checked = 0;
    for r in out.telemetry.iter().filter(|r| r.scheduled > f.time) {
        let th = rcube_model::Vector3::from(r.theta);
        let zero = rcube_model::Vector3::zeros();
        let tau_g = rcube_model::dynamics::inverse_dynamics(&dev, &th, &zero, &zero, &zero, true);
        let v_r = dev.c_wr.transpose() * rcube_model::Vector3::from(r.vel_w);
        let mut f_r = -b * v_r;
        if f_r.norm() > cfg.safety.max_force {
            f_r *= cfg.safety.max_force / f_r.norm();
        }
        for i in 0..3 {
            let expect = tau_g[i] + dev.params.legs[i].l1 * th[i].cos() * f_r[i];
            assert!((r.torque[i] - expect).abs() < 1e-12, "tick {}: motor {}: {} vs {expect}", r.tick, i + 1, r.torque[i]);
        }
        checked += 1;
    }
    assert!(checked > 100, "{checked} ticks after the fault");
}

#[test]
fn a_sensor_clock_that_leaps_forward_is_a_fault() {
    let mut s = Safety::new(config(), &prototype());
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    s.check_reading(1e-4, &reading(0.5, &[0.0; 3], &[2.5; 3])); // a half-second stall: believable
    assert!(s.faults().next().is_none());
    s.check_reading(2e-4, &reading(1000.5, &[0.0; 3], &[2.5; 3]));
    let f = s.faults().next().expect("a fault");
    assert_eq!(f.kind, FaultKind::ClockJump);
    assert!(f.to_string().contains("leapt forward by 1000.000 s"), "{f}");
    assert!(s.torque_is_zeroed());
}

/// A servo on the prototype's twin (a hand holding the handle in the spring scene) run at the
/// release points `times` (session s, lateness): stalls injected stepped, not waited for.
fn run_at(times: &[(f64, f64)], rate: f64) -> (Vec<rcube_runtime::Fault>, Vec<rcube_runtime::TickRecord>) {
    use rcube_runtime::hal::clock::Clock;
    use rcube_runtime::{ControlParams, HapticDevice, Servo, ServoConfig, Twin};
    let dev = prototype();
    let clock = Clock::simulated();
    let mut twin = Twin::new(
        dev.clone(),
        TwinConfig { hand: HandScript::from(rcube_runtime::twin::Motion::Hold), ..TwinConfig::default() },
        clock.clone(),
    );
    twin.enable().unwrap();
    let (_input, output) = triple_buffer::triple_buffer(&ControlParams::default());
    let (producer, mut consumer) = rtrb::RingBuffer::new(times.len() + 1);
    let safety = Safety::new(config(), &dev);
    let mut servo =
        Servo::new(dev, twin, output, Some(producer), safety, ServoConfig { rate_hz: rate, ..ServoConfig::default() })
            .with_scenes(vec![common::builtin("spring")]);
    rcube_runtime::run_stepped_at(&mut servo, &clock, times, |_, _| {});
    let recs = std::iter::from_fn(|| consumer.pop().ok()).collect();
    (servo.safety().faults().copied().collect(), recs)
}

#[test]
fn host_stalls_of_13_ms_pass_and_a_25_ms_stall_latches_loop_stall() {
    let period = 1e-4;
    // At 0.3 s the loop stalls, then catches up: each late tick begins when the last one ends.
    let stalled = |stall: f64| -> Vec<(f64, f64)> {
        let late_ticks = (stall / period) as usize;
        (0..8000)
            .map(|k| {
                let t = k as f64 * period;
                let late = if (3000..3000 + late_ticks).contains(&k) { stall - (k - 3000) as f64 * period * 0.9 } else { 0.0 };
                (t, late.max(0.0))
            })
            .collect()
    };
    for stall in [0.005, 0.013] {
        let (faults, _) = run_at(&stalled(stall), 1e4);
        assert!(faults.is_empty(), "a {stall} s stall: {faults:?}");
    }
    let (faults, recs) = run_at(&stalled(0.025), 1e4);
    let f = faults.iter().find(|f| f.kind == FaultKind::LoopStall).expect("a 25 ms stall is a fault");
    assert!((f.time - 0.3).abs() < 1e-9 && (f.value - 0.025).abs() < 1e-3, "{f}");
    assert!(recs.iter().filter(|r| r.scheduled >= 0.3).all(|r| r.torque == [0.0; 3]), "zero torque after the stall");
    // A loop that skips: 25 ms without a tick.
    let skipped: Vec<(f64, f64)> =
        (0..8000).map(|k| (k as f64 * period, 0.0)).filter(|(t, _)| !(0.3..0.325).contains(t)).collect();
    assert!(run_at(&skipped, 1e4).0.iter().any(|f| f.kind == FaultKind::LoopStall));
}

#[test]
fn a_scene_too_heavy_for_the_rate_latches_overrun_within_a_window() {
    // 600 ticks a second instead of 10 000 (release points skipped): 94 % missed.
    let times: Vec<(f64, f64)> = (0..2000).map(|k| (k as f64 / 600.0, 0.0)).collect();
    let (faults, recs) = run_at(&times, 1e4);
    assert_eq!(faults.len(), 1, "{faults:?}");
    let f = faults[0];
    assert_eq!(f.kind, FaultKind::Overrun);
    assert!(f.value > 0.9 && f.time <= config().overrun_window + 0.01, "{f}");
    assert!(recs.iter().filter(|r| r.scheduled > f.time).all(|r| r.torque == [0.0; 3]));
    // A loop that runs late by more than a period on every tick, catching up, is the same.
    let late: Vec<(f64, f64)> = (0..10_000).map(|k| (k as f64 * 1e-4, 2e-4 + k as f64 * 1e-5)).collect();
    assert!(run_at(&late, 1e4).0.iter().any(|f| f.kind == FaultKind::Overrun));
}

#[test]
fn the_start_up_injects_no_energy_into_a_hand_pressing_a_wall() {
    // A fast push into the wall from the first tick, and a hand already 15 mm deep at the start
    // (the target there at once): the device gives the hand no energy (∫ F·v dt ≤ 0, up to the
    // energy the engagement step can store, start_force² / 2k = 4e-5 J for the 500 N/m wall).
    for hand in ["push:depth=0.02,move=0.05,hold=1", "push:depth=0.015,move=0.001,hold=1"] {
        for duration in [0.2, 0.6] {
            let twin = TwinConfig { hand: HandScript::parse(hand).unwrap(), ..TwinConfig::default() };
            let out = stepped(duration, 10_000.0, |c| c.scene = "wall".into(), twin);
            let e = out.summary["energy_to_hand_j"].as_f64().unwrap();
            assert!(e <= 4e-5, "{hand}, first {duration} s: {e} J given to the hand");
            assert!(out.faults.is_empty(), "{:?}", out.faults);
        }
    }
}

fn scene_file(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("rcube-safety-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn a_scene_with_objects_and_a_spring_field_ramps_in_rather_than_wait() {
    // A floor and a spring field: the spring's force is rarely small, so the scene ramps in.
    let text = "format_version = 1\nname = \"floor and spring\"\n[[object]]\ntype = \"plane\"\npoint_mm = [0.0, 0.0, -40.0]\n\
                normal = [0.0, 0.0, 1.0]\nstiffness_n_per_m = 500.0\n[[field]]\ntype = \"spring\"\nanchor_mm = [0.0, 0.0, -20.0]\n\
                stiffness_n_per_m = 100.0\n";
    let p = scene_file("floor-spring", text);
    let out = stepped(
        1.0,
        10_000.0,
        |c| c.scene = p.clone(),
        TwinConfig { hand: HandScript::from(rcube_runtime::twin::Motion::Hold), ..TwinConfig::default() },
    );
    assert!(out.summary["max_force_n"].as_f64().unwrap() > 1.0, "{}", out.summary["max_force_n"]);
    let ramp: Vec<f64> = out.telemetry.iter().take(2000).map(|r| r.force_scale).collect();
    assert!(ramp[0] == 0.0 && (ramp[1000] - 0.5).abs() < 1e-3 && ramp[1999] > 0.99, "{:?}", &ramp[..3]);
}
