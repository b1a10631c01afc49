//! Batched evaluation: N states as (N, 3) C-contiguous float64 arrays in, a flat result out,
//! computed with the GIL released. Non-finite inputs and non-finite results are errors that
//! name the state (as exception attributes, which the Python layer maps back to the caller's
//! shape).

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rcube_model::dynamics::f64x4;
use rcube_model::Vector3;

/// Why a batch stopped: the first bad state, by input name and row.
pub enum BatchError {
    NotFinite { input: &'static str, row: usize, col: usize, value: f64 },
    Model { row: usize, message: String },
}

impl BatchError {
    /// A ValueError whose attributes say where: `row` (the state), and for a bad input `input`,
    /// `col` and `value`; `reason` is the message without the place, which the Python layer
    /// names in the caller's shape.
    pub fn into_py(self) -> PyErr {
        Python::attach(|py| {
            let err = match &self {
                BatchError::NotFinite { input, row, col, value } => {
                    PyValueError::new_err(format!("{input} row {row}, column {col} is {value}: inputs must be finite"))
                }
                BatchError::Model { row, message } => PyValueError::new_err(format!("state {row}: {message}")),
            };
            let v = err.value(py);
            let set = |k: &str, x: Bound<'_, PyAny>| {
                let _ = v.setattr(k, x);
            };
            match self {
                BatchError::NotFinite { input, row, col, value } => {
                    set("input", pyo3::types::PyString::new(py, input).into_any());
                    set("row", row.into_pyobject(py).expect("an int").into_any());
                    set("col", col.into_pyobject(py).expect("an int").into_any());
                    set("value", value.into_pyobject(py).expect("a float").into_any());
                    // The value as the message shows it (NaN, inf), and the reason.
                    set("reason", pyo3::types::PyString::new(py, &format!("{value}: inputs must be finite")).into_any());
                }
                BatchError::Model { row, message } => {
                    set("row", row.into_pyobject(py).expect("an int").into_any());
                    set("reason", pyo3::types::PyString::new(py, &message).into_any());
                }
            }
            err
        })
    }
}

/// A named (N, 3) input borrowed from numpy.
pub struct Input<'a> {
    pub name: &'static str,
    pub data: &'a [f64],
}

pub fn rows<'py>(name: &'static str, a: &'py PyReadonlyArray2<'py, f64>) -> PyResult<Input<'py>> {
    let shape = a.shape();
    if shape[1] != 3 {
        return Err(PyValueError::new_err(format!("{name} must have shape (N, 3), got {shape:?}")));
    }
    let data = a.as_slice().map_err(|_| PyValueError::new_err(format!("{name} must be C-contiguous")))?;
    Ok(Input { name, data })
}

/// The first non-finite value of an input, as an error (checked in bulk before the loop).
fn check_finite(inp: &Input) -> Result<(), BatchError> {
    if inp.data.iter().all(|x| x.is_finite()) {
        return Ok(());
    }
    let k = inp.data.iter().position(|x| !x.is_finite()).unwrap_or(0);
    Err(BatchError::NotFinite { input: inp.name, row: k / 3, col: k % 3, value: inp.data[k] })
}

/// Runs `f` on every row of the inputs (all of equal length N), writing `width` floats per
/// row, with the GIL released. `f` returns an error message for a state it cannot evaluate;
/// a non-finite result is reported with `explain`'s account of that state.
pub fn map<F, E>(py: Python<'_>, inputs: &[Input], width: usize, f: F, explain: E) -> PyResult<(usize, Vec<f64>)>
where
    F: Fn(&[Vector3<f64>], &mut [f64]) -> Result<(), String> + Sync,
    E: Fn(&[Vector3<f64>]) -> String + Sync,
{
    let n = inputs[0].data.len() / 3;
    same_length(inputs, n)?;
    let args_at = |row: usize| -> [Vector3<f64>; 4] {
        let mut args = [Vector3::zeros(); 4];
        for (k, inp) in inputs.iter().enumerate() {
            args[k] = Vector3::from_column_slice(&inp.data[3 * row..3 * row + 3]);
        }
        args
    };
    let out = py.detach(|| -> Result<Vec<f64>, BatchError> {
        let mut out = vec![0.0; n * width];
        // Finiteness is accumulated without branches in the one pass over the data; the
        // first bad value is looked for only when there is one.
        let mut finite = true;
        for (row, dst) in out.chunks_exact_mut(width).enumerate() {
            let args = args_at(row);
            for a in &args[..inputs.len()] {
                finite &= a[0].is_finite() & a[1].is_finite() & a[2].is_finite();
            }
            f(&args[..inputs.len()], dst).map_err(|message| BatchError::Model { row, message })?;
            for x in dst.iter() {
                finite &= x.is_finite();
            }
        }
        if !finite {
            for inp in inputs {
                check_finite(inp)?;
            }
            let row = out.iter().position(|x| !x.is_finite()).unwrap_or(0) / width;
            let args = args_at(row);
            return Err(BatchError::Model { row, message: explain(&args[..inputs.len()]) });
        }
        Ok(out)
    });
    out.map(|v| (n, v)).map_err(BatchError::into_py)
}

/// Like `map` with `W` outputs per row, but four rows per step through a four-lane kernel
/// (`f64x4`, lane k = row k); a short tail is padded with its last row. The kernel gives the
/// same bits as the single-state path, so only the speed differs. The model's `*_x4` kernels
/// run in the copy `rcube_model::real::Kernel::selected()` names (AVX2 where the CPU has it);
/// this loop around them stays baseline code: an AVX2 copy of it measured no faster (37 against
/// 38 ns/state), and one with the kernel inlined into it slower.
pub fn map_x4<const W: usize, F, E>(py: Python<'_>, inputs: &[Input], f: F, explain: E) -> PyResult<(usize, Vec<f64>)>
where
    F: Fn(&[[f64x4; 3]]) -> [f64x4; W] + Sync,
    E: Fn(&[Vector3<f64>]) -> String + Sync,
{
    let n = inputs[0].data.len() / 3;
    same_length(inputs, n)?;
    let out = py.detach(|| -> Result<Vec<f64>, BatchError> {
        let mut out = vec![0.0; n * W];
        let mut finite = true;
        let mut lanes = [[f64x4::ZERO; 3]; 4];
        for (block, dst) in out.chunks_mut(4 * W).enumerate() {
            let rows = dst.len() / W;
            for (k, inp) in inputs.iter().enumerate() {
                let src = &inp.data[12 * block..12 * block + 3 * rows];
                finite &= src.iter().all(|x| x.is_finite());
                lanes[k] = std::array::from_fn(|j| f64x4::new(std::array::from_fn(|r| src[3 * r.min(rows - 1) + j])));
            }
            let res = f(&lanes[..inputs.len()]);
            for j in 0..W {
                let lane = res[j].as_array();
                for r in 0..rows {
                    dst[W * r + j] = lane[r];
                    finite &= lane[r].is_finite();
                }
            }
        }
        if !finite {
            for inp in inputs {
                check_finite(inp)?;
            }
            let row = out.iter().position(|x| !x.is_finite()).unwrap_or(0) / W;
            let args: Vec<Vector3<f64>> =
                inputs.iter().map(|inp| Vector3::from_column_slice(&inp.data[3 * row..3 * row + 3])).collect();
            return Err(BatchError::Model { row, message: explain(&args) });
        }
        Ok(out)
    });
    out.map(|v| (n, v)).map_err(BatchError::into_py)
}

fn same_length(inputs: &[Input], n: usize) -> PyResult<()> {
    for inp in inputs {
        if inp.data.len() != 3 * n {
            return Err(PyValueError::new_err(format!(
                "{} has {} states but {} has {n}: batch inputs must have the same length",
                inp.name,
                inp.data.len() / 3,
                inputs[0].name
            )));
        }
    }
    Ok(())
}

/// A flat result as a numpy array of shape `shape`.
pub fn array<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_vec(py, data);
    Ok(a.reshape(shape)?.into_any())
}
