//! The session schema and the session around the loop: the configuration serialises and reads
//! back, unknown settings are refused by name, a recording replays from Rust alone under its
//! own settings, a newer recording format is refused by its version, any `HapticDevice` can be
//! driven and is left at zero torque and disabled, a scene index past the table is a fault,
//! the external force adds to the scene, and the memory lock is shared between sessions.

use crate::common;

use std::sync::{Arc, Mutex};

use common::{builtin, prototype, reading};
use rcube_model::Vector3;
use rcube_runtime::config::{CONFIG_KEY, FORMAT_KEY};
use rcube_runtime::hal::clock::Clock;
use rcube_runtime::record::McapFile;
use rcube_runtime::session::{self, BackendConfig, SessionConfig};
use rcube_runtime::{
    ControlParams, DeviceFault, External, FaultKind, HandScript, HapticDevice, JointReading, RuntimeError, Safety, SafetyConfig,
    ScheduleEntry, Servo, ServoConfig, Twin, TwinConfig,
};
use serde_json::json;

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("rcube-session-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("run.mcap")
}

fn spring_session() -> SessionConfig {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.duration = 0.3;
    cfg.realtime = None;
    cfg.keep_telemetry = true;
    cfg.scene = "spring".into();
    cfg.stiffness = Some(250.0);
    cfg.schedule = vec![ScheduleEntry { t: 0.15, stiffness: Some(320.0), ..ScheduleEntry::default() }];
    cfg.backend =
        BackendConfig::twin(TwinConfig { hand: HandScript::parse("push:move=0.1,hold=0.1").unwrap(), ..TwinConfig::default() });
    cfg
}

#[test]
fn the_configuration_serialises_and_reads_back() {
    let dev = prototype();
    let cfg = spring_session();
    let back = SessionConfig::from_json(&dev, &cfg.to_json()).unwrap();
    assert_eq!(back, cfg);
    // Only what changes needs saying; the rest are the device's defaults.
    let some = SessionConfig::from_json(&dev, &json!({"scene": "wall", "backend": {"twin": {"friction": false}}})).unwrap();
    let mut want = SessionConfig::new(&dev);
    want.scene = "wall".into();
    want.backend = BackendConfig::twin(TwinConfig { friction: false, ..TwinConfig::default() });
    assert_eq!(some, want);
    // Another backend replaces the twin whole.
    let pb = SessionConfig::from_json(&dev, &json!({"backend": {"playback": "x.mcap"}})).unwrap();
    assert_eq!(pb.backend, BackendConfig::playback("x.mcap"));
    // Non-finite forces and limits travel as words.
    let nan = SessionConfig::from_json(&dev, &json!({"force": ["NaN", 0.0, "-inf"], "safety": {"max_force": "inf"}})).unwrap();
    assert!(nan.force.unwrap()[0].is_nan() && nan.force.unwrap()[2] == f64::NEG_INFINITY);
    assert_eq!(nan.safety.max_force, f64::INFINITY);
    assert_eq!(SessionConfig::from_json(&dev, &nan.to_json()).unwrap().safety.max_force, f64::INFINITY);
}

#[test]
fn unknown_or_mistyped_settings_are_refused_by_name() {
    let dev = prototype();
    for (changes, names) in [
        (json!({"scenee": "wall"}), "scenee"),
        (json!({"safety": {"max_forse": 3.0}}), "max_forse"),
        (json!({"backend": {"twin": {"hand": "pusj"}}}), "pusj"),
        (json!({"schedule": [{"t": 0.1, "stifness": 3.0}]}), "stifness"),
        (json!({"duration": "long"}), "long"),
        (json!({"safety": {"max_stale_readings": 1e12}}), "safety.max_stale_readings"),
        (json!({"backend": {"twin": {"hand": {"csv": {"t": [0.0, 1.0], "p": [[0.0, 0.0, 0.0]]}}}}}), "2 times but 1 positions"),
    ] {
        let e = SessionConfig::from_json(&dev, &changes).unwrap_err().to_string();
        assert!(e.contains(names), "{e}");
    }
    let mut cfg = spring_session();
    cfg.schedule[0].anchor = None;
    cfg.scene = "wall".into();
    cfg.stiffness = None;
    cfg.schedule[0].stiffness = Some(3.0);
    match session::run(dev, cfg).err().expect("refused") {
        RuntimeError::Setting(e) => {
            assert_eq!(e.key, "schedule[0].stiffness");
            assert_eq!(e.value, "3");
            assert_eq!(e.to_string(), "schedule[0].stiffness = 3: does not apply to the \"wall\" scene");
        }
        other => panic!("{other}"),
    }
}

#[test]
fn a_recording_replays_from_rust_alone_under_its_own_settings() {
    let path = temp("replay");
    let mut cfg = spring_session();
    cfg.record = Some(path.clone());
    let out = session::run(prototype(), cfg.clone()).unwrap();
    let again = SessionConfig::from_recording(&prototype(), &path).unwrap();
    assert_eq!(again.backend, BackendConfig::playback(path.clone()));
    assert_eq!((again.scene.as_str(), again.stiffness, again.schedule.clone()), ("spring", Some(250.0), cfg.schedule));
    let pb = session::run(prototype(), again).unwrap();
    let recorded: Vec<[f64; 3]> = out.telemetry.iter().map(|r| r.torque).collect();
    assert_eq!(pb.rows("written").unwrap(), &recorded[..], "the same torques, tick for tick");
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn a_recording_of_a_newer_format_is_refused_naming_its_version() {
    let path = temp("newer");
    let meta = [(FORMAT_KEY.to_string(), "99".to_string()), (CONFIG_KEY.to_string(), "{}".to_string())].into_iter().collect();
    let mut f = McapFile::create(&path, &meta, true).unwrap();
    f.write_ticks(&[rcube_runtime::TickRecord::default()]).unwrap();
    f.finish(0.0, &json!({})).unwrap();
    let e = SessionConfig::from_recording(&prototype(), &path).unwrap_err();
    assert!(matches!(&e, RuntimeError::RecordingVersion { version, .. } if version == "99"), "{e}");
    assert!(e.to_string().contains("recording format version 99"), "{e}");
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

/// A device that only says what it was told, in a log the test keeps.
#[derive(Default)]
struct Log {
    enabled: bool,
    last: [f64; 3],
    writes: u32,
}

struct Logging {
    twin: Twin,
    log: Arc<Mutex<Log>>,
}

impl HapticDevice for Logging {
    fn enable(&mut self) -> Result<(), DeviceFault> {
        self.log.lock().unwrap().enabled = true;
        self.twin.enable()
    }
    fn disable(&mut self) {
        self.log.lock().unwrap().enabled = false;
        self.twin.disable()
    }
    fn read(&mut self) -> Result<JointReading, DeviceFault> {
        self.twin.read()
    }
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault> {
        let mut l = self.log.lock().unwrap();
        l.last = *torque;
        l.writes += 1;
        self.twin.write(torque)
    }
    fn name(&self) -> &'static str {
        "logging"
    }
    fn checked(&self) -> bool {
        true
    }
}

#[test]
fn any_device_can_be_driven_and_is_left_at_zero_torque_and_disabled() {
    let log = Arc::new(Mutex::new(Log::default()));
    let dev = prototype();
    let cfg = spring_session();
    let (l, d) = (log.clone(), dev.clone());
    let out = session::run_on(dev, cfg, &session::Stop::new(), move |clock| Logging {
        twin: Twin::new(d, TwinConfig::default(), clock),
        log: l,
    })
    .unwrap();
    assert_eq!(out.summary["backend"], "logging");
    // It declares no drive watchdog of its own: the session says what that means.
    assert!(out.warnings.iter().any(|w| w.contains("backend logging declares no drive watchdog")), "{:?}", out.warnings);
    let l = log.lock().unwrap();
    assert!(l.writes >= 3000, "{} writes", l.writes);
    assert_eq!((l.enabled, l.last), (false, [0.0; 3]));
}

#[test]
fn dropping_the_servo_leaves_zero_torque_and_the_device_disabled() {
    let log = Arc::new(Mutex::new(Log::default()));
    let dev = prototype();
    let clock = Clock::simulated();
    let mut device = Logging { twin: Twin::new(dev.clone(), TwinConfig::default(), clock.clone()), log: log.clone() };
    device.enable().unwrap();
    let params =
        ControlParams { external: Some(External { force: [0.0, 0.0, 2.0], seq: 0, watchdog: None }), ..ControlParams::default() };
    let (_input, output) = triple_buffer::triple_buffer(&params);
    let mut servo =
        Servo::new(dev.clone(), device, output, None, Safety::new(SafetyConfig::for_device(&dev), &dev), ServoConfig::default())
            .with_scenes(vec![builtin("free")]);
    for k in 0..3000u64 {
        clock.set_ns(k * 100_000);
        servo.tick(k as f64 * 1e-4, 0.0);
    }
    assert_ne!(log.lock().unwrap().last, [0.0; 3], "the device pushes");
    drop(servo);
    let l = log.lock().unwrap();
    assert_eq!((l.enabled, l.last), (false, [0.0; 3]));
}

#[test]
fn a_scene_index_past_the_table_is_a_latched_fault() {
    let dev = prototype();
    let clock = Clock::simulated();
    let mut twin = Twin::new(dev.clone(), TwinConfig::default(), clock.clone());
    twin.enable().unwrap();
    let (_input, output) = triple_buffer::triple_buffer(&ControlParams { scene: 3, ..ControlParams::default() });
    let mut servo =
        Servo::new(dev.clone(), twin, output, None, Safety::new(SafetyConfig::for_device(&dev), &dev), ServoConfig::default())
            .with_scenes(vec![builtin("spring")]);
    let rec = servo.tick(0.0, 0.0);
    assert_eq!(rec.torque, [0.0; 3]);
    let f = servo.safety().faults().next().expect("a fault");
    assert_eq!((f.kind, f.value), (FaultKind::InvalidCommand, 3.0));
    assert!(f.to_string().contains("no scene 3"), "{f}");
}

#[test]
fn the_external_force_adds_to_what_the_scene_renders() {
    // The spring at rest at the centre renders nothing: the command is the external force; off
    // the centre it is the spring's plus the external force.
    let dev = prototype();
    let mut cfg = spring_session();
    cfg.schedule.clear();
    cfg.force = Some([0.0, 0.5, 0.0]);
    cfg.backend =
        BackendConfig::twin(TwinConfig { hand: HandScript::from(rcube_runtime::twin::Motion::Hold), ..TwinConfig::default() });
    let out = session::run(dev.clone(), cfg).unwrap();
    let centre = dev.c_wr * dev.workspace_center();
    for r in out.telemetry.iter().step_by(97) {
        let spring: Vec<f64> = (0..3).map(|i| -250.0 * (r.pos_w[i] - centre[i]) - 2.0 * r.vel_w[i]).collect();
        for i in 0..3 {
            let ext = [0.0, 0.5, 0.0][i];
            assert!((r.force_cmd_w[i] - (spring[i] + ext)).abs() < 1e-12, "tick {}: {:?}", r.tick, r.force_cmd_w);
        }
    }
}

#[test]
fn the_memory_lock_is_held_while_any_session_holds_it() {
    let opts = rcube_runtime::RealTime { fifo_priority: None, latency_qos: false, ..Default::default() };
    let before = rcube_runtime::rt::memory_lock_holders();
    let (a, ga) = rcube_runtime::rt::request(&opts);
    if !a.memory_locked {
        // Without the privilege to lock memory there is nothing to share; the count stays.
        assert_eq!(rcube_runtime::rt::memory_lock_holders(), before);
        return;
    }
    let (b, gb) = rcube_runtime::rt::request(&opts);
    assert!(b.memory_locked);
    assert_eq!(rcube_runtime::rt::memory_lock_holders(), before + 2);
    drop(ga);
    assert_eq!(rcube_runtime::rt::memory_lock_holders(), before + 1, "the second session keeps its lock");
    drop(gb);
    assert_eq!(rcube_runtime::rt::memory_lock_holders(), before);
}

#[test]
fn every_schema_name_list_is_complete() {
    let names = SessionConfig::names();
    let shipped = names["shipped_scenes"].as_array().unwrap().len();
    assert_eq!(shipped, rcube_runtime::render::Scene::shipped_names().len());
    let safety: Vec<String> = names["safety"].as_object().unwrap().keys().cloned().collect();
    let mut keys: Vec<String> =
        serde_json::to_value(SafetyConfig::for_device(&prototype())).unwrap().as_object().unwrap().keys().cloned().collect();
    keys.sort();
    assert_eq!(safety, keys, "every safety setting has its help");
    let summary = session::run(prototype(), spring_session()).unwrap().summary;
    let mut got: Vec<&str> = summary.as_object().unwrap().keys().map(String::as_str).collect();
    let mut want: Vec<&str> = session::SUMMARY_KEYS.iter().map(|(k, _)| *k).collect();
    got.sort();
    want.sort();
    assert_eq!(got, want, "SUMMARY_KEYS lists the summary");
}

#[test]
fn sessions_too_long_or_with_impossible_faults_are_refused_before_they_run() {
    let dev = prototype();
    let refused = |changes: serde_json::Value| match session::run(dev.clone(), SessionConfig::from_json(&dev, &changes).unwrap())
    {
        Err(RuntimeError::Setting(e)) => (e.key.clone(), e.to_string()),
        other => panic!("not refused: {:?}", other.map(|o| o.summary)),
    };
    let (setting, message) = refused(json!({"duration": 1e9, "realtime": null}));
    assert_eq!(setting, "duration");
    assert!(message.starts_with("duration = 1e9: duration × rate at most 2e8 ticks"), "{message}");
    assert!(message.contains("1.000e13 ticks at 10000 Hz are too many"), "{message}");
    let glitch = json!({"t": 0.0, "motor": 1, "counts": i64::MAX});
    // Refused as the configuration is read (the schema's range), and so by a session built in code.
    let changes = json!({"duration": 0.01, "realtime": null, "backend": {"twin": {"faults": {"encoder_glitch": glitch}}}});
    match SessionConfig::from_json(&dev, &changes) {
        Err(RuntimeError::Setting(e)) => assert_eq!(e.key, "backend.twin.faults.encoder_glitch.counts"),
        other => panic!("not refused: {other:?}"),
    }
    let mut cfg = SessionConfig::from_json(&dev, &json!({"duration": 0.01, "realtime": null})).unwrap();
    cfg.backend = BackendConfig::twin(TwinConfig {
        faults: rcube_runtime::FaultPlan {
            encoder_glitch: Some(rcube_runtime::EncoderGlitch { t: 0.0, motor: 1, counts: i64::MAX }),
            ..Default::default()
        },
        ..TwinConfig::default()
    });
    match session::run(dev.clone(), cfg) {
        Err(RuntimeError::Setting(e)) => assert_eq!(e.key, "backend.twin.faults.encoder_glitch.counts"),
        other => panic!("not refused: {:?}", other.map(|o| o.summary)),
    }
}

#[test]
fn a_schedule_of_thousands_of_distinct_scenes_builds_one_table_entry_each() {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.scene = "spring".into();
    cfg.schedule = (0..5000)
        .map(|k| ScheduleEntry { t: k as f64 * 1e-4, stiffness: Some(100.0 + (k % 2500) as f64), ..ScheduleEntry::default() })
        .collect();
    let plan = session::plan(&dev, &cfg).unwrap();
    // The initial default spring, then 2500 stiffnesses, each once.
    assert_eq!(plan.scenes.len(), 2501);
    assert_eq!(plan.schedule[2500].1.scene, plan.schedule[0].1.scene);
}

#[test]
fn safety_limits_above_the_device_s_ratings_and_rates_out_of_range_are_refused() {
    let dev = prototype();
    for (changes, setting, says) in [
        (json!({"safety": {"max_force": "inf"}}), "safety.max_force", "safety.max_force = inf: at most what the motors' peak torque gives"),
        (json!({"safety": {"max_force": 1e9}}), "safety.max_force", "safety.max_force = 1e9: at most what the motors' peak torque gives at the handle, 55.4 N"),
        (
            json!({"safety": {"max_torque": [1e9, 0.6, 0.6]}}),
            "safety.max_torque",
            "safety.max_torque = [1e9, 0.6, 0.6]: at most the motors' peak torque, 3.6 N·m, for each motor: motor 1's 1000000000 N·m is over",
        ),
        (json!({"safety": {"max_velocity": "inf"}}), "safety.max_velocity", "safety.max_velocity = inf: finite and at most the motors' top speed"),
        (json!({"safety": {"max_joint_acceleration": 1e9}}), "safety.max_joint_acceleration", "safety.max_joint_acceleration = 1e9: at most ten times"),
        (json!({"servo": {"rate_hz": 1e-9}}), "servo.rate_hz", "servo.rate_hz = 1e-9: at least 100 and at most 100000 Hz"),
        (json!({"servo": {"rate_hz": 1e7}}), "servo.rate_hz", "servo.rate_hz = 1e7: at least 100 and at most 100000 Hz"),
    ] {
        let cfg = SessionConfig::from_json(&dev, &json!({"realtime": null, "duration": 0.01})).unwrap();
        let mut v = cfg.to_json();
        for (k, x) in changes.as_object().unwrap() {
            for (kk, xx) in x.as_object().unwrap() {
                v[k][kk] = xx.clone();
            }
        }
        // Refused where the configuration is read (the schema's ranges) or before the session
        // runs (the device's ratings); a configuration built in code is held to both.
        match SessionConfig::from_json(&dev, &v).and_then(|cfg| session::run(dev.clone(), cfg)) {
            Err(RuntimeError::Setting(e)) => {
                assert_eq!(e.key, setting);
                assert!(e.to_string().contains(says), "{e}");
            }
            other => panic!("{setting}: not refused: {:?}", other.map(|o| o.summary)),
        }
        let mut cfg = cfg.clone();
        cfg.servo.rate_hz = v["servo"]["rate_hz"].as_f64().unwrap_or(cfg.servo.rate_hz);
        if setting == "servo.rate_hz" {
            match session::run(dev.clone(), cfg) {
                Err(RuntimeError::Setting(e)) => assert_eq!(e.key, setting),
                other => panic!("{setting}: not refused in code: {:?}", other.map(|o| o.summary)),
            }
        }
    }
}

#[test]
fn a_recording_is_not_written_over_an_existing_file_unless_asked() {
    let path = temp("overwrite");
    std::fs::write(&path, b"precious").unwrap();
    let mut cfg = spring_session();
    cfg.record = Some(path.clone());
    let e = session::run(prototype(), cfg.clone()).err().expect("refused").to_string();
    assert!(e.contains("the file exists") && e.contains("overwrite"), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), b"precious", "the file is left as it was");
    cfg.overwrite = true;
    session::run(prototype(), cfg).unwrap();
    assert!(SessionConfig::from_recording(&prototype(), &path).is_ok());
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn hand_scripts_given_twice_too_far_or_too_fast_are_refused() {
    for (spec, says) in [
        ("push:depth=0.01,depth=0.02", "depth given twice"),
        ("push:depth=1000", "within ±0.1 m"),
        ("sine:freq=1e9", "at most 20 Hz"),
        ("circle:period=0.001", "at most 20 times a second"),
        ("stroke:amplitude=-5", "within ±0.1 m"),
    ] {
        let e = HandScript::parse(spec).unwrap_err().to_string();
        assert!(e.contains(says), "{spec}: {e}");
    }
    let e = HandScript::from_csv_str("0,0,0,0\n1,1e6,0,0\n", "far.csv").unwrap_err().to_string();
    assert!(e.contains("far.csv") && e.contains("within ±0.1 m"), "{e}");
}

#[test]
fn every_watchdog_episode_is_a_fault_of_its_own() {
    // The external force is updated until 0.1 s, stops, resumes at 0.3 s and stops again.
    let mut cfg = spring_session();
    cfg.duration = 0.6;
    cfg.scene = "external".into();
    (cfg.stiffness, cfg.force) = (None, Some([0.0, 0.0, 0.5]));
    let upd = |t: f64| ScheduleEntry { t, force: Some([0.0, 0.0, 0.5]), ..ScheduleEntry::default() };
    cfg.schedule = (0..10).map(|k| upd(k as f64 * 0.01)).chain((30..40).map(|k| upd(k as f64 * 0.01))).collect();
    let out = session::run(prototype(), cfg).unwrap();
    let times: Vec<f64> = out.faults.iter().filter(|f| f.kind == FaultKind::Watchdog).map(|f| f.time).collect();
    assert_eq!(times.len(), 2, "{:?}", out.faults);
    assert!((times[0] - 0.14).abs() < 2e-3 && (times[1] - 0.44).abs() < 2e-3, "{times:?}");
}

/// The twin, asking the operator's stop at a set read (as a Ctrl-C in the middle of a run).
struct StopsAt {
    twin: Twin,
    reads: u32,
    at: u32,
    stop: session::Stop,
}

impl HapticDevice for StopsAt {
    fn enable(&mut self) -> Result<(), DeviceFault> {
        self.twin.enable()
    }
    fn disable(&mut self) {
        self.twin.disable()
    }
    fn read(&mut self) -> Result<JointReading, DeviceFault> {
        self.reads += 1;
        if self.reads == self.at {
            self.stop.request();
        }
        self.twin.read()
    }
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault> {
        self.twin.write(torque)
    }
    fn name(&self) -> &'static str {
        "stopping twin"
    }
    fn checked(&self) -> bool {
        true
    }
}

#[test]
fn an_operator_s_stop_ramps_the_force_out_holds_the_handle_then_lets_go() {
    // A hand pressing into the spring; the stop comes at 0.5 s of a 10 s session (10 kHz).
    let dev = prototype();
    let mut cfg = spring_session();
    (cfg.duration, cfg.schedule) = (10.0, Vec::new());
    let path = temp("stop");
    cfg.record = Some(path.clone());
    let stop = session::Stop::new();
    let (s, d) = (stop.clone(), dev.clone());
    let hand = HandScript::parse("push:depth=0.015,move=0.3,hold=20").unwrap();
    let out = session::run_on(dev.clone(), cfg, &stop, move |clock| StopsAt {
        twin: Twin::new(d, TwinConfig { hand, ..TwinConfig::default() }, clock),
        reads: 0,
        at: 5000,
        stop: s,
    })
    .unwrap();
    assert_eq!(out.summary["interrupted"], true);
    let t0 = out.summary["stopped_at_s"].as_f64().unwrap();
    assert!((t0 - 0.5).abs() < 1e-9, "{t0}");
    // The stop completes within about a second: 5 ms, 0.5 s held, 0.5 s ramp.
    let end = out.telemetry.last().unwrap().scheduled;
    assert!((end - (t0 + 1.0)).abs() < 2e-4, "ended at {end}");
    let z = Vector3::zeros();
    for r in &out.telemetry {
        let th = Vector3::from(r.theta);
        let c = rcube_model::Configuration::new(&dev, &th);
        let tau_g = rcube_model::dynamics::inverse_dynamics_at(&dev, &c, &z, &z, &z, true);
        let dt = r.scheduled - t0;
        let fnorm = Vector3::from(r.force_w).norm();
        if dt < 0.0 {
            continue;
        } else if (0.005 - 1e-9..=0.5).contains(&dt) {
            // Force off, gravity compensation held whole.
            assert!(fnorm < 1e-9, "t {}: {fnorm} N on the hand", r.scheduled);
            assert!((Vector3::from(r.torque) - tau_g).norm() < 1e-12, "t {}: {:?}", r.scheduled, r.torque);
        } else if dt > 0.5 {
            let want = (1.0 - (dt - 0.5) / 0.5).clamp(0.0, 1.0);
            assert!((Vector3::from(r.torque) - tau_g * want).norm() < 1e-9, "t {}: {:?}", r.scheduled, r.torque);
        } else {
            // The 5 ms ramp: the force falls linearly.
            assert!(fnorm <= 4.0 * (1.0 - dt / 0.005) + 1e-9, "t {}: {fnorm}", r.scheduled);
        }
    }
    assert_eq!(out.telemetry.last().unwrap().torque, [0.0; 3]);
    // The recording is finished and says so.
    let again = SessionConfig::from_recording(&dev, &path).unwrap();
    assert!((again.duration - out.telemetry.len() as f64 / 10_000.0).abs() < 1e-9);
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn after_a_stall_an_encoder_step_is_judged_against_the_time_it_took() {
    // 0.5 s at 2 kHz, a 0.2 s stall (no tick), 0.3 s more: the circling hand moved the handle
    // far more in the stall than the acceleration bound allows in one period, which is no
    // encoder fault: the bound is scaled by the time the step took.
    let dev = prototype();
    let clock = Clock::simulated();
    let hand = HandScript::parse("circle:radius=0.02,period=0.5").unwrap();
    let mut twin = Twin::new(dev.clone(), TwinConfig { hand, ..TwinConfig::default() }, clock.clone());
    twin.enable().unwrap();
    let (_input, output) = triple_buffer::triple_buffer(&ControlParams::default());
    let safety = Safety::new(SafetyConfig::for_device(&dev), &dev);
    let config = ServoConfig { rate_hz: 2000.0, ..ServoConfig::default() };
    let (producer, mut consumer) = rtrb::RingBuffer::new(4096);
    let mut servo = Servo::new(dev.clone(), twin, output, Some(producer), safety, config).with_scenes(vec![builtin("spring")]);
    let times: Vec<(f64, f64)> =
        (0..1000).map(|k| (k as f64 / 2000.0, 0.0)).chain((0..600).map(|k| (0.7 + k as f64 / 2000.0, 0.0))).collect();
    rcube_runtime::run_stepped_at(&mut servo, &clock, &times, |_, _| {});
    let recs: Vec<_> = std::iter::from_fn(|| consumer.pop().ok()).collect();
    let step = (0..3).map(|i| (recs[1000].theta[i] - recs[999].theta[i]).abs()).fold(0.0, f64::max);
    let cfg = SafetyConfig::for_device(&dev);
    let one_period = 2.0 * dev.encoder_quantum + cfg.max_joint_acceleration * 5e-4 * 5e-4;
    assert!(step > 10.0 * one_period, "the stall moved the handle {step} rad");
    // The stall itself is a fault of the loop's timing (longer than max_stall), not of the encoder.
    let kinds: Vec<_> = servo.safety().faults().map(|f| f.kind).collect();
    assert_eq!(kinds.first(), Some(&FaultKind::LoopStall), "{kinds:?}");
    assert!(!kinds.iter().any(|k| matches!(k, FaultKind::EncoderJump | FaultKind::HallMismatch)), "{kinds:?}");
    // A step as large within one period is still a jump.
    let mut s = Safety::new(SafetyConfig::for_device(&dev), &dev);
    s.check_reading(0.0, &reading(0.0, &[0.0; 3], &[2.5; 3]));
    s.check_reading(5e-4, &reading(5e-4, &[0.0; 3], &[2.5; 3]));
    s.check_reading(1e-3, &reading(1e-3, &[step, 0.0, 0.0], &[2.5; 3]));
    assert_eq!(s.faults().next().map(|f| f.kind), Some(FaultKind::EncoderJump));
}

#[test]
fn the_twin_s_drives_stop_pushing_when_the_loop_stops_writing() {
    let dev = prototype();
    let clock = Clock::simulated();
    let mut twin = Twin::new(dev, TwinConfig { gravity: false, friction: false, ..TwinConfig::default() }, clock.clone());
    twin.enable().unwrap();
    twin.read().unwrap();
    twin.write(&[0.3, 0.0, 0.0]).unwrap();
    clock.set_ns(10_000_000); // 10 ms: within the drives' 20 ms watchdog
    twin.read().unwrap();
    assert!(twin.truth().motor_torque[0] > 0.25, "the command is applied (less the back-EMF derating)");
    clock.set_ns(200_000_000); // 200 ms without a command: a stopped loop
    twin.read().unwrap();
    assert_eq!(twin.truth().motor_torque, [0.0; 3]);
}

#[test]
fn passivity_is_checked_again_at_the_rate_a_slow_loop_achieved() {
    // The wall is passive at 10 kHz; a loop that only reached 500 Hz rendered it with a period
    // twenty times longer, and K_max = 2 (b − |B|)/T falls with it.
    let dev = prototype();
    let cfg = SessionConfig::from_json(&dev, &json!({"scene": "wall", "realtime": null})).unwrap();
    let plan = session::plan(&dev, &cfg).unwrap();
    let at = |rate: f64| {
        session::summary::passivity_at(
            &dev,
            &plan,
            rate,
            &rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 },
        )
    };
    assert_eq!(at(10_000.0)["passive"], json!(true), "{}", at(10_000.0));
    let slow = at(500.0);
    assert_eq!(slow["passive"], json!(false), "{slow}");
    assert!(slow["margin_n_per_m"].as_f64().unwrap() < 0.0);
}

/// The twin with a drive watchdog of its own choosing.
struct Watchdogged(Twin, f64);

impl HapticDevice for Watchdogged {
    fn enable(&mut self) -> Result<(), DeviceFault> {
        self.0.enable()
    }
    fn disable(&mut self) {
        self.0.disable()
    }
    fn read(&mut self) -> Result<JointReading, DeviceFault> {
        self.0.read()
    }
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault> {
        self.0.write(torque)
    }
    fn name(&self) -> &'static str {
        "watchdogged"
    }
    fn checked(&self) -> bool {
        true
    }
    fn watchdog(&self) -> Option<f64> {
        Some(self.1)
    }
}

#[test]
fn a_backend_s_drive_watchdog_must_outlast_two_periods() {
    let dev = prototype();
    for (w, ok) in [(1e-4, false), (0.02, true)] {
        let d = dev.clone();
        let r = session::run_on(dev.clone(), spring_session(), &session::Stop::new(), move |clock| {
            Watchdogged(Twin::new(d, TwinConfig::default(), clock), w)
        });
        match r {
            Ok(out) => {
                assert!(ok, "a {w} s watchdog was accepted");
                assert!(!out.warnings.iter().any(|x| x.contains("watchdog")), "{:?}", out.warnings);
            }
            Err(e) => {
                assert!(!ok, "{e}");
                assert!(e.to_string().contains("drive watchdog of 0.0001 s is shorter than two periods"), "{e}");
            }
        }
    }
}

#[test]
fn a_measured_zwidth_is_reported_beside_the_passivity_bound_at_its_rate_only() {
    let dev = prototype();
    let z = json!({"rate_hz": 10000.0, "points": [[0.0, 9000.0], [0.5, 4000.0]]});
    let changes = json!({"scene": "wall", "duration": 0.05, "realtime": null, "zwidth": z});
    let cfg = SessionConfig::from_json(&dev, &changes).unwrap();
    let out = session::run(dev.clone(), cfg).unwrap();
    let p = &out.summary["passivity"];
    assert_eq!(p["measured_zwidth"], true);
    // The shipped wall: K = 500 N/m, |B| = 0.05 N·s/m, between the grid's points: the lesser.
    assert_eq!(p["elements"][0]["measured_k_max_n_per_m"], 4000.0);
    // Measured at another rate, or with a damping given twice: refused by key.
    for (z, want) in [
        (json!({"rate_hz": 1000.0, "points": [[0.0, 900.0]]}), "zwidth.rate_hz = 1000: the servo rate, 10000 Hz"),
        (json!({"rate_hz": 10000.0, "points": [[0.0, 9.0], [0.0, 8.0]]}), "zwidth.points[1] = 0: each damping once"),
        (json!({"rate_hz": 10000.0, "points": []}), "zwidth.points"),
    ] {
        let e = SessionConfig::from_json(&dev, &json!({"zwidth": z}))
            .map_err(|e| e.to_string())
            .and_then(|cfg| session::plan(&dev, &cfg).map(drop).map_err(|e| e.to_string()))
            .unwrap_err();
        assert!(e.starts_with(want), "{e}");
    }
}
