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
//! - A transport delay that is negative, not finite or too long:
//!   `quadctl.DelayError`, a subclass of `ValueError`, with `which`
//!   (`"state"`, `"command"`) and the `value` given.
//! - Margins that cannot be computed: `quadctl.MarginError`, a subclass of
//!   `ValueError`, with `kind` (`"bad_rate"`, `"bad_time_constant"`,
//!   `"unstable"`, ...) and, where there is one, the offending `value`.
//! - A numeric parameter out of its range (`ControlError::Parameter`: a
//!   negative bandwidth, a NaN time step, a gain of zero, a loop rate that
//!   does not divide): `quadctl.ParameterError`, a subclass of
//!   `ValueError`, with the parameter's `name` and the `value` given.
//! - A control law that produced a non-finite command: `ArithmeticError`.
//! - File errors while writing a log: `OSError`.

use pyo3::create_exception;
use pyo3::exceptions::{PyArithmeticError, PyOSError, PyValueError};
use pyo3::prelude::*;
use quad_control::care::CareError as RustCareError;
use quad_control::margins::MarginError as RustMarginError;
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

create_exception!(
    quadctl,
    DelayError,
    PyValueError,
    "A transport delay (``Scenario.state_delay``, ``Scenario.command_delay``)\n\
that is negative, NaN, infinite or longer than the delay line holds.\n\n\
Subclass of ValueError; ``which`` is ``\"state\"`` or ``\"command\"``,\n\
``value`` the delay given, s.\n\n\
>>> import quadctl\n\
>>> s = quadctl.Scenario.builtin(\"step-1m\"); s.command_delay = -0.01\n\
>>> try:\n\
...     quadctl.simulate(s, \"lqr\")\n\
... except quadctl.DelayError as e:\n\
...     print(e.which, e.value)\n\
command -0.01"
);

create_exception!(
    quadctl,
    MarginError,
    PyValueError,
    "Stability margins that cannot be computed: a bad controller rate or\n\
time constant, a nominal loop that is already unstable, a numerical\n\
failure.\n\n\
Subclass of ValueError; ``kind`` is ``bad_rate``, ``bad_time_constant``,\n\
``non_finite``, ``mixed_motor_lag``, ``bad_options``, ``unstable``,\n\
``numerical`` or ``model``; ``value`` is the rate or time constant given\n\
(or the spectral radius for ``unstable``), else None.\n\n\
>>> import quadctl\n\
>>> try:\n\
...     quadctl.loop_margins([[1.0]], [[1.0]], [[3.0]], -5.0)\n\
... except quadctl.MarginError as e:\n\
...     print(e.kind, e.value)\n\
bad_rate -5.0"
);

create_exception!(
    quadctl,
    ParameterError,
    PyValueError,
    "A numeric parameter out of its range: not finite, negative or zero\n\
where it must be positive, or a loop rate that does not divide the rate\n\
it runs under.\n\n\
Subclass of ValueError; ``name`` names the parameter as the Rust core\n\
does (``\"dt\"``, ``\"integral_limit.y\"``, ``\"rate.kp.x\"``), ``value`` is\n\
the value given, and the message states both.\n\n\
>>> import quadctl\n\
>>> try:\n\
...     quadctl.Lqi(quadctl.Params.belkheiri2012(), limits=[2.0, 0.0, 2.0, 2.0])\n\
... except quadctl.ParameterError as e:\n\
...     print(e.name, e.value)\n\
integral_limit.y 0.0"
);

/// A `quadctl.ParameterError` for parameter `name` = `value` with message
/// `msg`.
fn parameter(name: &str, value: f64, msg: String) -> PyErr {
    let err = ParameterError::new_err(msg);
    Python::attach(|py| {
        let v = err.value(py);
        let _ = v.setattr("name", name);
        let _ = v.setattr("value", value);
    });
    err
}

/// Margin errors as `quadctl.MarginError`.
pub fn margins(e: RustMarginError) -> PyErr {
    let (kind, value) = match e {
        RustMarginError::NonFinite { .. } => ("non_finite", None),
        RustMarginError::BadRate { value } => ("bad_rate", Some(value)),
        RustMarginError::BadTimeConstant { value } => ("bad_time_constant", Some(value)),
        RustMarginError::MixedMotorLag => ("mixed_motor_lag", None),
        RustMarginError::BadOptions => ("bad_options", None),
        RustMarginError::Unstable {
            spectral_radius, ..
        } => ("unstable", Some(spectral_radius)),
        RustMarginError::Control(_) => ("model", None),
        _ => ("numerical", None),
    };
    let err = MarginError::new_err(e.to_string());
    Python::attach(|py| {
        let v = err.value(py);
        let _ = v.setattr("kind", kind);
        let _ = v.setattr("value", value);
    });
    err
}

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
        ControlError::Parameter { name, value } => parameter(name, value, e.to_string()),
        ControlError::Qp(q) => crate::nmpc_dyn::qp_error(q, e.to_string()),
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
        SimError::ControllerSetup {
            error: ControlError::Parameter { name, value },
            ..
        } => parameter(name, *value, e.to_string()),
        SimError::Io { .. } => PyOSError::new_err(e.to_string()),
        SimError::InvalidDelay { which, value, .. } => {
            let err = DelayError::new_err(e.to_string());
            Python::attach(|py| {
                let v = err.value(py);
                let _ = v.setattr("which", *which);
                let _ = v.setattr("value", *value);
            });
            err
        }
        SimError::Margins { error, .. } => margins(*error),
        _ => PyValueError::new_err(e.to_string()),
    }
}
