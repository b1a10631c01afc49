//! A session: a device backend (the twin, or a recording played back), the servo loop in its
//! own thread (real time) or on a simulated clock (stepped), the recording thread, and the
//! summary the CLI prints.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use rcube_model::Device;
use serde_json::{json, Value};

use crate::clock::Clock;
use crate::control::{ControlParams, Field};
use crate::device::HapticDevice;
use crate::playback::Playback;
use crate::record::{self, McapFile};
use crate::render::{passivity, PassivityPolicy, Scene};
use crate::rt::RealTime;
use crate::safety::{Fault, Safety, SafetyConfig};
use crate::servo::{run_realtime, run_stepped, run_stepped_at, zero_on_panic, RunStats, Servo, ServoConfig};
use crate::telemetry::TickRecord;
use crate::twin::{Twin, TwinConfig, TwinTruth};

/// Which device the loop drives.
#[derive(Clone, Debug)]
pub enum Backend {
    Twin(Box<TwinConfig>),
    /// Play an rcube MCAP recording back through the loop.
    Playback(PathBuf),
}

#[derive(Clone, Debug)]
pub struct SessionConfig {
    pub scene: String,
    pub hand: String,
    pub servo: ServoConfig,
    pub duration: f64,
    /// None: stepped (simulated clock, deterministic).
    pub realtime: Option<RealTime>,
    pub control: ControlParams,
    /// Parameter changes at session times (s), applied through the loop's triple buffer.
    pub schedule: Vec<(f64, ControlParams)>,
    pub backend: Backend,
    pub safety: SafetyConfig,
    pub record: Option<PathBuf>,
    /// Hand the records back to the caller (for the Python API's arrays).
    pub keep_telemetry: bool,
    /// Extra entries for the recording's `rcube.session` metadata (e.g. the caller's whole
    /// configuration, so that a recording can be played back under the same settings).
    pub metadata: BTreeMap<String, String>,
    /// The scenes `Field::Scene(i)` of the control and the schedule index, preloaded.
    pub scenes: Vec<Arc<Scene>>,
    /// What to do with a scene that breaks the passivity condition at the servo rate.
    pub passivity: PassivityPolicy,
}

impl SessionConfig {
    pub fn new(dev: &Device) -> SessionConfig {
        SessionConfig {
            scene: "free".into(),
            hand: "free".into(),
            servo: ServoConfig::default(),
            duration: 10.0,
            realtime: Some(RealTime::default()),
            control: ControlParams::default(),
            schedule: Vec::new(),
            backend: Backend::Twin(Box::default()),
            safety: SafetyConfig::for_device(dev),
            record: None,
            keep_telemetry: false,
            metadata: BTreeMap::new(),
            scenes: Vec::new(),
            passivity: PassivityPolicy::Warn,
        }
    }
}

impl SessionConfig {
    /// Add `scene` to the session's table and return the field that renders it.
    pub fn add_scene(&mut self, scene: Arc<Scene>) -> Result<Field, String> {
        if let Some(i) = self.scenes.iter().position(|s| Arc::ptr_eq(s, &scene)) {
            return Ok(Field::Scene(i as u16));
        }
        let i = u16::try_from(self.scenes.len()).map_err(|_| "too many scenes in one session".to_string())?;
        self.scenes.push(scene);
        Ok(Field::Scene(i))
    }
}

/// The names `rcube run --scene` takes: the basic fields, then the shipped scenes.
pub fn scene_names() -> Vec<&'static str> {
    Field::NAMES.iter().copied().chain(Scene::shipped_names()).collect()
}

/// A shipped scene by name, or a scene file (a path ending `.toml`); errors name the file,
/// the object or field and the key, or list the names.
pub fn load_scene(spec: &str) -> Result<Scene, String> {
    if spec.ends_with(".toml") {
        return Scene::from_toml_file(std::path::Path::new(spec)).map_err(|e| e.to_string());
    }
    Scene::shipped(spec)
        .ok_or_else(|| format!("unknown scene {spec:?}: use one of {}, or a scene file (FILE.toml)", scene_names().join(", ")))
}

pub struct SessionOutput {
    pub summary: Value,
    pub stats: RunStats,
    pub faults: Vec<Fault>,
    pub telemetry: Vec<TickRecord>,
    /// The twin's hidden state at the end (None for playback).
    pub truth: Option<TwinTruth>,
    /// Playback only: the torques the recording wrote and those the loop wrote now.
    pub playback_torques: Option<Torques>,
}

/// Sets the flag that stops the recording thread when dropped.
struct StopOnDrop(Arc<AtomicBool>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

fn ring_capacity(ticks: u64) -> usize {
    // Room for about a second at 10 kHz: the recorder drains it every millisecond.
    (ticks as usize + 1).clamp(1024, 1 << 14)
}

/// Run a session to its end and return its summary and telemetry.
/// Every setting of a session in range, or an error naming it: nothing runs otherwise.
fn check(dev: &Device, cfg: &SessionConfig) -> Result<(), String> {
    let positive = |what: &str, v: f64, unit: &str| {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(format!("{what} {v} {unit}: must be a positive number"))
        }
    };
    positive("rate", cfg.servo.rate_hz, "Hz")?;
    positive("duration", cfg.duration, "s")?;
    positive("velocity filter cutoff", cfg.servo.velocity_cutoff_hz, "Hz")?;
    if let Backend::Twin(tc) = &cfg.backend {
        positive("twin max_step", tc.max_step, "s")?;
    }
    cfg.safety.check()?;
    // Soft walls as deep as half the workspace would push everywhere.
    let half = (0..3).map(|i| dev.params.legs[i].l1 * dev.legs[i].theta_max.sin()).fold(f64::INFINITY, f64::min);
    if cfg.safety.wall_margin >= half {
        return Err(format!(
            "safety wall_margin {} m: the soft walls would cover the whole workspace (half its side is {half:.4} m)",
            cfg.safety.wall_margin
        ));
    }
    let fields = std::iter::once(&cfg.control).chain(cfg.schedule.iter().map(|(_, p)| p));
    for p in fields {
        if let Some(i) = p.field.scene_index() {
            if i >= cfg.scenes.len() {
                return Err(format!("scene index {i}: the session has {} scene(s)", cfg.scenes.len()));
            }
        }
    }
    Ok(())
}

pub fn run(dev: Arc<Device>, cfg: SessionConfig) -> Result<SessionOutput, String> {
    check(&dev, &cfg)?;
    let ticks = (cfg.duration * cfg.servo.rate_hz).round().max(1.0) as u64;
    let clock = if cfg.realtime.is_some() { Clock::monotonic() } else { Clock::simulated() };
    let counts = dev.params.encoders.as_ref().map(|e| e.counts_per_turn).unwrap_or(1 << 20);
    match &cfg.backend {
        Backend::Twin(tc) => {
            let twin = Twin::new(dev.clone(), (**tc).clone(), clock.clone());
            drive(dev, cfg.clone(), ticks, clock, twin, None, |t| (Some(t.truth()), None))
        }
        Backend::Playback(path) => {
            let pb = Playback::from_mcap(path, counts, clock.clone())?;
            let ticks = ticks.min(pb.len() as u64);
            // Stepped, the playback follows the recording's own schedule (when it has one).
            let times: Vec<f64> = pb.scheduled[..ticks as usize].to_vec();
            let times = times.iter().all(|t| t.is_finite()).then_some(times);
            drive(dev, cfg.clone(), ticks, clock, pb, times, |p| (None, Some((p.recorded_torque.clone(), p.written.clone()))))
        }
    }
}

/// The recorded and the replayed torques of a playback.
pub type Torques = (Vec<[f64; 3]>, Vec<[f64; 3]>);

type Extra = (Option<TwinTruth>, Option<Torques>);

fn drive<D: HapticDevice + 'static>(
    dev: Arc<Device>,
    cfg: SessionConfig,
    ticks: u64,
    clock: Clock,
    mut device: D,
    times: Option<Vec<f64>>,
    extra: impl FnOnce(&D) -> Extra,
) -> Result<SessionOutput, String> {
    let passivity = check_passivity(&dev, &cfg)?;
    let mut metadata = BTreeMap::new();
    metadata.insert("device".to_string(), dev.params.name.clone());
    metadata.insert("scene".to_string(), cfg.scene.clone());
    metadata.insert("hand".to_string(), cfg.hand.clone());
    metadata.insert("rate_hz".to_string(), cfg.servo.rate_hz.to_string());
    metadata.insert("backend".to_string(), device.name().to_string());
    metadata.insert("mode".to_string(), if cfg.realtime.is_some() { "realtime" } else { "stepped" }.to_string());
    for (k, v) in &cfg.metadata {
        metadata.entry(k.clone()).or_insert_with(|| v.clone());
    }
    let file = match &cfg.record {
        Some(p) => Some(McapFile::create(p, &metadata)?),
        None => None,
    };
    let (producer, consumer) = rtrb::RingBuffer::new(ring_capacity(ticks));
    let done = Arc::new(AtomicBool::new(false));
    let recorder = record::spawn(consumer, file, cfg.keep_telemetry, ticks as usize, done.clone());
    // However this function ends, the recording thread is told to stop.
    let _stop = StopOnDrop(done.clone());
    let (mut input, output) = triple_buffer::triple_buffer(&cfg.control);
    device.enable().map_err(|e| e.to_string())?;
    let safety = Safety::new(cfg.safety);
    let mut servo = Servo::new(dev.clone(), device, output, Some(producer), safety, cfg.servo).with_scenes(cfg.scenes.clone());
    let mut schedule = cfg.schedule.clone();
    schedule.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut next = 0;
    let mut between = move |_k: u64, t: f64| {
        while next < schedule.len() && schedule[next].0 <= t {
            input.write(schedule[next].1);
            next += 1;
        }
    };
    let (stats, mut servo) = match cfg.realtime {
        Some(rt) => {
            let handle = std::thread::Builder::new()
                .name("rcube-servo".into())
                .spawn(move || {
                    let stats = zero_on_panic(&mut servo, |s| run_realtime(s, &clock, ticks, rt, &mut between));
                    (stats, servo)
                })
                .map_err(|e| e.to_string())?;
            let (stats, servo) = handle.join().map_err(|_| "the servo thread panicked".to_string())?;
            (stats?, servo)
        }
        None => {
            let stats = match &times {
                Some(t) => zero_on_panic(&mut servo, |s| run_stepped_at(s, &clock, t, &mut between))?,
                None => zero_on_panic(&mut servo, |s| run_stepped(s, &clock, ticks, &mut between))?,
            };
            (stats, servo)
        }
    };
    let _ = servo.device.write(&[0.0; 3]);
    servo.device.disable();
    done.store(true, Ordering::Release);
    let recorded = recorder.join().map_err(|_| "the recording thread panicked".to_string())?;
    let faults: Vec<Fault> = servo.safety.faults().copied().collect();
    let mut summary = summarize(&cfg, &stats, &servo, &faults);
    summary["passivity"] = passivity;
    // A recording that fails is an error, which also says what the session itself did: it ran
    // and drove the motors.
    let failed = |e: String| {
        // No half-written file is left behind.
        if let Some(p) = &cfg.record {
            let _ = std::fs::remove_file(p);
        }
        let fired: Vec<String> = faults.iter().map(|f| f.to_string()).collect();
        let fired = if fired.is_empty() { "none".to_string() } else { fired.join("; ") };
        format!("recording failed: {e} (the session ran {} ticks; faults: {fired})", stats.ticks)
    };
    if let Some(e) = recorded.error {
        return Err(failed(e));
    }
    if let Some(mut f) = recorded.file {
        for fault in &faults {
            f.write_fault(fault.time, &fault_json(fault)).map_err(failed)?;
        }
        f.finish(stats.ticks as f64 / cfg.servo.rate_hz, &summary).map_err(failed)?;
    }
    let (truth, mut playback_torques) = extra(&servo.device);
    if let Some((_, written)) = playback_torques.as_mut() {
        written.truncate(stats.ticks as usize); // not the zero torque written at the end
    }
    Ok(SessionOutput { summary, stats, faults, telemetry: recorded.records, truth, playback_torques })
}

/// The passivity check of every scene of the session at its servo rate: warnings on stderr
/// (or an error under `PassivityPolicy::Refuse`), and the summary's `passivity` (null
/// without a scene): whether all are passive, the least margin K_max − K, each element.
fn check_passivity(dev: &Device, cfg: &SessionConfig) -> Result<Value, String> {
    if cfg.scenes.is_empty() {
        return Ok(Value::Null);
    }
    let mut elements = Vec::new();
    let mut warnings = Vec::new();
    let mut refused = Vec::new();
    let mut passive = true;
    let mut margin = f64::INFINITY;
    let mut b = 0.0;
    for scene in &cfg.scenes {
        let r = passivity::check_device(scene, dev, cfg.servo.rate_hz);
        b = r.b;
        passive &= r.passive();
        for e in &r.elements {
            margin = margin.min(e.margin());
            elements.push(json!({
                "scene": scene.name(), "element": e.element, "stiffness_n_per_m": e.stiffness,
                "damping_n_s_per_m": e.damping, "k_max_n_per_m": e.k_max, "margin_n_per_m": e.margin(),
                "passive": e.passive,
            }));
        }
        match r.enforce(cfg.passivity) {
            Ok(w) => {
                if !w.is_empty() {
                    eprintln!("rcube: scene {}: {}", scene.name(), r.header());
                }
                for m in w {
                    eprintln!("rcube: scene {}: {m}", scene.name());
                    warnings.push(format!("scene {}: {m}", scene.name()));
                }
            }
            Err(e) => refused.push(format!("scene {} is not passive (refused): {e}", scene.name())),
        }
    }
    if !refused.is_empty() {
        return Err(refused.join("\n"));
    }
    Ok(json!({
        "passive": passive,
        "b_n_s_per_m": b,
        "rate_hz": cfg.servo.rate_hz,
        "margin_n_per_m": if margin.is_finite() { json!(margin) } else { Value::Null },
        "warnings": warnings,
        "elements": elements,
    }))
}

/// The stiffness of the first object of the session's scene (the initial one, else the
/// first the schedule uses), None without one.
fn wall_stiffness(cfg: &SessionConfig) -> Option<f64> {
    let scene = match cfg.control.field.scene_index() {
        Some(i) => cfg.scenes.get(i),
        None => cfg.scenes.first(),
    }?;
    scene.objects().first().map(|o| o.stiffness)
}

pub fn fault_json(f: &Fault) -> Value {
    json!({"kind": f.kind.name(), "time_s": f.time, "motor": f.motor.map(|m| m + 1), "value": f.value, "message": f.to_string()})
}

fn summarize<D: HapticDevice>(cfg: &SessionConfig, stats: &RunStats, servo: &Servo<D>, faults: &[Fault]) -> Value {
    let us = 1e6;
    let (torque_scaled, force_limited) = servo.safety.saturation_counts();
    // Release points not served on time either way: the strict count of a real-time run.
    let missed = stats.deadline_misses + stats.skipped;
    json!({
        "scene": cfg.scene,
        "hand": cfg.hand,
        "backend": servo.device.name(),
        "mode": if cfg.realtime.is_some() { "realtime" } else { "stepped" },
        // The schedule run: for a playback, as much of the recording as was played.
        "duration_s": (stats.ticks + stats.skipped) as f64 / cfg.servo.rate_hz,
        "rate_hz_target": cfg.servo.rate_hz,
        "rate_hz": stats.ticks as f64 / stats.wall_time.max(1e-12),
        "ticks": stats.ticks,
        "wall_time_s": stats.wall_time,
        "deadline_misses": stats.deadline_misses,
        "periods_skipped": stats.skipped,
        "release_points_missed": missed,
        "release_points_missed_fraction": missed as f64 / (stats.ticks + stats.skipped).max(1) as f64,
        "overrun": cfg.realtime.map(|r| r.overrun.name()),
        "deadline_miss_fraction": stats.deadline_misses as f64 / stats.ticks.max(1) as f64,
        "period_jitter_p50_us": stats.lateness.quantile(0.5) * us,
        "period_jitter_p99_us": stats.lateness.quantile(0.99) * us,
        "period_jitter_max_us": stats.lateness.max() * us,
        "tick_compute_p50_us": stats.compute.quantile(0.5) * us,
        "tick_compute_p99_us": stats.compute.quantile(0.99) * us,
        "tick_compute_max_us": stats.compute.max() * us,
        "rt_policy": stats.rt_policy.policy,
        "memory_locked": stats.rt_policy.memory_locked,
        "cpu_latency_qos": stats.rt_policy.latency_qos,
        "spin_us": stats.spin * us,
        "max_force_n": servo.max_force,
        "wall_stiffness_n_per_m": wall_stiffness(cfg),
        "max_penetration_mm": servo.max_penetration * 1e3,
        "energy_to_hand_j": servo.energy_to_hand,
        "max_torque_nm": servo.max_torque,
        "torque_limited_ticks": torque_scaled,
        "force_limited_ticks": force_limited,
        "telemetry_dropped": servo.dropped_records,
        "recorded": cfg.record.as_ref().map(|p| p.display().to_string()),
        "faults": faults.iter().map(fault_json).collect::<Vec<_>>(),
    })
}
