//! `rcube._native.read_recording`: an rcube MCAP recording read by the runtime's reader (the
//! one the playback uses), as the Python package's `Recording` takes it: the session's
//! metadata, the telemetry's columns (those the file has), the faults, the summary, the
//! messages per topic, and where a torn file ends.

use std::path::Path;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use rcube_runtime::playback::RecordingFile;
use rcube_runtime::record::TICKS_TOPIC;
use rcube_runtime::TickRecord;

use crate::session::{column, json_value};

/// Read the recording at `path` (its telemetry too, unless `telemetry` is false; the raw
/// messages of `topics`, as (log time s, bytes)). A file that is not an MCAP recording, or a
/// session's torn before its first tick, is a ValueError naming it.
#[pyfunction]
#[pyo3(signature = (path, telemetry=true, topics=Vec::new()))]
pub fn read_recording<'py>(py: Python<'py>, path: &str, telemetry: bool, topics: Vec<String>) -> PyResult<Bound<'py, PyDict>> {
    let p = Path::new(path);
    let unreadable = |why: String| PyValueError::new_err(format!("{path}: not a readable MCAP recording ({why})"));
    let f = py.detach(|| RecordingFile::read_with(p, telemetry, &topics)).map_err(|e| unreadable(e.to_string()))?;
    let tick_messages = f.message_counts.get(TICKS_TOPIC).copied().unwrap_or(0);
    if f.torn.is_some() && tick_messages == 0 {
        return Err(unreadable(format!("{}, before any tick", f.torn.unwrap_or_default())));
    }
    let out = PyDict::new(py);
    out.set_item("metadata", f.metadata.clone())?;
    let tel = PyDict::new(py);
    if telemetry {
        for (c, data) in TickRecord::columns(&f.ticks) {
            if f.columns.contains(c.name) {
                tel.set_item(c.name, column(py, data, c.width)?)?;
            }
        }
    }
    out.set_item("telemetry", tel)?;
    let faults = PyList::empty(py);
    for v in &f.fault_records {
        faults.append(json_value(py, v)?)?;
    }
    out.set_item("faults", faults)?;
    out.set_item("summary", f.summary.as_ref().map(|s| json_value(py, s)).transpose()?)?;
    out.set_item("message_counts", f.message_counts.clone())?;
    out.set_item("metadata_records", f.metadata_records.clone())?;
    let messages = PyDict::new(py);
    for (topic, ms) in &f.messages {
        let list = PyList::empty(py);
        for (t, data) in ms {
            list.append((*t as f64 * 1e-9, PyBytes::new(py, data)))?;
        }
        messages.set_item(topic, list)?;
    }
    out.set_item("messages", messages)?;
    let read = if telemetry { format!("{} ticks", f.ticks.len()) } else { format!("{tick_messages} tick messages") };
    out.set_item("torn", f.torn.map(|t| format!("{t}; read up to the tear ({read})")))?;
    Ok(out)
}
