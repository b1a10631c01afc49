//! Which copy of the four-lane kernels the batched calls run (`rcube_model::real::Kernel`),
//! chosen at import from the CPU's features or forced by `RCUBE_CPU`, and what this build of
//! the module was compiled for.

use pyo3::exceptions::{PyImportError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rcube_model::real::Kernel;

/// The environment variable that forces a copy: `baseline`, `avx2` or `auto` (the default).
pub const ENV: &str = "RCUBE_CPU";

/// The x86 features this module was compiled to assume everywhere (outside the AVX2 copies):
/// the x86-64 baseline in a portable build.
fn compiled_for() -> Vec<&'static str> {
    let mut f = vec![];
    macro_rules! check {
        ($($name:tt),*) => {$(
            if cfg!(target_feature = $name) {
                f.push($name);
            }
        )*};
    }
    check!("sse", "sse2", "sse3", "ssse3", "sse4.1", "sse4.2", "popcnt", "avx", "avx2", "fma", "bmi1", "bmi2", "avx512f");
    f
}

/// The CPU's features that matter here, as it reports them.
fn detected() -> Vec<&'static str> {
    let mut f = vec![];
    #[cfg(target_arch = "x86_64")]
    {
        macro_rules! check {
            ($($name:tt),*) => {$(
                if std::arch::is_x86_feature_detected!($name) {
                    f.push($name);
                }
            )*};
        }
        check!("sse2", "sse4.2", "avx", "avx2", "fma", "avx512f");
    }
    f
}

/// Applies `RCUBE_CPU` at import: an unknown value, or a copy this CPU cannot run, fails the
/// import with a message that says so.
pub fn init() -> PyResult<()> {
    let value = std::env::var(ENV).unwrap_or_default();
    let kernel = match value.as_str() {
        "" | "auto" => Kernel::best(),
        name => Kernel::from_name(name)
            .ok_or_else(|| PyImportError::new_err(format!("{ENV}={name}: use one of auto, baseline, avx2")))?,
    };
    kernel.select().map_err(|e| PyImportError::new_err(format!("{ENV}={value}: {e}")))
}

/// {"selected", "available", "copies": {name: features}, "compiled_for", "cpu", "env"}.
#[pyfunction]
pub fn kernels(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("selected", Kernel::selected().name())?;
    let available: Vec<&str> = Kernel::ALL.iter().filter(|k| k.available()).map(|k| k.name()).collect();
    d.set_item("available", available)?;
    let copies = PyDict::new(py);
    for k in Kernel::ALL {
        copies.set_item(k.name(), k.features())?;
    }
    d.set_item("copies", copies)?;
    d.set_item("compiled_for", compiled_for())?;
    d.set_item("cpu", detected())?;
    d.set_item("env", ENV)?;
    Ok(d)
}

/// Use this copy from now on (process-wide): "baseline", "avx2", or "auto" for the fastest.
#[pyfunction]
pub fn select_kernel(name: &str) -> PyResult<()> {
    let k = if name == "auto" {
        Kernel::best()
    } else {
        Kernel::from_name(name).ok_or_else(|| PyValueError::new_err(format!("kernel {name:?}: one of auto, baseline, avx2")))?
    };
    k.select().map_err(PyValueError::new_err)
}
