//! `Rotor` and `Aero`: the per-rotor data and drag coefficients of an airframe.

use crate::convert::{value_error, vec_out, vector, vector_or};
use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::prelude::*;
use quad_model as qm;
use quad_model::Spin;

/// One rotor and its motor: hub position (body frame, from the geometric
/// centre, m), spin direction ``"ccw"`` or ``"cw"`` seen from above,
/// thrust coefficient (N s^2), drag-torque coefficient (N m s^2), speed
/// limits (rad/s), rotor inertia (kg m^2) and an optional first-order motor
/// time constant (s).
///
/// >>> import quadctl
/// >>> r = quadctl.Params.belkheiri2012().rotors[0]
/// >>> r.spin, r.k_thrust, r.speed_max
/// ('ccw', 5.42e-05, 400.0)
#[pyclass(module = "quadctl", frozen, from_py_object)]
#[derive(Clone)]
pub struct Rotor {
    pub inner: qm::Rotor<f64>,
}

pub(super) fn spin_str(s: Spin) -> &'static str {
    match s {
        Spin::Ccw => "ccw",
        Spin::Cw => "cw",
    }
}

fn parse_spin(s: &str) -> PyResult<Spin> {
    match s.to_ascii_lowercase().as_str() {
        "ccw" | "+1" | "1" => Ok(Spin::Ccw),
        "cw" | "-1" => Ok(Spin::Cw),
        _ => Err(value_error(format!(
            "spin must be \"ccw\" or \"cw\", got {s:?}"
        ))),
    }
}

#[pymethods]
impl Rotor {
    #[new]
    #[pyo3(signature = (position, spin, k_thrust, k_torque, speed_min, speed_max, inertia = 0.0, time_constant = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        position: &Bound<'_, PyAny>,
        spin: &str,
        k_thrust: f64,
        k_torque: f64,
        speed_min: f64,
        speed_max: f64,
        inertia: f64,
        time_constant: Option<f64>,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: qm::Rotor {
                position: vector::<3>(position, "position")?,
                spin: parse_spin(spin)?,
                k_thrust,
                k_torque,
                speed_min,
                speed_max,
                inertia,
                time_constant,
            },
        })
    }

    /// Hub position, body frame, m.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.position)
    }
    /// ``"ccw"`` or ``"cw"``.
    #[getter]
    fn spin(&self) -> &'static str {
        spin_str(self.inner.spin)
    }
    /// Thrust coefficient, N s^2.
    #[getter]
    fn k_thrust(&self) -> f64 {
        self.inner.k_thrust
    }
    /// Drag-torque coefficient, N m s^2.
    #[getter]
    fn k_torque(&self) -> f64 {
        self.inner.k_torque
    }
    /// Lowest speed, rad/s.
    #[getter]
    fn speed_min(&self) -> f64 {
        self.inner.speed_min
    }
    /// Highest speed, rad/s.
    #[getter]
    fn speed_max(&self) -> f64 {
        self.inner.speed_max
    }
    /// Rotor plus motor inertia, kg m^2.
    #[getter]
    fn inertia(&self) -> f64 {
        self.inner.inertia
    }
    /// Motor time constant, s, or None.
    #[getter]
    fn time_constant(&self) -> Option<f64> {
        self.inner.time_constant
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "Rotor(position=[{:?}, {:?}, {:?}], spin={:?}, k_thrust={:?}, k_torque={:?}, speed_min={:?}, speed_max={:?}, inertia={:?}, time_constant={})",
            r.position.x,
            r.position.y,
            r.position.z,
            spin_str(r.spin),
            r.k_thrust,
            r.k_torque,
            r.speed_min,
            r.speed_max,
            r.inertia,
            r.time_constant
                .map(|t| t.to_string())
                .unwrap_or_else(|| "None".into())
        )
    }
}

/// Aerodynamic drag coefficients (thesis eq. 12-15, Beniak eq. 7); every
/// term may be zero, which switches it off.
///
/// ``c_a``, ``c_b``: blade flapping (s/m); ``c_dx``, ``c_dy``: induced drag
/// (s/m); ``rho`` (kg/m^3), ``c_drag``, ``area`` (m^2): parasitic drag;
/// ``quadratic``: Beniak's per-axis resistance (kg/m).
///
/// >>> import quadctl
/// >>> quadctl.Aero.thesis_typical().rho
/// 1.225
#[pyclass(module = "quadctl", frozen, from_py_object)]
#[derive(Clone)]
pub struct Aero {
    pub inner: qm::Aero<f64>,
}

#[pymethods]
impl Aero {
    #[new]
    #[pyo3(signature = (c_a = 0.0, c_b = 0.0, c_dx = 0.0, c_dy = 0.0, rho = 0.0, c_drag = 0.0, area = 0.0, quadratic = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        c_a: f64,
        c_b: f64,
        c_dx: f64,
        c_dy: f64,
        rho: f64,
        c_drag: f64,
        area: f64,
        quadratic: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: qm::Aero {
                c_a,
                c_b,
                c_dx,
                c_dy,
                rho,
                c_drag,
                area,
                quadratic: vector_or::<3>(quadratic, "quadratic", Vector3::zeros())?,
            },
        })
    }

    /// No drag.
    #[staticmethod]
    fn none() -> Self {
        Self {
            inner: qm::Aero::none(),
        }
    }
    /// Representative thesis drag for a 1 kg quadrotor (see the Rust docs of
    /// ``Aero::thesis_typical``).
    #[staticmethod]
    fn thesis_typical() -> Self {
        Self {
            inner: qm::Aero::thesis_typical(),
        }
    }
    /// Beniak and Gudzenko's quadratic resistance ``S = (0.0024, 0.0072, 0.0072)``.
    #[staticmethod]
    fn beniak2016() -> Self {
        Self {
            inner: qm::Aero::beniak2016(),
        }
    }

    /// Longitudinal blade-flapping coefficient, s/m.
    #[getter]
    fn c_a(&self) -> f64 {
        self.inner.c_a
    }
    /// Lateral blade-flapping coefficient, s/m.
    #[getter]
    fn c_b(&self) -> f64 {
        self.inner.c_b
    }
    /// Induced-drag coefficient along body x, s/m.
    #[getter]
    fn c_dx(&self) -> f64 {
        self.inner.c_dx
    }
    /// Induced-drag coefficient along body y, s/m.
    #[getter]
    fn c_dy(&self) -> f64 {
        self.inner.c_dy
    }
    /// Air density, kg/m^3.
    #[getter]
    fn rho(&self) -> f64 {
        self.inner.rho
    }
    /// Parasitic drag coefficient (dimensionless).
    #[getter]
    fn c_drag(&self) -> f64 {
        self.inner.c_drag
    }
    /// Reference area for parasitic drag, m^2.
    #[getter]
    fn area(&self) -> f64 {
        self.inner.area
    }
    /// Beniak's per-axis quadratic resistance (3,), kg/m.
    #[getter]
    fn quadratic<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.quadratic)
    }

    fn __repr__(&self) -> String {
        let a = &self.inner;
        format!(
            "Aero(c_a={}, c_b={}, c_dx={}, c_dy={}, rho={}, c_drag={}, area={}, quadratic=[{}, {}, {}])",
            a.c_a, a.c_b, a.c_dx, a.c_dy, a.rho, a.c_drag, a.area, a.quadratic.x, a.quadratic.y, a.quadratic.z
        )
    }
}
