//! A session: a device backend (the twin, a recording played back, or any `HapticDevice`),
//! the servo loop in its own thread (real time) or on a simulated clock (stepped), the
//! recording thread, and the summary. `plan` turns the configuration into the loop's scene
//! table and parameters; `summary` says what the run did.

pub mod plan;
pub mod startup;
pub mod stepper;
pub mod summary;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use rcube_model::Device;
use serde_json::Value;

use crate::control::ControlParams;
use crate::error::RuntimeError;
use crate::playback::RecordingFile;
use crate::record::{self, McapFile};
use crate::record::{CONFIG_KEY, FORMAT_KEY, FORMAT_VERSION};
use crate::safety::{Fault, Safety};
use crate::servo::{run_realtime, run_stepped, run_stepped_at, zero_on_panic, RunStats, Servo};
use crate::telemetry::TickRecord;
use rcube_hal::clock::Clock;
use rcube_hal::{DeviceOutput, HapticDevice, OutputValue};

pub use crate::config::{BackendConfig, ScheduleEntry, SessionConfig, StartupChecks};
pub use plan::{load_scene, plan, scene_names, Plan};
pub use summary::{fault_json, SUMMARY_KEYS};

pub struct SessionOutput {
    pub summary: Value,
    pub stats: RunStats,
    pub faults: Vec<Fault>,
    pub telemetry: Vec<TickRecord>,
    /// The backend's own output (the twin's hidden final state; a playback's `recorded` and
    /// `written` torques).
    pub output: DeviceOutput,
    /// What the session warns of, one line each (the caller shows them).
    pub warnings: Vec<String>,
}

impl SessionOutput {
    /// A three-vector of the backend's output (e.g. the twin's final `theta`).
    pub fn vector3(&self, name: &str) -> Option<[f64; 3]> {
        match self.output.get(name) {
            Some(OutputValue::Vector(v)) if v.len() == 3 => Some([v[0], v[1], v[2]]),
            _ => None,
        }
    }

    /// Rows of three of the backend's output (e.g. a playback's `written` torques).
    pub fn rows(&self, name: &str) -> Option<&[[f64; 3]]> {
        match self.output.get(name) {
            Some(OutputValue::Rows(r)) => Some(r),
            _ => None,
        }
    }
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

pub use crate::servo::Stop;

/// Run a session on the backend its configuration names, to its end.
pub fn run(dev: Arc<Device>, cfg: SessionConfig) -> Result<SessionOutput, RuntimeError> {
    run_until(dev, cfg, &Stop::new())
}

/// Run a session to its end or until `stop` is requested and its ramps have run.
pub fn run_until(dev: Arc<Device>, cfg: SessionConfig, stop: &Stop) -> Result<SessionOutput, RuntimeError> {
    let plan = plan::plan(&dev, &cfg)?;
    let clock = if cfg.realtime.is_some() { Clock::monotonic() } else { Clock::simulated() };
    let opened = cfg.backend.open(&dev, cfg.servo.rate_hz, cfg.duration, &clock)?;
    let ticks = opened.ticks.map_or(cfg.ticks(), |n| n.min(cfg.ticks()));
    // Stepped, a device with a schedule of its own (a recording's) is run on it.
    let times = opened.times.map(|mut t| {
        t.truncate(ticks as usize);
        t
    });
    let times = times.filter(|t| t.iter().all(|t| t.0.is_finite()));
    let mut out = drive(dev, &cfg, plan, ticks, clock, opened.device, times, stop)?;
    if let Some(finish) = opened.finish {
        let faults = out.faults.iter().map(|f| (f.kind.name().to_string(), f.time)).collect();
        let end = rcube_hal::Ended { faults, ticks: out.stats.ticks, output: &out.output };
        let done = finish(&end);
        for w in done.warnings {
            out.summary["warnings"].as_array_mut().expect("a list").push(Value::from(w.clone()));
            out.warnings.push(w);
        }
        if let Some((key, value)) = done.summary {
            out.summary[key] = value;
        }
    }
    Ok(out)
}

/// Run a session on `device`, any backend: the configuration's backend is not used. The
/// device must read the clock it is given (a simulated one when stepped).
pub fn run_on<D: HapticDevice + 'static>(
    dev: Arc<Device>,
    cfg: SessionConfig,
    stop: &Stop,
    make: impl FnOnce(Clock) -> D,
) -> Result<SessionOutput, RuntimeError> {
    let plan = plan::plan(&dev, &cfg)?;
    let clock = if cfg.realtime.is_some() { Clock::monotonic() } else { Clock::simulated() };
    let device = make(clock.clone());
    drive(dev, &cfg, plan, cfg.ticks(), clock, device, None, stop)
}

/// The recording's metadata: the device and scene, the format and the whole configuration.
fn metadata(dev: &Device, cfg: &SessionConfig, backend: &str) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert(FORMAT_KEY.to_string(), FORMAT_VERSION.to_string());
    m.insert(CONFIG_KEY.to_string(), cfg.to_json().to_string());
    m.insert("device".to_string(), dev.params.name.clone());
    m.insert("scene".to_string(), cfg.scene.clone());
    m.insert("rate_hz".to_string(), cfg.servo.rate_hz.to_string());
    m.insert("backend".to_string(), backend.to_string());
    m.insert("mode".to_string(), if cfg.realtime.is_some() { "realtime" } else { "stepped" }.to_string());
    for (k, v) in &cfg.metadata {
        m.entry(k.clone()).or_insert_with(|| v.clone());
    }
    m
}

#[allow(clippy::too_many_arguments)]
fn drive<D: HapticDevice + 'static>(
    dev: Arc<Device>,
    cfg: &SessionConfig,
    plan: Plan,
    ticks: u64,
    clock: Clock,
    device: D,
    times: Option<Vec<(f64, f64)>>,
    stop: &Stop,
) -> Result<SessionOutput, RuntimeError> {
    launch(dev, cfg, plan, ticks, clock, device, times, stop, None)?.wait()
}

/// How the servo runs: in its own thread (real time), or already run (stepped).
enum Runner<D: HapticDevice> {
    Thread(std::thread::JoinHandle<(Result<RunStats, RuntimeError>, Servo<D>)>),
    Done(RunStats, Box<Servo<D>>),
}

/// A session under way: its servo, its recorder, what the summary needs at the end.
pub(crate) struct Running<D: HapticDevice> {
    dev: Arc<Device>,
    cfg: SessionConfig,
    plan: Plan,
    runner: Runner<D>,
    recorder: std::thread::JoinHandle<record::Recorded>,
    done: Arc<AtomicBool>,
    _stop: StopOnDrop,
    passivity: Value,
    warnings: Vec<String>,
    homing: Value,
    selftest: Value,
}

/// Start a session: the checks, the recorder, the servo with its device enabled. Real time,
/// the servo runs in its own thread from here; stepped, it runs to its end now. A live
/// session brings its link and takes the loop's parameters' input (`params`) instead of a
/// schedule.
#[allow(clippy::too_many_arguments)]
pub(crate) fn launch<D: HapticDevice + 'static>(
    dev: Arc<Device>,
    cfg: &SessionConfig,
    plan: Plan,
    ticks: u64,
    clock: Clock,
    mut device: D,
    times: Option<Vec<(f64, f64)>>,
    stop: &Stop,
    live: Option<(crate::servo::ports::LiveLink, &mut Option<triple_buffer::Input<ControlParams>>)>,
) -> Result<Running<D>, RuntimeError> {
    let (passivity, mut warnings) = summary::check_passivity(&dev, cfg, &plan)?;
    if plan.initial.feedforward || plan.schedule.iter().any(|(_, p)| p.feedforward) {
        // A known defect, said where it acts: θ̈ differenced from encoder counts is noise.
        warnings.push(
            "the feed-forward's θ̈ is a difference of filtered velocities, so encoder-count noise: it pushes the hand \
             in bursts up to max_force even in free space (docs/SAFETY.md)"
                .to_string(),
        );
    }
    check_watchdog(&device, cfg, &mut warnings)?;
    let homing = home_first(&mut device, &dev, cfg, &clock, stop, &mut warnings)?;
    let selftest = check_first(&mut device, &dev, cfg, &clock, stop, &mut warnings)?;
    let file = match &cfg.record {
        Some(p) => Some(
            McapFile::create(p, &metadata(&dev, cfg, device.name()), cfg.overwrite)?.with_foxglove(foxglove(&dev, cfg, &plan))?,
        ),
        None => None,
    };
    let (producer, consumer) = rtrb::RingBuffer::new(ring_capacity(ticks));
    let done = Arc::new(AtomicBool::new(false));
    let keep = if cfg.keep_telemetry { ticks as usize } else { 0 };
    let recorder = record::spawn(consumer, file, cfg.keep_telemetry, keep, done.clone());
    // However this function ends, the recording thread is told to stop.
    let stop_recorder = StopOnDrop(done.clone());
    let (mut input, output) = triple_buffer::triple_buffer(&plan.initial);
    device.enable()?;
    // From here the servo owns the device: dropping it, however this ends, zeroes the torque
    // and disables the device.
    let mut servo = Servo::new(dev.clone(), device, output, Some(producer), Safety::new(cfg.safety, &dev), cfg.servo)
        .with_scenes(plan.scenes.clone())
        .with_stop(stop.flag());
    let mut schedule = plan.schedule.clone();
    if let Some((link, params)) = live {
        servo = servo.with_live(link);
        // The live handle writes the parameters from now on (a live session has no schedule).
        *params = Some(input);
        input = triple_buffer::triple_buffer(&plan.initial).0;
        schedule.clear();
    }
    let mut next = 0;
    let between = move |_k: u64, t: f64| {
        while next < schedule.len() && schedule[next].0 <= t {
            input.write(schedule[next].1);
            next += 1;
        }
    };
    let runner = start(servo, clock, ticks, cfg.realtime, times, between)?;
    Ok(Running {
        dev,
        cfg: cfg.clone(),
        plan,
        runner,
        recorder,
        done,
        _stop: stop_recorder,
        passivity,
        warnings,
        homing,
        selftest,
    })
}

/// The drive's own watchdog is the last line of defence when the host stalls: it must be
/// there (a warning where it is not), and long enough not to cut every command.
fn check_watchdog<D: HapticDevice>(device: &D, cfg: &SessionConfig, warnings: &mut Vec<String>) -> Result<(), RuntimeError> {
    if !device.drives_motors() {
        return Ok(());
    }
    match device.watchdog() {
        None => warnings.push(format!(
            "backend {} declares no drive watchdog: a stalled host would leave the last torque on the motors",
            device.name()
        )),
        Some(w) if w.is_nan() || w < 2.0 / cfg.servo.rate_hz => {
            return Err(rcube_model::SettingError::new(
                "backend",
                device.name(),
                format!("its drive watchdog of {w} s is shorter than two periods at {} Hz", cfg.servo.rate_hz),
            )
            .into())
        }
        Some(_) => {}
    }
    Ok(())
}

/// The self-test first (`startup_checks`), after homing, where the device has not passed them
/// since power-up: its report, the session's clock then restarted for the loop. A failed check
/// refuses the session, the device left disabled. A device left unhomed (homing off) gets no
/// torque at all: nothing to check.
fn check_first<D: HapticDevice>(
    device: &mut D,
    dev: &Device,
    cfg: &SessionConfig,
    clock: &Clock,
    stop: &Stop,
    warnings: &mut Vec<String>,
) -> Result<Value, RuntimeError> {
    if !device.drives_motors() || device.checked() || !device.homed() {
        return Ok(Value::Null);
    }
    match cfg.startup_checks {
        StartupChecks::Waived => {
            warnings.push(format!(
                "backend {} has not passed homing and the self-test since power-up, and startup_checks is waived: \
                 a wiring fault is left to the run-time checks (docs/SAFETY.md)",
                device.name()
            ));
            return Ok(Value::Null);
        }
        StartupChecks::Required if device.simulation_ref().is_none() => {
            return Err(rcube_model::SettingError::new(
                "startup_checks",
                "required",
                format!(
                    "backend {} has not passed homing and the self-test since power-up: run `rcube selftest` on it, \
                     or set startup_checks to run (them first) or waived",
                    device.name()
                ),
            )
            .into());
        }
        StartupChecks::Required | StartupChecks::Run => {}
    }
    let st = crate::startup::SelftestConfig { homing: cfg.homing.unwrap_or_default(), ..Default::default() };
    let at = crate::startup::At { clock: clock.clone(), stop: stop.clone() };
    let report = crate::startup::selftest(device, dev, &at, &st);
    clock.restart();
    if let Some(c) = report.checks.iter().find(|c| !c.passed) {
        return Err(crate::startup::StartupFault {
            kind: c.name,
            motor: c.unit,
            message: format!("the self-test before the session failed: {}", c.message),
        }
        .into());
    }
    device.set_checked();
    Ok(report.to_json())
}

/// Homing first, where the encoders do not know their zero (its report); the session's clock
/// then starts again for the loop. With homing off, a warning: no torque at all until homed.
fn home_first<D: HapticDevice>(
    device: &mut D,
    dev: &Device,
    cfg: &SessionConfig,
    clock: &Clock,
    stop: &Stop,
    warnings: &mut Vec<String>,
) -> Result<Value, RuntimeError> {
    if !device.drives_motors() || device.homed() {
        return Ok(Value::Null);
    }
    let Some(h) = &cfg.homing else {
        warnings.push(format!(
            "backend {} does not know its encoders' zero and homing is off: no torque at all until it is homed",
            device.name()
        ));
        return Ok(Value::Null);
    };
    let report = crate::startup::home(device, dev, &crate::startup::At { clock: clock.clone(), stop: stop.clone() }, h)?;
    clock.restart();
    Ok(report.to_json())
}

/// What a recording's Foxglove channels draw: the scenes as the schedule switches them (a live
/// session's switches are its clients' and are not known here: its first scene is drawn).
fn foxglove(dev: &Arc<Device>, cfg: &SessionConfig, plan: &Plan) -> record::foxglove::FoxgloveSource {
    let mut scenes: Vec<(f64, Arc<rcube_render::Scene>)> = Vec::new();
    let starts = std::iter::once((0.0, &plan.initial)).chain(plan.schedule.iter().map(|(t, p)| (*t, p)));
    for (t, params) in starts {
        if let Some(s) = plan.scenes.get(params.scene as usize) {
            if scenes.last().is_none_or(|(_, last)| !Arc::ptr_eq(s, last)) {
                scenes.push((t, s.clone()));
            }
        }
    }
    record::foxglove::FoxgloveSource { dev: dev.clone(), scenes, rate_hz: cfg.servo.rate_hz, max_force: cfg.safety.max_force }
}

/// Run the servo: in real time on a thread of its own, or stepped here to its end (on the
/// recording's own schedule where `times` gives one).
fn start<D: HapticDevice + 'static>(
    mut servo: Servo<D>,
    clock: Clock,
    ticks: u64,
    realtime: Option<crate::rt::RealTime>,
    times: Option<Vec<(f64, f64)>>,
    mut between: impl FnMut(u64, f64) + Send + 'static,
) -> Result<Runner<D>, RuntimeError> {
    match realtime {
        Some(rt) => {
            let handle = std::thread::Builder::new()
                .name("rcube-servo".into())
                .spawn(move || {
                    let stats = zero_on_panic(&mut servo, |s| run_realtime(s, &clock, ticks, rt, &mut between));
                    (stats, servo)
                })
                .map_err(|e| RuntimeError::Thread(e.to_string()))?;
            Ok(Runner::Thread(handle))
        }
        None => {
            let stats = match &times {
                Some(t) => zero_on_panic(&mut servo, |s| run_stepped_at(s, &clock, t, &mut between))?,
                None => zero_on_panic(&mut servo, |s| run_stepped(s, &clock, ticks, &mut between))?,
            };
            Ok(Runner::Done(stats, Box::new(servo)))
        }
    }
}

impl<D: HapticDevice + 'static> Running<D> {
    /// Whether the servo has ended (its run over, or its thread gone).
    pub(crate) fn finished(&self) -> bool {
        match &self.runner {
            Runner::Thread(h) => h.is_finished(),
            Runner::Done(..) => true,
        }
    }

    /// Wait for the servo to end, then the recorder; the summary.
    pub(crate) fn wait(self) -> Result<SessionOutput, RuntimeError> {
        let Running { dev, cfg, plan, runner, recorder, done, _stop, passivity, mut warnings, homing, selftest } = self;
        let cfg = &cfg;
        let (stats, mut servo) = match runner {
            Runner::Thread(handle) => {
                let (stats, servo) = handle.join().map_err(|_| RuntimeError::Thread("the servo thread panicked".into()))?;
                (stats?, servo)
            }
            Runner::Done(stats, servo) => (stats, *servo),
        };
        let output = servo.device.simulation().map(|s| s.output()).unwrap_or_default();
        let backend = servo.device.name();
        let hand = servo.device.simulation_ref().and_then(|s| s.hand());
        // Zero torque and disabled now, before waiting for the recorder (the servo's Drop would too).
        rcube_hal::zero_and_disable(&mut servo.device);
        done.store(true, Ordering::Release);
        let recorded = recorder.join().map_err(|_| RuntimeError::Thread("the recording thread panicked".into()))?;
        let faults: Vec<Fault> = servo.safety().faults().copied().collect();
        let ran = summary::Ran {
            cfg,
            plan: &plan,
            stats: &stats,
            accounts: servo.accounts(),
            saturation: servo.safety().saturation_counts(),
            backend,
            hand,
            faults: &faults,
        };
        let mut summary = summary::summarize(&ran);
        summary["homing"] = homing;
        summary["selftest"] = selftest;
        summary["homed"] = Value::from(servo.device.homed());
        summary["interrupted"] = Value::from(servo.safety().stop_time().is_some());
        summary["stopped_at_s"] = servo.safety().stop_time().map_or(Value::Null, Value::from);
        let mut passivity = passivity;
        // Checked at the planned rate; a real-time loop that fell short is checked again at the
        // rate it achieved (release points run per second of the run).
        let achieved = if stats.wall_time > 0.0 { stats.ticks as f64 / stats.wall_time } else { cfg.servo.rate_hz };
        if cfg.realtime.is_some() && passivity.is_object() && achieved < 0.99 * cfg.servo.rate_hz {
            let at = summary::passivity_at(&dev, &plan, achieved, &cfg.servo.estimator());
            if at["passive"] == Value::Bool(false) && passivity["passive"] == Value::Bool(true) {
                warnings.push(format!(
                    "the loop ran at {achieved:.0} Hz, not {} Hz: at that rate the scene is not passive (margin {} N/m)",
                    cfg.servo.rate_hz, at["margin_n_per_m"]
                ));
            }
            passivity["achieved"] = at;
        }
        summary["passivity"] = passivity;
        summary["warnings"] = Value::from(warnings.clone());
        // A recording that fails (a full disk) does not undo the session: it ran and drove the
        // motors, and its summary says so. The file keeps what was written before the failure,
        // which playback and `rcube replay` read up to the tear.
        let mut recording_error = recorded.error.map(|e| e.to_string());
        if let (Some(mut f), None) = (recorded.file, &recording_error) {
            let finished = faults
                .iter()
                .try_for_each(|fault| f.write_fault(fault.time, &fault_json(fault)))
                .and_then(|_| f.finish(stats.ticks as f64 / cfg.servo.rate_hz, &summary));
            recording_error = finished.err().map(|e| e.to_string());
        }
        if let Some(e) = &recording_error {
            let path = cfg.record.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
            let w = format!("the recording failed: {e}; {path} holds the ticks written before the failure");
            warnings.push(w.clone());
            summary["warnings"].as_array_mut().expect("a list").push(Value::from(w));
            summary["recording_error"] = Value::from(e.clone());
        }
        Ok(SessionOutput { summary, stats, faults, telemetry: recorded.records, output, warnings })
    }
}

impl SessionConfig {
    /// The configuration a recording was made with, set to play it back through the loop: the
    /// same scene and its parameters, control, safety, rate and schedule, for as long as the
    /// recording lasts, stepped. Recordings of format 0 (before the schema, the Python API's
    /// settings) are read too; a newer format is refused, naming its version.
    pub fn from_recording(dev: &Device, path: &Path) -> Result<SessionConfig, RuntimeError> {
        let file = RecordingFile::read(path)?;
        let version = file.metadata.get(FORMAT_KEY).cloned().unwrap_or_else(|| "0".to_string());
        let shown = path.display().to_string();
        let refuse = |message: &str| RuntimeError::RecordingVersion {
            path: shown.clone(),
            version: version.clone(),
            message: message.to_string(),
        };
        let mut cfg = match version.parse::<u32>() {
            // Format 2 stored the filtered estimator's cutoff (`servo.velocity_cutoff_hz`), which
            // the schema still reads as that estimator.
            Ok(v) if (1..=FORMAT_VERSION).contains(&v) => {
                let text = file.metadata.get(CONFIG_KEY).ok_or_else(|| refuse("no session configuration in the metadata"))?;
                let mut json: Value =
                    serde_json::from_str(text).map_err(|e| refuse(&format!("the configuration does not parse: {e}")))?;
                if v == 1 {
                    from_format_1(&mut json);
                }
                if v <= 3 {
                    from_format_3(&mut json);
                }
                SessionConfig::from_json(dev, &json)?
            }
            Ok(0) => {
                let text = file.metadata.get("config").ok_or_else(|| refuse("no session configuration in the metadata"))?;
                let old: Value =
                    serde_json::from_str(text).map_err(|e| refuse(&format!("the configuration does not parse: {e}")))?;
                let mut json = from_format_0(&old);
                from_format_1(&mut json);
                from_format_3(&mut json);
                SessionConfig::from_json(dev, &json)?
            }
            _ => return Err(refuse(&format!("this rcube reads formats 0 to {FORMAT_VERSION}"))),
        };
        cfg.backend = BackendConfig::playback(path);
        cfg.duration = file.ticks.len().max(1) as f64 / cfg.servo.rate_hz;
        cfg.realtime = None;
        cfg.record = None;
        cfg.overwrite = false;
        Ok(cfg)
    }
}

/// A format-1 recording's settings in this schema: the fixed encoder step gave way to the
/// acceleration bound (the playback judges the encoders by today's checks), and the scene's
/// force then ramped in over `ramp_in` from the first tick, which an infinite `start_force`
/// replays. The velocity then came from the filtered difference (300 Hz unless set).
fn from_format_1(cfg: &mut Value) {
    if let Some(top) = cfg.as_object_mut() {
        let servo = top.entry("servo").or_insert_with(|| serde_json::json!({}));
        if let Some(servo) = servo.as_object_mut() {
            servo.entry("velocity_cutoff_hz").or_insert_with(|| Value::from(300.0));
        }
    }
    if let Some(safety) = cfg.get_mut("safety").and_then(Value::as_object_mut) {
        safety.remove("max_encoder_step");
        safety.entry("start_force").or_insert_with(|| Value::from("inf"));
    } else if let Some(top) = cfg.as_object_mut() {
        top.insert("safety".into(), serde_json::json!({"start_force": "inf"}));
    }
}

/// Formats up to 3 ran the feed-forward on the unfiltered difference of velocities.
fn from_format_3(cfg: &mut Value) {
    if let Some(top) = cfg.as_object_mut() {
        let servo = top.entry("servo").or_insert_with(|| serde_json::json!({}));
        if let Some(servo) = servo.as_object_mut() {
            servo.entry("acceleration_cutoff_hz").or_insert(Value::Null);
        }
    }
}

/// A format-0 recording's settings (the Python API's flat dict) in format 1's schema.
fn from_format_0(old: &Value) -> Value {
    let mut out = serde_json::Map::new();
    let mut safety = serde_json::Map::new();
    for (k, v) in old.as_object().into_iter().flatten() {
        match k.as_str() {
            "scene" | "anchor" | "stiffness" | "damping" | "force" | "gravity_compensation" | "feedforward" | "duration" => {
                out.insert(k.clone(), v.clone());
            }
            "rate" => {
                out.insert("servo".into(), serde_json::json!({"rate_hz": v}));
            }
            "schedule" => {
                let entries: Vec<Value> = v
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|e| {
                        let mut m = e[1].as_object().cloned().unwrap_or_default();
                        m.insert("t".into(), e[0].clone());
                        Value::Object(m)
                    })
                    .collect();
                out.insert("schedule".into(), Value::from(entries));
            }
            s if crate::schema::of::<crate::safety::SafetyConfig>()["properties"].get(s).is_some() => {
                let v = if s == "max_torque" && v.is_number() { serde_json::json!([v, v, v]) } else { v.clone() };
                safety.insert(k.clone(), v);
            }
            _ => {}
        }
    }
    if !safety.is_empty() {
        out.insert("safety".into(), Value::Object(safety));
    }
    Value::Object(out)
}
