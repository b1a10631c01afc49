//! The session schema derived from the configuration types: each setting's default (the
//! device's), unit, range and help are in it, and every refusal of a setting names its key
//! path, the value and the rule, whether the schema's validator refuses it or a rule in code
//! (the device's ratings). A setting added to a copy of the schema is held to its range by
//! the same validator.

use crate::common::prototype;

use rcube_runtime::schema;
use rcube_runtime::session::{self, SessionConfig};
use rcube_runtime::{RuntimeError, SafetyConfig};
use serde_json::{json, Value};

/// The refusal of `changes` over the defaults: read, then run stepped.
fn refusal(changes: Value) -> rcube_runtime::SettingError {
    let dev = prototype();
    let mut all = json!({"realtime": null, "duration": 0.01});
    for (k, v) in changes.as_object().unwrap() {
        all[k] = v.clone();
    }
    match SessionConfig::from_json(&dev, &all).and_then(|cfg| session::run(dev.clone(), cfg)) {
        Err(RuntimeError::Setting(e)) => e,
        other => panic!("{changes}: not refused as a setting: {:?}", other.map(|o| o.summary)),
    }
}

#[test]
fn the_schema_has_each_setting_s_default_unit_range_and_help() {
    let dev = prototype();
    let s = SessionConfig::schema(&dev);
    let safety = &s["properties"]["safety"]["properties"];
    let max_force = &safety["max_force"];
    assert_eq!(max_force["unit"], "N");
    assert_eq!(max_force["exclusiveMinimum"], 0);
    assert_eq!(max_force["default"], 4.0);
    assert!(max_force["description"].as_str().unwrap().starts_with("Largest force applied to the hand"));
    // The device's defaults: the prototype's torque limit is its motors' peak (it has a thermal model).
    let peak = dev.params.motors.as_ref().unwrap().peak_torque;
    assert_eq!(safety["max_torque"]["default"], json!([peak, peak, peak]));
    assert_eq!(safety["max_joint_acceleration"]["default"], json!(rcube_runtime::safety::acceleration_bound(&dev)));
    let rate = &s["properties"]["servo"]["properties"]["rate_hz"];
    assert_eq!((rate["minimum"].as_f64(), rate["maximum"].as_f64(), rate["unit"].as_str()), (Some(100.0), Some(1e5), Some("Hz")));
    assert_eq!(rate["default"], 10_000.0);
    // Into the backend's twin variant: the hand and the twin's settings with their defaults.
    let twin = s["properties"]["backend"]["oneOf"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["properties"].get("twin").is_some())
        .expect("a twin variant");
    let twin = &twin["properties"]["twin"]["properties"];
    assert_eq!(twin["hand"]["default"], "free");
    assert_eq!(twin["max_step"]["default"], 50e-6);
    let glitch = &twin["faults"]["properties"]["encoder_glitch"];
    let glitch = glitch.get("anyOf").map_or(glitch, |a| &a[0]);
    assert_eq!(glitch["properties"]["motor"]["maximum"], 3);
    assert_eq!(glitch["properties"]["t"]["unit"], "s");
    // Every safety setting has its help, from its doc comment.
    for (k, v) in safety.as_object().unwrap() {
        assert!(v["description"].as_str().is_some_and(|d| d.len() > 10), "safety.{k} has no help");
    }
    assert_eq!(
        safety.as_object().unwrap().len(),
        serde_json::to_value(SafetyConfig::for_device(&dev)).unwrap().as_object().unwrap().len()
    );
    // The defaults themselves pass the schema.
    schema::validate(&s, &SessionConfig::new(&dev).to_json()).unwrap();
}

#[test]
fn every_hostile_setting_is_refused_naming_its_key_value_and_rule() {
    for (changes, message) in [
        (json!({"safety": {"max_force": "inf"}}), "safety.max_force = inf: at most what the motors' peak torque gives at the handle, 55.4 N"),
        (json!({"safety": {"max_force": 1e9}}), "safety.max_force = 1e9: at most what the motors' peak torque gives at the handle, 55.4 N"),
        (
            json!({"safety": {"max_torque": [1e9, 1e9, 1e9]}}),
            "safety.max_torque = [1e9, 1e9, 1e9]: at most the motors' peak torque, 3.6 N·m, for each motor: motor 1's 1000000000 N·m is over",
        ),
        (
            json!({"safety": {"max_velocity": "inf"}}),
            "safety.max_velocity = inf: finite and at most the motors' top speed at the handle, 4.08 m/s",
        ),
        (
            json!({"safety": {"max_joint_acceleration": 1e12}}),
            "safety.max_joint_acceleration = 1e12: at most ten times what the motors and a hand can give",
        ),
        (json!({"safety": {"hall_tolerance": 5.0}}), "safety.hall_tolerance = 5: more than 0 and at most 1 hall states"),
        (json!({"safety": {"start_force": -1.0}}), "safety.start_force = -1: at least 0 N"),
        (json!({"safety": {"overrun_fraction": 1.5}}), "safety.overrun_fraction = 1.5: more than 0 and less than 1"),
        (json!({"safety": {"max_stall": 0.0}}), "safety.max_stall = 0: more than 0 and at most 1 s"),
        (json!({"safety": {"overrun_window": 1e9}}), "safety.overrun_window = 1e9: more than 0 and at most 60 s"),
        (json!({"safety": {"stop_ramp": 10.0}}), "safety.stop_ramp = 10: more than 0 and at most 0.5 s"),
        (json!({"safety": {"max_stale_readings": -1}}), "safety.max_stale_readings = -1: at least 0"),
        (json!({"safety": {"max_forse": 3.0}}), "safety.max_forse = 3: unknown setting: use one of "),
        (json!({"safety": {"wall_damping": "soft"}}), "safety.wall_damping = \"soft\": must be a finite number"),
        (json!({"servo": {"rate_hz": "NaN"}}), "servo.rate_hz = NaN: must be a finite number"),
        (json!({"duration": -1.0}), "duration = -1: more than 0 s"),
        (json!({"backend": {"twin": {"faults": {"stuck_encoder": {"t": 0.0, "motor": 4}}}}}), "backend.twin.faults.stuck_encoder.motor = 4: at least 1 and at most 3"),
        (json!({"backend": {"twin": {"wiring": {"dead_pot": 0}}}}), "backend.twin.wiring.dead_pot = 0: at least 1 and at most 3"),
        (json!({"backend": {"twin": {"initial_theta": [2.0, 0.0, 0.0]}}}), "backend.twin.initial_theta[0] = 2: within the joint limits"),
        (json!({"backend": {"twin": {"arm": {"mass": -1.0}}}}), "backend.twin.arm.mass = -1: at least 0 kg"),
        (json!({"backend": {"twin": {"hand": "pusj"}}}), "backend.twin.hand = \"pusj\": unknown hand script"),
        (json!({"servo": {"velocity": {"method": "foaw", "noise_counts": 1e9}}}), "servo.velocity.noise_counts = 1e9: at least 0.01 and at most 1000 counts"),
        (json!({"realtime": {"overrun": "fast"}}), "realtime.overrun = \"fast\": must be "),
        (json!({"schedule": [{"t": 0.001, "stiffness": -3.0}]}), "schedule[0].stiffness = -3: at least 0 N/m"),
        (json!({"scene": "wall", "stiffness": 3.0}), "stiffness = 3: does not apply to the \"wall\" scene"),
    ] {
        let e = refusal(changes.clone());
        assert!(e.to_string().starts_with(message), "{changes}: {e}\n  wanted: {message}");
        assert!(!e.key.is_empty() && !e.value.is_empty() && !e.rule.is_empty(), "{e:?}");
    }
}

#[test]
fn a_setting_added_to_a_copy_of_the_schema_is_held_to_its_range() {
    let dev = prototype();
    let mut copy = SessionConfig::schema(&dev);
    copy["properties"]["safety"]["properties"]["max_jerk"] = json!({
        "type": "number", "exclusiveMinimum": 0, "maximum": 1e4, "unit": "m/s³",
        "description": "the largest jerk of the handle", "default": 100.0,
    });
    let merged = SessionConfig::merged(&dev, &json!({"safety": {"max_jerk": 2e6}}));
    let e = schema::validate(&copy, &merged).unwrap_err();
    assert_eq!(
        (e.key.as_str(), e.value.as_str(), e.rule.as_str()),
        ("safety.max_jerk", "2000000", "more than 0 and at most 10000 m/s³")
    );
    let ok = SessionConfig::merged(&dev, &json!({"safety": {"max_jerk": 50.0}}));
    schema::validate(&copy, &ok).unwrap();
    // The real schema does not know it.
    let e = SessionConfig::read(ok, &SessionConfig::type_schema()).unwrap_err();
    assert_eq!(e.key, "safety.max_jerk");
    assert!(e.rule.starts_with("unknown setting: use one of ") && e.rule.contains("max_force, "), "{e}");
}

#[test]
fn homing_and_self_test_settings_are_refused_by_their_key() {
    use rcube_runtime::startup::{HomingConfig, SelftestConfig};
    let h = HomingConfig { torque: 5.0, ..HomingConfig::default() };
    assert_eq!(h.check().unwrap_err().to_string(), "torque = 5: more than 0 and at most 1 N·m");
    let h = HomingConfig { speed: 6.0, ..HomingConfig::default() };
    assert_eq!(h.check().unwrap_err().to_string(), "speed = 6: below max_speed, 5 rad/s");
    let s = SelftestConfig { homing: HomingConfig { rate_hz: 50.0, ..HomingConfig::default() }, ..SelftestConfig::default() };
    assert_eq!(
        s.check().unwrap_err().at("selftest").to_string(),
        "selftest.homing.rate_hz = 50: at least 100 and at most 10000 Hz"
    );
}
