//! Live sessions on the twin in real time: the state read while the loop runs, each command
//! reaching the loop (an external force and its watchdog, a scene switch by name and by text,
//! gravity compensation, a hold, the operating modes, a clear), commands that are refused and
//! change nothing, and the handle's buttons and presence switch from hand scripts.
//!
//! These run at 1 kHz with a long `max_stall`: the tests share two cores with each other, and
//! they are about the commands, not the loop's timing (servo_loop.rs and the benchmarks are).

use crate::common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use common::prototype;
use rcube_model::Device;
use rcube_runtime::control::Mode;
use rcube_runtime::live::{self, Cause, LiveSession, OperatingState};
use rcube_runtime::render::{FieldParams, PassivityPolicy};
use rcube_runtime::session::{BackendConfig, SessionConfig};
use rcube_runtime::{HandScript, TwinConfig};

fn config(dev: &Device, hand: &str) -> SessionConfig {
    let mut cfg = SessionConfig::new(dev);
    cfg.duration = 30.0;
    cfg.servo.rate_hz = 1000.0;
    cfg.safety.max_stall = 0.5;
    cfg.safety.overrun_fraction = 0.9;
    cfg.backend = BackendConfig::twin(TwinConfig { hand: HandScript::parse(hand).unwrap(), ..TwinConfig::default() });
    cfg
}

fn start(dev: Arc<Device>, cfg: SessionConfig) -> LiveSession {
    let s = live::start(dev, cfg).expect("a live session starts");
    wait_until(&s, 2.0, |st| st.rec.tick > 10);
    s
}

/// Wait until the state satisfies `ok` (panics after `secs`).
fn wait_until(s: &LiveSession, secs: f64, ok: impl Fn(&live::LiveState) -> bool) -> live::LiveState {
    let t0 = Instant::now();
    loop {
        let st = s.state();
        if ok(&st) {
            return st;
        }
        assert!(t0.elapsed().as_secs_f64() < secs, "not reached in {secs} s; last state {st:?}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[test]
fn an_external_force_reaches_the_hand_and_the_watchdog_ramps_it_out_when_it_stops() {
    let dev = prototype();
    let s = start(dev.clone(), config(&dev, "hold"));
    // Streamed at 200 Hz for 0.6 s (ramp_in is 0.1 s): the applied force is the command.
    let t0 = Instant::now();
    let mut seen = 0.0f64;
    while t0.elapsed() < Duration::from_millis(600) {
        s.set_force([0.0, 0.0, 2.0]).unwrap();
        std::thread::sleep(Duration::from_millis(5));
        if t0.elapsed() > Duration::from_millis(300) {
            seen = seen.max(s.state().rec.force_cmd_w[2]);
        }
    }
    let st = s.state();
    assert!((st.rec.force_w[2] - 2.0).abs() < 0.05, "applied force {:?}", st.rec.force_w);
    assert!((seen - 2.0).abs() < 1e-12, "commanded {seen}");
    assert!(st.external_applied_ns >= st.written_ns.saturating_sub(20_000_000), "{st:?}");
    // Then silence: past the 50 ms timeout the force ramps out over 100 ms.
    std::thread::sleep(Duration::from_millis(300));
    let st = s.state();
    assert!(st.rec.force_w[2].abs() < 0.05 && st.rec.external_scale == 0.0, "{:?}", st.rec);
    let out = s.stop().unwrap();
    let faults: Vec<&str> = out.faults.iter().map(|f| f.kind.name()).collect();
    assert_eq!(faults, ["watchdog"], "{faults:?}");
}

#[test]
fn scenes_switch_by_name_and_by_text_and_a_bad_one_changes_nothing() {
    let dev = prototype();
    // The wall is passive from 1339 Hz on.
    let mut cfg = config(&dev, "hold");
    cfg.servo.rate_hz = 2000.0;
    let s = start(dev.clone(), cfg);
    let start_scene = s.state().scene;
    s.set_scene("wall", FieldParams::default(), PassivityPolicy::Refuse).unwrap();
    let wall = s.params().scene;
    assert_ne!(wall, start_scene);
    wait_until(&s, 1.0, |st| st.scene == wall);
    let text = "format_version = 1\nname = \"one sphere\"\n[[object]]\ntype = \"sphere\"\ncenter_mm = [0, 0, -40]\nradius_mm = 10\nstiffness_n_per_m = 300\n";
    s.set_scene(text, FieldParams::default(), PassivityPolicy::Refuse).unwrap();
    let sphere = s.params().scene;
    wait_until(&s, 1.0, |st| st.scene == sphere);
    // The same text again is the same slot.
    s.set_scene(text, FieldParams::default(), PassivityPolicy::Refuse).unwrap();
    assert_eq!(s.params().scene, sphere);
    for (bad, cause) in [
        ("no-such-scene", Cause::BadScene),
        ("[[object]]\ntype = \"sphere\"\n", Cause::BadScene),
        (&text.replace("300", "1e9") as &str, Cause::BadScene),
    ] {
        let e = s.set_scene(bad, FieldParams::default(), PassivityPolicy::Refuse).unwrap_err();
        assert_eq!(e.cause, cause, "{bad}: {e}");
        assert_eq!(s.params().scene, sphere, "{bad}: the scene did not change");
    }
    // More distinct scenes than the table holds: the least recently used give way.
    for k in 0..(live::link::MAX_SCENES + 20) {
        let t = text.replace("radius_mm = 10", &format!("radius_mm = {}", 5.0 + k as f64 * 0.01));
        s.set_scene(&t, FieldParams::default(), PassivityPolicy::Refuse).unwrap();
        if k % 64 == 0 {
            let want = s.params().scene;
            wait_until(&s, 1.0, |st| st.scene == want);
        }
    }
    let last = s.params().scene;
    wait_until(&s, 1.0, |st| st.scene == last);
    assert_eq!(s.state().rec.latched_faults, 0);
    // Built-in parameters: a spring with its anchor. At this session's 2 kHz the filtered
    // difference's factor on damping is 0.32: 0.5 N·s/m counts as 0.16 against the device's 0.24
    // and is passive; 5 N·s/m is not, and is refused under the refusing policy, naming it.
    let p = FieldParams { anchor: Some([0.0, 0.0, 0.01]), stiffness: Some(100.0), damping: Some(5.0) };
    let e = s.set_scene("spring", p, PassivityPolicy::Refuse).unwrap_err();
    assert!(e.message.contains("|B| = 5 N·s/m") && e.message.contains("not passive"), "{e:?}");
    let p = FieldParams { damping: Some(0.5), ..p };
    s.set_scene("spring", p, PassivityPolicy::Refuse).unwrap();
    let spring = s.params().scene;
    wait_until(&s, 1.0, |st| st.scene == spring);
    s.stop().unwrap();
}

#[test]
fn a_hold_brings_the_free_handle_to_its_target() {
    let dev = prototype();
    let s = start(dev.clone(), config(&dev, "free"));
    let centre = dev.c_wr * dev.workspace_center();
    let target = [centre[0] + 0.01, centre[1] - 0.005, centre[2] + 0.005];
    s.hold(target, None, None).unwrap();
    let st = wait_until(&s, 3.0, |st| {
        let p = st.rec.pos_w;
        norm([p[0] - target[0], p[1] - target[1], p[2] - target[2]]) < 0.002
    });
    assert!(st.hold_anchor.is_some());
    // Outside the workspace, not finite, too stiff: refused, the hold unchanged.
    let far = [centre[0] + 0.2, centre[1], centre[2]];
    assert_eq!(s.hold(far, None, None).unwrap_err().cause, Cause::OutOfReach);
    assert_eq!(s.hold([f64::NAN, 0.0, 0.0], None, None).unwrap_err().cause, Cause::NonFinite);
    assert_eq!(s.hold(target, Some(1e12), None).unwrap_err().cause, Cause::Absurd);
    assert_eq!(s.params().hold.unwrap().target, target);
    s.release().unwrap();
    wait_until(&s, 1.0, |st| st.hold_anchor.is_none());
    s.stop().unwrap();
}

#[test]
fn modes_disable_pause_and_enable_the_force() {
    let dev = prototype();
    let s = start(dev.clone(), config(&dev, "hold"));
    let hold = |s: &LiveSession| {
        for _ in 0..40 {
            s.set_force([1.5, 0.0, 0.0]).unwrap();
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    hold(&s);
    assert!((s.state().rec.force_w[0] - 1.5).abs() < 0.05);
    s.set_mode(Mode::Paused).unwrap();
    hold(&s);
    let st = s.state();
    assert_eq!(st.operating_state(), OperatingState::Paused);
    // Paused: no force on the hand, the mechanism still held up (torque = gravity's).
    assert!(norm(st.rec.force_w) < 0.05, "{:?}", st.rec.force_w);
    assert!(norm(st.rec.torque) > 1e-3, "{:?}", st.rec.torque);
    s.set_mode(Mode::Disabled).unwrap();
    hold(&s);
    let st = s.state();
    assert_eq!(st.operating_state(), OperatingState::Disabled);
    assert_eq!(st.rec.torque, [0.0; 3]);
    s.set_mode(Mode::Enabled).unwrap();
    hold(&s);
    let st = s.state();
    assert_eq!(st.operating_state(), OperatingState::Enabled);
    assert!((st.rec.force_w[0] - 1.5).abs() < 0.05, "{:?}", st.rec.force_w);
    // Gravity compensation off: the torque is the force's alone.
    s.set_gravity_compensation(false).unwrap();
    wait_until(&s, 1.0, |st| !st.gravity_compensation);
    s.stop().unwrap();
}

#[test]
fn hostile_forces_are_refused_and_change_nothing() {
    let dev = prototype();
    let s = start(dev.clone(), config(&dev, "hold"));
    let seq = s.set_force([0.0, 0.0, 1.0]).unwrap();
    for (f, cause) in [
        ([f64::NAN, 0.0, 0.0], Cause::NonFinite),
        ([0.0, f64::INFINITY, 0.0], Cause::NonFinite),
        ([0.0, 0.0, 1e6], Cause::Absurd),
        ([1e200, 1e200, 1e200], Cause::Absurd),
    ] {
        assert_eq!(s.set_force(f).unwrap_err().cause, cause, "{f:?}");
    }
    let p = s.params();
    assert_eq!(p.external.unwrap().seq, seq);
    assert_eq!(p.external.unwrap().force, [0.0, 0.0, 1.0]);
    // Within ten times the limit, the safety layer limits it.
    for _ in 0..60 {
        s.set_force([0.0, 0.0, 5.0 * s.limits.max_force]).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let st = s.state();
    assert!((norm(st.rec.force_w) - s.limits.max_force).abs() < 0.05 * s.limits.max_force, "{:?}", st.rec.force_w);
    s.stop().unwrap();
}

#[test]
fn a_velocity_fault_is_cleared_and_an_encoder_fault_is_not() {
    let dev = prototype();
    let mut cfg = config(&dev, "push:depth=0.015,move=0.3,hold=20");
    cfg.safety.max_velocity = 0.02;
    let s = start(dev.clone(), cfg);
    wait_until(&s, 3.0, |st| st.operating_state() == OperatingState::Fault);
    // The push is over after 0.3 s: the handle is still, the fault may go.
    std::thread::sleep(Duration::from_millis(800));
    s.clear().unwrap();
    let st = wait_until(&s, 1.0, |st| st.operating_state() == OperatingState::Enabled);
    assert_eq!(st.rec.latched_faults, 0);
    s.stop().unwrap();

    let mut cfg = config(&dev, "hold");
    let mut tc = rcube_runtime::TwinBackend::config(&cfg.backend.settings).unwrap();
    tc.faults.stuck_encoder = Some(rcube_runtime::StuckEncoder { t: 0.2, motor: 1 });
    tc.hand = HandScript::parse("circle:radius=0.02,period=1").unwrap();
    cfg.backend = BackendConfig::twin(tc);
    let s = start(dev.clone(), cfg);
    wait_until(&s, 5.0, |st| st.operating_state() == OperatingState::Fault);
    let e = s.clear().unwrap_err();
    assert_eq!(e.cause, Cause::Refused);
    assert!(e.message.contains("may not be cleared"), "{e}");
    assert_eq!(s.state().operating_state(), OperatingState::Fault);
    assert_eq!(s.state().rec.torque, [0.0; 3]);
    s.stop().unwrap();
}

#[test]
fn buttons_from_a_hand_script_reach_the_state() {
    let dev = prototype();
    let s = start(dev.clone(), config(&dev, "hold:press=1@0.3-0.6,press=2@0.5-0.9"));
    let st = wait_until(&s, 2.0, |st| st.rec.buttons == 0b11);
    assert!(st.rec.time >= 0.5 && st.rec.time < 0.6, "{}", st.rec.time);
    wait_until(&s, 2.0, |st| st.rec.buttons == 0b10);
    wait_until(&s, 2.0, |st| st.rec.buttons == 0 && st.rec.time > 0.9);
    assert_eq!(s.state().rec.presence, -1, "the prototype has no presence switch");
    s.stop().unwrap();
}

#[test]
fn with_a_presence_switch_force_reaches_the_hand_only_while_it_is_held() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../devices/prototype.toml")).unwrap();
    let text = text.replace("presence_switch = false", "presence_switch = true");
    let dev = Arc::new(rcube_model::device_file::from_toml_str(&text, "prototype with a presence switch").unwrap());
    let s = start(dev.clone(), config(&dev, "hold:release=0.6-1.2"));
    let push = |s: &LiveSession, until: f64| loop {
        s.set_force([0.0, 0.0, 1.0]).unwrap();
        std::thread::sleep(Duration::from_millis(5));
        if s.state().rec.time > until {
            return s.state();
        }
    };
    let st = push(&s, 0.5);
    assert_eq!(st.rec.presence, 1);
    assert!((st.rec.force_w[2] - 1.0).abs() < 0.05, "{:?}", st.rec.force_w);
    let st = push(&s, 0.9);
    assert_eq!(st.rec.presence, 0);
    assert!(norm(st.rec.force_w) < 0.05, "{:?}", st.rec.force_w);
    assert!(norm(st.rec.torque) > 1e-3, "gravity compensation holds the handle");
    let st = push(&s, 1.6);
    assert_eq!(st.rec.presence, 1);
    assert!((st.rec.force_w[2] - 1.0).abs() < 0.05, "{:?}", st.rec.force_w);
    s.stop().unwrap();
}

#[test]
fn a_live_session_refuses_what_it_cannot_do() {
    let dev = prototype();
    let mut cfg = config(&dev, "hold");
    cfg.realtime = None;
    assert!(live::start(dev.clone(), cfg).err().unwrap().to_string().contains("real time"));
    let mut cfg = config(&dev, "hold");
    cfg.keep_telemetry = true;
    assert!(live::start(dev.clone(), cfg).err().unwrap().to_string().contains("telemetry"));
    // Started, its first tick has run: the state is the loop's, not a default.
    let s = live::start(dev.clone(), config(&dev, "hold")).unwrap();
    let st = s.state();
    assert!(st.written_ns != 0 && st.operating_state() == OperatingState::Enabled, "{st:?}");
    s.stop().unwrap();
    // A session that ended refuses commands.
    let mut cfg = config(&dev, "hold");
    cfg.duration = 0.2;
    let s = live::start(dev.clone(), cfg).unwrap();
    std::thread::sleep(Duration::from_millis(600));
    assert!(s.finished());
    assert_eq!(s.set_force([0.0; 3]).unwrap_err().cause, Cause::Refused);
    let out = s.stop().unwrap();
    assert!(out.stats.ticks >= 190, "{}", out.stats.ticks);
}

#[test]
fn a_client_presses_the_twins_buttons_and_more_than_the_device_has_is_refused() {
    let dev = prototype();
    let s = start(dev.clone(), config(&dev, "free"));
    s.press(&[false, true]).unwrap();
    wait_until(&s, 1.0, |st| st.rec.buttons == 0b10);
    // The prototype has two buttons: a third is refused and the press stays as it was.
    assert_eq!(s.press(&[true, true, true]).unwrap_err().cause, Cause::OutOfReach);
    std::thread::sleep(Duration::from_millis(20));
    assert_eq!(s.state().rec.buttons, 0b10);
    s.press(&[]).unwrap();
    wait_until(&s, 1.0, |st| st.rec.buttons == 0);
    s.stop().unwrap();
}

#[test]
fn the_state_shows_the_proxy_and_penetration_and_the_scene_can_be_drawn() {
    let dev = prototype();
    let s = start(dev.clone(), config(&dev, "free"));
    // (Not passive at these tests' 1 kHz: a warning, and the hold's damping keeps it calm.)
    s.set_scene("wall", FieldParams::default(), PassivityPolicy::Warn).unwrap();
    let drawing = rcube_runtime::render::drawing(&s.scene().expect("a scene is rendered"));
    assert_eq!(drawing["name"], "wall");
    let wall = &drawing["objects"][0];
    assert_eq!(wall["type"], "plane");
    let wall_z = wall["point"][2].as_f64().unwrap();
    assert_eq!(wall["normal"][2], 1.0);
    // Held 10 mm below the wall's surface by the hold's spring: the wall pushes back, the handle
    // sinks in a little, the proxy stays on the surface.
    let centre = dev.c_wr * dev.workspace_center();
    s.hold([centre[0], centre[1], centre[2] + wall_z - 0.01], None, None).unwrap();
    let st = wait_until(&s, 4.0, |st| st.rec.contacts == 1 && st.rec.penetration > 2e-4 && !st.hold_moving);
    std::thread::sleep(Duration::from_millis(300));
    let st2 = s.state();
    assert_eq!(st2.rec.contacts, 1, "contact lost while held into the wall: {st:?}");
    let r = st2.rec;
    assert!((r.proxy_w[2] - (centre[2] + wall_z)).abs() < 1e-6, "proxy {:?} wall at {}", r.proxy_w, centre[2] + wall_z);
    assert!((r.penetration - (r.proxy_w[2] - r.pos_w[2])).abs() < 1e-9, "{r:?}");
    assert!(r.penetration < 0.01, "{}", r.penetration);
    s.stop().unwrap();
}

#[test]
fn buttons_are_pressed_on_the_twin_only() {
    // A playback has the recorded hand's buttons: a client's press is refused there.
    let dev = prototype();
    let dir = std::env::temp_dir().join(format!("rcube-live-press-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rec.mcap");
    let mut rec = config(&dev, "free");
    rec.realtime = None;
    rec.duration = 1.0;
    rec.record = Some(path.clone());
    rcube_runtime::session::run(dev.clone(), rec).unwrap();
    let mut cfg = config(&dev, "free");
    cfg.backend = BackendConfig::playback(path.clone());
    let s = live::start(dev.clone(), cfg).unwrap();
    let e = s.press(&[true]).unwrap_err();
    assert_eq!(e.cause, Cause::Refused, "{e:?}");
    assert!(e.message.contains("simulated device only"), "{}", e.message);
    assert_eq!(s.params().press, 0);
    // The loop's greatest lateness over its last complete window is reported.
    let st = wait_until(&s, 2.0, |st| st.rec.tick > 2 * u64::from(live::LATE_WINDOW));
    assert!(st.late_peak >= 0.0 && st.late_peak.is_finite(), "{}", st.late_peak);
    s.stop().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_hand_over_to_another_commander_blends_the_force_instead_of_jumping() {
    // A second client took the lease and sent −3 N against the first's +3 N: a 6 N jump in one
    // tick. Handed over, the loop blends from the applied force to the new one's. (A live
    // session keeps no telemetry: the state is sampled, each sample with its tick.)
    let dev = prototype();
    let s = start(dev.clone(), config(&dev, "hold"));
    let mut seen: Vec<(u64, f64)> = Vec::new();
    let stream = |f: f64, ms: u64, seen: &mut Vec<(u64, f64)>| {
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_millis(ms) {
            s.set_force([0.0, 0.0, f]).unwrap();
            for _ in 0..5 {
                let r = s.state().rec;
                seen.push((r.tick, r.force_cmd_w[2]));
                std::thread::sleep(Duration::from_micros(700));
            }
        }
    };
    stream(3.0, 400, &mut seen);
    assert!(seen.iter().any(|&(_, f)| (f - 3.0).abs() < 1e-9), "+3 N applied");
    let handed = seen.len();
    s.hand_over().unwrap();
    stream(-3.0, 500, &mut seen);
    s.stop().unwrap();
    assert!(seen[handed..].iter().any(|&(_, f)| (f + 3.0).abs() < 1e-9), "−3 N reached");
    // 6 N over TAKEOVER_RAMP (0.2 s) at 1 kHz: at most 0.03 N a tick, between any two samples.
    let per_tick = 6.0 / (rcube_runtime::control::TAKEOVER_RAMP * 1000.0) * 1.01;
    for w in seen[handed.saturating_sub(1)..].windows(2) {
        let ((t0, f0), (t1, f1)) = (w[0], w[1]);
        let ticks = t1.saturating_sub(t0).max(1) as f64;
        assert!((f1 - f0).abs() <= per_tick * ticks + 1e-9, "{f0} N at tick {t0}, {f1} N at tick {t1}");
    }
    // And it did blend: samples strictly between the two forces, over about the ramp.
    let between: Vec<u64> = seen[handed..].iter().filter(|&&(_, f)| f > -2.9 && f < 2.9).map(|&(t, _)| t).collect();
    let span = between.last().unwrap() - between.first().unwrap();
    assert!((120..=220).contains(&span), "blended over {span} ticks");
}
