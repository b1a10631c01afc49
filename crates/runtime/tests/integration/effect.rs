//! The torque's effect checked at run time (`safety::effect`): a motor wired backwards latches
//! `motion_against_command` on that motor in every shipped scene and scripted hand, before the
//! hand feels more than the force limit plus `MARGIN`; a healthy twin never raises it. The
//! force on the hand is recomputed from the torques the twin's motors really deliver (the
//! reversed one negated), as the commanded force says nothing of it.

use crate::common;

use common::prototype;
use rcube_model::{dynamics, Configuration, Vector3};
use rcube_runtime::render::Scene;
use rcube_runtime::session::{self, BackendConfig, SessionConfig, SessionOutput};
use rcube_runtime::twin::ArmImpedance;
use rcube_runtime::twin::Wiring;
use rcube_runtime::{HandScript, TwinConfig};

/// What the hand may feel beyond `max_force` before the fault (N): the reversed compensation
/// pulls the handle with twice the mechanism's weight on that axis, against the hand, for the
/// detection time (a few windows of 5 ms) — see docs/SAFETY.md.
const MARGIN: f64 = 1.0;

const HANDS: [&str; 8] = [
    "free",
    "hold",
    "push",
    "stroke",
    "circle",
    "sine:axis=x,amplitude=0.02,freq=3",
    "sine:axis=z,amplitude=0.01,freq=8",
    "sine:axis=y,amplitude=0.003,freq=20",
];

/// The shipped scenes and the built-in fields.
fn scenes() -> Vec<&'static str> {
    Scene::shipped_names().into_iter().chain(["free", "spring", "damping"]).collect()
}

fn session(scene: &str, hand: &str, reversed: Option<usize>, duration: f64) -> SessionOutput {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.duration = duration;
    cfg.servo.rate_hz = 10_000.0;
    cfg.realtime = None;
    cfg.keep_telemetry = true;
    cfg.scene = scene.into();
    cfg.startup_checks = rcube_runtime::session::StartupChecks::Waived;
    let wiring = Wiring { reversed_motor: reversed, ..Wiring::default() };
    cfg.backend = BackendConfig::twin(TwinConfig { hand: HandScript::parse(hand).unwrap(), wiring, ..TwinConfig::default() });
    session::run(dev, cfg).expect("session runs")
}

/// The largest force between the twin's hand and the handle up to `until` (s, N): its arm's
/// spring and damper to the script's target (`ArmImpedance`), from the handle's measured
/// position and velocity.
fn felt(out: &SessionOutput, hand: &str, until: f64) -> f64 {
    let dev = prototype();
    let script = HandScript::parse(hand).unwrap();
    let arm = ArmImpedance::default();
    let centre = dev.c_wr * dev.workspace_center();
    out.telemetry
        .iter()
        .filter(|r| r.scheduled <= until)
        .filter_map(|r| {
            let (p, v) = script.target(r.time)?;
            let f = arm.stiffness * (centre + Vector3::from(p) - Vector3::from(r.pos_w))
                + arm.damping * (Vector3::from(v) - Vector3::from(r.vel_w));
            Some(f.norm())
        })
        .fold(0.0, f64::max)
}

/// The largest force the device put on a hand that held the handle still, up to `until` (s,
/// N): the torques delivered (motor `reversed` negated) less the weight they hold, through J
/// (eq. 7).
fn held(out: &SessionOutput, reversed: Option<usize>, until: f64) -> f64 {
    let dev = prototype();
    let zero = Vector3::zeros();
    out.telemetry
        .iter()
        .filter(|r| r.scheduled <= until)
        .map(|r| {
            let cfg = Configuration::new(&dev, &Vector3::from(r.theta));
            let g = dynamics::inverse_dynamics_at(&dev, &cfg, &zero, &zero, &zero, true);
            let tau = Vector3::from_fn(|i, _| if reversed == Some(i + 1) { -r.torque[i] } else { r.torque[i] });
            let jd = Vector3::from_fn(|i, _| dev.params.legs[i].l1 * cfg.cos[i]);
            (dev.c_wr * (tau - g).component_div(&jd)).norm()
        })
        .fold(0.0, f64::max)
}

fn fault(out: &SessionOutput, kind: &str) -> Option<(f64, Option<usize>, f64)> {
    out.faults.iter().find(|f| f.kind.name() == kind).map(|f| (f.time, f.motor, f.value))
}

#[test]
fn a_reversed_motor_is_caught_in_every_scene_and_hand_before_the_hand_feels_more_than_the_limit() {
    let max_force = SessionConfig::new(&prototype()).safety.max_force;
    let mut worst: (f64, String) = (0.0, String::new());
    let mut slowest: (f64, String) = (0.0, String::new());
    let mut rigid: f64 = 0.0;
    for scene in scenes() {
        for hand in HANDS {
            for motor in 1..=3 {
                let out = session(scene, hand, Some(motor), 0.4);
                let case = format!("{scene}/{hand}, motor {motor} reversed");
                let (t, m, beta) = fault(&out, "motion_against_command").unwrap_or_else(|| {
                    panic!("{case}: not caught; faults {:?}", out.faults.iter().map(|f| f.to_string()).collect::<Vec<_>>())
                });
                assert_eq!(m, Some(motor - 1), "{case}: the fault names motor {m:?}");
                assert!(beta < 0.0, "{case}: response {beta}");
                let f = felt(&out, hand, t);
                rigid = rigid.max(held(&out, Some(motor), t));
                assert!(f <= max_force + MARGIN, "{case}: the hand felt {f:.2} N before the fault at {t:.4} s");
                if f > worst.0 {
                    worst = (f, case.clone());
                }
                if t > slowest.0 {
                    slowest = (t, case);
                }
            }
        }
    }
    let dev = prototype();
    let (rho, threshold) = (rcube_runtime::safety::effect::inertia_share(&dev), rcube_runtime::safety::effect::threshold(&dev));
    println!(
        "the prototype's inertia share against a {} kg hand: {rho:.3}, threshold {threshold:.3}",
        rcube_runtime::safety::effect::HAND_MASS
    );
    println!(
        "worst force felt before the fault: {:.3} N ({}); slowest detection {:.4} s ({}); a hand holding the handle still would have felt {rigid:.2} N",
        worst.0, worst.1, slowest.0, slowest.1
    );
}

#[test]
fn a_healthy_twin_never_moves_against_its_command() {
    for scene in scenes() {
        for hand in HANDS {
            let out = session(scene, hand, None, 3.0);
            assert!(
                fault(&out, "motion_against_command").is_none(),
                "{scene}/{hand}: {:?}",
                out.faults.iter().map(|f| f.to_string()).collect::<Vec<_>>()
            );
        }
    }
}

#[test]
fn a_firm_grip_and_a_heavy_hand_do_not_hide_it() {
    // Up to 10 kN/m (a firm grip: the twin's arm is 300 N/m) and 1 kg at the handle. Only a
    // grip that holds the handle still hides it (30 kN/m here; docs/SAFETY.md).
    for stiffness in [300.0, 3000.0, 10_000.0] {
        for mass in [0.25, 1.0] {
            let dev = prototype();
            let mut cfg = SessionConfig::new(&dev);
            cfg.duration = 0.3;
            cfg.realtime = None;
            cfg.scene = "wall".into();
            cfg.startup_checks = rcube_runtime::session::StartupChecks::Waived;
            let wiring = Wiring { reversed_motor: Some(2), ..Wiring::default() };
            let arm = ArmImpedance { stiffness, mass, ..ArmImpedance::default() };
            let hand = HandScript::parse("push").unwrap();
            cfg.backend = BackendConfig::twin(TwinConfig { hand, wiring, arm, ..TwinConfig::default() });
            let out = session::run(dev, cfg).expect("session runs");
            let (t, m, _) =
                fault(&out, "motion_against_command").unwrap_or_else(|| panic!("{stiffness} N/m, {mass} kg: not caught"));
            assert_eq!(m, Some(1));
            assert!(t < 0.05, "{stiffness} N/m, {mass} kg: caught at {t} s");
        }
    }
}
