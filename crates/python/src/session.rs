//! `rcube._native.run_session`: one haptic session of rcube-runtime, run with the GIL
//! released. The configuration comes as JSON in the runtime's own schema (the settings to
//! change; `rcube.Session` builds it) and is only deserialised here; the result is a dict with
//! the summary, the telemetry as numpy arrays (columns from `TickRecord::COLUMNS`), the faults,
//! the backend's output and the warnings.

use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rcube_runtime::session::{self, SessionConfig};
use rcube_runtime::{ColumnData, FaultKind, OutputValue, RuntimeError, TickRecord};

use crate::device::PyDevice;

pyo3::create_exception!(
    rcube,
    SettingError,
    PyValueError,
    "A session setting refused: `key` (its path in the session schema, e.g. safety.max_force), \
     `value` (as given) and `rule` (what it breaks); `setting` is `key` too. A ValueError."
);

/// A refused setting as `SettingError`, with its key, value and rule as attributes.
pub fn setting_err(py: Python<'_>, e: &rcube_runtime::SettingError) -> PyErr {
    let err = SettingError::new_err(e.to_string());
    let v = err.value(py);
    for (k, x) in [("key", &e.key), ("setting", &e.key), ("value", &e.value), ("rule", &e.rule)] {
        let _ = v.setattr(k, x.as_str());
    }
    err
}

/// A runtime error as a ValueError; a refused setting as `SettingError` (`setting_err`).
pub fn py_err(py: Python<'_>, e: RuntimeError) -> PyErr {
    match &e {
        RuntimeError::Setting(s) => setting_err(py, s),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The session schema for a device, as a dict: every setting with its type, default (the
/// device's), unit, range and help (`SessionConfig::schema`).
#[pyfunction]
pub fn session_schema<'py>(py: Python<'py>, device: &PyDevice) -> PyResult<Bound<'py, PyAny>> {
    json_value(py, &SessionConfig::schema(&device.dev))
}

/// Check `config` (a JSON object of the settings to change, as for `run_session`) over the
/// device's defaults: against `schema` when given (a JSON Schema of the session, e.g. a copy
/// of `session_schema`'s with a setting added: only its rules then), else against the
/// runtime's own schema and every rule of a session before it runs (the device's ratings,
/// settings that depend on each other, the scenes it loads). Raises `SettingError`.
#[pyfunction]
#[pyo3(signature = (device, config, schema=None))]
pub fn check_settings(py: Python<'_>, device: &PyDevice, config: &str, schema: Option<&str>) -> PyResult<()> {
    let changes: serde_json::Value =
        serde_json::from_str(config).map_err(|e| PyValueError::new_err(format!("session configuration: {e}")))?;
    let merged = SessionConfig::merged(&device.dev, &changes);
    match schema {
        Some(s) => {
            let s: serde_json::Value =
                serde_json::from_str(s).map_err(|e| PyValueError::new_err(format!("session schema: {e}")))?;
            rcube_runtime::schema::validate(&s, &merged).map_err(|e| setting_err(py, &e))?;
        }
        None => {
            let cfg = SessionConfig::read(merged, &SessionConfig::type_schema()).map_err(|e| setting_err(py, &e))?;
            // The whole plan: the scenes loaded (a scene file's errors name it) and every rule.
            session::plan(&std::sync::Arc::new(device.dev.clone()), &cfg).map_err(|e| py_err(py, e))?;
        }
    }
    Ok(())
}

/// A JSON value as the Python object it stands for (dicts, lists, numbers, strings, None).
pub fn json_value<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(pythonize::pythonize(py, v)?)
}

pub fn column<'py>(py: Python<'py>, data: ColumnData, width: usize) -> PyResult<Bound<'py, PyAny>> {
    let (a, n) = match data {
        ColumnData::Float(v) => {
            let n = v.len() / width.max(1);
            (PyArray1::from_vec(py, v).into_any(), n)
        }
        ColumnData::Integer(v) => {
            let n = v.len() / width.max(1);
            (PyArray1::from_vec(py, v).into_any(), n)
        }
    };
    if width == 1 {
        Ok(a)
    } else {
        a.call_method1("reshape", ((n, width),))
    }
}

fn output_value<'py>(py: Python<'py>, v: OutputValue) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        OutputValue::Scalar(x) => x.into_pyobject(py)?.into_any(),
        OutputValue::Vector(x) => x.into_pyobject(py)?.into_any(),
        OutputValue::Rows(r) => {
            let n = r.len();
            PyArray1::from_vec(py, r.into_iter().flatten().collect::<Vec<f64>>()).reshape([n, 3])?.into_any()
        }
    })
}

/// Wait for `handle`'s thread, watching for signals meanwhile: the first one that raises (a
/// Ctrl-C) requests `stop`, and its exception is returned once the thread has ended.
fn watch_signals<T>(py: Python<'_>, handle: &std::thread::JoinHandle<T>, stop: &session::Stop) -> Option<PyErr> {
    let mut interrupt: Option<PyErr> = None;
    while !handle.is_finished() {
        py.detach(|| std::thread::sleep(std::time::Duration::from_millis(10)));
        if interrupt.is_none() {
            if let Err(e) = py.check_signals() {
                stop.request();
                interrupt = Some(e);
            }
        }
    }
    interrupt
}

/// Run one session. `config`: a JSON object of the settings to change, nested as the runtime's
/// `SessionConfig` is (`session_schema` gives each setting's default).
#[pyfunction]
pub fn run_session<'py>(py: Python<'py>, device: &PyDevice, config: &str) -> PyResult<Bound<'py, PyDict>> {
    let changes: serde_json::Value =
        serde_json::from_str(config).map_err(|e| PyValueError::new_err(format!("session configuration: {e}")))?;
    let cfg = SessionConfig::from_json(&device.dev, &changes).map_err(|e| py_err(py, e))?;
    let dev = Arc::new(device.dev.clone());
    // The session runs on its own thread while this one watches for signals: a Ctrl-C (or a
    // SIGTERM the CLI turns into an exception) becomes the operator's stop, and the session
    // still ends with its ramps, its recording and its summary.
    let stop = session::Stop::new();
    let running = stop.clone();
    let handle = std::thread::Builder::new()
        .name("rcube-session".into())
        .spawn(move || {
            session::run_until(dev, cfg, &running).map(|mut out| {
                let recs = std::mem::take(&mut out.telemetry);
                (out, TickRecord::columns(&recs))
            })
        })
        .map_err(|e| PyValueError::new_err(format!("cannot start the session thread: {e}")))?;
    let interrupt = watch_signals(py, &handle, &stop);
    let out =
        handle.join().map_err(|_| PyValueError::new_err("the session thread panicked (the device was left at zero torque)"))?;
    let (out, cols) = out.map_err(|e| py_err(py, e))?;
    let result = output_dict(py, out, cols)?;
    // What stopped the session: the exception a signal raised (KeyboardInterrupt, ...), or None.
    result.set_item("interrupt", interrupt.map(|e| e.value(py).clone().into_any()))?;
    Ok(result)
}

/// Homing or the self-test on the backend a session configuration names (`config`, as for
/// `run_session`): `which` is `{"home": {...}}` or `{"selftest": {...}}`, each with its settings
/// to change. The result as a dict; a Ctrl-C stops it at zero torque (its exception second).
#[pyfunction]
pub fn run_startup<'py>(
    py: Python<'py>,
    device: &PyDevice,
    config: &str,
    which: &str,
) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
    use rcube_runtime::session::startup::Which;
    use rcube_runtime::startup::{HomingConfig, SelftestConfig};
    let changes: serde_json::Value =
        serde_json::from_str(config).map_err(|e| PyValueError::new_err(format!("session configuration: {e}")))?;
    let cfg = SessionConfig::from_json(&device.dev, &changes).map_err(|e| py_err(py, e))?;
    let w: serde_json::Value = serde_json::from_str(which).map_err(|e| PyValueError::new_err(format!("procedure: {e}")))?;
    // Each procedure's settings over its defaults, checked against its schema, then read.
    fn settings<T: Default + serde::Serialize + serde::de::DeserializeOwned + schemars::JsonSchema>(
        py: Python<'_>,
        name: &str,
        changes: &serde_json::Value,
    ) -> PyResult<T> {
        let mut merged = serde_json::to_value(T::default()).expect("the defaults serialise");
        if let (Some(m), Some(c)) = (merged.as_object_mut(), changes.as_object()) {
            for (k, v) in c {
                match (m.get_mut(k), v) {
                    (Some(serde_json::Value::Object(inner)), serde_json::Value::Object(vc)) => {
                        inner.extend(vc.iter().map(|(a, b)| (a.clone(), b.clone())))
                    }
                    _ => {
                        m.insert(k.clone(), v.clone());
                    }
                }
            }
        } else if !changes.is_null() {
            merged = changes.clone();
        }
        rcube_runtime::schema::validate(&rcube_runtime::schema::of::<T>(), &merged).map_err(|e| setting_err(py, &e.at(name)))?;
        serde_json::from_value::<T>(merged).map_err(|e| PyValueError::new_err(format!("{name} settings: {e}")))
    }
    let which = match (w.get("home"), w.get("selftest")) {
        (Some(h), None) => Which::Home(settings::<HomingConfig>(py, "homing", h)?),
        (None, Some(s)) => Which::Selftest(settings::<SelftestConfig>(py, "selftest", s)?),
        _ => return Err(PyValueError::new_err("procedure: give {\"home\": {...}} or {\"selftest\": {...}}")),
    };
    let dev = Arc::new(device.dev.clone());
    let stop = session::Stop::new();
    let running = stop.clone();
    let handle = std::thread::Builder::new()
        .name("rcube-startup".into())
        .spawn(move || rcube_runtime::session::startup::run_on_backend(dev, &cfg, which, &running))
        .map_err(|e| PyValueError::new_err(format!("cannot start the start-up thread: {e}")))?;
    let interrupt = watch_signals(py, &handle, &stop);
    let out =
        handle.join().map_err(|_| PyValueError::new_err("the start-up thread panicked (the device was left at zero torque)"))?;
    let out = out.map_err(|e| py_err(py, e))?;
    Ok((json_value(py, &out)?, interrupt.map(|e| e.value(py).clone().into_any())))
}

/// A session's output as the Python package reads it: the summary, the telemetry's columns,
/// the faults, the backend's output, the warnings.
pub fn output_dict<'py>(
    py: Python<'py>,
    out: session::SessionOutput,
    cols: Vec<(rcube_runtime::Column, ColumnData)>,
) -> PyResult<Bound<'py, PyDict>> {
    let result = PyDict::new(py);
    result.set_item("summary", json_value(py, &out.summary)?)?;
    let tel = PyDict::new(py);
    for (c, data) in cols {
        tel.set_item(c.name, column(py, data, c.width)?)?;
    }
    result.set_item("telemetry", tel)?;
    let faults = PyList::empty(py);
    for f in &out.faults {
        faults.append(json_value(py, &session::fault_json(f))?)?;
    }
    result.set_item("faults", faults)?;
    let output = PyDict::new(py);
    for (k, v) in out.output {
        output.set_item(k, output_value(py, v)?)?;
    }
    result.set_item("output", output)?;
    result.set_item("warnings", out.warnings)?;
    Ok(result)
}

/// The drawing of a scene as a session names it (`render::drawing`), as a dict.
#[pyfunction]
#[pyo3(signature = (spec, anchor=None, stiffness=None, damping=None))]
pub fn scene_drawing<'py>(
    py: Python<'py>,
    spec: &str,
    anchor: Option<[f64; 3]>,
    stiffness: Option<f64>,
    damping: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let params = rcube_runtime::render::FieldParams { anchor, stiffness, damping };
    let scene = rcube_runtime::session::plan::scene_of(spec, &params).map_err(|e| PyValueError::new_err(e.to_string()))?;
    json_value(py, &rcube_runtime::render::drawing(&scene))
}

/// The configuration that plays the recording at `path` back under its recorded settings, as
/// a dict (`SessionConfig::from_recording`).
#[pyfunction]
pub fn recording_config<'py>(py: Python<'py>, device: &PyDevice, path: &str) -> PyResult<Bound<'py, PyAny>> {
    let cfg = SessionConfig::from_recording(&device.dev, std::path::Path::new(path)).map_err(|e| py_err(py, e))?;
    json_value(py, &cfg.to_json())
}

/// The schema's name lists (scenes, hands, faults, safety settings with their help, ...), the
/// telemetry columns and the summary keys.
pub fn schema() -> serde_json::Value {
    let mut names = SessionConfig::names();
    names["tick_columns"] = TickRecord::COLUMNS
        .iter()
        .map(|c| serde_json::json!({"name": c.name, "width": c.width, "integer": c.integer, "doc": c.doc}))
        .collect();
    names["summary_keys"] = session::SUMMARY_KEYS.iter().map(|(k, d)| serde_json::json!([k, d])).collect();
    names["recording_format"] = rcube_runtime::config::FORMAT_VERSION.into();
    use rcube_runtime::record::{FAULTS_TOPIC, SUMMARY_TOPIC, TICKS_TOPIC};
    names["topics"] = serde_json::json!({"ticks": TICKS_TOPIC, "faults": FAULTS_TOPIC, "summary": SUMMARY_TOPIC});
    names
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

/// A session configuration from the JSON of the settings changed (`SessionConfig::from_json`).
pub(crate) fn session_config(py: Python<'_>, device: &PyDevice, config: &str) -> PyResult<SessionConfig> {
    let changes: serde_json::Value =
        serde_json::from_str(config).map_err(|e| PyValueError::new_err(format!("session configuration: {e}")))?;
    SessionConfig::from_json(&device.dev, &changes).map_err(|e| py_err(py, e))
}
