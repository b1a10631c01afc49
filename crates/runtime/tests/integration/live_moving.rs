//! A live session's driven objects: an application moving a scene's plate at 100 Hz through
//! `move_object` (the loop takes the updates without a lock and interpolates between them),
//! and the updates it refuses: an unknown object, one the scene does not let move, values that
//! are not finite, too far or too fast, and a flood.
//!
//! At 1 kHz with a long `max_stall`, as live.rs, for the same reason.

use crate::common;

use std::time::{Duration, Instant};

use common::prototype;
use rcube_runtime::live::{self, Cause};
use rcube_runtime::render::{FieldParams, PassivityPolicy, Quaternion, Vector3};
use rcube_runtime::session::{BackendConfig, SessionConfig};
use rcube_runtime::{HandScript, TwinConfig};

const PLATE: &str = r#"
format_version = 1
name = "moving plate"

[[object]]
type = "box"
name = "plate"
center_mm = [0, 0, -30]
size_mm = [60, 60, 4]
stiffness_n_per_m = 300
damping_n_s_per_m = 1
motion = { type = "driven", max_speed_mm_s = 200 }

[[object]]
type = "sphere"
name = "still"
center_mm = [40, 40, 40]
radius_mm = 5
stiffness_n_per_m = 300
"#;

#[test]
fn an_application_lifts_a_driven_plate_into_the_held_handle_and_bad_updates_are_refused() {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.duration = 30.0;
    cfg.servo.rate_hz = 1000.0;
    cfg.safety.max_stall = 0.5;
    cfg.safety.overrun_fraction = 0.9;
    cfg.backend = BackendConfig::twin(TwinConfig { hand: HandScript::parse("free").unwrap(), ..TwinConfig::default() });
    let s = live::start(dev.clone(), cfg).expect("a live session starts");
    s.set_scene(PLATE, FieldParams::default(), PassivityPolicy::Warn).unwrap();
    let centre = dev.c_wr * dev.workspace_center();
    s.hold([centre[0], centre[1], centre[2]], None, None).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(s.state().rec.contacts, 0, "the plate starts 28 mm below the handle");
    // The application lifts the plate's centre from −30 mm to +2 mm (its top face 4 mm above the
    // hold's target) at 40 mm/s, sending its pose at 100 Hz.
    let t0 = Instant::now();
    let mut top;
    loop {
        let t = t0.elapsed().as_secs_f64();
        let z = (-0.030 + 0.04 * t).min(0.002);
        s.move_object("plate", Vector3::new(0.0, 0.0, z), None, None).unwrap();
        top = z + 0.002;
        if t > 1.2 {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(300));
    let r = s.state().rec;
    assert_eq!(r.contacts, 1, "the plate pushes the handle: {r:?}");
    assert!(
        (r.proxy_w[2] - (centre[2] + top)).abs() < 1e-6,
        "the proxy rides on the plate's top: {:?}, top {}",
        r.proxy_w,
        centre[2] + top
    );
    assert!(r.pos_w[2] < r.proxy_w[2], "the hand is held under the surface, pushed up");

    let refused = |what: &str, cause: Cause, words: &str, e: Result<(), live::CommandError>| {
        let e = e.expect_err(what);
        assert_eq!(e.cause, cause, "{what}: {e}");
        assert!(e.message.contains(words), "{what}: {e}");
    };
    std::thread::sleep(Duration::from_millis(5));
    refused(
        "unknown",
        Cause::BadScene,
        "has no such object (its objects: plate, still)",
        s.move_object("lid", Vector3::zeros(), None, None),
    );
    refused("static", Cause::BadScene, "does not let it move", s.move_object("still", Vector3::zeros(), None, None));
    refused("index", Cause::BadScene, "has no such object", s.move_object("7", Vector3::zeros(), None, None));
    refused("NaN", Cause::NonFinite, "finite", s.move_object("plate", Vector3::new(f64::NAN, 0.0, 0.0), None, None));
    refused(
        "inf",
        Cause::NonFinite,
        "finite",
        s.move_object("plate", Vector3::zeros(), None, Some(Vector3::new(f64::INFINITY, 0.0, 0.0))),
    );
    refused("far", Cause::Absurd, "more than 1 m", s.move_object("plate", Vector3::new(5.0, 0.0, 0.0), None, None));
    refused(
        "fast",
        Cause::Absurd,
        "faster than the object's 0.2 m/s",
        s.move_object("plate", Vector3::zeros(), None, Some(Vector3::new(0.5, 0.0, 0.0))),
    );
    refused(
        "zero quaternion",
        Cause::Absurd,
        "quaternion",
        s.move_object("plate", Vector3::zeros(), Some(Quaternion::new(0.0, 0.0, 0.0, 0.0)), None),
    );
    // By index, then at once again: a flood.
    s.move_object("0", Vector3::new(0.0, 0.0, top - 0.002), None, None).unwrap();
    refused(
        "flood",
        Cause::Refused,
        "updates a second per object",
        s.move_object("plate", Vector3::new(0.0, 0.0, 0.0), None, None),
    );
    std::thread::sleep(Duration::from_millis(200));
    let after = s.state().rec;
    assert_eq!(after.contacts, 1, "the refused updates changed nothing: {after:?}");
    assert!((after.proxy_w[2] - (centre[2] + top)).abs() < 1e-6, "{:?}", after.proxy_w);
    s.stop().unwrap();
}
