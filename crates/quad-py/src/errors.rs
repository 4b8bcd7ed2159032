//! Rust errors as Python exceptions.
//!
//! - quad-model, trajectory, configuration and simulation-setup errors:
//!   `ValueError` with the Rust message (`str(e)` is the `Display` text).
//! - A quaternion that carries no attitude (zero, subnormal, largest
//!   component below epsilon) or a rigid-body state off the unit sphere:
//!   `quadctl.QuaternionError`, a subclass of `ValueError`, with `kind`
//!   (`"degenerate"`, `"not_unit"`) and the quaternion's `norm`. A NaN or
//!   infinite quaternion is a non-finite input like any other:
//!   `ValueError`.
//! - CARE failures (also inside a controller's gain synthesis):
//!   `quadctl.CareError`, a subclass of `ValueError` (the data admit no
//!   stabilizing solution, which is a property of the arguments), with an
//!   attribute `kind` naming the variant (`"not_stabilizable"`, ...).
//! - A control law that produced a non-finite command: `ArithmeticError`.
//! - File errors while writing a log: `OSError`.

use pyo3::create_exception;
use pyo3::exceptions::{PyArithmeticError, PyOSError, PyValueError};
use pyo3::prelude::*;
use quad_control::care::CareError as RustCareError;
use quad_control::metrics::MetricsError;
use quad_control::trajectory::TrajectoryError;
use quad_control::ControlError;
use quad_model::ModelError;
use quad_sim::SimError;

create_exception!(
    quadctl,
    CareError,
    PyValueError,
    "The continuous algebraic Riccati equation has no (computable) stabilizing\n\
solution for the given data.\n\n\
Subclass of ValueError. The attribute ``kind`` names the reason:\n\
``non_finite_input``, ``invalid_option``, ``not_symmetric``,\n\
``r_not_positive_definite``,\n\
``q_not_positive_semidefinite``, ``imaginary_axis_eigenvalue``,\n\
``not_stabilizable``, ``no_convergence``, ``inaccurate`` or\n\
``numerical_overflow``.\n\n\
>>> import numpy as np, quadctl\n\
>>> A = np.diag([1.0, -1.0]); B = np.array([[0.0], [1.0]])\n\
>>> try:\n\
...     quadctl.care(A, B, np.eye(2), np.eye(1))\n\
... except quadctl.CareError as e:\n\
...     print(e.kind)\n\
not_stabilizable"
);

create_exception!(
    quadctl,
    QuaternionError,
    PyValueError,
    "A quaternion that gives no attitude.\n\n\
Subclass of ValueError, raised for quad_model's DegenerateQuaternion (a\n\
finite quaternion whose largest component is below the float64 epsilon:\n\
zero, subnormal or tiny; ``kind == \"degenerate\"``) and\n\
NotUnitQuaternion (``kind == \"not_unit\"``). ``norm`` is the quaternion's\n\
norm. Any other finite quaternion is renormalized, not refused; NaN and\n\
infinity raise a plain ValueError, like every non-finite input.\n\n\
>>> import quadctl\n\
>>> try:\n\
...     quadctl.unit_quaternion([0.0, 0.0, 5e-324, 0.0])\n\
... except quadctl.QuaternionError as e:\n\
...     print(e.kind)\n\
degenerate"
);

/// A `quadctl.CareError` with message `msg` and `kind` set.
pub fn care_error(e: &RustCareError, msg: String) -> PyErr {
    let err = CareError::new_err(msg);
    Python::attach(|py| {
        let _ = err.value(py).setattr("kind", e.kind());
    });
    err
}

/// quad-model errors.
pub fn model(e: ModelError) -> PyErr {
    let (kind, norm) = match e {
        ModelError::DegenerateQuaternion { norm } => ("degenerate", norm),
        ModelError::NotUnitQuaternion { norm } => ("not_unit", norm),
        _ => return PyValueError::new_err(e.to_string()),
    };
    let err = QuaternionError::new_err(e.to_string());
    Python::attach(|py| {
        let v = err.value(py);
        let _ = v.setattr("kind", kind);
        let _ = v.setattr("norm", norm);
    });
    err
}

/// CARE errors.
pub fn care(e: RustCareError) -> PyErr {
    care_error(&e, e.to_string())
}

/// Controller errors.
pub fn control(e: ControlError) -> PyErr {
    match e {
        ControlError::Care(c) => care_error(&c, e.to_string()),
        ControlError::Solver { .. } => PyArithmeticError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Trajectory errors.
pub fn trajectory(e: TrajectoryError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Metrics errors.
#[allow(dead_code)]
pub fn metrics(e: MetricsError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Simulation setup errors.
pub fn sim(e: SimError) -> PyErr {
    match &e {
        SimError::ControllerSetup {
            error: ControlError::Care(c),
            ..
        } => care_error(c, e.to_string()),
        SimError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}
