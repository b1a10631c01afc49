//! The teleoperation link's parts: the passivity controller takes out what an active link
//! generates and nothing from a passive one, wave variables conserve power, the impaired link
//! is reproducible and keeps order, the master port drops bad samples, and a silent slave's
//! force leaves the hand within the link's watchdog.

use crate::common;

use common::prototype;
use rcube_runtime::config::{BackendConfig, SessionConfig};
use rcube_runtime::session::stepper::Stepper;
use rcube_runtime::teleop::{wave, Impairment, Link, MasterPort, Port, Refused, SlaveSample, Stabiliser, TeleopConfig};
use rcube_runtime::{External, HandScript, TwinConfig};

#[test]
fn the_master_controller_dissipates_what_the_link_generates_and_no_more() {
    // A link that pushes the hand along its motion (an active element: F·v > 0) with nothing
    // let in at the slave: the observed energy would fall without the controller.
    let (dt, v) = (1e-3, [0.05, 0.0, 0.0]);
    let mut on = Port::default();
    let mut off = Port::default();
    for _ in 0..1000 {
        let f = on.master([1.0, 0.0, 0.0], v, dt, 0.0, 1e6, 0.0, true);
        on.observe(-f[0] * v[0] * dt);
        let f = off.master([1.0, 0.0, 0.0], v, dt, 0.0, 1e6, 0.0, false);
        off.observe(-f[0] * v[0] * dt);
    }
    assert!(off.observed(0.0) < -0.04, "without the controller the link made {} J", -off.observed(0.0));
    assert!(on.observed(0.0) >= -1e-12, "with it the observed energy stays at zero: {}", on.observed(0.0));
    assert!((on.dissipated - 0.05).abs() < 1e-9, "it took out the 0.05 J the link made: {}", on.dissipated);
    // A passive link (the hand pushing against the force) is left alone.
    let mut p = Port::default();
    let f = p.master([-1.0, 0.0, 0.0], v, dt, 0.0, 1e6, 0.0, true);
    assert_eq!(f, [-1.0, 0.0, 0.0]);
    assert_eq!(p.dissipated, 0.0);
    // Within the reserve, the controller waits.
    let mut r = Port::default();
    assert_eq!(r.master([1.0, 0.0, 0.0], v, dt, 0.0, 1e6, 1e-3, true), [1.0, 0.0, 0.0]);
}

#[test]
fn the_slave_controller_bends_the_motion_by_what_is_in_excess() {
    let mut s = Port::default();
    // 0.01 J let in at the master; the coupling's force along the reference's motion lets out
    // 1 N × 1 mm per sample: after 10 samples the controller holds the reference back.
    let mut moved = 0.0;
    for _ in 0..20 {
        moved += s.slave([1.0, 0.0, 0.0], 0.0, [1e-3, 0.0, 0.0], 0.01, 0.0, true)[0];
    }
    assert!((s.e_out - 0.01).abs() < 1e-12, "out {}", s.e_out);
    assert!((s.dissipated - 0.01).abs() < 1e-12, "withheld {}", s.dissipated);
    assert!((moved - 0.01).abs() < 1e-12, "the reference moved 10 mm, not 20: {moved}");
    assert!(s.observed(0.01) >= -1e-12);
    // The work of the step on the coupling's damper counts: a fast step with no force before it
    // still lets energy out (G |Δx|²), and is shortened to what was let in.
    let mut d = Port::default();
    let dx = d.slave([0.0; 3], 12.0 / 1e-3, [1e-3, 0.0, 0.0], 1e-3, 0.0, true);
    assert!((d.e_out - 1e-3).abs() < 1e-12 && dx[0] < 1e-3, "{} J out, moved {}", d.e_out, dx[0]);
    let mut free = Port::default();
    free.slave([0.0; 3], 12.0 / 1e-3, [1e-3, 0.0, 0.0], 0.0, 0.0, false);
    assert!((free.e_out - 0.012).abs() < 1e-12, "uncontrolled, the damper's 12 mJ leave: {}", free.e_out);
}

#[test]
fn wave_variables_carry_power_as_half_the_difference_of_their_squares() {
    let b = 10.0;
    let (v, back) = ([0.03, -0.01, 0.02], [0.2, 0.1, -0.3]);
    let (f, u) = wave::master(v, back, b);
    let p: f64 = (0..3).map(|i| f[i] * v[i]).sum();
    let w: f64 = (0..3).map(|i| (u[i] * u[i] - back[i] * back[i]) / 2.0).sum();
    assert!((p - w).abs() < 1e-12, "{p} vs {w}");
    // The slave's end, solved with its coupling, satisfies its own constraint and power identity.
    let (k, c, dt) = (2000.0, 10.0, 1e-3);
    let (x_end, x_p, v_p) = ([0.001, 0.0, 0.0], [0.0, 0.0, 0.0], [0.01, 0.0, 0.0]);
    let (f, xd, back) = wave::slave(u, x_end, x_p, v_p, k, c, dt, b);
    for i in 0..3 {
        let want = k * (x_end[i] + xd[i] * dt - x_p[i]) + c * (xd[i] - v_p[i]);
        assert!((f[i] - want).abs() < 1e-9);
    }
    let p: f64 = (0..3).map(|i| f[i] * xd[i]).sum();
    let w: f64 = (0..3).map(|i| (u[i] * u[i] - back[i] * back[i]) / 2.0).sum();
    assert!((p - w).abs() < 1e-12);
}

fn run_link(imp: Impairment) -> Vec<(u64, f64)> {
    let mut link = Link::new(imp);
    let mut got = Vec::new();
    for k in 0..2000u64 {
        let t = k as f64 * 1e-3;
        link.send(t, k);
        while let Some(m) = link.recv(t) {
            got.push((m, t));
        }
    }
    got
}

#[test]
fn the_impaired_link_is_reproducible_keeps_order_and_loses_what_it_is_told() {
    let imp = Impairment { delay: 0.02, jitter: 0.005, loss: 0.1, reorder: false, seed: 7 };
    let a = run_link(imp);
    assert_eq!(a, run_link(imp), "the same seed, the same deliveries");
    assert_ne!(a, run_link(Impairment { seed: 8, ..imp }));
    assert!(a.windows(2).all(|w| w[0].0 < w[1].0), "no message before one sent earlier");
    let lost = 2000 - a.len() as i64 - 30; // (the last ~25 ms are still in flight)
    assert!((150..=250).contains(&lost), "about 10 % lost: {lost}");
    for (m, t) in &a {
        let age = t - *m as f64 * 1e-3;
        assert!((0.02 - 1e-9..=0.026 + 1e-9).contains(&age), "delay within delay + jitter: {age}");
    }
    let r = run_link(Impairment { reorder: true, loss: 0.0, ..imp });
    assert!(r.windows(2).any(|w| w[0].0 > w[1].0), "with reorder allowed, jitter swaps some");
    assert!(Impairment { loss: 1.0, ..imp }.check().is_err());
    assert!(Impairment { delay: f64::NAN, ..imp }.check().unwrap_err().contains("delay"));
}

fn sample(seq: u64, stamp: f64) -> SlaveSample {
    SlaveSample { seq, stamp, force: [0.0, 0.0, 1.0], ..SlaveSample::default() }
}

#[test]
fn the_master_port_drops_malformed_stale_and_out_of_order_samples() {
    let mut m = MasterPort::new(TeleopConfig::default());
    assert!(m.receive(sample(2, 1.0), 1.001).is_ok());
    assert_eq!(m.receive(sample(1, 1.0005), 1.002), Err(Refused::OutOfOrder));
    assert_eq!(m.receive(sample(3, 0.9), 1.002), Err(Refused::Stale));
    assert_eq!(m.receive(sample(4, 1.5), 1.002), Err(Refused::Stale), "a stamp from the future");
    let mut bad = sample(5, 1.002);
    bad.force[0] = f64::NAN;
    assert_eq!(m.receive(bad, 1.002), Err(Refused::Malformed));
    bad.force[0] = 1e9;
    assert_eq!(m.receive(bad, 1.002), Err(Refused::Malformed));
    bad = sample(6, 1.002);
    bad.energy_in = -1.0;
    assert_eq!(m.receive(bad, 1.002), Err(Refused::Malformed));
    assert_eq!((m.drops.malformed, m.drops.stale, m.drops.out_of_order), (3, 2, 1));
    // What was rendered is the one good sample.
    let (f, _) = m.step(1.003, [0.0; 3], [0.0; 3], [0.0; 3], 0);
    assert_eq!(f, Some(([0.0, 0.0, 1.0], 1)));
    // Silent past the timeout: nothing more for the loop.
    let (f, _) = m.step(1.05, [0.0; 3], [0.0; 3], [0.0; 3], 0);
    assert_eq!(f, None);
    // A slave started again after the silence counts from 1: a new link, taken.
    assert!(m.receive(sample(1, 1.06), 1.061).is_ok());
    assert_eq!(m.streams, 1);
    assert_eq!(m.receive(sample(1, 1.062), 1.063), Err(Refused::OutOfOrder), "but a replay within the timeout is not");
}

#[test]
fn the_slave_s_energies_are_running_sums_bounded_by_what_the_link_carries() {
    // `energy_in = 1e300` gave the passivity controller unbounded credit.
    let cfg = TeleopConfig::default();
    let most_per_ms = cfg.max_force * rcube_runtime::teleop::master::MAX_LINK_SPEED * 1e-3;
    let mut m = MasterPort::new(cfg);
    let at = |seq, t, e_in: f64, e_out: f64| SlaveSample { energy_in: e_in, energy_out: e_out, ..sample(seq, t) };
    assert!(m.receive(at(1, 1.000, 0.01, 0.0), 1.0005).is_ok());
    assert_eq!(m.receive(at(2, 1.001, 1e300, 0.0), 1.0015), Err(Refused::Malformed), "a leap");
    assert_eq!(m.receive(at(3, 1.002, 0.005, 0.0), 1.0025), Err(Refused::Malformed), "a sum that went down");
    assert!(m.receive(at(4, 1.003, 0.01, 0.0), 1.0035).is_ok(), "the same sums");
    // Up to what 3 ms carry (since the last taken) is taken; more is not.
    assert!(m.receive(at(5, 1.006, 0.01 + 0.9 * 3.0 * most_per_ms, 0.0), 1.0065).is_ok());
    assert_eq!(m.receive(at(6, 1.007, 0.01 + 2.0 * 3.0 * most_per_ms, 0.0), 1.0075), Err(Refused::Malformed));
    assert_eq!(m.drops.malformed, 3);
}

#[test]
fn a_silent_slave_s_force_leaves_the_hand_within_the_link_watchdog() {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.realtime = None;
    cfg.scene = "free".into();
    cfg.backend = BackendConfig::twin(TwinConfig { hand: HandScript::parse("hold").unwrap(), ..TwinConfig::default() });
    let mut st = Stepper::new(dev, &cfg).unwrap();
    let tc = TeleopConfig { stabiliser: Stabiliser::None, ..TeleopConfig::default() };
    let mut port = MasterPort::new(tc);
    let per = 10; // 10 kHz servo, 1 kHz link
    let mut last_msg = 0.0;
    let mut k = 0u64;
    let mut zero_at = None;
    while st.time() < 1.0 {
        let t = st.time();
        if t < 0.5 {
            k += 1;
            port.receive(SlaveSample { seq: k, stamp: t, force: [0.0, 0.0, 2.0], ..SlaveSample::default() }, t).unwrap();
            last_msg = t;
        }
        let r = *st.last();
        let (f, _) = port.step(t, r.pos_w, r.vel_w, r.force_w, 0);
        if let Some((f, seq)) = f {
            st.set_external(Some(External { force: f, seq, watchdog: Some(tc.watchdog()) }));
        }
        let r = st.step(per);
        let n = r.force_w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if t > 0.4 && t < 0.5 {
            assert!(n > 1.5, "the slave's force is on the hand: {n}");
        }
        if t > 0.5 && zero_at.is_none() && n < 0.01 {
            zero_at = Some(st.time());
        }
    }
    let after = zero_at.expect("the force went") - last_msg;
    assert!(after <= 0.05, "below 0.01 N {after} s after the last message");
    assert!(after >= tc.timeout, "not before the timeout: {after}");
}
