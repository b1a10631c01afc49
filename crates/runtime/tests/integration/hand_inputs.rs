//! Hand scripts' digital inputs: buttons pressed over intervals, the presence switch let go,
//! CSV input columns; what they read back as, what is refused, and a session refusing a button
//! the device does not have.

use crate::common;

use rcube_runtime::session::{self, BackendConfig, SessionConfig};
use rcube_runtime::{HandScript, TwinConfig};

#[test]
fn presses_and_releases_are_read_over_their_intervals() {
    let h = HandScript::parse("push:depth=0.01,press=1@2.5-3.0,press=2@2.8-4,press=1@5-5.5,release=1-1.5").unwrap();
    assert_eq!(h.inputs(2.4), (0, true));
    assert_eq!(h.inputs(2.5), (0b01, true));
    assert_eq!(h.inputs(2.9), (0b11, true));
    assert_eq!(h.inputs(3.0), (0b10, true), "an interval is [from, to)");
    assert_eq!(h.inputs(5.2), (0b01, true));
    assert_eq!(h.inputs(1.2), (0, false));
    assert_eq!(h.highest_button(), 2);
    // The spec reads back to the same script, and so does its serde form.
    assert_eq!(HandScript::parse(&h.to_string()).unwrap(), h);
    let json = serde_json::to_string(&h).unwrap();
    assert_eq!(serde_json::from_str::<HandScript>(&json).unwrap(), h);
    let never = HandScript::parse("hold:presence=0").unwrap();
    assert_eq!(never.inputs(0.0), (0, false));
    assert_eq!(HandScript::parse("free").unwrap().to_string(), "free");
}

#[test]
fn csv_columns_carry_buttons_and_presence() {
    let text = "t,x,y,z,button2,presence\n0,0,0,0,0,1\n1,0,0,-0.01,1,1\n2,0,0,-0.01,0,0\n";
    let h = HandScript::from_csv_str(text, "h.csv").unwrap();
    assert_eq!(h.inputs(0.5), (0, true));
    assert_eq!(h.inputs(1.5), (0b10, true));
    assert_eq!(h.inputs(2.5), (0, false));
    assert_eq!(h.highest_button(), 2);
    let json = serde_json::to_string(&h).unwrap();
    assert_eq!(serde_json::from_str::<HandScript>(&json).unwrap(), h, "{json}");
    for (bad, says) in [
        ("t,x,y,z,knob\n0,0,0,0,1\n", "knob"),
        ("t,x,y,z,button0\n0,0,0,0,1\n", "button0"),
        ("t,x,y,z,button1\n0,0,0,0,2\n", "0 or 1"),
        ("t,x,y,z,button1\n0,0,0,0\n", "expected 5"),
    ] {
        let e = HandScript::from_csv_str(bad, "h.csv").unwrap_err().to_string();
        assert!(e.contains(says), "{bad:?}: {e}");
    }
}

#[test]
fn bad_inputs_in_a_spec_are_refused_with_a_reason() {
    for (bad, says) in [
        ("hold:press=0@1-2", "from 1 to 32"),
        ("hold:press=33@1-2", "from 1 to 32"),
        ("hold:press=1@2-1", "from < to"),
        ("hold:press=1@nan-2", "interval"),
        ("hold:press=1", "BUTTON@FROM-TO"),
        ("hold:release=3", "interval"),
        ("hold:presence=2", "0 or 1"),
        ("hold:presence=0,presence=1", "twice"),
    ] {
        let e = HandScript::parse(bad).unwrap_err().to_string();
        assert!(e.contains(says), "{bad}: {e}");
    }
}

#[test]
fn a_session_refuses_a_button_the_device_does_not_have() {
    let dev = common::prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.realtime = None;
    cfg.duration = 0.1;
    cfg.backend =
        BackendConfig::twin(TwinConfig { hand: HandScript::parse("hold:press=3@0-1").unwrap(), ..TwinConfig::default() });
    let e = session::run(dev, cfg).err().unwrap().to_string();
    assert!(e.contains("presses button 3") && e.contains("declares 2 buttons"), "{e}");
}
