//! The servo loop as a whole: stepped runs are deterministic, a tick does not allocate,
//! recordings are finished MCAP files that play back through the loop, and the hand scripts
//! parse and move as described.

use crate::common;

use std::sync::Arc;

use common::{builtin, prototype, stepped};
use rcube_model::Device;
use rcube_runtime::hal::clock::Clock;
use rcube_runtime::session::{self, BackendConfig, SessionConfig};
use rcube_runtime::{ControlParams, HandScript, Safety, SafetyConfig, Servo, ServoConfig, Twin, TwinConfig};

use crate::alloc_counter;
use alloc_counter::{counted, counted_both};

#[test]
fn a_tick_does_not_allocate() {
    let spring = ControlParams { feedforward: true, ..ControlParams::default() };
    ticks_do_not_allocate(spring, vec![builtin("spring")]);
    // Rendered scenes too: the stroke presses on the wall, and slides on the ice and the
    // textured surface.
    for name in ["wall", "ice", "texture"] {
        let scene = Arc::new(rcube_runtime::render::Scene::shipped(name).unwrap());
        ticks_do_not_allocate(ControlParams::default(), vec![scene]);
    }
}

fn ticks_do_not_allocate(params: ControlParams, scenes: Vec<Arc<rcube_runtime::render::Scene>>) {
    let dev = prototype();
    let clock = Clock::simulated();
    let twin_cfg = TwinConfig { hand: HandScript::parse("stroke").unwrap(), ..TwinConfig::default() };
    let mut twin = Twin::new(dev.clone(), twin_cfg, clock.clone());
    rcube_runtime::HapticDevice::enable(&mut twin).unwrap();
    let (_input, output) = triple_buffer::triple_buffer(&params);
    let (producer, mut consumer) = rtrb::RingBuffer::new(64);
    let safety = Safety::new(SafetyConfig::for_device(&dev), &dev);
    let mut servo = Servo::new(dev, twin, output, Some(producer), safety, ServoConfig::default()).with_scenes(scenes);
    let (_, n) = counted(|| vec![0u8; 16].len());
    assert!(n >= 1, "the counter counts");
    let mut total = 0;
    for k in 0..20000u64 {
        clock.set_ns(k * 100_000);
        let (rec, n) = counted(|| {
            let rec = servo.tick(k as f64 * 1e-4, 0.0);
            servo.publish(rec);
            rec
        });
        total += n;
        let _ = consumer.pop();
        assert!(rec.torque.iter().all(|t| t.is_finite()));
    }
    assert_eq!(total, 0, "ticks allocated {total} times");
}

/// A live session's tick: scenes arriving (appended, replaced, with a larger working state),
/// a hold, the modes, a clear and the telemetry tap; the tick neither allocates nor frees (what
/// it replaces goes back out through the ring).
#[test]
fn a_live_tick_neither_allocates_nor_frees() {
    use rcube_runtime::control::{Hold, Mode};
    use rcube_runtime::live::link::{self, Install};
    use rcube_runtime::render::{Scene, SceneState};
    let dev = prototype();
    let clock = Clock::simulated();
    let twin_cfg = TwinConfig { hand: HandScript::parse("stroke:press=1@0.2-0.4").unwrap(), ..TwinConfig::default() };
    let mut twin = Twin::new(dev.clone(), twin_cfg, clock.clone());
    rcube_runtime::HapticDevice::enable(&mut twin).unwrap();
    let mut params = ControlParams::default();
    let (mut input, output) = triple_buffer::triple_buffer(&params);
    let (producer, mut consumer) = rtrb::RingBuffer::new(64);
    let (live, mut ends) = link::link(true);
    let safety = Safety::new(SafetyConfig::for_device(&dev), &dev);
    let mut servo = Servo::new(dev.clone(), twin, output, Some(producer), safety, ServoConfig::default())
        .with_scenes(vec![builtin("free")])
        .with_live(live);
    let centre = dev.c_wr * dev.workspace_center();
    let (mut allocs, mut frees, mut retired) = (0, 0, 0);
    for k in 0..20000u64 {
        // Outside the tick, as a client does: scenes loaded, parameters written.
        match k {
            1000 => {
                let wall = Arc::new(Scene::shipped("wall").unwrap());
                let state = Some(SceneState::with_capacity(wall.objects().len()));
                assert!(ends.installs.push(Install { slot: 1, scene: wall, state }).is_ok());
                params.scene = 1;
            }
            3000 => {
                let ice = Arc::new(Scene::shipped("ice").unwrap());
                assert!(ends.installs.push(Install { slot: 1, scene: ice, state: None }).is_ok());
            }
            5000 => {
                params.hold =
                    Some(Hold { target: [centre[0] + 0.01, centre[1], centre[2]], stiffness: 200.0, damping: 2.0, speed: 0.05 })
            }
            8000 => params.mode = Mode::Paused,
            9000 => params.mode = Mode::Disabled,
            10000 => {
                params.mode = Mode::Enabled;
                params.clear += 1;
            }
            _ => {}
        }
        input.write(params);
        clock.set_ns(k * 100_000);
        let (rec, n, f) = counted_both(|| {
            let rec = servo.tick(k as f64 * 1e-4, 0.0);
            servo.publish(rec);
            rec
        });
        allocs += n;
        frees += f;
        let _ = consumer.pop();
        while ends.telemetry.as_mut().unwrap().pop().is_ok() {}
        while ends.retired.pop().is_ok() {
            retired += 1;
        }
        assert!(rec.torque.iter().all(|t| t.is_finite()));
    }
    assert_eq!((allocs, frees), (0, 0), "live ticks allocated {allocs} and freed {frees} times");
    assert_eq!(retired, 2, "the first scene's working state, then the wall, came back out");
    let st = *ends.latest.read();
    assert_eq!((st.rec.tick, st.scene, st.cleared), (19999, 1, 1));
}

fn spring_push(duration: f64) -> SessionConfig {
    let dev = prototype();
    let mut cfg = SessionConfig::new(&dev);
    cfg.duration = duration;
    cfg.realtime = None;
    cfg.keep_telemetry = true;
    cfg.scene = "spring".into();
    cfg.backend =
        BackendConfig::twin(TwinConfig { hand: HandScript::parse("push:move=0.2,hold=0.2").unwrap(), ..TwinConfig::default() });
    cfg
}

#[test]
fn stepped_runs_are_deterministic() {
    let a = session::run(prototype(), spring_push(0.6)).unwrap();
    let b = session::run(prototype(), spring_push(0.6)).unwrap();
    assert_eq!(a.telemetry.len(), 6000);
    assert_eq!(a.telemetry, b.telemetry, "the same inputs give the same log");
    assert_eq!(a.output, b.output);
}

#[test]
fn recordings_are_finished_mcap_files_that_play_back() {
    let dir = std::env::temp_dir().join(format!("rcube-loop-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let mut cfg = spring_push(0.35);
    cfg.record = Some(path.clone());
    let out = session::run(prototype(), cfg).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    let stats = summary.stats.expect("a statistics record");
    // 3500 ticks in batches of 100, the summary, and Foxglove's three channels at 200 Hz of 10 kHz.
    assert_eq!(stats.message_count, 35 + 1 + 3 * 70);
    assert_eq!(summary.channels.len(), 3 + 3);
    let mut ticks = 0;
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        if msg.channel.topic == rcube_runtime::record::TICKS_TOPIC {
            let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
            let theta = v["theta"].as_array().unwrap();
            for (k, th) in theta.iter().enumerate() {
                let rec = &out.telemetry[ticks + k];
                for i in 0..3 {
                    assert_eq!(th[i].as_f64().unwrap(), rec.theta[i]);
                }
            }
            ticks += theta.len();
        }
    }
    assert_eq!(ticks, out.telemetry.len());
    // Played back through the loop (stepped), the same readings give the same torques.
    let mut again = spring_push(0.35);
    again.backend = BackendConfig::playback(path.clone());
    let pb = session::run(prototype(), again).unwrap();
    let (recorded, written) = (pb.rows("recorded").unwrap(), pb.rows("written").unwrap());
    assert_eq!(written.len(), recorded.len());
    assert_eq!(written, recorded);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn hand_scripts_parse_and_move() {
    assert_eq!(HandScript::parse("free").unwrap().target(1.0), None);
    assert_eq!(HandScript::parse("hold").unwrap().target(3.0), Some(([0.0; 3], [0.0; 3])));
    let push = HandScript::parse("push:depth=0.02,move=1,hold=2").unwrap();
    assert_eq!(push.target(0.0).unwrap().0, [0.0, 0.0, 0.0]);
    assert!((push.target(1.5).unwrap().0[2] + 0.02).abs() < 1e-15);
    assert!((push.target(0.5).unwrap().0[2] + 0.01).abs() < 1e-12);
    assert!(push.target(4.5).unwrap().0[2].abs() < 1e-15);
    let stroke = HandScript::parse("stroke:amplitude=0.03,stroke=4").unwrap();
    let (p, v) = stroke.target(2.0).unwrap();
    assert!((p[0] - 0.03).abs() < 1e-12 && (p[2] + 0.015).abs() < 1e-15 && v[0].abs() < 1e-12);
    let sine = HandScript::parse("sine:axis=z,amplitude=0.01,freq=2").unwrap();
    assert!((sine.target(0.125).unwrap().0[2] - 0.01).abs() < 1e-15);
    let circle = HandScript::parse("circle:radius=0.02,period=2").unwrap();
    let (p, _) = circle.target(5.0).unwrap();
    assert!(((p[0] * p[0] + p[1] * p[1]).sqrt() - 0.02).abs() < 1e-12 && p[2] == 0.0);
    let csv = HandScript::from_csv_str("t,x,y,z\n0,0,0,0\n1,0.01,0,-0.01\n", "hand.csv").unwrap();
    assert_eq!(csv.target(0.5).unwrap().0, [0.005, 0.0, -0.005]);
    for (bad, says) in [
        ("jump", "unknown hand script \"jump\""),
        ("push:depth=abc", "depth=abc is not a number"),
        ("push:deep=1", "unknown parameter \"deep\""),
        ("sine:axis=w", "axis=w must be x, y or z"),
        ("circle:period=0", "period must be positive"),
    ] {
        let e = HandScript::parse(bad).unwrap_err().to_string();
        assert!(e.contains(says), "{bad}: {e}");
    }
    let e = HandScript::from_csv_str("t,x,y,z\n0,0,0,0\n0,1,1,1\n", "h.csv").unwrap_err().to_string();
    assert!(e.contains("h.csv:3") && e.contains("does not increase"), "{e}");
}

#[test]
fn the_hand_presses_the_spring_with_the_series_force() {
    // Hand (300 N/m) and spring scene (200 N/m) in series, the hand target 15 mm down: at rest
    // the handle sits where the two forces balance: x = k_h d / (k_h + k_s).
    let out = stepped(
        3.0,
        2000.0,
        |c| {
            c.scene = "spring".into();
            (c.anchor, c.stiffness, c.damping) = (Some([0.0; 3]), Some(200.0), Some(2.0));
        },
        TwinConfig { hand: HandScript::parse("push:depth=0.015,move=0.5,hold=2").unwrap(), ..TwinConfig::default() },
    );
    let dev: Arc<Device> = prototype();
    let centre = dev.c_wr * dev.workspace_center();
    let at = out.telemetry.iter().find(|r| (r.tick as f64 / 2000.0 - 2.0).abs() < 1e-9).unwrap();
    let x = at.pos_w[2] - centre[2];
    let want = -300.0 * 0.015 / 500.0;
    assert!((x - want).abs() < 2e-4, "handle at {x} m, expected {want}");
    let fz = at.force_w[2];
    assert!((fz - 200.0 * -x).abs() < 0.05, "force {fz} N against −k x = {}", -200.0 * x);
}

/// A device whose `read` panics at a set tick, and which remembers what it was last told.
struct Crashing {
    reads: u32,
    panic_at: u32,
    enabled: bool,
    last_torque: [f64; 3],
}

impl rcube_runtime::HapticDevice for Crashing {
    fn enable(&mut self) -> Result<(), rcube_runtime::DeviceFault> {
        self.enabled = true;
        Ok(())
    }
    fn disable(&mut self) {
        self.enabled = false;
    }
    fn read(&mut self) -> Result<rcube_runtime::JointReading, rcube_runtime::DeviceFault> {
        self.reads += 1;
        assert!(self.reads < self.panic_at, "a driver bug");
        Ok(rcube_runtime::JointReading { time: self.reads as f64 * 1e-4, pots: [2.5; 3], ..Default::default() })
    }
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), rcube_runtime::DeviceFault> {
        self.last_torque = *torque;
        Ok(())
    }
    fn name(&self) -> &'static str {
        "crashing"
    }
}

#[test]
fn a_panicking_loop_leaves_zero_torque_and_the_device_disabled() {
    let dev = prototype();
    let device = Crashing { reads: 0, panic_at: 50, enabled: true, last_torque: [0.0; 3] };
    let (_input, output) = triple_buffer::triple_buffer(&ControlParams::default());
    let safety = Safety::new(SafetyConfig::for_device(&dev), &dev);
    let mut servo = Servo::new(dev, device, output, None, safety, ServoConfig::default());
    let clock = Clock::simulated();
    let mut ran = 0;
    let r = rcube_runtime::zero_on_panic(&mut servo, |s| rcube_runtime::run_stepped(s, &clock, 100, |_, _| ran += 1));
    assert_eq!(r.unwrap_err().to_string(), "the servo loop panicked: zero torque written, device disabled");
    assert_eq!(ran, 49, "it ran until the panic");
    assert_eq!(servo.device.last_torque, [0.0; 3]);
    assert!(!servo.device.enabled);
}

/// The twin, with one read that takes `stall` (a driver hiccup, a page fault, a preempted core).
struct Stalling {
    twin: Twin,
    reads: u32,
    at: u32,
    stall: std::time::Duration,
}

impl rcube_runtime::HapticDevice for Stalling {
    fn enable(&mut self) -> Result<(), rcube_runtime::DeviceFault> {
        self.twin.enable()
    }
    fn disable(&mut self) {
        self.twin.disable()
    }
    fn read(&mut self) -> Result<rcube_runtime::JointReading, rcube_runtime::DeviceFault> {
        self.reads += 1;
        if self.reads == self.at {
            std::thread::sleep(self.stall);
        }
        self.twin.read()
    }
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), rcube_runtime::DeviceFault> {
        self.twin.write(torque)
    }
    fn name(&self) -> &'static str {
        "stalling twin"
    }
    fn simulation(&mut self) -> Option<&mut dyn rcube_runtime::Simulated> {
        self.twin.simulation()
    }
}

/// One second at 2 kHz in real time (no special scheduling) on the spring scene, with a 10 ms
/// stall (20 periods) in the 200th read, during the force ramp-in; its stats and records.
fn stalled_run(overrun: rcube_runtime::Overrun) -> (rcube_runtime::RunStats, Vec<rcube_runtime::TickRecord>) {
    use rcube_runtime::HapticDevice;
    let dev = prototype();
    let clock = Clock::monotonic();
    let twin =
        Twin::new(dev.clone(), TwinConfig { hand: HandScript::parse("circle").unwrap(), ..TwinConfig::default() }, clock.clone());
    let mut device = Stalling { twin, reads: 0, at: 200, stall: std::time::Duration::from_millis(10) };
    device.enable().unwrap();
    let spring = ControlParams::default();
    let (_input, output) = triple_buffer::triple_buffer(&spring);
    let (producer, mut consumer) = rtrb::RingBuffer::new(4096);
    let safety = Safety::new(SafetyConfig::for_device(&dev), &dev);
    let config = ServoConfig { rate_hz: 2000.0, ..ServoConfig::default() };
    let mut servo = Servo::new(dev, device, output, Some(producer), safety, config).with_scenes(vec![builtin("spring")]);
    let rt =
        rcube_runtime::RealTime { fifo_priority: None, lock_memory: false, latency_qos: false, overrun, ..Default::default() };
    let stats = rcube_runtime::run_realtime(&mut servo, &clock, 2000, rt, |_, _| {});
    let records = std::iter::from_fn(|| consumer.pop().ok()).collect();
    (stats, records)
}

#[test]
fn after_a_stall_the_loop_skips_the_release_points_it_passed_or_catches_up() {
    // Skip: one tick goes on from the latest release point passed; the 19 or more passed over
    // are counted, not run (the machine may stall the loop more, never less).
    let (s, _) = stalled_run(rcube_runtime::Overrun::Skip);
    assert!(s.skipped >= 19, "skipped {}", s.skipped);
    assert_eq!(s.ticks + s.skipped, 2000);
    // Catch-up: every tick runs; the ones after the stall start more than a period late.
    let (c, _) = stalled_run(rcube_runtime::Overrun::CatchUp);
    assert_eq!((c.ticks, c.skipped), (2000, 0));
    assert!(c.deadline_misses >= 18, "misses {}", c.deadline_misses);
}

#[test]
fn a_real_time_run_with_skipped_release_points_plays_back_stepped_bit_for_bit() {
    let (stats, records) = stalled_run(rcube_runtime::Overrun::Skip);
    assert_eq!(records.len() as u64, stats.ticks);
    let gaps = records.windows(2).filter(|w| w[1].scheduled - w[0].scheduled > 1.5 / 2000.0).count();
    assert!(gaps >= 1, "the recording has the stall's gap");
    // The recorded release points and late starts: the timing supervision replays too.
    let scheduled: Vec<(f64, f64)> = records.iter().map(|r| (r.scheduled, r.lateness)).collect();
    let dev = prototype();
    let clock = Clock::simulated();
    let mut pb = rcube_runtime::playback::Playback::from_ticks(&records);
    rcube_runtime::HapticDevice::enable(&mut pb).unwrap();
    let spring = ControlParams::default();
    let (_input, output) = triple_buffer::triple_buffer(&spring);
    let safety = Safety::new(SafetyConfig::for_device(&dev), &dev);
    let config = ServoConfig { rate_hz: 2000.0, ..ServoConfig::default() };
    let mut servo = Servo::new(dev, pb, output, None, safety, config).with_scenes(vec![builtin("spring")]);
    rcube_runtime::run_stepped_at(&mut servo, &clock, &scheduled, |_, _| {});
    assert_eq!(servo.device.written, servo.device.recorded_torque, "the same torques, tick for tick");
}

#[test]
fn the_schedule_counts_misses_and_skips_release_points_passed_over() {
    use rcube_runtime::{Overrun, Schedule};
    // Period 100, clock start 0, now 50: release points at 100, 200, ..., 1000.
    for overrun in [Overrun::Skip, Overrun::CatchUp] {
        let mut s = Schedule::new(0, 50, 100, 10);
        let mut starts = Vec::new();
        while let Some(due) = s.next() {
            // The tick for 300 stalls until 750; every other tick begins on time and takes 5.
            let begun = due.max(starts.last().map(|&(_, end)| end).unwrap_or(0));
            let end = if due == 300 { 750 } else { begun + 5 };
            let late = s.begin(due, begun);
            assert_eq!(late, begun - due);
            starts.push((due, end));
            s.end(end, overrun);
        }
        let dues: Vec<u64> = starts.iter().map(|&(d, _)| d).collect();
        match overrun {
            // 750 is past 400 by more than a period: on from 700, the latest passed.
            Overrun::Skip => {
                assert_eq!(dues, [100, 200, 300, 700, 800, 900, 1000]);
                assert_eq!((s.ran, s.skipped, s.misses), (7, 3, 0));
            }
            // Every tick runs: 400, 500 and 600 begin more than a period late (at 750, 755, 760).
            Overrun::CatchUp => {
                assert_eq!(dues, [100, 200, 300, 400, 500, 600, 700, 800, 900, 1000]);
                assert_eq!((s.ran, s.skipped, s.misses), (10, 0, 3));
            }
        }
    }
}
