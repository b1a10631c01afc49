//! The velocity estimators (`rcube_runtime::velocity`) over recorded or synthetic angles, for
//! the comparison in `rcube.velocity`, and their methods with the parameters' defaults.

use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rcube_runtime::velocity::VelocityConfig;

use crate::batch;

/// The estimator a JSON object names (`{"method": ..., parameter: value}`), checked at the rate.
fn config(spec: &str, rate_hz: f64) -> PyResult<VelocityConfig> {
    let c: VelocityConfig = serde_json::from_str(spec).map_err(|e| PyValueError::new_err(format!("velocity: {e}")))?;
    Python::attach(|py| c.check(rate_hz).map_err(|e| crate::session::setting_err(py, &e.at("servo.velocity"))))?;
    Ok(c)
}

/// The estimate (N, 3) (rad/s) of `spec` over angles `theta` (N, 3) (rad) sampled at `time`
/// (N,) (s), for a servo at `rate_hz` and an encoder of `quantum` (rad). The GIL is released.
#[pyfunction]
pub fn estimate_velocity<'py>(
    py: Python<'py>,
    spec: &str,
    theta: PyReadonlyArray2<'py, f64>,
    time: PyReadonlyArray1<'py, f64>,
    rate_hz: f64,
    quantum: f64,
) -> PyResult<Bound<'py, PyAny>> {
    if !(rate_hz.is_finite() && rate_hz > 0.0 && quantum.is_finite() && quantum > 0.0) {
        return Err(PyValueError::new_err(format!("rate_hz {rate_hz} and quantum {quantum} must be finite and above zero")));
    }
    let cfg = config(spec, rate_hz)?;
    let th = batch::rows("theta", &theta)?;
    let t = time.as_slice().map_err(|_| PyValueError::new_err("time must be C-contiguous"))?;
    let n = t.len();
    if th.data.len() != 3 * n {
        return Err(PyValueError::new_err(format!("theta has {} rows and time {n}: they must match", th.data.len() / 3)));
    }
    let data = th.data.to_vec();
    let times = t.to_vec();
    let out = py.detach(move || {
        let mut e = cfg.estimator(1.0 / rate_hz, quantum);
        let mut out = Vec::with_capacity(3 * n);
        for (row, &ti) in data.chunks_exact(3).zip(&times) {
            out.extend(e.update(&[row[0], row[1], row[2]], ti));
        }
        out
    });
    batch::array(py, out, &[n, 3])
}

/// The velocity per angle of a linear estimator at `freq_hz` (complex; None for an adaptive one).
#[pyfunction]
pub fn velocity_response(spec: &str, rate_hz: f64, freq_hz: f64) -> PyResult<Option<(f64, f64)>> {
    let cfg = config(spec, rate_hz)?;
    Ok(cfg.response(1.0 / rate_hz, std::f64::consts::TAU * freq_hz).map(|c| (c.re, c.im)))
}

/// Each method with its parameters' defaults: {method: {parameter: default}}.
pub fn methods(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for c in VelocityConfig::all_defaults() {
        let p = PyDict::new(py);
        for (k, v) in c.parameters() {
            p.set_item(k, v)?;
        }
        d.set_item(c.method(), p)?;
    }
    Ok(d)
}
