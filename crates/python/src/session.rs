//! `rcube._native.run_session`: one haptic session of rcube-runtime (the servo loop on the
//! digital twin or on a recording played back), run with the GIL released. The configuration
//! comes as a dict (the Python `rcube.Session` validates and fills it); the result is a dict
//! with the summary, the telemetry as numpy arrays, the faults, the twin's hidden final state
//! and, for playback, the recorded and the replayed torques.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rcube_runtime::render::{PassivityPolicy, Scene};
use rcube_runtime::session::{self, Backend, SessionConfig};
use rcube_runtime::{ArmImpedance, ControlParams, FaultKind, Field, HandScript, Overrun, RealTime, TickRecord, TwinConfig};

use crate::device::PyDevice;

/// The configuration dict, read key by key; keys left over are an error (a typo in the
/// Python layer, not the user's: `rcube.Session` names the user's bad arguments).
struct Opts<'py> {
    d: Bound<'py, PyDict>,
    used: Vec<String>,
}

impl<'py> Opts<'py> {
    fn new(d: Bound<'py, PyDict>) -> Self {
        Opts { d, used: Vec::new() }
    }

    fn get<T>(&mut self, key: &str) -> PyResult<Option<T>>
    where
        T: for<'a> FromPyObject<'a, 'py>,
    {
        self.used.push(key.to_string());
        match self.d.get_item(key)? {
            None => Ok(None),
            Some(v) if v.is_none() => Ok(None),
            Some(v) => v.extract::<T>().map(Some).map_err(|e| {
                let e: PyErr = e.into();
                PyTypeError::new_err(format!("session option {key}: {e}"))
            }),
        }
    }

    fn or<T>(&mut self, key: &str, default: T) -> PyResult<T>
    where
        T: for<'a> FromPyObject<'a, 'py>,
    {
        Ok(self.get(key)?.unwrap_or(default))
    }

    fn finish(self) -> PyResult<()> {
        for k in self.d.keys() {
            let k: String = k.extract()?;
            if !self.used.contains(&k) {
                return Err(PyValueError::new_err(format!("unknown session option {k:?}")));
            }
        }
        Ok(())
    }
}

/// The rendered scenes a session uses, by the name or path they were given, loaded once.
type Scenes = Vec<(String, Arc<Scene>)>;

/// The field of a scene, with the parameters the options give; a shipped scene or a scene
/// file (`.toml`) is loaded into `scenes` and rendered.
fn field(scene: &str, o: &mut Opts, seq: u64, scenes: &mut Scenes) -> PyResult<Field> {
    let base = match scene {
        "external" => Field::External { force: [0.0; 3], seq },
        s => match Field::by_name(s) {
            Some(f) => f,
            None => {
                let i = match scenes.iter().position(|(n, _)| n == s) {
                    Some(i) => i,
                    None => {
                        let sc = session::load_scene(s).map_err(|e| {
                            PyValueError::new_err(if s.ends_with(".toml") { e } else { format!("{e} (or external)") })
                        })?;
                        scenes.push((s.to_string(), Arc::new(sc)));
                        scenes.len() - 1
                    }
                };
                Field::Scene(u16::try_from(i).map_err(|_| PyValueError::new_err("too many scenes"))?)
            }
        },
    };
    Ok(match base {
        Field::Free => Field::Free,
        Field::Spring { anchor, stiffness, damping } => Field::Spring {
            anchor: o.or("anchor", anchor)?,
            stiffness: o.or("stiffness", stiffness)?,
            damping: o.or("damping", damping)?,
        },
        Field::Damping { damping } => Field::Damping { damping: o.or("damping", damping)? },
        Field::External { force, seq } => Field::External { force: o.or("force", force)?, seq },
        Field::Scene(i) => Field::Scene(i),
    })
}

/// The scene's own options, read so that `finish` does not call them unknown when unused.
fn touch_field_keys(o: &mut Opts) -> PyResult<()> {
    for k in ["anchor", "stiffness", "damping", "force"] {
        let _: Option<Bound<PyAny>> = o.get(k)?;
    }
    Ok(())
}

/// The initial control parameters and the schedule of changes. A schedule entry is
/// (time, {scene?, anchor?, stiffness?, damping?, force?, gravity_compensation?, feedforward?});
/// keys it leaves out keep their values; every entry that sets `force` is a new update of the
/// external force (the watchdog sees its sequence number change).
fn control(o: &mut Opts, scene: &str, scenes: &mut Scenes) -> PyResult<(ControlParams, Vec<(f64, ControlParams)>)> {
    let f = field(scene, o, 0, scenes)?;
    touch_field_keys(o)?;
    let initial = ControlParams {
        field: f,
        gravity_compensation: o.or("gravity_compensation", true)?,
        feedforward: o.or("feedforward", false)?,
    };
    let entries: Vec<(f64, Bound<PyDict>)> = o.or("schedule", Vec::new())?;
    let mut sorted: Vec<(usize, f64, Bound<PyDict>)> = entries.into_iter().enumerate().map(|(i, (t, d))| (i, t, d)).collect();
    sorted.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let mut current = initial;
    let mut current_scene = scene.to_string();
    // Scene parameters as last set, so that a later entry changing only one keeps the others.
    let mut params = PyDict::new(o.d.py());
    for k in ["anchor", "stiffness", "damping", "force"] {
        if let Some(v) = o.d.get_item(k)? {
            params.set_item(k, v)?;
        }
    }
    let mut seq = 0u64;
    let mut out = Vec::with_capacity(sorted.len());
    for (i, t, d) in sorted {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("schedule[{i}]: time {t} is not finite")));
        }
        let mut e = Opts::new(d.clone());
        let new_scene: Option<String> = e.get("scene")?;
        if let Some(s) = &new_scene {
            if *s != current_scene {
                params = PyDict::new(o.d.py());
                current_scene = s.clone();
            }
        }
        for k in ["anchor", "stiffness", "damping", "force"] {
            if let Some(v) = d.get_item(k)? {
                params.set_item(k, v)?;
            }
        }
        let sets_force = d.contains("force")?;
        if sets_force || new_scene.is_some() {
            seq += 1;
        }
        let mut po = Opts::new(params.clone());
        current.field = field(&current_scene, &mut po, seq, scenes)
            .map_err(|err| PyValueError::new_err(format!("schedule[{i}]: {}", err.value(o.d.py()))))?;
        touch_field_keys(&mut e)?;
        if let Some(g) = e.get("gravity_compensation")? {
            current.gravity_compensation = g;
        }
        if let Some(ff) = e.get("feedforward")? {
            current.feedforward = ff;
        }
        e.finish().map_err(|err| PyValueError::new_err(format!("schedule[{i}]: {}", err.value(o.d.py()))))?;
        out.push((t, current));
    }
    Ok((initial, out))
}

fn twin_config(o: &mut Opts, hand: &str) -> PyResult<TwinConfig> {
    let d = TwinConfig::default();
    let arm = ArmImpedance::default();
    let script = HandScript::parse(hand).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut faults = rcube_runtime::FaultPlan::default();
    if let Some((t, motor, counts)) = o.get::<(f64, usize, i64)>("encoder_glitch")? {
        faults.encoder_glitch = Some((t, motor_index(motor, "encoder_glitch")?, counts));
    }
    if let Some((t, motor)) = o.get::<(f64, usize)>("stuck_encoder")? {
        faults.stuck_encoder = Some((t, motor_index(motor, "stuck_encoder")?));
    }
    if let Some((t, count)) = o.get::<(f64, u32)>("dropped_ticks")? {
        faults.dropped_ticks = Some((t, count));
    }
    Ok(TwinConfig {
        max_step: o.or("twin_max_step", d.max_step)?,
        friction: o.or("friction", d.friction)?,
        gravity: o.or("twin_gravity", d.gravity)?,
        hand: script,
        arm: ArmImpedance {
            mass: o.or("arm_mass", arm.mass)?,
            stiffness: o.or("arm_stiffness", arm.stiffness)?,
            damping: o.or("arm_damping", arm.damping)?,
        },
        wrist_amplitude: o.or("wrist_amplitude", d.wrist_amplitude)?,
        wrist_freq: o.or("wrist_freq", d.wrist_freq)?,
        initial_theta: o.or("initial_theta", d.initial_theta)?,
        initial_dtheta: o.or("initial_dtheta", d.initial_dtheta)?,
        faults,
        ..d
    })
}

/// Motors are numbered 1..3 in the Python API and in fault messages.
fn motor_index(motor: usize, what: &str) -> PyResult<usize> {
    if (1..=3).contains(&motor) {
        Ok(motor - 1)
    } else {
        Err(PyValueError::new_err(format!("{what}: motor {motor} must be 1, 2 or 3")))
    }
}

fn build(dev: &rcube_model::Device, d: Bound<'_, PyDict>) -> PyResult<SessionConfig> {
    let mut o = Opts::new(d);
    let mut cfg = SessionConfig::new(dev);
    let scene: String = o.or("scene", "free".to_string())?;
    let hand: String = o.or("hand", "free".to_string())?;
    cfg.servo.rate_hz = o.or("rate", cfg.servo.rate_hz)?;
    cfg.servo.velocity_cutoff_hz = o.or("velocity_cutoff_hz", cfg.servo.velocity_cutoff_hz)?;
    cfg.duration = o.or("duration", cfg.duration)?;
    let realtime: bool = o.or("realtime", true)?;
    let fifo: bool = o.or("fifo", true)?;
    let rt = RealTime::default();
    let rt = RealTime {
        fifo_priority: if fifo {
            Some(o.or("fifo_priority", rt.fifo_priority.unwrap_or(80))?)
        } else {
            let _: Option<i32> = o.get("fifo_priority")?;
            None
        },
        lock_memory: o.or("lock_memory", rt.lock_memory)?,
        latency_qos: o.or("latency_qos", rt.latency_qos)?,
        spin: o.or::<f64>("spin_us", rt.spin * 1e6)? * 1e-6,
        cpu: o.get::<usize>("cpu")?,
        overrun: match o.or("overrun", rt.overrun.name().to_string())?.as_str() {
            "skip" => Overrun::Skip,
            "catch-up" => Overrun::CatchUp,
            other => return Err(PyValueError::new_err(format!("overrun {other:?}: use skip or catch-up"))),
        },
    };
    cfg.realtime = realtime.then_some(rt);
    let mut scenes = Scenes::new();
    let (control, schedule) = control(&mut o, &scene, &mut scenes)?;
    cfg.control = control;
    cfg.schedule = schedule;
    cfg.scenes = scenes.into_iter().map(|(_, s)| s).collect();
    if o.or("refuse_nonpassive", false)? {
        cfg.passivity = PassivityPolicy::Refuse;
    }
    let playback: Option<String> = o.get("playback")?;
    let twin = twin_config(&mut o, &hand)?;
    cfg.backend = match playback {
        Some(p) => Backend::Playback(PathBuf::from(p)),
        None => Backend::Twin(Box::new(twin)),
    };
    let s = &mut cfg.safety;
    if let Some(t) = o.get::<Bound<PyAny>>("max_torque")? {
        s.max_torque = match t.extract::<f64>() {
            Ok(x) => [x; 3],
            Err(_) => t.extract::<[f64; 3]>().map_err(|_| PyTypeError::new_err("max_torque: a number or three numbers"))?,
        };
    }
    s.max_force = o.or("max_force", s.max_force)?;
    s.max_velocity = o.or("max_velocity", s.max_velocity)?;
    s.velocity_fault_damping = o.or("velocity_fault_damping", s.velocity_fault_damping)?;
    s.wall_margin = o.or("wall_margin", s.wall_margin)?;
    s.wall_stiffness = o.or("wall_stiffness", s.wall_stiffness)?;
    s.wall_damping = o.or("wall_damping", s.wall_damping)?;
    s.watchdog_timeout = o.or("watchdog_timeout", s.watchdog_timeout)?;
    s.watchdog_ramp = o.or("watchdog_ramp", s.watchdog_ramp)?;
    s.ramp_in = o.or("ramp_in", s.ramp_in)?;
    s.max_stale_readings = o.or("max_stale_readings", s.max_stale_readings)?;
    s.max_encoder_step = o.or("max_encoder_step", s.max_encoder_step)?;
    cfg.record = o.get::<String>("record")?.map(PathBuf::from);
    cfg.keep_telemetry = o.or("keep_telemetry", true)?;
    let metadata: BTreeMap<String, String> = o.or("metadata", BTreeMap::new())?;
    cfg.metadata = metadata;
    cfg.scene = scene;
    cfg.hand = if matches!(cfg.backend, Backend::Playback(_)) { "(playback)".into() } else { hand };
    o.finish()?;
    Ok(cfg)
}

/// Telemetry columns: name → (values, columns per tick), floats and integers apart.
struct Columns {
    floats: Vec<(&'static str, usize, Vec<f64>)>,
    ints: Vec<(&'static str, usize, Vec<i64>)>,
}

fn columns(recs: &[TickRecord]) -> Columns {
    let n = recs.len();
    macro_rules! f1 {
        ($f:ident) => {
            (stringify!($f), 1, recs.iter().map(|r| r.$f).collect::<Vec<f64>>())
        };
    }
    macro_rules! fk {
        ($f:ident, $k:expr) => {{
            let mut v = Vec::with_capacity(n * $k);
            for r in recs {
                v.extend_from_slice(&r.$f);
            }
            (stringify!($f), $k, v)
        }};
    }
    let mut counts = Vec::with_capacity(3 * n);
    for r in recs {
        counts.extend_from_slice(&r.counts);
    }
    Columns {
        floats: vec![
            f1!(scheduled),
            f1!(lateness),
            f1!(compute),
            f1!(time),
            fk!(theta, 3),
            fk!(dtheta, 3),
            fk!(pos_w, 3),
            fk!(vel_w, 3),
            fk!(force_cmd_w, 3),
            fk!(force_w, 3),
            fk!(torque, 3),
            fk!(pots, 3),
            fk!(wrist_q, 3),
            fk!(quat, 4),
            f1!(force_scale),
            f1!(torque_scale),
        ],
        ints: vec![
            ("tick", 1, recs.iter().map(|r| r.tick as i64).collect()),
            ("counts", 3, counts),
            ("fault_bits", 1, recs.iter().map(|r| r.fault_bits as i64).collect()),
        ],
    }
}

fn arr_f<'py>(py: Python<'py>, v: Vec<f64>, k: usize) -> PyResult<Bound<'py, PyAny>> {
    let n = v.len() / k.max(1);
    let a = PyArray1::from_vec(py, v);
    Ok(if k == 1 { a.into_any() } else { a.reshape([n, k])?.into_any() })
}

fn arr_i<'py>(py: Python<'py>, v: Vec<i64>, k: usize) -> PyResult<Bound<'py, PyAny>> {
    let n = v.len() / k.max(1);
    let a = PyArray1::from_vec(py, v);
    Ok(if k == 1 { a.into_any() } else { a.reshape([n, k])?.into_any() })
}

fn rows3<'py>(py: Python<'py>, v: &[[f64; 3]]) -> PyResult<Bound<'py, PyAny>> {
    arr_f(py, v.iter().flatten().copied().collect(), 3)
}

/// Run one session. `config` keys (all optional): scene (free, spring, damping, external, a
/// shipped scene or a scene file .toml), refuse_nonpassive, hand, rate, duration, realtime,
/// fifo, fifo_priority, lock_memory, latency_qos, spin_us, overrun, cpu, velocity_cutoff_hz, anchor, stiffness, damping,
/// force, gravity_compensation, feedforward, schedule, playback, friction, twin_gravity,
/// twin_max_step, arm_mass, arm_stiffness, arm_damping, wrist_amplitude, wrist_freq,
/// initial_theta, initial_dtheta, encoder_glitch (t, motor 1..3, counts), stuck_encoder
/// (t, motor), dropped_ticks (t, count), max_torque, max_force, max_velocity,
/// velocity_fault_damping, wall_margin, wall_stiffness, wall_damping, watchdog_timeout,
/// watchdog_ramp, ramp_in, max_stale_readings, max_encoder_step, record, keep_telemetry,
/// metadata (str → str, added to the recording's metadata).
#[pyfunction]
pub fn run_session<'py>(py: Python<'py>, device: &PyDevice, config: Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    let cfg = build(&device.dev, config)?;
    let dev = Arc::new(device.dev.clone());
    let (out, cols) = py
        .detach(move || {
            session::run(dev, cfg).map(|mut out| {
                let recs = std::mem::take(&mut out.telemetry);
                let cols = columns(&recs);
                (out, cols)
            })
        })
        .map_err(PyValueError::new_err)?;
    let json = py.import("json")?;
    let result = PyDict::new(py);
    result.set_item("summary", json.call_method1("loads", (out.summary.to_string(),))?)?;
    let tel = PyDict::new(py);
    for (name, k, v) in cols.floats {
        tel.set_item(name, arr_f(py, v, k)?)?;
    }
    for (name, k, v) in cols.ints {
        tel.set_item(name, arr_i(py, v, k)?)?;
    }
    result.set_item("telemetry", tel)?;
    let faults = PyList::empty(py);
    for f in &out.faults {
        faults.append(json.call_method1("loads", (session::fault_json(f).to_string(),))?)?;
    }
    result.set_item("faults", faults)?;
    match out.truth {
        Some(t) => {
            let d = PyDict::new(py);
            d.set_item("time", t.time)?;
            d.set_item("theta", t.theta.to_vec())?;
            d.set_item("dtheta", t.dtheta.to_vec())?;
            d.set_item("motor_torque", t.motor_torque.to_vec())?;
            d.set_item("hand_force_w", t.hand_force_w.to_vec())?;
            d.set_item("hand_target_w", t.hand_target_w.to_vec())?;
            result.set_item("truth", d)?;
        }
        None => result.set_item("truth", py.None())?,
    }
    match &out.playback_torques {
        Some((recorded, written)) => {
            let d = PyDict::new(py);
            d.set_item("recorded", rows3(py, recorded)?)?;
            d.set_item("written", rows3(py, written)?)?;
            result.set_item("playback", d)?;
        }
        None => result.set_item("playback", py.None())?,
    }
    Ok(result)
}

/// Fault kinds: name → bit in the telemetry's `fault_bits`.
pub fn fault_bits<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for k in FaultKind::ALL {
        d.set_item(k.name(), k.bit())?;
    }
    Ok(d)
}

/// Wrist potentiometer calibration (least squares per joint, q = gain · (reading − offset))
/// from readings taken at known joint angles (rad): {"gain", "offset", "rms_residual"}.
#[pyfunction]
pub fn calibrate_wrist<'py>(py: Python<'py>, readings: Vec<[f64; 3]>, angles: Vec<[f64; 3]>) -> PyResult<Bound<'py, PyDict>> {
    let c = rcube_model::wrist::calibrate(&readings, &angles).map_err(PyValueError::new_err)?;
    let d = PyDict::new(py);
    d.set_item("gain", c.gain.to_vec())?;
    d.set_item("offset", c.offset.to_vec())?;
    d.set_item("rms_residual", c.rms_residual.to_vec())?;
    Ok(d)
}
