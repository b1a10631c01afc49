//! Scenes rendered in the servo loop, through `session::run` stepped: the wall pushes back
//! with its stiffness and is not passed through, a scene comes in through the schedule, the
//! passivity check warns or refuses, and every shipped scene runs.

use crate::common;

use common::prototype;
use rcube_runtime::render::{PassivityPolicy, Scene, Vector3};
use rcube_runtime::session::{self, BackendConfig, SessionConfig, SessionOutput};
use rcube_runtime::{HandScript, ScheduleEntry, TwinConfig};

fn config(scene: &str, hand: &str, duration: f64, rate: f64) -> SessionConfig {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.duration = duration;
    cfg.servo.rate_hz = rate;
    cfg.realtime = None;
    cfg.keep_telemetry = true;
    cfg.scene = scene.into();
    cfg.backend = BackendConfig::twin(TwinConfig { hand: HandScript::parse(hand).unwrap(), ..TwinConfig::default() });
    cfg
}

fn run(cfg: SessionConfig) -> SessionOutput {
    session::run(prototype(), cfg).expect("session runs")
}

fn centre_z() -> f64 {
    let dev = prototype();
    (dev.c_wr * dev.workspace_center())[2]
}

#[test]
fn the_wall_pushes_back_with_its_stiffness() {
    let out = run(config("wall", "push:depth=0.015,move=0.5,hold=1.5", 2.0, 2000.0));
    let s = &out.summary;
    assert_eq!(s["wall_stiffness_n_per_m"].as_f64(), Some(500.0));
    assert_eq!(s["passivity"]["passive"].as_bool(), Some(true), "{}", s["passivity"]);
    let at = out.telemetry.iter().find(|r| r.tick == 3000).unwrap(); // t = 1.5 s, held
    let depth = -0.010 - (at.pos_w[2] - centre_z());
    assert!(depth > 0.0005, "pressing: {depth} m into the wall");
    assert!(
        (at.force_w[2] - 500.0 * depth).abs() < 0.05 + 0.05 * 500.0 * depth,
        "{} N vs k d = {}",
        at.force_w[2],
        500.0 * depth
    );
    let pen = s["max_penetration_mm"].as_f64().unwrap();
    assert!(pen > 0.5 && pen < 10.0, "{pen} mm");
    assert!(s["energy_to_hand_j"].as_f64().unwrap().is_finite());
}

#[test]
fn a_fast_push_does_not_pass_through_the_wall() {
    // The hand target 15 mm beyond the wall in 20 ms (the hand meets it at about 0.35 m/s).
    // No force ramp-in and a 20 N limit, so that the wall acts with its whole stiffness: the
    // handle sinks in as far as the arm's momentum and force take it against 500 N/m, and
    // the proxy stays on the surface (the force is k times the depth below the plane).
    let mut cfg = config("wall", "push:depth=0.025,move=0.02,hold=0.4", 0.6, 5000.0);
    cfg.safety.ramp_in = 0.0;
    cfg.safety.max_force = 20.0;
    let out = run(cfg);
    let mut deepest: f64 = 0.0;
    for r in &out.telemetry {
        let depth = -0.010 - (r.pos_w[2] - centre_z());
        deepest = deepest.max(depth);
        if depth > 0.001 {
            assert!(
                (r.force_cmd_w[2] - 500.0 * depth).abs() < 0.1 + 0.05 * 500.0 * depth,
                "t {}: {} N at {depth} m",
                r.scheduled,
                r.force_cmd_w[2]
            );
        }
        assert!(r.force_cmd_w[2] >= 0.0, "the wall only pushes up");
    }
    assert!(deepest > 0.005 && deepest < 0.020, "deepest {deepest} m");
    let pen = out.summary["max_penetration_mm"].as_f64().unwrap();
    assert!((pen - deepest * 1e3).abs() < 1.0, "{pen} mm vs {} mm", deepest * 1e3);
}

#[test]
fn the_schedule_swaps_a_scene_in() {
    // Swapped in at 0.2 s, before the hand (reaching 15 mm down at 0.6 s) meets the wall at
    // 10 mm (a wall swapped in around the handle would only be felt once it had left it).
    let mut cfg = config("wall", "push:depth=0.015,move=0.6,hold=1", 1.2, 2000.0);
    cfg.scene = "free".into();
    cfg.schedule = vec![ScheduleEntry { t: 0.2, scene: Some("wall".into()), ..ScheduleEntry::default() }];
    let out = run(cfg);
    let before = out.telemetry.iter().find(|r| r.tick == 300).unwrap(); // 0.15 s, free
    let after = out.telemetry.iter().find(|r| r.tick == 2200).unwrap(); // 1.1 s, the wall
    assert!(before.force_w[2].abs() < 0.1, "free: {}", before.force_w[2]);
    assert!(after.force_w[2] > 0.3, "the wall pushes: {}", after.force_w[2]);
}

#[test]
fn a_nonpassive_scene_is_refused_when_asked() {
    let text = Scene::shipped_text("wall").unwrap().replace("stiffness_n_per_m = 500.0", "stiffness_n_per_m = 9000.0");
    let dir = std::env::temp_dir().join(format!("rcube-scenes-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stiff = dir.join("stiff.toml");
    std::fs::write(&stiff, text).unwrap();
    let mut cfg = config(stiff.to_str().unwrap(), "hold", 0.1, 2000.0);
    let warned = run(cfg.clone());
    assert_eq!(warned.summary["passivity"]["passive"].as_bool(), Some(false));
    assert!(warned.summary["passivity"]["margin_n_per_m"].as_f64().unwrap() < 0.0);
    cfg.passivity = PassivityPolicy::Refuse;
    let e = session::run(prototype(), cfg).err().expect("refused").to_string();
    std::fs::remove_dir_all(&dir).ok();
    assert!(e.contains("not passive") && e.contains("object 0 (plane)"), "{e}");
}

#[test]
fn every_shipped_scene_runs_with_every_hand() {
    for scene in Scene::shipped_names() {
        for hand in ["free", "hold", "push", "stroke", "circle", "sine"] {
            let out = run(config(scene, hand, 0.3, 2000.0));
            assert!(out.faults.is_empty(), "{scene} / {hand}: {:?}", out.faults);
            assert!(out.telemetry.iter().all(|r| r.torque.iter().all(|t| t.is_finite())), "{scene} / {hand}");
        }
    }
    let e = session::load_scene("walll").unwrap_err().to_string();
    assert!(e.contains("wall, box, ice"), "{e}");
}

/// A hand that presses 15 mm down over 0.5 s, waits, then slides along x(W) at `speed` (m/s).
fn press_and_slide(speed: f64, slide_time: f64) -> HandScript {
    let mut csv = String::from("t,x,y,z\n0,0,0,0\n0.5,0,0,-0.015\n1.0,0,0,-0.015\n");
    csv += &format!("{},{},0,-0.015\n", 1.0 + slide_time, speed * slide_time);
    HandScript::from_csv_str(&csv, "slide.csv").unwrap()
}

#[test]
fn stick_slip_switches_at_static_friction() {
    // The floor: μ_s = 0.6, μ_d = 0.3. Pressed, then dragged: the tangential force grows while
    // the proxy sticks, lets go at μ_s·N and slides at μ_d·N.
    let mut cfg = config("stick-slip", "hold", 3.0, 2000.0);
    cfg.backend = BackendConfig::twin(TwinConfig { hand: press_and_slide(0.02, 2.0), ..TwinConfig::default() });
    let out = run(cfg);
    let ratio: Vec<(f64, f64)> = out
        .telemetry
        .iter()
        .filter(|r| r.time > 1.0 && r.force_cmd_w[2] > 0.2)
        .map(|r| (r.time, r.force_cmd_w[0].abs() / r.force_cmd_w[2]))
        .collect();
    assert!(ratio.len() > 2000, "in contact while sliding");
    let peak = ratio.iter().map(|p| p.1).fold(0.0, f64::max);
    assert!((peak - 0.6).abs() < 0.02, "sticks up to μ_s: peak |F_t|/F_n = {peak}");
    let sliding = ratio.iter().filter(|p| (p.1 - 0.3).abs() < 0.02).count();
    assert!(sliding > 100, "slides at μ_d: {sliding} ticks");
    // Dragged through the arm's spring, the handle sticks and slips again and again: each time
    // the ratio reaches μ_s it falls to μ_d.
    let mut cycles = 0;
    let mut armed = false;
    for &(_, r) in &ratio {
        if r > 0.58 {
            armed = true;
        } else if armed && (r - 0.3).abs() < 0.02 {
            cycles += 1;
            armed = false;
        }
    }
    assert!(cycles >= 2, "stick-slip cycles: {cycles}");
}

#[test]
fn stroking_the_texture_gives_a_force_at_speed_over_wavelength() {
    let speed = 0.03; // m/s over bumps 3 mm apart: 10 Hz
    let mut cfg = config("texture", "hold", 3.0, 2000.0);
    cfg.backend = BackendConfig::twin(TwinConfig { hand: press_and_slide(speed, 2.0), ..TwinConfig::default() });
    let out = run(cfg);
    let window: Vec<_> = out.telemetry.iter().filter(|r| r.time > 1.5 && r.time < 2.9).collect();
    let dt = window[1].time - window[0].time;
    let span = window.last().unwrap().time - window[0].time;
    let v = (window.last().unwrap().pos_w[0] - window[0].pos_w[0]) / span;
    let fz: Vec<f64> = window.iter().map(|r| r.force_cmd_w[2]).collect();
    let mean = fz.iter().sum::<f64>() / fz.len() as f64;
    let power = |f: f64| {
        let (mut re, mut im) = (0.0, 0.0);
        for (k, x) in fz.iter().enumerate() {
            let ph = std::f64::consts::TAU * f * k as f64 * dt;
            re += (x - mean) * ph.cos();
            im += (x - mean) * ph.sin();
        }
        re * re + im * im
    };
    let freqs: Vec<f64> = (4..=100).map(|k| k as f64 * 0.25).collect(); // 1..25 Hz
    let best = freqs.iter().copied().max_by(|a, b| power(*a).total_cmp(&power(*b))).unwrap();
    let expected = v / 0.003;
    assert!((best - expected).abs() <= 0.75, "spectrum peak {best} Hz, speed/wavelength {expected} Hz (v = {v} m/s)");
}

#[test]
fn objects_touched_at_once_count_their_stiffness_together() {
    use rcube_runtime::render::passivity;
    use rcube_runtime::render::{Object, Scene};
    let dev = common::prototype();
    let plane = || Object::plane(Vector3::new(0.0, 0.0, -0.01), Vector3::new(0.0, 0.0, 1.0), 500.0).unwrap();
    // One 500 N/m plane is passive at 10 kHz; a thousand coincident ones are a 5e5 N/m wall.
    let one = Scene::new("one", "", vec![plane()], vec![]).unwrap();
    assert!(passivity::check_device(
        &one,
        &dev,
        10_000.0,
        rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0),
        None
    )
    .passive());
    let many = Scene::new("many", "", (0..1000).map(|_| plane()).collect(), vec![]).unwrap();
    let r = passivity::check_device(
        &many,
        &dev,
        10_000.0,
        rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0),
        None,
    );
    assert!(!r.passive());
    let e = r.elements.iter().find(|e| e.element.starts_with("1000 objects touched at once")).expect("counted");
    assert_eq!(e.stiffness, 500.0 * 1000.0);
    // Two spheres that overlap by 2 mm: counted; apart: not.
    let sphere = |x: f64| Object::sphere(Vector3::new(x, 0.0, 0.0), 0.02, 400.0);
    let overlapping = Scene::new("two", "", vec![sphere(-0.019), sphere(0.019)], vec![]).unwrap();
    let c = passivity::simultaneous(&overlapping).expect("they overlap");
    assert_eq!((c.objects.clone(), c.stiffness), (vec![0, 1], 800.0));
    let apart = Scene::new("apart", "", vec![sphere(-0.03), sphere(0.03)], vec![]).unwrap();
    assert_eq!(passivity::simultaneous(&apart), None);
    // Overlaps the grid misses: a lens between two 4 mm spheres 6 mm apart, off the grid's
    // points, and two 0.8 mm plates crossing.
    let small = |x: f64| Object::sphere(Vector3::new(x, 0.0037, 0.0041), 0.004, 3000.0);
    let lens = Scene::new("lens", "", vec![small(-0.003), small(0.003)], vec![]).unwrap();
    assert_eq!(passivity::simultaneous(&lens).map(|c| c.stiffness), Some(6000.0));
    let plate = |a: f64| Object::cuboid(Vector3::new(0.0013, 0.0027, -0.0331), Vector3::new(0.03, 0.0008, 0.03), a, 3000.0);
    let crossing = Scene::new("plates", "", vec![plate(0.0), plate(std::f64::consts::FRAC_PI_2)], vec![]).unwrap();
    assert_eq!(passivity::simultaneous(&crossing).map(|c| c.stiffness), Some(6000.0));
    assert!(!passivity::check_device(
        &crossing,
        &dev,
        10_000.0,
        rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0),
        None
    )
    .passive());
    // No shipped scene has objects that overlap (their passivity is that of each object).
    for name in Scene::shipped_names() {
        assert_eq!(passivity::simultaneous(&Scene::shipped(name).unwrap()), None, "{name}");
    }
}

#[test]
fn a_scene_too_heavy_for_the_rate_is_refused_at_load_naming_the_rate_it_fits() {
    // 5000 spheres: about 252 µs a tick, over the 30 µs a 10 kHz tick allows; fits at 1 kHz.
    let mut text = String::from("format_version = 1\nname = \"crowd\"\n");
    for k in 0..5000 {
        let (x, y) = ((k % 70) as f64 * 2.0 - 70.0, (k / 70) as f64 * 2.0 - 70.0);
        text.push_str(&format!(
            "[[object]]\ntype = \"sphere\"\ncenter_mm = [{x}, {y}, -40.0]\nradius_mm = 0.5\nstiffness_n_per_m = 300.0\n"
        ));
    }
    let dir = std::env::temp_dir().join(format!("rcube-heavy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("crowd.toml");
    std::fs::write(&path, text).unwrap();
    let scene = path.to_str().unwrap();
    let Err(e) = session::run(common::prototype(), config(scene, "hold", 0.01, 10_000.0)) else { panic!("ran at 10 kHz") };
    let e = e.to_string();
    assert!(e.contains("5000 objects") && e.contains("over the budget of 30.00 µs at 10000 Hz"), "{e}");
    assert!(e.contains("it fits at a rate of 1190 Hz or less"), "{e}");
    let out = session::run(common::prototype(), config(scene, "hold", 0.01, 1000.0)).expect("runs at 1 kHz");
    assert_eq!(out.summary["ticks"], 10);
    // One mesh of 5000 long triangles that all overlap: the hierarchy cannot separate them and
    // every query visits thousands; a closed 100k-triangle surface costs a few microseconds.
    use rcube_runtime::render::cost::{check_budget, tick_cost};
    use rcube_runtime::render::Object;
    let n = 5000usize;
    let mut v = Vec::new();
    let mut t = Vec::new();
    for k in 0..n {
        let a = k as f64 * std::f64::consts::PI / n as f64;
        let (c, s) = (a.cos(), a.sin());
        let i = v.len() as u32;
        v.extend([
            Vector3::new(0.04 * c, 0.04 * s, -0.03),
            Vector3::new(-0.04 * c, -0.04 * s, -0.03),
            Vector3::new(0.0, 0.0, -0.03 - 0.001 * (1.0 + (k % 7) as f64)),
        ]);
        t.push([i, i + 1, i + 2]);
    }
    let chords = Scene::new("chords", "", vec![Object::mesh(v, &t, 300.0).unwrap()], vec![]).unwrap();
    let e = check_budget(&chords, 10_000.0).unwrap_err();
    assert!(e.contains("chords") && e.contains("over the budget"), "{e}");
    let surface = Scene::new(
        "surface",
        "",
        vec![Object {
            shape: rcube_runtime::render::geometry::Shape::Mesh(bumpy(160)),
            ..Object::sphere(Vector3::zeros(), 0.01, 300.0)
        }],
        vec![],
    )
    .unwrap();
    assert!(tick_cost(&surface) < 15e-6, "{} s", tick_cost(&surface));
    check_budget(&surface, 10_000.0).unwrap();
    // Every shipped scene fits at 10 kHz.
    for name in Scene::shipped_names() {
        check_budget(&Scene::shipped(name).unwrap(), 10_000.0).unwrap();
    }
    std::fs::remove_dir_all(dir).ok();
}

use crate::shapes;

fn bumpy(rings: usize) -> rcube_runtime::render::geometry::Mesh {
    shapes::bumpy_sphere(rings, 0.04)
}

/// The drawing a view gets of a scene: every object with its shape's numbers as the scene
/// holds them, every field's anchor, and a scene's id that changes with the scene.
#[test]
fn a_scene_is_drawn_as_its_objects_and_fields() {
    use rcube_runtime::render::{drawing, Shape};
    let text = r#"
format_version = 1
name = "drawn"
[[object]]
type = "box"
center_mm = [0.0, 0.0, -20.0]
size_mm = [40.0, 30.0, 10.0]
rotation_deg = 30.0
stiffness_n_per_m = 1500.0
[[object]]
type = "sphere"
center_mm = [10.0, 0.0, 0.0]
radius_mm = 8.0
stiffness_n_per_m = 800.0
[[field]]
type = "magnet"
point_mm = [0.0, 5.0, 0.0]
radius_mm = 10.0
stiffness_n_per_m = 100.0
"#;
    let scene = Scene::from_toml_str(text, "drawn.toml").unwrap_or_else(|e| panic!("{e}"));
    let d = drawing(&scene);
    assert_eq!(d["name"], "drawn");
    assert_eq!(d["id"], scene.id());
    let objects = d["objects"].as_array().unwrap();
    assert_eq!(objects.len(), scene.objects().len());
    let Shape::Box(b) = &scene.objects()[0].shape else { panic!("a box") };
    assert_eq!(objects[0]["type"], "box");
    assert_eq!(objects[0]["half"], serde_json::json!(b.half.as_slice()));
    assert_eq!(objects[0]["angle"].as_f64().unwrap(), b.angle);
    assert_eq!(objects[0]["stiffness"], 1500.0);
    assert_eq!(objects[1]["type"], "sphere");
    assert_eq!(objects[1]["radius"].as_f64().unwrap(), 0.008);
    assert_eq!(d["fields"][0]["type"], "magnet");
    assert_eq!(d["fields"][0]["point"][1].as_f64().unwrap(), 0.005);
    // Every shipped scene draws, object for object; a scene loaded again is a new scene.
    for name in rcube_runtime::render::scene_names() {
        let s = rcube_runtime::session::plan::scene_of(name, &Default::default()).unwrap();
        let d = drawing(&s);
        assert_eq!(d["objects"].as_array().unwrap().len(), s.objects().len(), "{name}");
        assert_eq!(d["fields"].as_array().unwrap().len(), s.fields().len(), "{name}");
    }
    assert_ne!(drawing(&Scene::from_toml_str(text, "again.toml").unwrap())["id"], d["id"]);
}
