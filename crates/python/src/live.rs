//! `rcube._native.LiveSession` and `Service`: a live session of rcube-runtime (the servo in its
//! own thread, commands from Python) and the Zenoh service of rcube-service on one; and the
//! CDR codec of the service's message layouts, for the Python client. Every call that waits
//! releases the GIL.

use std::sync::Arc;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rcube_runtime::control::Mode;
use rcube_runtime::live::{self, CommandError, LiveSession, LiveState};
use rcube_runtime::render::{FieldParams, PassivityPolicy, Quaternion, Vector3};
use rcube_runtime::FaultKind;
use rcube_service::{msgs, Service, ServiceOptions};
use serde_json::{json, Value};

use crate::device::PyDevice;
use crate::session::{json_value, output_dict, py_err, session_config};

/// A refused command as a ValueError whose `.cause` names why (non_finite, absurd, ...).
fn cmd_err(py: Python<'_>, e: CommandError) -> PyErr {
    let err = PyValueError::new_err(e.message.clone());
    let _ = err.value(py).setattr("cause", e.cause.name());
    err
}

/// A number for JSON, where NaN and infinity are not numbers: as their words.
fn nonfinite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        json!(x.to_string())
    }
}

/// The latest state as JSON: what `state()` gives in Python.
pub fn state_json(dev: &rcube_model::Device, st: &LiveState) -> Value {
    let r = &st.rec;
    let n = dev.params.inputs.as_ref().map_or(0, |i| i.buttons);
    json!({
        "tick": r.tick,
        "time_s": r.time,
        "state": st.operating_state().name(),
        "faults": FaultKind::from_bits(r.latched_faults).map(|k| k.name()).collect::<Vec<_>>(),
        "is_homed": st.homed,
        "winding_temp_c": r.winding_temp.map(nonfinite),
        "torque_limit_nm": r.torque_limit,
        "position_w": r.pos_w,
        "velocity_w": r.vel_w,
        "orientation_wxyz": r.quat,
        "wrist_q": r.wrist_q,
        "force_w": r.force_w,
        "force_cmd_w": r.force_cmd_w,
        "torque": r.torque,
        "theta": r.theta,
        "dtheta": r.dtheta,
        "buttons": (0..n).map(|k| (r.buttons >> k) & 1 == 1).collect::<Vec<_>>(),
        "presence": if r.presence < 0 { Value::Null } else { json!(r.presence == 1) },
        "scene": st.scene,
        "gravity_compensation": st.gravity_compensation,
        "hold_anchor_w": st.hold_anchor,
        "hold_moving": st.hold_moving,
        "external_scale": r.external_scale,
    })
}

fn mode(name: &str) -> PyResult<Mode> {
    match name {
        "enabled" | "enable" => Ok(Mode::Enabled),
        "disabled" | "disable" => Ok(Mode::Disabled),
        "paused" | "pause" => Ok(Mode::Paused),
        _ => Err(PyValueError::new_err(format!("mode {name:?}: enabled, disabled or paused"))),
    }
}

fn policy(refuse: bool) -> PassivityPolicy {
    if refuse {
        PassivityPolicy::Refuse
    } else {
        PassivityPolicy::Warn
    }
}

/// A live session: `LiveSession(device, config_json)` starts it.
#[pyclass(module = "rcube._native", name = "LiveSession")]
pub struct PyLive {
    live: Option<Arc<LiveSession>>,
}

impl PyLive {
    fn get(&self) -> PyResult<&Arc<LiveSession>> {
        self.live.as_ref().ok_or_else(|| PyValueError::new_err("the live session was stopped"))
    }
}

#[pymethods]
impl PyLive {
    #[new]
    fn new(py: Python<'_>, device: &PyDevice, config_json: &str) -> PyResult<PyLive> {
        let cfg = session_config(py, device, config_json)?;
        let dev = Arc::new(device.dev.clone());
        let live = py.detach(|| live::start(dev, cfg)).map_err(|e| py_err(py, e))?;
        Ok(PyLive { live: Some(Arc::new(live)) })
    }

    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let l = self.get()?;
        json_value(py, &state_json(l.device(), &l.state()))
    }

    fn finished(&self) -> bool {
        self.live.as_ref().is_none_or(|l| l.finished())
    }

    fn set_force(&self, py: Python<'_>, force: [f64; 3]) -> PyResult<u64> {
        self.get()?.set_force(force).map_err(|e| cmd_err(py, e))
    }

    fn clear_force(&self, py: Python<'_>) -> PyResult<()> {
        self.get()?.clear_force().map_err(|e| cmd_err(py, e))
    }

    #[pyo3(signature = (spec, anchor=None, stiffness=None, damping=None, refuse_nonpassive=true))]
    fn set_scene(
        &self,
        py: Python<'_>,
        spec: &str,
        anchor: Option<[f64; 3]>,
        stiffness: Option<f64>,
        damping: Option<f64>,
        refuse_nonpassive: bool,
    ) -> PyResult<Vec<String>> {
        let l = self.get()?.clone();
        let p = FieldParams { anchor, stiffness, damping };
        py.detach(|| l.set_scene(spec, p, policy(refuse_nonpassive))).map_err(|e| cmd_err(py, e))
    }

    fn set_gravity_compensation(&self, py: Python<'_>, on: bool) -> PyResult<()> {
        self.get()?.set_gravity_compensation(on).map_err(|e| cmd_err(py, e))
    }

    #[pyo3(signature = (target, stiffness=None, damping=None))]
    fn hold(&self, py: Python<'_>, target: [f64; 3], stiffness: Option<f64>, damping: Option<f64>) -> PyResult<()> {
        self.get()?.hold(target, stiffness, damping).map_err(|e| cmd_err(py, e))
    }

    /// Move a driven object of the scene rendered (its name or index) to `position` (m, W from
    /// the workspace centre), turned by `orientation` [w, x, y, z], moving at `velocity` (m/s).
    #[pyo3(signature = (object, position, orientation=None, velocity=None))]
    fn move_object(
        &self,
        py: Python<'_>,
        object: &str,
        position: [f64; 3],
        orientation: Option<[f64; 4]>,
        velocity: Option<[f64; 3]>,
    ) -> PyResult<()> {
        let orientation = orientation.map(|[w, x, y, z]| Quaternion::new(w, x, y, z));
        let (position, velocity) = (Vector3::from(position), velocity.map(Vector3::from));
        self.get()?.move_object(object, position, orientation, velocity).map_err(|e| cmd_err(py, e))
    }

    fn release(&self, py: Python<'_>) -> PyResult<()> {
        self.get()?.release().map_err(|e| cmd_err(py, e))
    }

    fn set_mode(&self, py: Python<'_>, name: &str) -> PyResult<()> {
        self.get()?.set_mode(mode(name)?).map_err(|e| cmd_err(py, e))
    }

    fn clear(&self, py: Python<'_>) -> PyResult<()> {
        let l = self.get()?.clone();
        py.detach(|| l.clear()).map_err(|e| cmd_err(py, e))
    }

    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let l = &self.get()?.limits;
        json_value(
            py,
            &json!({"max_force_n": l.max_force, "rate_hz": l.rate_hz, "cube_r_m": l.bounds_r,
                    "hold_stiffness_max_n_per_m": if l.k_max.is_finite() { json!(l.k_max) } else { Value::Null }}),
        )
    }

    /// Stop (the ramps run) and return the session's output.
    fn stop<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let live = self.live.take().ok_or_else(|| PyValueError::new_err("the live session was already stopped"))?;
        let live = Arc::try_unwrap(live).map_err(|_| PyValueError::new_err("the live session is in use by a service"))?;
        let out = py.detach(|| live.stop()).map_err(|e| py_err(py, e))?;
        output_dict(py, out, Vec::new())
    }
}

/// A live session exposed on Zenoh: `Service(device, config_json, options_json)`.
#[pyclass(module = "rcube._native", name = "Service")]
pub struct PyService {
    svc: Option<Service>,
    warnings: Vec<String>,
    zid: String,
}

fn options(o: &str) -> PyResult<ServiceOptions> {
    let v: Value = serde_json::from_str(o).map_err(|e| PyValueError::new_err(format!("service options: {e}")))?;
    let name = v["name"].as_str().ok_or_else(|| PyValueError::new_err("service options: a name"))?;
    let mut so = ServiceOptions::new(name);
    let strings = |k: &str| -> Option<Vec<String>> {
        v[k].as_array().map(|a| a.iter().filter_map(|x| x.as_str().map(String::from)).collect())
    };
    if let Some(l) = strings("listen") {
        so.listen = l;
    }
    if let Some(c) = strings("connect") {
        so.connect = c;
    }
    if let Some(h) = v["publish_hz"].as_f64() {
        so.publish_hz = h;
    }
    so.allow_remote = v["allow_remote"].as_bool().unwrap_or(false);
    so.telemetry = v["telemetry"].as_bool().unwrap_or(false);
    if let Some(t) = v["lease_timeout"].as_f64() {
        so.lease_timeout = t;
    }
    so.servo_cpu = v["servo_cpu"].as_u64().map(|c| c as usize);
    so.zenoh_config = v["zenoh_config"].as_str().map(Into::into);
    if let Some(s) = v.get("senders").filter(|s| !s.is_null()) {
        let s = s.as_str().ok_or_else(|| PyValueError::new_err("service options: senders is \"named\" or \"authenticated\""))?;
        so.senders = rcube_service::Senders::parse(s).map_err(PyValueError::new_err)?;
    }
    so.measured_stiffness = v["measured_stiffness"].as_f64();
    if let Some(t) = v.get("teleop").filter(|t| !t.is_null()) {
        so.teleop = Some(crate::teleop::config(t)?);
    }
    Ok(so)
}

#[pymethods]
impl PyService {
    #[new]
    fn new(py: Python<'_>, device: &PyDevice, config_json: &str, options_json: &str) -> PyResult<PyService> {
        let cfg = session_config(py, device, config_json)?;
        let o = options(options_json)?;
        let start_disabled =
            serde_json::from_str::<Value>(options_json).ok().and_then(|v| v["start_disabled"].as_bool()).unwrap_or(false);
        rcube_service::check_options(&o).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let dev = Arc::new(device.dev.clone());
        let opts =
            live::LiveOptions { telemetry: o.telemetry, mode: if start_disabled { Mode::Disabled } else { Mode::Enabled } };
        let live = py.detach(|| live::start_with(dev, cfg, opts)).map_err(|e| py_err(py, e))?;
        let svc = py.detach(|| Service::start(Arc::new(live), &o)).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(PyService { warnings: svc.warnings.clone(), zid: svc.zid.clone(), svc: Some(svc) })
    }

    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    #[getter]
    fn zid(&self) -> String {
        self.zid.clone()
    }

    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.svc.as_ref().ok_or_else(|| PyValueError::new_err("the service was stopped"))?;
        json_value(py, &s.stats())
    }

    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.svc.as_ref().ok_or_else(|| PyValueError::new_err("the service was stopped"))?;
        json_value(py, &state_json(s.live().device(), &s.live().state()))
    }

    fn finished(&self) -> bool {
        self.svc.as_ref().is_none_or(|s| s.finished())
    }

    /// Stop the session (its ramps run) and leave the network: the session's output, with the
    /// service's counts under "service".
    fn stop<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let svc = self.svc.take().ok_or_else(|| PyValueError::new_err("the service was already stopped"))?;
        let stopped = py.detach(|| svc.stop()).map_err(|e| py_err(py, e))?;
        let d = output_dict(py, stopped.output, Vec::new())?;
        d.set_item("service", json_value(py, &stopped.summary)?)?;
        Ok(d)
    }
}

/// A message of the service's layouts from JSON to its CDR payload.
#[pyfunction]
pub fn cdr_encode(ty: &str, value_json: &str) -> PyResult<Vec<u8>> {
    fn enc<T: serde::Serialize + for<'de> serde::Deserialize<'de>>(v: &str) -> PyResult<Vec<u8>> {
        let m: T = serde_json::from_str(v).map_err(|e| PyValueError::new_err(format!("message: {e}")))?;
        Ok(msgs::encode(&m))
    }
    match ty {
        "geometry_msgs/msg/PoseStamped" => enc::<msgs::PoseStamped>(value_json),
        "geometry_msgs/msg/TwistStamped" => enc::<msgs::TwistStamped>(value_json),
        "geometry_msgs/msg/WrenchStamped" => enc::<msgs::WrenchStamped>(value_json),
        "sensor_msgs/msg/JointState" => enc::<msgs::JointState>(value_json),
        "sensor_msgs/msg/Joy" => enc::<msgs::Joy>(value_json),
        "std_msgs/msg/String" => enc::<msgs::StringMsg>(value_json),
        "rcube_msgs/msg/OperatingState" => enc::<msgs::OperatingState>(value_json),
        "rcube_msgs/msg/MotorThermal" => enc::<msgs::MotorThermal>(value_json),
        "rcube_msgs/msg/TeleopMaster" => enc::<msgs::TeleopMaster>(value_json),
        "rcube_msgs/msg/TeleopSlave" => enc::<msgs::TeleopSlave>(value_json),
        _ => Err(PyValueError::new_err(format!("no message type {ty:?}: use one of {}", msgs::TYPES[..10].join(", ")))),
    }
}

/// A CDR payload of one of the service's layouts, as the message's Python dict.
#[pyfunction]
pub fn cdr_decode<'py>(py: Python<'py>, ty: &str, payload: &[u8]) -> PyResult<Bound<'py, PyAny>> {
    fn dec<'py, T: serde::Serialize + for<'de> serde::Deserialize<'de>>(
        py: Python<'py>,
        b: &[u8],
        ty: &'static str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m: T = msgs::decode(b, ty).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(pythonize::pythonize(py, &m)?)
    }
    match ty {
        "geometry_msgs/msg/PoseStamped" => dec::<msgs::PoseStamped>(py, payload, "geometry_msgs/msg/PoseStamped"),
        "geometry_msgs/msg/TwistStamped" => dec::<msgs::TwistStamped>(py, payload, "geometry_msgs/msg/TwistStamped"),
        "geometry_msgs/msg/WrenchStamped" => dec::<msgs::WrenchStamped>(py, payload, "geometry_msgs/msg/WrenchStamped"),
        "sensor_msgs/msg/JointState" => dec::<msgs::JointState>(py, payload, "sensor_msgs/msg/JointState"),
        "sensor_msgs/msg/Joy" => dec::<msgs::Joy>(py, payload, "sensor_msgs/msg/Joy"),
        "std_msgs/msg/String" => dec::<msgs::StringMsg>(py, payload, "std_msgs/msg/String"),
        "rcube_msgs/msg/OperatingState" => dec::<msgs::OperatingState>(py, payload, "rcube_msgs/msg/OperatingState"),
        "rcube_msgs/msg/MotorThermal" => dec::<msgs::MotorThermal>(py, payload, "rcube_msgs/msg/MotorThermal"),
        "rcube_msgs/msg/TeleopMaster" => dec::<msgs::TeleopMaster>(py, payload, "rcube_msgs/msg/TeleopMaster"),
        "rcube_msgs/msg/TeleopSlave" => dec::<msgs::TeleopSlave>(py, payload, "rcube_msgs/msg/TeleopSlave"),
        _ => Err(PyValueError::new_err(format!("no message type {ty:?}: use one of {}", msgs::TYPES[..10].join(", ")))),
    }
}

/// A message type's `ros2msg` schema (for an MCAP channel), or None.
#[pyfunction]
pub fn ros2msg_schema(ty: &str) -> Option<String> {
    msgs::ros2msg_schema(ty)
}

/// The service's keys, types, defaults and message definitions, as JSON.
pub fn service_schema() -> Value {
    use rcube_service::keys::KEYS;
    json!({
        "keys": KEYS.iter().map(|k| json!({"suffix": k.suffix, "role": k.role.name(), "type": k.ty, "frame": k.frame, "doc": k.doc})).collect::<Vec<_>>(),
        "default_listen": rcube_service::DEFAULT_LISTEN,
        // Where an authenticated sender's commands go, for str.format(name=, principal=, suffix=).
        "principal_key": rcube_service::identity::key_from("{name}", "{principal}", "{suffix}"),
        "state_commands": rcube_service::info::STATE_COMMANDS,
        "lease_timeout_s": rcube_service::lease::LEASE_TIMEOUT,
        "info_format": rcube_service::info::INFO_FORMAT,
        "model_format": rcube_service::info::MODEL_FORMAT,
        "operating_state_msg": msgs::OPERATING_STATE_MSG,
        "motor_thermal_msg": msgs::MOTOR_THERMAL_MSG,
        "teleop_master_msg": msgs::TELEOP_MASTER_MSG,
        "teleop_slave_msg": msgs::TELEOP_SLAVE_MSG,
        "joint_names": rcube_service::publish::JOINT_NAMES,
    })
}

/// A service name for a device name (lower case, dashes).
#[pyfunction]
pub fn service_name(device_name: &str) -> String {
    rcube_service::keys::default_name(device_name)
}

/// An endpoint to listen on or connect to, parsed (`rcube_service::check_endpoint`): None on
/// loopback, a warning elsewhere where `allow_remote`; a ValueError naming it otherwise.
#[pyfunction]
pub fn check_endpoint(endpoint: &str, role: &str, allow_remote: bool) -> PyResult<Option<String>> {
    rcube_service::check_endpoint(endpoint, role, allow_remote).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A service name checked as a name (a key holds it; never a pattern such as `**`).
#[pyfunction]
pub fn check_service_name(name: &str) -> PyResult<()> {
    rcube_service::keys::check_name(name).map_err(PyValueError::new_err)
}

/// A Zenoh error's message without the source locations Zenoh appends to it.
#[pyfunction]
pub fn zenoh_message(message: &str) -> String {
    rcube_service::zenoh_message(message)
}

/// An authenticated sender's principal (`rcube/<name>/from/<principal>/`): a ValueError naming
/// it unless it is one key chunk of letters, digits and `_.-`.
#[pyfunction]
pub fn check_principal(principal: &str) -> PyResult<()> {
    rcube_service::identity::check_principal(principal).map_err(PyValueError::new_err)
}
