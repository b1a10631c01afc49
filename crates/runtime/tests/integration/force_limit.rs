//! The force limit holds for everything the device does to the hand that is not gravity
//! compensation, computed here from the torque written and the model (not from the summary):
//! an ice slide's feed-forward counts against it, a saturated command keeps gravity
//! compensation whole, and forces whose squares overflow are limited, not dropped.

use crate::common;

use common::prototype;
use rcube_model::{dynamics, Configuration, Device, Vector3};
use rcube_runtime::render::Scene;
use rcube_runtime::session::{self, BackendConfig, SessionConfig, SessionOutput};
use rcube_runtime::{HandScript, SafetyConfig, TickRecord, TwinConfig};

fn scene_file(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("rcube-force-limit-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn run(scene: &str, hand: &str, duration: f64, set: impl FnOnce(&mut SessionConfig)) -> SessionOutput {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    (cfg.duration, cfg.realtime, cfg.keep_telemetry) = (duration, None, true);
    cfg.scene = scene.into();
    cfg.backend = BackendConfig::twin(TwinConfig { hand: HandScript::parse(hand).unwrap(), ..TwinConfig::default() });
    set(&mut cfg);
    session::run(dev, cfg).expect("the session runs")
}

/// The force on the hand from the torque written: F_R = J⁻ᵀ (τ − τ_g(θ)), in W (N).
fn force_from_torque(dev: &Device, r: &TickRecord) -> Vector3<f64> {
    let th = Vector3::from(r.theta);
    let cfg = Configuration::new(dev, &th);
    let z = Vector3::zeros();
    let tau_g = dynamics::inverse_dynamics_at(dev, &cfg, &z, &z, &z, true);
    let jd = Vector3::from_fn(|i, _| dev.params.legs[i].l1 * cfg.cos[i]);
    dev.c_wr * (Vector3::from(r.torque) - tau_g).component_div(&jd)
}

fn ice(slide_mm: f64, duration_s: f64) -> String {
    Scene::shipped_text("ice")
        .unwrap()
        .replace("slide_mm = 10.0", &format!("slide_mm = {slide_mm}"))
        .replace("duration_s = 0.25", &format!("duration_s = {duration_s}"))
}

#[test]
fn an_ice_slide_s_feed_forward_counts_against_the_force_limit() {
    // The longest, fastest slide a scene may ask for, under a 1 N limit.
    let p = scene_file("ice", &ice(50.0, 0.17));
    let out = run(p.to_str().unwrap(), "stroke:depth=0.02,move=0.3,amplitude=0.03,stroke=1", 1.5, |c| {
        c.safety.max_force = 1.0;
    });
    let dev = prototype();
    let worst = out.telemetry.iter().map(|r| force_from_torque(&dev, r).norm()).fold(0.0, f64::max);
    assert!(worst <= 1.0 + 1e-9, "{worst} N on the hand under a 1 N limit");
    assert!(worst > 0.9, "the slide pushed ({worst} N)");
    // The summary says what was commanded.
    assert!((out.summary["max_force_n"].as_f64().unwrap() - worst).abs() < 1e-9);
    std::fs::remove_dir_all(p.parent().unwrap()).ok();
}

#[test]
fn slides_too_long_or_too_fast_for_a_hand_are_refused_at_load() {
    let e = Scene::from_toml_str(&ice(1e6, 0.25), "long.toml").unwrap_err().to_string();
    assert!(e.contains("ice.slide_mm") && e.contains("at most 50 mm"), "{e}");
    let e = Scene::from_toml_str(&ice(40.0, 0.15), "fast.toml").unwrap_err().to_string();
    assert!(e.contains("ice.duration_s") && e.contains("m/s²") && e.contains("at least"), "{e}");
}

#[test]
fn a_saturated_command_keeps_gravity_compensation_whole() {
    // A stiff spring far off the centre saturates the motors: what is left after τ_g is the
    // command scaled, so it pushes along the commanded force (not off in another direction).
    let out = run("spring", "hold", 0.3, |c| {
        (c.anchor, c.stiffness, c.damping) = (Some([0.05, 0.02, 0.0]), Some(1e6), Some(0.0));
        // The spring asks for a large force from the first tick: engage it at once (ramped in
        // over no time), rather than wait for a small force (the start-up rule), to saturate
        // from the start.
        c.safety = SafetyConfig {
            max_force: 50.0,
            start_force: f64::INFINITY,
            ramp_in: 0.0,
            max_torque: [1.0; 3],
            ..SafetyConfig::for_device(&prototype())
        };
    });
    let dev = prototype();
    let mut saturated = 0;
    for r in out.telemetry.iter().filter(|r| r.torque_scale < 1.0 && r.torque_scale > 0.0) {
        saturated += 1;
        let f = force_from_torque(&dev, r);
        let cmd = Vector3::from(r.force_cmd_w);
        let cos = f.dot(&cmd) / (f.norm() * cmd.norm());
        assert!(cos > 1.0 - 1e-9, "tick {}: applied {f:?} against commanded {cmd:?}", r.tick);
        // Each motor within the limit in force (max_torque, lowered as its winding heats).
        let peak = dev.params.motors.as_ref().unwrap().peak_torque;
        assert!(r.torque_limit.iter().all(|l| *l <= peak), "{:?}", r.torque_limit);
        assert!((0..3).all(|i| r.torque[i].abs() <= r.torque_limit[i] * (1.0 + 1e-12)), "{:?} {:?}", r.torque, r.torque_limit);
    }
    assert!(saturated > 100, "{saturated} saturated ticks");
}

#[test]
fn forces_whose_squares_overflow_are_limited_not_dropped() {
    // A wall of 1e200 N/m: any penetration gives a force whose square overflows.
    let text = Scene::shipped_text("wall").unwrap().replace("stiffness_n_per_m = 500.0", "stiffness_n_per_m = 1e200");
    let p = scene_file("stiff", &text);
    let out = run(p.to_str().unwrap(), "push:depth=0.02,move=0.3,hold=0.3", 0.8, |_| {});
    let dev = prototype();
    let worst = out.telemetry.iter().map(|r| force_from_torque(&dev, r).norm()).fold(0.0, f64::max);
    assert!((worst - 4.0).abs() < 1e-6, "the wall pushes with the 4 N limit: {worst}");
    // It holds the hand better than the shipped 500 N/m wall under the same push.
    let pen = out.summary["max_penetration_mm"].as_f64().unwrap();
    let soft = run("wall", "push:depth=0.02,move=0.3,hold=0.3", 0.8, |_| {}).summary["max_penetration_mm"].as_f64().unwrap();
    assert!(pen < soft, "penetration {pen} mm, the 500 N/m wall's {soft} mm");
    // An external force of 1e200 N, likewise (held: no watchdog over this short run).
    let out = run("external", "hold", 0.4, |c| {
        c.force = Some([1e200, -1e200, 0.0]);
        c.safety.watchdog_timeout = 0.5;
    });
    let last = force_from_torque(&dev, out.telemetry.last().unwrap());
    assert!((last.norm() - 4.0).abs() < 1e-6, "{last:?}");
    assert!(out.faults.is_empty(), "{:?}", out.faults);
    std::fs::remove_dir_all(p.parent().unwrap()).ok();
}
