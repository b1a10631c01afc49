//! `rcube._native`'s teleoperation parts: the master's port, the TDPA port and wave end the
//! slave runs, the impaired link, and a stepped session, for the Python slave and the lockstep
//! harness. The algorithms are rcube-runtime's (`teleop`); this only converts.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rcube_runtime::session::stepper::Stepper;
use rcube_runtime::teleop::{self, Impairment, Link, MasterPort, MasterSample, SlaveSample, Stabiliser, TeleopConfig};
use rcube_runtime::External;
use serde_json::{json, Value};

use crate::device::PyDevice;
use crate::session::{json_value, py_err, session_config};

/// A link's settings from JSON (the names of `TeleopConfig`'s fields, `stabiliser` by name);
/// what is left out keeps its default. Checked.
pub fn config(v: &Value) -> PyResult<TeleopConfig> {
    let mut c = TeleopConfig::default();
    let known = ["stabiliser", "rate_hz", "wave_b", "alpha_max", "reserve", "timeout", "ramp", "max_force"];
    if let Some(o) = v.as_object() {
        if let Some(k) = o.keys().find(|k| !known.contains(&k.as_str())) {
            return Err(PyValueError::new_err(format!("teleoperation setting {k:?}: not one of {}", known.join(", "))));
        }
    } else {
        return Err(PyValueError::new_err("teleoperation settings: an object"));
    }
    if let Some(s) = v.get("stabiliser") {
        let name = s.as_str().unwrap_or("");
        c.stabiliser = Stabiliser::parse(name).ok_or_else(|| {
            PyValueError::new_err(format!("stabiliser {s}: one of {}", Stabiliser::ALL.map(|x| x.name()).join(", ")))
        })?;
    }
    let num = |k: &str, d: f64| -> PyResult<f64> {
        match v.get(k) {
            None => Ok(d),
            Some(x) => x.as_f64().ok_or_else(|| PyValueError::new_err(format!("teleoperation {k} {x}: a number"))),
        }
    };
    c.rate_hz = num("rate_hz", c.rate_hz)?;
    c.wave_b = num("wave_b", c.wave_b)?;
    c.alpha_max = num("alpha_max", c.alpha_max)?;
    c.reserve = num("reserve", c.reserve)?;
    c.timeout = num("timeout", c.timeout)?;
    c.ramp = num("ramp", c.ramp)?;
    c.max_force = num("max_force", c.max_force)?;
    c.check().map_err(PyValueError::new_err)?;
    Ok(c)
}

/// The link's defaults, as JSON (`rcube._native.TELEOP`).
pub fn defaults() -> Value {
    let c = TeleopConfig::default();
    json!({
        "stabiliser": c.stabiliser.name(), "stabilisers": Stabiliser::ALL.map(|s| s.name()), "rate_hz": c.rate_hz,
        "wave_b": c.wave_b, "alpha_max": c.alpha_max, "reserve": c.reserve, "timeout_margin": teleop::master::TIMEOUT_MARGIN,
        "ramp": c.ramp, "max_force": c.max_force, "future_slack": teleop::master::FUTURE_SLACK,
    })
}

fn master_json(s: &MasterSample) -> Value {
    json!({
        "seq": s.seq, "stamp": s.stamp, "position": s.position, "velocity": s.velocity, "force": s.force,
        "buttons": s.buttons, "stabiliser": Stabiliser::from_code(s.stabiliser).unwrap_or_default().name(),
        "energy_in": s.energy_in, "energy_out": s.energy_out, "dissipated": s.dissipated, "observed": s.observed, "wave": s.wave,
    })
}

fn slave_of(d: &Bound<'_, PyAny>) -> PyResult<SlaveSample> {
    let get = |k: &str| d.get_item(k).map_err(|_| PyValueError::new_err(format!("slave sample: no {k:?}")));
    let v3 = |k: &str| -> PyResult<[f64; 3]> { get(k)?.extract() };
    let f = |k: &str| -> PyResult<f64> { get(k)?.extract() };
    Ok(SlaveSample {
        seq: get("seq")?.extract()?,
        stamp: f("stamp")?,
        force: v3("force")?,
        wave: v3("wave")?,
        energy_in: f("energy_in")?,
        energy_out: f("energy_out")?,
        dissipated: f("dissipated")?,
        observed: f("observed")?,
        contact: v3("contact")?,
        clutched: get("clutched")?.extract()?,
    })
}

/// A step's force for the loop with its link sequence (None: nothing fresh), and the sample.
type Step<'py> = (Option<([f64; 3], u64)>, Bound<'py, PyAny>);

/// The master's port (`rcube_runtime::teleop::MasterPort`).
#[pyclass(module = "rcube._native", name = "MasterPort")]
pub struct PyMasterPort {
    port: MasterPort,
}

#[pymethods]
impl PyMasterPort {
    #[new]
    fn new(config_json: &str) -> PyResult<PyMasterPort> {
        let v: Value =
            serde_json::from_str(config_json).map_err(|e| PyValueError::new_err(format!("teleoperation settings: {e}")))?;
        Ok(PyMasterPort { port: MasterPort::new(config(&v)?) })
    }

    /// Take a slave sample (a dict of `SlaveSample`'s fields) received at `now`: None if taken,
    /// else why it was dropped (`malformed`, `stale`, `out_of_order`).
    fn receive(&mut self, sample: &Bound<'_, PyAny>, now: f64) -> Option<&'static str> {
        match slave_of(sample) {
            Ok(s) => self.port.receive(s, now).err().map(|r| r.name()),
            Err(_) => {
                self.port.malformed();
                Some("malformed")
            }
        }
    }

    /// One sample: (the force for the loop and its link sequence, or None; the sample to send).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        now: f64,
        x: [f64; 3],
        v: [f64; 3],
        applied: [f64; 3],
        buttons: u32,
    ) -> PyResult<Step<'py>> {
        let (f, s) = self.port.step(now, x, v, applied, buttons);
        Ok((f, json_value(py, &master_json(&s))?))
    }

    /// The passivity controllers' reserve (J).
    #[getter]
    fn reserve(&self) -> f64 {
        self.port.cfg.reserve
    }

    /// The loop's watchdog for the link's force (timeout, ramp; s).
    fn watchdog(&self) -> [f64; 2] {
        self.port.cfg.watchdog()
    }

    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let p = &self.port;
        let v = json!({
            "taken": p.taken(),
            "dropped": {"malformed": p.drops.malformed, "stale": p.drops.stale, "out_of_order": p.drops.out_of_order},
            "energy_in_j": p.port.e_in, "energy_out_j": p.port.e_out, "dissipated_j": p.port.dissipated,
            "min_observed_j": p.min_observed,
        });
        json_value(py, &v)
    }
}

/// A TDPA port (`rcube_runtime::teleop::Port`), for the slave's end.
#[pyclass(module = "rcube._native", name = "TdpaPort")]
#[derive(Default)]
pub struct PyTdpaPort {
    port: teleop::Port,
}

#[pymethods]
impl PyTdpaPort {
    #[new]
    fn new() -> PyTdpaPort {
        PyTdpaPort::default()
    }

    /// The slave's sample: the coupling's force before it `f0` and its gain `g` on the reference's
    /// displacement, the displacement `dx` asked (the master's units); the displacement to apply
    /// (`Port::slave`).
    #[allow(clippy::too_many_arguments)]
    fn slave(&mut self, f0: [f64; 3], g: f64, dx: [f64; 3], remote_in: f64, reserve: f64, control: bool) -> [f64; 3] {
        self.port.slave(f0, g, dx, remote_in, reserve, control)
    }

    /// A correction of the reference within the energy to spare (`Port::slave_spare`).
    fn slave_spare(&mut self, f0: [f64; 3], g: f64, dx: [f64; 3], remote_in: f64, reserve: f64) -> [f64; 3] {
        self.port.slave_spare(f0, g, dx, remote_in, reserve)
    }

    /// Add energy that flowed into the link through the port (J; out if negative).
    fn observe(&mut self, e: f64) {
        self.port.observe(e)
    }

    fn observed(&self, remote_in: f64) -> f64 {
        self.port.observed(remote_in)
    }

    #[getter]
    fn e_in(&self) -> f64 {
        self.port.e_in
    }

    #[getter]
    fn e_out(&self) -> f64 {
        self.port.e_out
    }

    #[getter]
    fn dissipated(&self) -> f64 {
        self.port.dissipated
    }
}

/// The wave variables' slave end (`rcube_runtime::teleop::wave::slave`): (force, link end's
/// velocity, backward wave).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn wave_slave(
    u: [f64; 3],
    x_end: [f64; 3],
    x_p: [f64; 3],
    v_p: [f64; 3],
    k: f64,
    c: f64,
    dt: f64,
    b: f64,
) -> ([f64; 3], [f64; 3], [f64; 3]) {
    teleop::wave::slave(u, x_end, x_p, v_p, k, c, dt, b)
}

/// An impaired link of Python objects (`rcube_runtime::teleop::Link`).
#[pyclass(module = "rcube._native", name = "Link")]
pub struct PyLink {
    link: Link<Py<PyAny>>,
}

#[pymethods]
impl PyLink {
    #[new]
    #[pyo3(signature = (delay=0.0, jitter=0.0, loss=0.0, reorder=false, seed=0))]
    fn new(delay: f64, jitter: f64, loss: f64, reorder: bool, seed: u64) -> PyResult<PyLink> {
        let imp = Impairment { delay, jitter, loss, reorder, seed };
        imp.check().map_err(PyValueError::new_err)?;
        Ok(PyLink { link: Link::new(imp) })
    }

    /// Send at `now` (s); when it will arrive, or None if lost.
    fn send(&mut self, now: f64, msg: Py<PyAny>) -> Option<f64> {
        self.link.send(now, msg)
    }

    /// The next message due by `now`, or None.
    fn recv(&mut self, now: f64) -> Option<Py<PyAny>> {
        self.link.recv(now)
    }

    fn next_due(&self) -> Option<f64> {
        self.link.next_due()
    }

    #[getter]
    fn sent(&self) -> u64 {
        self.link.sent
    }

    #[getter]
    fn lost(&self) -> u64 {
        self.link.lost
    }

    #[getter]
    fn delivered(&self) -> u64 {
        self.link.delivered
    }

    #[getter]
    fn worst_delay(&self) -> f64 {
        self.link.impairment().worst_delay()
    }
}

/// A session stepped from Python, a few ticks at a time (`rcube_runtime::session::stepper`).
#[pyclass(module = "rcube._native", name = "Stepper", unsendable)]
pub struct PyStepper {
    st: Stepper,
}

#[pymethods]
impl PyStepper {
    #[new]
    fn new(py: Python<'_>, device: &PyDevice, config_json: &str) -> PyResult<PyStepper> {
        let cfg = session_config(py, device, config_json)?;
        let st = Stepper::new(std::sync::Arc::new(device.dev.clone()), &cfg).map_err(|e| py_err(py, e))?;
        Ok(PyStepper { st })
    }

    /// Run `n` ticks; the last tick's record (a dict of the telemetry's columns).
    fn step<'py>(&mut self, py: Python<'py>, n: u64) -> PyResult<Bound<'py, PyAny>> {
        let r = self.st.step(n);
        json_value(py, &r.row_json())
    }

    /// An external force (W, N) from the next tick, with its sequence number and the link's
    /// watchdog (timeout, ramp; s); None takes it away.
    #[pyo3(signature = (force, seq=0, watchdog=None))]
    fn set_external(&mut self, force: Option<[f64; 3]>, seq: u64, watchdog: Option<[f64; 2]>) {
        self.st.set_external(force.map(|f| External { force: f, seq, watchdog }));
    }

    /// Press the twin's buttons (bit k: button k + 1).
    fn press(&mut self, mask: u32) {
        let p = rcube_runtime::ControlParams { press: mask, ..self.st.params() };
        self.st.set_params(p);
    }

    /// The session time of the next tick (s).
    #[getter]
    fn time(&self) -> f64 {
        self.st.time()
    }

    /// The faults the safety layer raised so far, by name.
    fn faults(&self) -> Vec<String> {
        self.st.servo().safety().faults().map(|f| f.kind.name().to_string()).collect()
    }
}
