//! The Z-width's bisection (`rcube_runtime::zwidth`) for one damping and rate, with the GIL
//! released so that the Python sweep runs one per core.

use std::sync::Arc;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rcube_runtime::render::passivity;
use rcube_runtime::{zwidth, SessionConfig};

use crate::device::PyDevice;
use crate::session::py_err;

/// (the largest stable K (N/m), [each trial as a dict]) for `damping` (N·s/m) at `rate_hz`, on
/// the session `config` (a JSON object of changes, as `run_session` takes).
#[pyfunction]
pub fn zwidth_bisect<'py>(
    py: Python<'py>,
    device: &PyDevice,
    config: &str,
    rate_hz: f64,
    damping: f64,
) -> PyResult<(f64, Bound<'py, PyList>)> {
    if !(rate_hz.is_finite() && rate_hz > 0.0 && damping.is_finite() && damping >= 0.0) {
        return Err(PyValueError::new_err(format!(
            "zwidth: rate {rate_hz} Hz must be above zero and damping {damping} N·s/m not negative, both finite"
        )));
    }
    let changes: serde_json::Value =
        serde_json::from_str(config).map_err(|e| PyValueError::new_err(format!("session configuration: {e}")))?;
    let cfg = SessionConfig::from_json(&device.dev, &changes).map_err(|e| py_err(py, e))?;
    let dev = Arc::new(device.dev.clone());
    let (bound, trials) = py.detach(|| zwidth::bisect(&dev, &cfg, rate_hz, damping, |_| {})).map_err(|e| py_err(py, e))?;
    let list = PyList::empty(py);
    for t in trials {
        let d = PyDict::new(py);
        d.set_item("stiffness", t.stiffness)?;
        d.set_item("hold_speed", t.hold_speed)?;
        d.set_item("release_speed", t.release_speed)?;
        d.set_item("energy_to_hand", t.energy_to_hand)?;
        d.set_item("max_penetration", t.max_penetration)?;
        d.set_item("saturated", t.saturated)?;
        d.set_item("faulted", t.faulted)?;
        d.set_item("stable", t.stable)?;
        list.append(d)?;
    }
    Ok((bound, list))
}

/// The criterion's constants, for the docs and the report.
pub fn constants(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("wall_below_m", zwidth::WALL_BELOW)?;
    d.set_item("press_depth_m", zwidth::PRESS_DEPTH)?;
    d.set_item("move_s", zwidth::MOVE)?;
    d.set_item("hold_s", zwidth::HOLD)?;
    d.set_item("settle_s", zwidth::SETTLE)?;
    d.set_item("oscillation_m_s", zwidth::OSCILLATION)?;
    d.set_item("decay", zwidth::DECAY)?;
    d.set_item("energy_j", zwidth::ENERGY)?;
    d.set_item("k_range_n_per_m", zwidth::K_RANGE)?;
    d.set_item("k_ratio", zwidth::K_RATIO)?;
    Ok(d)
}

/// The passivity check's bound K_max = 2 (b − |B| g)/T (N/m) at `rate_hz` for `damping`, with the
/// estimator of the session `config`; None when the device file gives no friction.
#[pyfunction]
pub fn passivity_bound(py: Python<'_>, device: &PyDevice, config: &str, rate_hz: f64, damping: f64) -> PyResult<Option<f64>> {
    let changes: serde_json::Value =
        serde_json::from_str(config).map_err(|e| PyValueError::new_err(format!("session configuration: {e}")))?;
    let cfg = SessionConfig::from_json(&device.dev, &changes).map_err(|e| py_err(py, e))?;
    let g = cfg.servo.estimator().damping_factor(rate_hz);
    Ok(passivity::handle_damping(&device.dev).map(|b| passivity::k_max_with(b, damping, rate_hz, g)))
}
