//! Arrays in and out, and the one place that turns Rust errors into Python
//! exceptions.
//!
//! Inputs: a C- or F-ordered `float64` ndarray of the right shape is read in
//! place (no copy). Anything else that holds real numbers (lists, tuples,
//! integer or `float32` arrays, numpy scalars) is converted once with
//! `numpy.asarray(x, dtype=float64)`. Complex, boolean, string and object
//! data raise `TypeError`, wrong shapes raise `ValueError`; both messages
//! name the argument.

use nalgebra::{SMatrix, SVector};
use numpy::ndarray::{Array2, ArrayView2};
use numpy::{
    PyArray1, PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods, ToPyArray,
};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Runs `f`, turning a Rust panic (which the library is designed never to
/// raise) into a `RuntimeError` instead of letting it reach Python.
#[inline]
pub fn guarded<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(PyRuntimeError::new_err(format!(
                "internal error in quadctl (please report it): {msg}"
            )))
        }
    }
}

/// The first `N` entries of a per-stage slice as the fixed-size array the
/// core's horizon-`N` solvers take. The callers check the length against
/// the horizon with a message naming the argument; a short slice that got
/// past them is still a typed error here, not an index panic.
///
/// # Errors
/// [`quad_control::ControlError::Config`] when `s` has fewer than `N`
/// entries.
pub fn horizon_array<T: Copy, const N: usize>(
    s: &[T],
) -> Result<[T; N], quad_control::ControlError> {
    s.get(..N)
        .and_then(|h| <[T; N]>::try_from(h).ok())
        .ok_or(quad_control::ControlError::Config {
            reason: "a per-stage array is shorter than the horizon",
        })
}

/// `ValueError(message)`.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// `TypeError(message)`.
pub fn type_error(msg: impl Into<String>) -> PyErr {
    PyTypeError::new_err(msg.into())
}

fn shape_str(shape: &[usize]) -> String {
    match shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// `obj` as a float64 ndarray: itself when it already is one, else one
/// conversion by `numpy.asarray`. Refuses non-real data with `TypeError`.
pub fn as_f64_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        return Ok(a.clone());
    }
    let py = obj.py();
    static ASARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
    let asarray = ASARRAY.get_or_try_init(py, || -> PyResult<Py<PyAny>> {
        Ok(py.import("numpy")?.getattr("asarray")?.unbind())
    })?;
    let arr = match obj.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => {
            if obj.is_none() {
                return Err(type_error(format!(
                    "{name} must be an array of real numbers, got None"
                )));
            }
            let a = asarray.bind(py).call1((obj,)).map_err(|e| {
                value_error(format!(
                    "{name} must be an array of real numbers: {}",
                    e.value(py)
                ))
            })?;
            a.cast_into::<PyUntypedArray>()
                .map_err(|_| type_error(format!("{name} must be an array of real numbers")))?
        }
    };
    let kind = arr.dtype().kind();
    if !matches!(kind, b'f' | b'i' | b'u') {
        let dt = arr.dtype().str().map(|s| s.to_string()).unwrap_or_default();
        return Err(type_error(format!(
            "{name} must hold real numbers (float or integer), got dtype {dt}"
        )));
    }
    let f64_dtype = numpy::dtype::<f64>(py);
    let conv = asarray.bind(py).call1((arr, f64_dtype))?;
    conv.cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| type_error(format!("{name} could not be converted to float64")))
}

/// A real array of any shape, copied into a row-major `Vec` with its shape.
///
/// The copy is read under the GIL straight from the array (`to_vec`, or
/// `to_owned_array` for a strided view), not through a `PyReadonlyArray`:
/// quadctl never keeps a Rust borrow of a Python array, so the numpy
/// crate's borrow registry has nothing to guard here, and entering and
/// leaving it cost more than the copy itself (CHANGELOG has the counts).
pub fn array_any(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let a = as_f64_array(obj, name)?;
    let shape = a.shape().to_vec();
    // `to_vec` copies memory order, which is row-major only for C order.
    let data = match a.is_c_contiguous().then(|| a.to_vec()) {
        Some(Ok(v)) => v,
        _ => a.to_owned_array().iter().copied().collect(),
    };
    Ok((shape, data))
}

/// Copies the elements of `a` in row-major order into `out`, which must
/// have as many. Nothing is allocated for a C-contiguous array, the usual
/// operand of a small solve called in a loop (the CARE reads its four
/// matrices through this into stack buffers); any other layout goes
/// through one owned copy.
pub fn copy_rows(a: &Bound<'_, PyArrayDyn<f64>>, name: &str, out: &mut [f64]) -> PyResult<()> {
    if a.len() != out.len() {
        return Err(value_error(format!(
            "{name} has {} elements, {} expected",
            a.len(),
            out.len()
        )));
    }
    // SAFETY: as in `to_vec`, which does the same: the slice is read under
    // the GIL and copied before any Python code can run, and quadctl keeps
    // no borrow of it. `as_slice` also accepts Fortran order, whose memory
    // order is not row-major, hence the layout test first.
    let contiguous = if a.is_c_contiguous() {
        unsafe { a.as_slice() }.ok()
    } else {
        None
    };
    match contiguous {
        Some(s) => out.copy_from_slice(s),
        None => {
            for (o, v) in out.iter_mut().zip(a.to_owned_array().iter()) {
                *o = *v;
            }
        }
    }
    Ok(())
}

/// Reads a vector of exactly `N` numbers.
pub fn vector<const N: usize>(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<SVector<f64, N>> {
    let (shape, data) = array_any(obj, name)?;
    if shape.len() != 1 || shape[0] != N {
        return Err(value_error(format!(
            "{name} must have shape ({N},), got {}",
            shape_str(&shape)
        )));
    }
    Ok(SVector::from_column_slice(&data))
}

/// Reads a `R x C` matrix (row-major in Python, as numpy prints it).
pub fn matrix<const R: usize, const C: usize>(
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<SMatrix<f64, R, C>> {
    let (shape, data) = array_any(obj, name)?;
    if shape != [R, C] {
        return Err(value_error(format!(
            "{name} must have shape ({R}, {C}), got {}",
            shape_str(&shape)
        )));
    }
    Ok(SMatrix::from_row_slice(&data))
}

/// Reads a vector of length `N` or a batch of them, shape `(k, N)`.
/// Returns the row-major data and `Some(k)` for a batch.
pub fn vector_or_batch<const N: usize>(
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<(Vec<SVector<f64, N>>, Option<usize>)> {
    let (shape, data) = array_any(obj, name)?;
    match shape.as_slice() {
        [n] if *n == N => Ok((vec![SVector::from_column_slice(&data)], None)),
        [k, n] if *n == N => Ok((
            data.chunks_exact(N)
                .map(SVector::from_column_slice)
                .collect(),
            Some(*k),
        )),
        _ => Err(value_error(format!(
            "{name} must have shape ({N},) or (k, {N}), got {}",
            shape_str(&shape)
        ))),
    }
}

/// An optional vector: `None` gives `default`.
pub fn vector_or<const N: usize>(
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
    default: SVector<f64, N>,
) -> PyResult<SVector<f64, N>> {
    match obj {
        Some(o) if !o.is_none() => vector::<N>(o, name),
        _ => Ok(default),
    }
}

/// A finite float, named in the error.
pub fn finite(x: f64, name: &str) -> PyResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(value_error(format!("{name} must be finite, got {x}")))
    }
}

/// A `(N,)` float64 array from a vector.
pub fn vec_out<'py, const N: usize>(
    py: Python<'py>,
    v: &SVector<f64, N>,
) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

/// A `(R, C)` float64 array from a matrix.
pub fn mat_out<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    // nalgebra stores columns; numpy wants rows, which are the columns of
    // the transpose.
    rows_out(py, R, C, m.transpose().as_slice())
}

/// A `(rows, cols)` float64 array from row-major data of that size.
///
/// Copied into an array numpy allocates, rather than moved into one that
/// keeps the `Vec` alive through a base object: for the small results
/// quadctl returns, the copy is cheaper than the second Python object.
pub fn rows_out<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    data: &[f64],
) -> Bound<'py, PyArray2<f64>> {
    debug_assert_eq!(data.len(), rows * cols);
    match ArrayView2::from_shape((rows, cols), data) {
        Ok(a) => a.to_pyarray(py),
        // Sizes are computed by the callers; an empty array stands in for
        // the impossible mismatch rather than a panic.
        Err(_) => Array2::<f64>::zeros((0, cols)).to_pyarray(py),
    }
}

/// A `(len,)` float64 array from a `Vec` (copied, as [`rows_out`] does).
pub fn vec1_out(py: Python<'_>, data: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    PyArray1::from_slice(py, &data)
}

/// The Python type object of a pyclass or exception, for `isinstance`-style
/// checks in messages.
#[allow(dead_code)]
pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .cast::<PyType>()
        .ok()
        .and_then(|t| t.name().ok().map(|n| n.to_string()))
        .unwrap_or_else(|| "?".to_string())
}
