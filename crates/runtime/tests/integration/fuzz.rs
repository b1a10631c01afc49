//! Every input format fuzzed: device files, scene files, hand scripts and CSV hands,
//! recordings and session settings. Each input either loads or is refused by name (an `Err`);
//! none panics, and what loads is used (a scene rendered, a device's kinematics, a session
//! planned). The inputs are the shipped files mutated: values replaced by hostile ones, lines
//! dropped, doubled or added; recordings with bytes flipped and cut.
//!
//! In the suite each target runs `CASES` cases. With `RCUBE_FUZZ_SECONDS` set (`make bench`),
//! each runs for that long instead and prints its executions and crashes; a crash fails it.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, TestRunner};

use crate::common;
use rcube_model::{device_file, Device, Vector3};
use rcube_runtime::render::{self, Scene, SceneState};
use rcube_runtime::session::{self, SessionConfig};
use rcube_runtime::HandScript;

/// Cases per target in the suite.
const CASES: u32 = 200;

/// What a value may be replaced by: numbers at and past every edge, wrong types, text that is
/// not text, structure where a value goes.
const HOSTILE: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0",
    "-0.0",
    "-1",
    "1e308",
    "-1e308",
    "5e-324",
    "18446744073709551616",
    "3",
    "1.5",
    "\"\"",
    "\"\\u001b[2J\"",
    "\"x\"",
    "true",
    "[]",
    "[[]]",
    "[1, 2, 3]",
    "[nan, 0, 0]",
    "[1e308, 1e308, 1e308]",
    "{}",
    "{ a = 1 }",
    "[0.0, 0.0, 0.0]",
    "\"../../../etc/passwd\"",
    "2026-12-22",
    "'''",
    "\"a\nb\"",
];

/// An edit of a text file, line-wise: (which line, as a fraction; what; which hostile value).
type Edit = (f64, u8, usize);

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec((0.0..1.0f64, 0u8..5, 0..HOSTILE.len()), 1..6)
}

/// `text` with `edits` applied: a line's value replaced, the line dropped or doubled, a hostile
/// line added, or the line cut short.
fn mutated(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for &(at, kind, v) in edits {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let i = ((at * lines.len() as f64) as usize).min(lines.len() - 1);
        let value = HOSTILE[v];
        match kind {
            0 => {
                if let Some((k, _)) = lines[i].split_once('=') {
                    lines[i] = format!("{k}= {value}");
                }
            }
            1 => {
                lines.remove(i);
            }
            2 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            3 => lines.insert(i, format!("k{v} = {value}")),
            _ => {
                let cut = lines[i].len() / 2;
                lines[i] = lines[i].chars().take(cut).collect();
            }
        }
    }
    lines.join("\n")
}

/// Run `f` on values of `strategy`: `CASES` of them, or for `RCUBE_FUZZ_SECONDS`; a panic is a
/// crash (counted, the input shown, the test failed).
fn fuzz<S: Strategy>(name: &str, strategy: S, f: impl Fn(&S::Value)) {
    let seconds = std::env::var("RCUBE_FUZZ_SECONDS").ok().and_then(|s| s.parse::<f64>().ok());
    let mut runner = TestRunner::new(Config { cases: CASES, failure_persistence: None, ..Config::default() });
    let (mut runs, mut crashes, mut first) = (0u64, 0u64, None);
    let t0 = Instant::now();
    let until = Duration::from_secs_f64(seconds.unwrap_or(0.0));
    // The default hook would print every caught panic: quiet while counting.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    while (seconds.is_some() && t0.elapsed() < until) || (seconds.is_none() && runs < CASES as u64) {
        let value = strategy.new_tree(&mut runner).expect("a value").current();
        if catch_unwind(AssertUnwindSafe(|| f(&value))).is_err() {
            crashes += 1;
            first.get_or_insert_with(|| format!("{value:?}"));
        }
        runs += 1;
    }
    std::panic::set_hook(hook);
    if seconds.is_some() {
        println!("fuzz {name}: {runs} executions in {:.1} s, {crashes} crashes", t0.elapsed().as_secs_f64());
    }
    assert_eq!(crashes, 0, "{name}: {crashes} of {runs} inputs panicked; the first: {}", first.unwrap_or_default());
}

#[test]
fn device_files_load_or_are_refused_never_panic() {
    let text = rcube_model::PROTOTYPE_TOML;
    fuzz("device file", edits(), |e| {
        if let Ok(dev) = device_file::from_toml_str(&mutated(text, e), "fuzz.toml") {
            // What loads is used: kinematics and statics at the workspace centre.
            let p = dev.workspace_center();
            let _ = rcube_model::kinematics::inverse(&dev, &p);
            let _ = SessionConfig::new(&dev);
        }
    });
}

#[test]
fn scene_files_load_or_are_refused_and_what_loads_renders() {
    let texts = [
        include_str!("../../../../scenes/wall.toml"),
        include_str!("../../../../scenes/box.toml"),
        include_str!("../../../../scenes/ice.toml"),
        include_str!("../../../../scenes/texture.toml"),
        include_str!("../../../../scenes/magnet.toml"),
        include_str!("../../../../scenes/stick-slip.toml"),
        include_str!("../../../../scenes/viscous.toml"),
    ];
    let input = (0..texts.len(), edits(), prop::collection::vec(prop::array::uniform3(-0.08..0.08f64), 1..8));
    fuzz("scene file", input, |(k, e, points)| {
        if let Ok(scene) = Scene::from_toml_str(&mutated(texts[*k], e), "fuzz.toml") {
            let mut st = SceneState::with_capacity(scene.objects().len());
            st.bind(&scene);
            for (i, p) in points.iter().enumerate() {
                let _ = render::render(&scene, &mut st, Vector3::from(*p), Vector3::zeros(), i as f64 * 1e-4);
            }
        }
    });
}

#[test]
fn hand_scripts_and_csv_hands_parse_or_are_refused() {
    let names = ["free", "hold", "push", "stroke", "circle", "sine", "x.csv", ""];
    let keys =
        ["depth", "move", "hold", "amplitude", "stroke", "radius", "period", "axis", "freq", "press", "release", "presence", "q"];
    let spec = (
        0..names.len(),
        prop::collection::vec((0..keys.len(), 0..HOSTILE.len()), 0..5),
        prop::collection::vec((0.0..1.0f64, 0u8..5, 0..HOSTILE.len()), 0..6),
    );
    let csv = "t,x,y,z\n0,0,0,0\n0.5,0.01,0,-0.01\n1.0,0,0.01,-0.02\n";
    fuzz("hand script", spec, |(n, kv, e)| {
        let args: Vec<String> = kv.iter().map(|(k, v)| format!("{}={}", keys[*k], HOSTILE[*v])).collect();
        let _ = HandScript::parse(&format!("{}:{}", names[*n], args.join(",")));
        if let Ok(h) = HandScript::from_csv_str(&mutated(csv, e), "fuzz.csv") {
            let _ = h.target(0.3);
        }
    });
}

#[test]
fn a_csv_hand_that_jumps_faster_than_a_hand_is_refused() {
    // 90 mm in 1 ms was accepted.
    let e = HandScript::from_csv_str("t,x,y,z\n0,0,0,0\n0.001,0.09,0,0\n", "jump.csv").map(|_| ()).unwrap_err();
    assert_eq!(e.to_string(), "jump.csv: row 2 moves the hand 90.0 mm in 0.0010 s (90.0 m/s): a hand moves at most 5 m/s");
    assert!(HandScript::from_csv_str("t,x,y,z\n0,0,0,0\n0.1,0.05,0,0\n", "slow.csv").is_ok());
}

#[test]
fn session_settings_are_read_or_refused_by_key() {
    let dev = common::prototype();
    let paths = [
        "scene",
        "anchor",
        "stiffness",
        "duration",
        "servo.rate_hz",
        "servo.velocity",
        "safety.max_force",
        "safety.watchdog_timeout",
        "safety.max_stale_readings",
        "safety.stop_hold",
        "safety.start_force",
        "backend.twin.hand",
        "backend.twin.arm.mass",
        "backend.twin.faults",
        "backend.twin.wiring.reversed_motor",
        "schedule",
        "zwidth",
        "record",
        "startup_checks",
        "homing.speed",
    ];
    let values = || {
        prop_oneof![
            any::<f64>().prop_map(serde_json::Value::from),
            any::<i64>().prop_map(serde_json::Value::from),
            "[a-z0-9_.:/=-]{0,12}".prop_map(serde_json::Value::from),
            Just(serde_json::json!(null)),
            Just(serde_json::json!([1e308, -1e308, 0])),
            Just(serde_json::json!({"t": 1e9})),
            Just(serde_json::json!([{"t": -1}])),
        ]
    };
    fuzz("session settings", prop::collection::vec((0..paths.len(), values()), 1..4), |changes| {
        let mut v = serde_json::json!({});
        for (p, value) in changes {
            let mut at = &mut v;
            let parts: Vec<&str> = paths[*p].split('.').collect();
            for key in &parts[..parts.len() - 1] {
                at = at.as_object_mut().unwrap().entry(key.to_string()).or_insert_with(|| serde_json::json!({}));
                if !at.is_object() {
                    *at = serde_json::json!({});
                }
            }
            at[parts[parts.len() - 1]] = value.clone();
        }
        if let Ok(mut cfg) = SessionConfig::from_json(&dev, &v) {
            cfg.record = None;
            let _ = session::plan(&dev, &cfg);
        }
    });
}

#[test]
fn recordings_with_bytes_flipped_or_cut_are_read_or_refused() {
    let dir = std::env::temp_dir().join(format!("rcube-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.mcap");
    common::stepped(
        0.05,
        1000.0,
        |c| {
            c.scene = "wall".into();
            c.record = Some(good.clone());
        },
        rcube_runtime::TwinConfig::default(),
    );
    let bytes = std::fs::read(&good).unwrap();
    let n = bytes.len();
    let input = (prop::collection::vec((0..n, any::<u8>()), 0..8), 0.5..1.0f64);
    let bad = dir.join("bad.mcap");
    let dev: Device = (*common::prototype()).clone();
    fuzz("recording", input, |(flips, keep)| {
        let mut b = bytes.clone();
        for &(i, x) in flips {
            b[i] ^= x;
        }
        b.truncate(((n as f64) * keep) as usize);
        std::fs::write(&bad, &b).unwrap();
        if rcube_runtime::playback::RecordingFile::read(&bad).is_ok() {
            let _ = SessionConfig::from_recording(&dev, &bad);
        }
    });
    std::fs::remove_dir_all(&dir).ok();
}
