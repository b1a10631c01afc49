//! The service over a real Zenoh session on loopback, with a Rust client in the same process (a
//! second Zenoh session connected to the service's endpoint): every state key arrives and
//! decodes, commands act, queries answer, the lease holds one commander at a time, and every
//! class of bad message is dropped and counted.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rcube_model::Device;
use rcube_runtime::live;
use rcube_runtime::session::{BackendConfig, SessionConfig};
use rcube_runtime::{HandScript, TwinConfig};
use rcube_service::msgs::{self, Header, JointState, Joy, OperatingState, PoseStamped, StringMsg, Time, Wrench, WrenchStamped};
use rcube_service::{keys, Service, ServiceOptions};
use serde_json::Value;
use zenoh::{Config, Session, Wait};

/// The tests run one at a time: each runs a servo in real time, and two cores shared by three
/// loops and their clients would make them late.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn service(hand: &str, name: &str) -> (Service, String) {
    let dev = Arc::new(Device::prototype());
    let mut cfg = SessionConfig::new(&dev);
    cfg.duration = 60.0;
    cfg.servo.rate_hz = 1000.0;
    cfg.safety.max_stall = 0.5;
    cfg.safety.overrun_fraction = 0.9;
    cfg.backend = BackendConfig::twin(TwinConfig { hand: HandScript::parse(hand).unwrap(), ..TwinConfig::default() });
    let live = Arc::new(live::start(dev, cfg).unwrap());
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut o = ServiceOptions::new(name);
    o.listen = vec![endpoint.clone()];
    (Service::start(live, &o).unwrap(), endpoint)
}

fn client(endpoint: &str) -> Session {
    let mut c = Config::default();
    for (k, v) in [
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
        ("listen/endpoints", "[]".into()),
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
    ] {
        c.insert_json5(k, &v).unwrap();
    }
    let s = zenoh::open(c).wait().unwrap();
    // Declarations travel asynchronously: give the link a moment.
    std::thread::sleep(Duration::from_millis(300));
    s
}

fn query(s: &Session, key: &str, payload: Option<&str>, sender: &str) -> Value {
    let mut g = s.get(key).timeout(Duration::from_secs(3)).attachment(format!("sender={sender}").into_bytes());
    if let Some(p) = payload {
        g = g.payload(p.to_string());
    }
    let replies = g.wait().unwrap();
    let r = replies.recv().expect("a reply");
    let bytes = r.result().expect("an answer").payload().to_bytes().into_owned();
    serde_json::from_slice(&bytes).unwrap()
}

fn put(s: &Session, key: &str, payload: Vec<u8>, sender: &str) {
    s.put(key, payload).attachment(format!("sender={sender}").into_bytes()).wait().unwrap();
}

fn now() -> Time {
    Time::from_secs(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64())
}

fn wrench(f: [f64; 3], frame: &str, stamp: Time) -> Vec<u8> {
    msgs::encode(&WrenchStamped {
        header: Header { stamp, frame_id: frame.into() },
        wrench: Wrench { force: f.into(), ..Wrench::default() },
    })
}

fn string(s: &str) -> Vec<u8> {
    msgs::encode(&StringMsg { data: s.into() })
}

/// Every (key, payload) received, in order.
type Received = Arc<Mutex<Vec<(String, Vec<u8>)>>>;

/// The payloads on each of `suffixes`.
fn listen(s: &Session, name: &str, suffixes: &[&'static str]) -> (Received, Vec<zenoh::pubsub::Subscriber<()>>) {
    let got = Arc::new(Mutex::new(Vec::new()));
    let subs = suffixes
        .iter()
        .map(|suffix| {
            let got = got.clone();
            s.declare_subscriber(keys::key(name, suffix))
                .callback(move |sample| {
                    let k = sample.key_expr().as_str().to_string();
                    got.lock().unwrap().push((k, sample.payload().to_bytes().into_owned()));
                })
                .wait()
                .unwrap()
        })
        .collect();
    (got, subs)
}

fn latest(got: &Mutex<Vec<(String, Vec<u8>)>>, key: &str) -> Option<Vec<u8>> {
    got.lock().unwrap().iter().rev().find(|(k, _)| k == key).map(|(_, b)| b.clone())
}

#[test]
fn every_state_key_arrives_and_commands_act() {
    let _one = serial();
    let name = "svc-round-trip";
    let (svc, ep) = service("hold:press=2@1.0-30", name);
    let c = client(&ep);
    // Liveliness: the service is found by its token.
    let alive: Vec<String> = c
        .liveliness()
        .get("rcube/*/alive")
        .timeout(Duration::from_secs(2))
        .wait()
        .unwrap()
        .iter()
        .filter_map(|r| r.result().ok().map(|s| s.key_expr().as_str().to_string()))
        .collect();
    assert!(alive.contains(&keys::key(name, keys::ALIVE)), "{alive:?}");
    let suffixes =
        [keys::MEASURED_CP, keys::MEASURED_CV, keys::MEASURED_CF, keys::MEASURED_JS, keys::OPERATING_STATE, keys::BUTTONS];
    let (got, _subs) = listen(&c, name, &suffixes);
    // A force streamed at 200 Hz for 0.6 s, in the device frame.
    let dev = svc.live().device().clone();
    let f_r = [0.5, -0.3, 1.0];
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(1500) {
        put(&c, &keys::key(name, keys::SERVO_CF), wrench(f_r, "device", now()), "rt-client");
        std::thread::sleep(Duration::from_millis(5));
    }
    let cf: WrenchStamped = msgs::decode(&latest(&got, &keys::key(name, keys::MEASURED_CF)).unwrap(), "w").unwrap();
    let f_w = dev.c_wr * rcube_model::Vector3::from(f_r);
    let applied: [f64; 3] = cf.wrench.force.into();
    for i in 0..3 {
        assert!((applied[i] - f_w[i]).abs() < 0.05, "applied {applied:?}, commanded {f_w:?} (W)");
    }
    assert_eq!(cf.header.frame_id, "world");
    let cp: PoseStamped = msgs::decode(&latest(&got, &keys::key(name, keys::MEASURED_CP)).unwrap(), "p").unwrap();
    let q = cp.pose.orientation;
    assert!(((q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w) - 1.0).abs() < 1e-9);
    let stamp_age = now().secs() - cp.header.stamp.secs();
    assert!((0.0..0.5).contains(&stamp_age), "stamp {stamp_age} s old; {} {:?}", svc.stats(), svc.live().state().rec.tick);
    let js: JointState = msgs::decode(&latest(&got, &keys::key(name, keys::MEASURED_JS)).unwrap(), "j").unwrap();
    assert_eq!(js.name, ["theta1", "theta2", "theta3"]);
    assert_eq!((js.position.len(), js.velocity.len(), js.effort.len()), (3, 3, 3));
    let op: OperatingState = msgs::decode(&latest(&got, &keys::key(name, keys::OPERATING_STATE)).unwrap(), "o").unwrap();
    assert_eq!((op.state.as_str(), op.is_homed), ("ENABLED", true));
    let joy: Joy = msgs::decode(&latest(&got, &keys::key(name, keys::BUTTONS)).unwrap(), "b").unwrap();
    assert_eq!(joy.buttons, [0, 1], "button 2 pressed from 1 s on, no presence switch");
    let _ = msgs::decode::<rcube_service::msgs::TwistStamped>(&latest(&got, &keys::key(name, keys::MEASURED_CV)).unwrap(), "t")
        .unwrap();
    // Queries.
    let info = query(&c, &keys::key(name, keys::INFO), None, "rt-client");
    assert_eq!(info["format_version"], 1);
    assert_eq!(info["name"], name);
    assert_eq!(info["buttons"], 2);
    assert!(
        info["stiffness_passive_n_per_m"]["at_servo_rate"].as_f64().unwrap()
            > info["stiffness_passive_n_per_m"]["at_publish_rate"].as_f64().unwrap() - 1e-9
    );
    let model = query(&c, &keys::key(name, keys::MODEL), None, "rt-client");
    let m = &model["mass_matrix_kg_m2"];
    assert!(m[0][0].as_f64().unwrap() > 0.0 && (m[0][1].as_f64().unwrap() - m[1][0].as_f64().unwrap()).abs() < 1e-12);
    assert!(model["apparent_mass_w_kg"][2][2].as_f64().unwrap() > 0.0);
    // State commands and a scene switch.
    put(&c, &keys::key(name, keys::STATE_COMMAND), string("pause"), "rt-client");
    let t0 = Instant::now();
    loop {
        let op: OperatingState = msgs::decode(&latest(&got, &keys::key(name, keys::OPERATING_STATE)).unwrap(), "o").unwrap();
        if op.state == "PAUSED" {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(2), "not paused: {}", op.state);
        std::thread::sleep(Duration::from_millis(10));
    }
    put(&c, &keys::key(name, keys::STATE_COMMAND), string("resume"), "rt-client");
    put(&c, &keys::key(name, keys::SCENE), string("wall"), "rt-client");
    std::thread::sleep(Duration::from_millis(300));
    let sphere = "format_version = 1\nname = \"sphere\"\n[[object]]\ntype = \"sphere\"\ncenter_mm = [0, 0, -40]\nradius_mm = 10\nstiffness_n_per_m = 300\n";
    put(&c, &keys::key(name, keys::SCENE), string(sphere), "rt-client");
    std::thread::sleep(Duration::from_millis(300));
    // A mesh without triangles (it panicked the scene thread, and every later scene was "still
    // loading"): refused by name, and the next scene loads.
    let empty = "format_version = 1\nname = \"empty\"\n[[object]]\ntype = \"mesh\"\nvertices_mm = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = []\nstiffness_n_per_m = 300\n";
    put(&c, &keys::key(name, keys::SCENE), string(empty), "rt-client");
    std::thread::sleep(Duration::from_millis(300));
    put(&c, &keys::key(name, keys::SCENE), string(&sphere.replace("\"sphere\"\n[[", "\"sphere 2\"\n[[")), "rt-client");
    std::thread::sleep(Duration::from_millis(300));
    let stats = query(&c, &keys::key(name, keys::STATS), None, "rt-client");
    // The wall (500 N/m) is not passive at 1 kHz: refused, counted as a bad scene, as is the
    // empty mesh; the spheres are not (the second is not refused as "still loading").
    assert_eq!(stats["commands_rejected"], 2, "{stats}");
    assert_eq!(stats["rejected"]["bad_scene"], 2, "{stats}");
    assert_eq!(stats["received"]["scene"], 4);
    let box_scene = svc.live().params().scene;
    assert!(svc.live().state().scene == box_scene);
    let out = svc.stop().unwrap();
    assert!(out.summary["messages_sent"].as_u64().unwrap() > 1000, "{}", out.summary);
    // The force stopped long ago: its watchdog tripped (more than once only if a loaded machine
    // delayed the stream by over 50 ms).
    assert!(out.summary["watchdog_trips"].as_u64().unwrap() >= 1, "{}", out.summary);
}

#[test]
fn one_client_commands_at_a_time_and_bad_messages_are_dropped_and_counted() {
    let _one = serial();
    let name = "svc-lease";
    let (svc, ep) = service("hold", name);
    let a = client(&ep);
    let b = client(&ep);
    let (status, _s) = listen(&b, name, &[keys::STATUS]);
    let cf = keys::key(name, keys::SERVO_CF);
    put(&a, &cf, wrench([0.0, 0.0, 1.0], "world", now()), "alice");
    std::thread::sleep(Duration::from_millis(100));
    put(&b, &cf, wrench([0.0, 0.0, -1.0], "world", now()), "bob");
    std::thread::sleep(Duration::from_millis(200));
    let st = latest(&status, &keys::key(name, keys::STATUS)).expect("a status for bob");
    let st: Value = serde_json::from_slice(&st).unwrap();
    assert_eq!(
        (st["cause"].as_str(), st["sender"].as_str(), st["lease_holder"].as_str()),
        (Some("not_owner"), Some("bob"), Some("alice"))
    );
    assert_eq!(svc.live().params().external.unwrap().force, [0.0, 0.0, 1.0]);
    // Bob takes over explicitly; alice is then the one refused.
    let lease = query(&b, &keys::key(name, keys::LEASE), Some("take"), "bob");
    assert_eq!(lease["holder"], "bob");
    put(&b, &cf, wrench([0.0, 0.0, -1.0], "world", now()), "bob");
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(svc.live().params().external.unwrap().force, [0.0, 0.0, -1.0]);
    // After 0.5 s of bob's silence the lease lapses and alice's command takes it.
    std::thread::sleep(Duration::from_millis(700));
    put(&a, &cf, wrench([0.0, 0.0, 0.5], "world", now()), "alice");
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(svc.live().params().external.unwrap().force, [0.0, 0.0, 0.5]);
    // Each class of bad message from the holder: dropped, counted, nothing applied.
    let t = now();
    let mut trailing = wrench([0.0; 3], "world", t);
    trailing.extend([1, 2, 3, 4, 5, 6, 7, 8]);
    let bad: Vec<(&str, Vec<u8>)> = vec![
        (keys::SERVO_CF, vec![1, 2, 3]),
        (keys::SERVO_CF, trailing),
        (keys::SERVO_CF, string("not a wrench")),
        (keys::SERVO_CF, wrench([0.0; 3], "base_link", t)),
        (keys::STATE_COMMAND, string("explode")),
        (keys::SERVO_CF, wrench([f64::NAN, 0.0, 0.0], "world", t)),
        (keys::SERVO_CF, wrench([0.0, 0.0, 1e9], "world", t)),
        (keys::SERVO_CF, wrench([0.0, 0.0, 0.7], "world", Time { sec: t.sec - 10, nanosec: 0 })),
        (
            keys::SERVO_CP,
            msgs::encode(&PoseStamped { header: Header { stamp: t, frame_id: "world".into() }, ..Default::default() }),
        ),
        (keys::SCENE, string("[[object]]\ntype = \"sphere\"\n")),
        (keys::SERVO_CF, {
            let mut big = wrench([0.0; 3], "world", t);
            big.resize(4096, 0);
            big
        }),
        (keys::SCENE, string("/etc/hosts.toml")),
        (keys::SERVO_CF, {
            // "world" with a length of 6 and an X where its NUL should be: decodes as "world"
            // by a lenient reader, so it is not the message's own encoding.
            let mut b = wrench([0.0; 3], "world", t);
            let at = b.windows(6).position(|w| w == b"world\0").unwrap();
            b[at + 5] = b'X';
            b
        }),
    ];
    for (k, p) in bad {
        put(&a, &keys::key(name, k), p, "alice");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let stats = query(&a, &keys::key(name, keys::STATS), None, "alice");
    let r = &stats["rejected"];
    let counts: Vec<(&str, u64)> =
        ["malformed", "wrong_type", "non_finite", "absurd", "out_of_order", "out_of_reach", "bad_scene", "not_owner"]
            .iter()
            .map(|c| (*c, r[c].as_u64().unwrap()))
            .collect();
    assert_eq!(
        counts,
        [
            ("malformed", 5),
            ("wrong_type", 2),
            ("non_finite", 1),
            ("absurd", 1),
            ("out_of_order", 1),
            ("out_of_reach", 1),
            ("bad_scene", 2),
            ("not_owner", 1)
        ],
        "{stats}"
    );
    assert_eq!(svc.live().params().external.unwrap().force, [0.0, 0.0, 0.5], "nothing bad was applied");
    assert!(stats["lease_changes"].as_u64().unwrap() >= 3, "{stats}");
    // A clock far ahead locks its sender out only while its lease lasts.
    let future = Time { sec: now().sec + 3600, nanosec: 0 };
    put(&a, &cf, wrench([0.0, 0.0, 0.6], "world", future), "alice");
    std::thread::sleep(Duration::from_millis(50));
    put(&a, &cf, wrench([0.0, 0.0, 0.4], "world", now()), "alice");
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(svc.live().params().external.unwrap().force, [0.0, 0.0, 0.6]);
    std::thread::sleep(Duration::from_millis(700));
    put(&a, &cf, wrench([0.0, 0.0, 0.4], "world", now()), "alice");
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(svc.live().params().external.unwrap().force, [0.0, 0.0, 0.4]);
    let out = svc.stop().unwrap();
    assert_eq!(out.summary["commands_rejected"], 15, "{}", out.summary);
    assert_eq!(out.summary["rejected"]["out_of_order"], 2, "{}", out.summary);
}

#[test]
fn the_service_refuses_a_remote_endpoint_unless_allowed() {
    let mut o = ServiceOptions::new("x");
    o.listen = vec!["tcp/0.0.0.0:7447".into()];
    let e = rcube_service::check_options(&o).unwrap_err().to_string();
    assert!(e.contains("--allow-remote"), "{e}");
    o.allow_remote = true;
    // Beyond this host, a sender is who the transport says it is, never the name it gives.
    let e = rcube_service::check_options(&o).unwrap_err().to_string();
    assert!(e.contains("--senders authenticated"), "{e}");
    o.senders = rcube_service::Senders::Authenticated;
    let e = rcube_service::check_options(&o).unwrap_err().to_string();
    assert!(e.contains("needs a Zenoh configuration"), "{e}");
    // The shipped example, its dictionary named from here (Zenoh reads it from the working folder).
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/zenoh-authenticated/");
    let text = std::fs::read_to_string(format!("{example}service.json5")).unwrap();
    let text = text.replace("\"examples/zenoh-authenticated/users.txt\"", &format!("{:?}", format!("{example}users.txt")));
    let file = std::env::temp_dir().join(format!("rcube-service-{}.json5", std::process::id()));
    std::fs::write(&file, text).unwrap();
    o.zenoh_config = Some(file.clone());
    let w = rcube_service::check_options(&o).unwrap();
    assert!(w[0].contains("TLS"), "{w:?}");
    o.listen = vec!["tcp/127.0.0.1:7447".into()];
    o.connect = vec!["tcp/10.0.0.1:7447".into()];
    o.senders = rcube_service::Senders::Named;
    let e = rcube_service::check_options(&o).unwrap_err().to_string();
    assert!(e.contains("--connect tcp/10.0.0.1:7447"), "{e}");
    o.connect.clear();
    o.allow_remote = false;
    o.zenoh_config = None;
    let _ = std::fs::remove_file(file);
    for bad in ["udp/127.0.0.1:1", "tcp/127.0.0.1", "tcp/127.0.0.1:x"] {
        o.listen = vec![bad.into()];
        assert!(rcube_service::check_options(&o).is_err(), "{bad}");
    }
    for (n, ok) in [("r-cube-prototype", true), ("R-CUBE", false), ("a/b", false), ("", false), ("-x", false)] {
        assert_eq!(keys::check_name(n).is_ok(), ok, "{n}");
    }
    assert_eq!(keys::default_name("R-CUBE prototype (paper)"), "r-cube-prototype-paper");
}

/// The service's parts on their own: who sent a command, in what order, who holds the lease,
/// how a `move` is read.
mod parts {
    use std::time::{Duration, Instant};

    use rcube_service::checks::{sender, Order, ANONYMOUS, MAX_SENDERS};
    use rcube_service::lease::Lease;
    use rcube_service::moves::{is_move, parse, Move};
    use rcube_service::msgs::Time;

    /// Every command's payload, fuzzed: random bytes and valid messages with bytes flipped or cut
    /// decode or are refused, never panic; so do endpoints and sender names.
    #[test]
    fn every_message_decodes_or_is_refused_never_panics() {
        use proptest::prelude::*;
        use rcube_service::msgs::{self, Joy, PoseStamped, StringMsg, TeleopSlave, WrenchStamped};
        let valid: Vec<Vec<u8>> = vec![
            msgs::encode(&WrenchStamped::default()),
            msgs::encode(&PoseStamped::default()),
            msgs::encode(&StringMsg::default()),
            msgs::encode(&Joy::default()),
            msgs::encode(&TeleopSlave::default()),
        ];
        let input = (
            0..valid.len(),
            prop::collection::vec((any::<usize>(), any::<u8>()), 0..6),
            any::<usize>(),
            prop::collection::vec(any::<u8>(), 0..64),
        );
        let mut runner = proptest::test_runner::TestRunner::new(proptest::test_runner::Config {
            cases: 2000,
            failure_persistence: None,
            ..Default::default()
        });
        runner
            .run(&input, |(k, flips, cut, junk)| {
                let mut b = valid[k].clone();
                for (i, x) in flips {
                    let n = b.len();
                    b[i % n] ^= x;
                }
                b.truncate(cut % (b.len() + 1));
                for bytes in [&b, &junk] {
                    let _ = msgs::decode::<WrenchStamped>(bytes, "w");
                    let _ = msgs::decode::<PoseStamped>(bytes, "p");
                    let _ = msgs::decode::<StringMsg>(bytes, "s");
                    let _ = msgs::decode::<Joy>(bytes, "j");
                    let _ = msgs::decode::<TeleopSlave>(bytes, "t");
                    let text = String::from_utf8_lossy(bytes);
                    let _ = rcube_service::endpoint::parse(&text);
                    let _ = sender(Some(bytes));
                    let _ = parse(&text);
                }
                Ok(())
            })
            .expect("no payload panics");
    }

    #[test]
    fn endpoints_are_parsed_not_matched() {
        use rcube_service::endpoint::parse;
        for (e, loopback) in [
            ("tcp/127.0.0.1:7447", true),
            ("tcp/127.1.2.3:1", true),
            ("tls/[::1]:7447", true),
            ("tcp/localhost:7447#iface=lo", true),
            ("tcp/0.0.0.0:7447", false),
            ("tcp/192.168.1.5:7447", false),
            ("tcp/[::]:7447", false),
        ] {
            assert_eq!(parse(e).map(|p| p.is_loopback()), Ok(loopback), "{e}");
        }
        for (e, says) in [
            ("tcp/127.0.0.1.attacker.example:7447", "a host name is not resolved here"),
            ("tcp/127.0.0.1", "give tcp/ADDRESS:PORT"),
            ("udp/127.0.0.1:7447", "the scheme is tcp or tls"),
            ("tcp/127.0.0.1:70000", "the port is a number"),
            ("tcp/[::1:7447", "an IP address"),
            ("tcp/::1:7447", "a host name is not resolved here"),
        ] {
            let m = parse(e).expect_err(e);
            assert!(m.contains(says), "{e}: {m}");
        }
        assert!(rcube_service::check_endpoint("tcp/0.0.0.0:1", "connect", false).is_err());
        assert!(rcube_service::check_endpoint("tcp/0.0.0.0:1", "connect", true).unwrap().is_some());
    }

    #[test]
    fn senders_are_named_by_their_attachment_or_anonymous() {
        assert_eq!(sender(Some(b"sender=lab-vr.1")), "lab-vr.1");
        assert_eq!(sender(None), ANONYMOUS);
        assert_eq!(sender(Some(b"sender=")), ANONYMOUS);
        assert_eq!(sender(Some(b"sender=a b")), ANONYMOUS);
        assert_eq!(sender(Some(&[0xff, 0x00])), ANONYMOUS);
        assert_eq!(sender(Some("sender=".repeat(20).as_bytes())), ANONYMOUS);
    }

    /// The shipped example's access control binds each principal to its user; every way of
    /// loosening it (a wildcard principal, a rule shared by two users, default allow, no
    /// authentication, access control off) is refused, naming what is wrong.
    #[test]
    fn an_authenticated_sender_is_its_key_and_access_control_must_bind_it() {
        use rcube_service::identity::{check_config, key_from, principal};
        use zenoh::Config;
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/zenoh-authenticated/service.json5");
        let text = std::fs::read_to_string(root).expect("the example configuration");
        let listen = ["tcp/127.0.0.1:7447".to_string()];
        let check = |t: &str| check_config(&Config::from_json5(t).expect("a configuration"), "r-cube-prototype", &listen);
        assert_eq!(check(&text), Ok(()));
        assert_eq!(principal(&key_from("r-cube-prototype", "alice", "servo_cf"), "r-cube-prototype", "servo_cf"), Some("alice"));
        assert_eq!(
            principal("rcube/r-cube-prototype/from/alice/teleop/slave", "r-cube-prototype", "teleop/slave"),
            Some("alice")
        );
        assert_eq!(principal("rcube/r-cube-prototype/servo_cf", "r-cube-prototype", "servo_cf"), None);
        assert_eq!(principal("rcube/other/from/alice/servo_cf", "r-cube-prototype", "servo_cf"), None);
        assert_eq!(principal("rcube/r-cube-prototype/from/a/b/servo_cf", "r-cube-prototype", "servo_cf"), None);
        for (from, to, says) in [
            ("rcube/*/from/bob/**", "rcube/*/from/*/**", "without naming one principal"),
            ("rcube/*/from/bob/**", "rcube/**", "without naming one principal"),
            ("rcube/*/from/bob/**", "rcube/*/from/alice/**", "lets subject \"bob\" send as \"alice\""),
            (r#"{ id: "bob", usernames: ["bob"] }"#, r#"{ id: "bob", interfaces: ["lo"] }"#, "send as \"bob\""),
            (r#"default_permission: "deny""#, r#"default_permission: "allow""#, "default_permission must be \"deny\""),
            ("enabled: true", "enabled: false", "access_control.enabled is not true"),
            (
                r#"dictionary_file: "examples/zenoh-authenticated/users.txt""#,
                r#"user: "svc", password: "x""#,
                "authenticates nobody",
            ),
        ] {
            assert!(text.contains(from), "{from}");
            let loosened = text.replacen(from, to, 1);
            let m = check(&loosened).expect_err(to);
            assert!(m.contains(says), "{to}: {m}");
        }
        // A rule without flows applies both ways, so it is checked as one that lets puts in.
        let no_flows = text.replacen(
            r#"flows: ["ingress"], messages: ["put", "query"],
        key_exprs: ["rcube/*/from/bob/**"]"#,
            r#"messages: ["put"], key_exprs: ["rcube/**"]"#,
            1,
        );
        assert_ne!(no_flows, text);
        assert!(check(&no_flows).is_err());
        // Client certificates authenticate only where every endpoint is TLS.
        let tls = text.replacen(
            "auth: { usrpwd: { dictionary_file: \"examples/zenoh-authenticated/users.txt\" } }",
            "link: { tls: { enable_mtls: true } }",
            1,
        );
        assert_ne!(tls, text);
        assert!(check(&tls).is_err());
        let tls_listen = ["tls/127.0.0.1:7447".to_string()];
        assert_eq!(check_config(&Config::from_json5(&tls).unwrap(), "r-cube-prototype", &tls_listen), Ok(()));
    }

    /// Zenoh's messages lose the build machine's source paths, and nothing else.
    #[test]
    fn a_zenoh_message_loses_its_source_locations() {
        use rcube_service::zenoh_message;
        let e = "f.json5: Empty config file at /root/.cargo/registry/src/zenoh-config-1.10.2/src/lib.rs:1475.";
        assert_eq!(zenoh_message(e), "f.json5: Empty config file");
        let two = "Rule 'nope' does not exist at /x/authorization.rs:551. at /y/session.rs:12.";
        assert_eq!(zenoh_message(two), "Rule 'nope' does not exist");
        assert_eq!(zenoh_message("look at this: it works"), "look at this: it works");
        assert_eq!(zenoh_message(""), "");
    }

    #[test]
    fn order_is_per_sender_and_key() {
        let mut o = Order::default();
        let t = |s, n| Time { sec: s, nanosec: n };
        o.applied("a", "servo_cf", t(10, 5));
        assert!(!o.in_order("a", "servo_cf", t(10, 4)));
        assert!(o.in_order("a", "servo_cf", t(10, 5)));
        assert!(o.in_order("b", "servo_cf", t(1, 0)), "another sender's clock is its own");
        assert!(o.in_order("a", "servo_cp", t(1, 0)), "another key's order is its own");
        o.forget("a");
        assert!(o.in_order("a", "servo_cf", t(10, 4)));
        for i in 0..(2 * MAX_SENDERS) {
            o.applied(&format!("s{i}"), "servo_cf", t(1, 0));
        }
        assert!(o.entries() <= MAX_SENDERS);
    }

    #[test]
    fn the_first_takes_it_others_wait_for_the_lapse_or_take_over() {
        let mut l = Lease::new(0.5);
        let t0 = Instant::now();
        assert_eq!(l.command("a", t0), Ok(()));
        assert_eq!(l.command("b", t0 + Duration::from_millis(100)), Err("a".to_string()));
        assert_eq!(l.command("a", t0 + Duration::from_millis(400)), Ok(()));
        // 0.5 s after a's last command, not its first.
        assert_eq!(l.command("b", t0 + Duration::from_millis(800)), Err("a".to_string()));
        assert_eq!(l.command("b", t0 + Duration::from_millis(901)), Ok(()));
        assert_eq!(l.holder(t0 + Duration::from_millis(950)), Some("b"));
        l.take("c", t0 + Duration::from_millis(960));
        assert_eq!(l.command("b", t0 + Duration::from_millis(970)), Err("c".to_string()));
        assert_eq!(l.changes, 3);
    }

    #[test]
    fn a_move_parses_by_name_and_index_and_malformed_ones_say_why() {
        let m = parse(r#"{"move": "plate", "position": [0, 0, 0.01], "velocity": [0, 0, 0.1]}"#).unwrap();
        assert_eq!(
            m,
            Move { object: "plate".into(), position: [0.0, 0.0, 0.01], orientation: None, velocity: Some([0.0, 0.0, 0.1]) }
        );
        assert_eq!(parse(r#"{"move": 2, "position": [0, 0, 0], "orientation": [1, 0, 0, 0]}"#).unwrap().object, "2");
        for (text, why) in [
            (r#"{"move": "plate"}"#, "position"),
            (r#"{"move": -1, "position": [0, 0, 0]}"#, "name or its index"),
            (r#"{"move": "plate", "position": [0, 0]}"#, "position"),
            (r#"{"move": "plate", "position": [0, 0, 0], "spin": 1}"#, "spin"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(why), "{text}: {e}");
        }
        assert!(is_move("  {\"move\": 0}") && !is_move("format_version = 1\n"));
    }
}
