//! `rcube._native`: the thin PyO3 layer over rcube-model and rcube-runtime. Batched calls take (N, 3) float64
//! arrays and run with the GIL released; the Python package shapes inputs and outputs.

use pyo3::prelude::*;

mod batch;
mod device;
mod kernels;
mod live;
mod recording;
mod session;
mod teleop;
mod velocity;
mod zwidth;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    kernels::init()?;
    m.add_function(wrap_pyfunction!(kernels::kernels, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::select_kernel, m)?)?;
    m.add_class::<device::PyDevice>()?;
    m.add_function(wrap_pyfunction!(device::link_length, m)?)?;
    m.add_function(wrap_pyfunction!(device::total_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(session::run_session, m)?)?;
    m.add_function(wrap_pyfunction!(session::run_startup, m)?)?;
    m.add_function(wrap_pyfunction!(session::calibrate_wrist, m)?)?;
    m.add_function(wrap_pyfunction!(session::session_schema, m)?)?;
    m.add_function(wrap_pyfunction!(session::check_settings, m)?)?;
    m.add("SettingError", m.py().get_type::<session::SettingError>())?;
    m.add_function(wrap_pyfunction!(session::scene_drawing, m)?)?;
    m.add_function(wrap_pyfunction!(recording::read_recording, m)?)?;
    m.add_function(wrap_pyfunction!(session::recording_config, m)?)?;
    m.add_class::<live::PyLive>()?;
    m.add_class::<live::PyService>()?;
    m.add_function(wrap_pyfunction!(live::cdr_encode, m)?)?;
    m.add_function(wrap_pyfunction!(live::cdr_decode, m)?)?;
    m.add_function(wrap_pyfunction!(live::service_name, m)?)?;
    m.add_function(wrap_pyfunction!(live::check_endpoint, m)?)?;
    m.add_function(wrap_pyfunction!(live::check_service_name, m)?)?;
    m.add_function(wrap_pyfunction!(live::check_principal, m)?)?;
    m.add_function(wrap_pyfunction!(live::zenoh_message, m)?)?;
    m.add_function(wrap_pyfunction!(live::ros2msg_schema, m)?)?;
    m.add_class::<teleop::PyMasterPort>()?;
    m.add_class::<teleop::PyTdpaPort>()?;
    m.add_class::<teleop::PyLink>()?;
    m.add_class::<teleop::PyStepper>()?;
    m.add_function(wrap_pyfunction!(teleop::wave_slave, m)?)?;
    m.add_function(wrap_pyfunction!(velocity::estimate_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(velocity::velocity_response, m)?)?;
    m.add("VELOCITY", velocity::methods(m.py())?)?;
    m.add_function(wrap_pyfunction!(zwidth::zwidth_bisect, m)?)?;
    m.add_function(wrap_pyfunction!(zwidth::passivity_bound, m)?)?;
    m.add("ZWIDTH", zwidth::constants(m.py())?)?;
    m.add("SERVICE", session::json_value(m.py(), &live::service_schema())?)?;
    m.add("ZENOH_RUNTIME", rcube_service::DEFAULT_ZENOH_RUNTIME)?;
    m.add("STATE_KEYS", rcube_runtime::live::STATE_KEYS.to_vec())?;
    m.add("RECORDING_FORMAT", rcube_runtime::record::FORMAT_VERSION)?;
    m.add("SCHEMA", session::json_value(m.py(), &session::schema())?)?;
    m.add("TELEOP", session::json_value(m.py(), &teleop::defaults())?)?;
    m.add("FAULT_BITS", session::fault_bits(m.py())?)?;
    m.add("DEVICE_FORMAT_VERSION", rcube_model::device_file::FORMAT_VERSION)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
