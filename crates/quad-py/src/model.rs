//! quad-model: airframes, dynamics, integration, linearization.

use crate::convert::{
    finite, guarded, mat_out, rows_out, type_error, value_error, vec_out, vector, vector_or,
    vector_or_batch,
};
use crate::errors;
use nalgebra::{Matrix3, SVector, Vector3, Vector4};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_model as qm;
use quad_model::{Disturbance as RDist, Input, Params as RParams, RotorSpec, Spin, State};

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

fn spin_str(s: Spin) -> &'static str {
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

/// Validated airframe parameters.
///
/// Presets: :meth:`belkheiri2012`, :meth:`belkheiri2012_with_drag`,
/// :meth:`beniak2016` (as published; cannot hover), :meth:`beniak2016_hoverable`.
/// Symmetric frames: :meth:`symmetric_plus`, :meth:`symmetric_x`. Custom:
/// ``Params(mass, inertia, rotors, com=None, gravity=9.81, aero=None)``; edit
/// a preset with :meth:`replace`. Every constructor validates and raises
/// ``ValueError`` with the reason (non-finite or non-positive numbers, an
/// inertia tensor that is not symmetric positive definite or breaks the
/// triangle inequality, bad speed limits, a singular mixer).
///
/// >>> import quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> p.mass, p.hover().round(1).tolist()
/// (1.0, [212.7, 212.7, 212.7, 212.7])
/// >>> p.replace(mass=-1.0)
/// Traceback (most recent call last):
/// ...
/// ValueError: mass must be positive, got -1
#[pyclass(module = "quadctl", frozen, from_py_object)]
#[derive(Clone)]
pub struct Params {
    pub inner: RParams<f64>,
}

fn rotors_arg(obj: &Bound<'_, PyAny>) -> PyResult<[qm::Rotor<f64>; 4]> {
    let items: Vec<Bound<'_, PyAny>> = obj
        .try_iter()
        .map_err(|_| type_error("rotors must be a sequence of four quadctl.Rotor"))?
        .collect::<PyResult<_>>()?;
    if items.len() != 4 {
        return Err(value_error(format!(
            "rotors must hold exactly four quadctl.Rotor, got {}",
            items.len()
        )));
    }
    let mut out = [RParams::<f64>::belkheiri2012().rotors()[0]; 4];
    for (i, it) in items.iter().enumerate() {
        let r = it.cast::<Rotor>().map_err(|_| {
            type_error(format!(
                "rotors[{i}] must be a quadctl.Rotor, got {}",
                it.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?;
        out[i] = r.get().inner;
    }
    Ok(out)
}

fn inertia_arg(obj: &Bound<'_, PyAny>) -> PyResult<Matrix3<f64>> {
    let (shape, data) = crate::convert::array_any(obj, "inertia")?;
    match shape.as_slice() {
        [3] => Ok(Matrix3::from_diagonal(&Vector3::from_column_slice(&data))),
        [3, 3] => Ok(Matrix3::from_row_slice(&data)),
        _ => Err(value_error(format!(
            "inertia must have shape (3,) (principal moments) or (3, 3), got {shape:?}"
        ))),
    }
}

impl Params {
    fn build(frame: qm::Airframe<f64>) -> PyResult<Self> {
        guarded(|| {
            Ok(Self {
                inner: RParams::new(frame).map_err(errors::model)?,
            })
        })
    }
}

#[allow(clippy::too_many_arguments)]
fn spec(
    k_thrust: f64,
    k_torque: f64,
    speed_min: f64,
    speed_max: f64,
    rotor_inertia: f64,
    time_constant: Option<f64>,
) -> RotorSpec<f64> {
    RotorSpec {
        k_thrust,
        k_torque,
        speed_min,
        speed_max,
        inertia: rotor_inertia,
        time_constant,
    }
}

#[pymethods]
impl Params {
    #[new]
    #[pyo3(signature = (mass, inertia, rotors, com = None, gravity = 9.81, aero = None))]
    fn new(
        mass: f64,
        inertia: &Bound<'_, PyAny>,
        rotors: &Bound<'_, PyAny>,
        com: Option<&Bound<'_, PyAny>>,
        gravity: f64,
        aero: Option<&Aero>,
    ) -> PyResult<Self> {
        Self::build(qm::Airframe {
            mass,
            inertia: inertia_arg(inertia)?,
            com: vector_or::<3>(com, "com", Vector3::zeros())?,
            gravity,
            rotors: rotors_arg(rotors)?,
            aero: aero.map(|a| a.inner).unwrap_or_else(qm::Aero::none),
        })
    }

    /// Belkheiri et al. 2012, Table I ("+" frame, 1 kg, hover 212.7 rad/s).
    #[staticmethod]
    fn belkheiri2012() -> Self {
        Self {
            inner: RParams::belkheiri2012(),
        }
    }
    /// The Belkheiri airframe with every thesis drag term on.
    #[staticmethod]
    fn belkheiri2012_with_drag() -> Self {
        Self {
            inner: RParams::belkheiri2012_with_drag(),
        }
    }
    /// Beniak and Gudzenko 2016 as published (asymmetric; cannot hover:
    /// :meth:`hover` raises ``ValueError``).
    #[staticmethod]
    fn beniak2016() -> Self {
        Self {
            inner: RParams::beniak2016(),
        }
    }
    /// The Beniak airframe with rotor coefficients that hover inside
    /// 150..500 rad/s.
    #[staticmethod]
    fn beniak2016_hoverable() -> Self {
        Self {
            inner: RParams::beniak2016_hoverable(),
        }
    }

    /// A symmetric "+" frame (rotors front, right, rear, left; 1 and 3
    /// counter-clockwise). ``inertia`` is the three principal moments.
    #[staticmethod]
    #[pyo3(signature = (mass, inertia, arm, k_thrust, k_torque, speed_min, speed_max, rotor_inertia = 0.0, time_constant = None))]
    #[allow(clippy::too_many_arguments)]
    fn symmetric_plus(
        mass: f64,
        inertia: &Bound<'_, PyAny>,
        arm: f64,
        k_thrust: f64,
        k_torque: f64,
        speed_min: f64,
        speed_max: f64,
        rotor_inertia: f64,
        time_constant: Option<f64>,
    ) -> PyResult<Self> {
        let i = vector::<3>(inertia, "inertia")?;
        Self::build(qm::Airframe::symmetric_plus(
            mass,
            i,
            arm,
            spec(
                k_thrust,
                k_torque,
                speed_min,
                speed_max,
                rotor_inertia,
                time_constant,
            ),
        ))
    }

    /// A symmetric "x" frame (PX4 numbering). ``inertia`` is the three
    /// principal moments, ``arm`` the hub-to-centre distance.
    #[staticmethod]
    #[pyo3(signature = (mass, inertia, arm, k_thrust, k_torque, speed_min, speed_max, rotor_inertia = 0.0, time_constant = None))]
    #[allow(clippy::too_many_arguments)]
    fn symmetric_x(
        mass: f64,
        inertia: &Bound<'_, PyAny>,
        arm: f64,
        k_thrust: f64,
        k_torque: f64,
        speed_min: f64,
        speed_max: f64,
        rotor_inertia: f64,
        time_constant: Option<f64>,
    ) -> PyResult<Self> {
        let i = vector::<3>(inertia, "inertia")?;
        Self::build(qm::Airframe::symmetric_x(
            mass,
            i,
            arm,
            spec(
                k_thrust,
                k_torque,
                speed_min,
                speed_max,
                rotor_inertia,
                time_constant,
            ),
        ))
    }

    /// An asymmetric airframe from Beniak and Gudzenko's component table:
    /// mass, centre of mass and inertia tensor computed from the geometry
    /// (their Tables 1 and 2, with the corrections documented in
    /// quad-model's ``asymmetric`` module), rotors numbered and spinning as
    /// in their eq. 9.
    ///
    /// ``geometry`` overrides entries of the published table (section 4):
    /// ``a``, ``b``, ``h1`` (platform), ``c``, ``d``, ``h2`` (equipment
    /// unit), ``l``, ``l1``, ``ls``, ``dl``, ``h3`` (arms), ``r``, ``h5``
    /// (motors), ``alpha`` (angle between the arms, rad), masses ``m1``,
    /// ``m2``, ``m3``, ``m5`` and motor inertias ``am``, ``cm``. With the
    /// defaults this is :meth:`beniak2016_hoverable`.
    ///
    /// >>> import quadctl
    /// >>> p = quadctl.Params.asymmetric(alpha=1.4)
    /// >>> round(p.mass, 3), bool(p.com[1] != 0.0)
    /// (0.7, True)
    /// >>> quadctl.Params.asymmetric(ls=0.5)
    /// Traceback (most recent call last):
    /// ...
    /// ValueError: airframe geometry: hub inset l_s must be shorter than l, l_1 and l_2 = 2 l - l_1
    #[staticmethod]
    #[pyo3(signature = (k_thrust = 1.6e-5, k_torque = 3.2e-6, speed_min = 150.0, speed_max = 500.0, rotor_inertia = 0.001, *, gravity = 9.8, aero = None, **geometry))]
    #[allow(clippy::too_many_arguments)]
    fn asymmetric(
        k_thrust: f64,
        k_torque: f64,
        speed_min: f64,
        speed_max: f64,
        rotor_inertia: f64,
        gravity: f64,
        aero: Option<&Aero>,
        geometry: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut g = qm::BeniakGeometry::<f64>::published();
        if let Some(d) = geometry {
            for (k, v) in d.iter() {
                let key: String = k.extract()?;
                let val: f64 = v
                    .extract()
                    .map_err(|_| type_error(format!("geometry {key} must be a number")))?;
                let slot = match key.as_str() {
                    "a" => &mut g.a,
                    "b" => &mut g.b,
                    "h1" => &mut g.h1,
                    "c" => &mut g.c,
                    "d" => &mut g.d,
                    "h2" => &mut g.h2,
                    "l" => &mut g.l,
                    "l1" => &mut g.l1,
                    "ls" => &mut g.ls,
                    "dl" => &mut g.dl,
                    "h3" => &mut g.h3,
                    "r" => &mut g.r,
                    "h5" => &mut g.h5,
                    "alpha" => &mut g.alpha,
                    "m1" => &mut g.m1,
                    "m2" => &mut g.m2,
                    "m3" => &mut g.m3,
                    "m5" => &mut g.m5,
                    "am" => &mut g.am,
                    "cm" => &mut g.cm,
                    _ => {
                        return Err(type_error(format!(
                            "asymmetric() got an unexpected keyword argument '{key}'"
                        )))
                    }
                };
                *slot = val;
            }
        }
        let frame = guarded(|| {
            g.airframe(k_thrust, k_torque, speed_min, speed_max, rotor_inertia)
                .map_err(errors::model)
        })?;
        let mut frame = frame;
        frame.gravity = gravity;
        frame.aero = aero.map(|a| a.inner).unwrap_or_else(qm::Aero::beniak2016);
        Self::build(frame)
    }

    /// A copy with some fields replaced (``mass``, ``inertia``, ``com``,
    /// ``gravity``, ``rotors``, ``aero``), validated again.
    ///
    /// >>> import quadctl
    /// >>> quadctl.Params.belkheiri2012().replace(mass=1.25).mass
    /// 1.25
    #[pyo3(signature = (*, mass = None, inertia = None, com = None, gravity = None, rotors = None, aero = None))]
    fn replace(
        &self,
        mass: Option<f64>,
        inertia: Option<&Bound<'_, PyAny>>,
        com: Option<&Bound<'_, PyAny>>,
        gravity: Option<f64>,
        rotors: Option<&Bound<'_, PyAny>>,
        aero: Option<&Aero>,
    ) -> PyResult<Self> {
        let mut f = *self.inner.airframe();
        if let Some(m) = mass {
            f.mass = m;
        }
        if let Some(i) = inertia {
            f.inertia = inertia_arg(i)?;
        }
        if let Some(c) = com {
            f.com = vector::<3>(c, "com")?;
        }
        if let Some(g) = gravity {
            f.gravity = g;
        }
        if let Some(r) = rotors {
            f.rotors = rotors_arg(r)?;
        }
        if let Some(a) = aero {
            f.aero = a.inner;
        }
        Self::build(f)
    }

    /// Total mass, kg.
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass()
    }
    /// Gravitational acceleration, m/s^2.
    #[getter]
    fn gravity(&self) -> f64 {
        self.inner.gravity()
    }
    /// Inertia tensor about the centre of mass (3, 3), kg m^2.
    #[getter]
    fn inertia<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_out(py, self.inner.inertia())
    }
    /// Centre-of-mass offset from the geometric centre (3,), m.
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.com())
    }
    /// The four rotors.
    #[getter]
    fn rotors(&self) -> Vec<Rotor> {
        self.inner
            .rotors()
            .iter()
            .map(|r| Rotor { inner: *r })
            .collect()
    }
    /// The drag coefficients.
    #[getter]
    fn aero(&self) -> Aero {
        Aero {
            inner: *self.inner.aero(),
        }
    }
    /// The effectiveness matrix E (4, 4): ``wrench = E @ (w * abs(w))``.
    #[getter]
    fn effectiveness<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_out(py, self.inner.mixer().effectiveness())
    }
    /// Lower rotor speed limits (4,), rad/s.
    #[getter]
    fn speed_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.speed_min())
    }
    /// Upper rotor speed limits (4,), rad/s.
    #[getter]
    fn speed_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.speed_max())
    }
    /// The hover wrench ``[m g, 0, 0, 0]``.
    #[getter]
    fn hover_wrench<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.hover_wrench().to_vector())
    }

    /// Trim rotor speeds (4,) that hold the airframe still; raises
    /// ``ValueError`` naming the rotor that would leave its limits.
    fn hover<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let w = guarded(|| self.inner.hover().map_err(errors::model))?;
        Ok(vec_out(py, &w))
    }

    /// Wrench ``[T, tau_x, tau_y, tau_z]`` (4,) produced by rotor speeds.
    fn wrench<'py>(
        &self,
        py: Python<'py>,
        rotor_speeds: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let w = vector::<4>(rotor_speeds, "rotor_speeds")?;
        Ok(vec_out(py, &self.inner.mixer().wrench(&w).to_vector()))
    }

    /// Net rotor angular momentum along body z at speeds ``rotor_speeds``.
    fn rotor_momentum(&self, rotor_speeds: &Bound<'_, PyAny>) -> PyResult<f64> {
        Ok(self
            .inner
            .rotor_momentum(&vector::<4>(rotor_speeds, "rotor_speeds")?))
    }

    /// The parameters as a plain dict (arrays as lists).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("mass", self.inner.mass())?;
        d.set_item("gravity", self.inner.gravity())?;
        d.set_item("inertia", self.inertia(py).call_method0("tolist")?)?;
        d.set_item("com", self.com(py).call_method0("tolist")?)?;
        let rotors = pyo3::types::PyList::empty(py);
        for r in self.inner.rotors() {
            let rd = PyDict::new(py);
            rd.set_item("position", r.position.as_slice().to_vec())?;
            rd.set_item("spin", spin_str(r.spin))?;
            rd.set_item("k_thrust", r.k_thrust)?;
            rd.set_item("k_torque", r.k_torque)?;
            rd.set_item("speed_min", r.speed_min)?;
            rd.set_item("speed_max", r.speed_max)?;
            rd.set_item("inertia", r.inertia)?;
            rd.set_item("time_constant", r.time_constant)?;
            rotors.append(rd)?;
        }
        d.set_item("rotors", rotors)?;
        let a = self.inner.aero();
        let ad = PyDict::new(py);
        ad.set_item("c_a", a.c_a)?;
        ad.set_item("c_b", a.c_b)?;
        ad.set_item("c_dx", a.c_dx)?;
        ad.set_item("c_dy", a.c_dy)?;
        ad.set_item("rho", a.rho)?;
        ad.set_item("c_drag", a.c_drag)?;
        ad.set_item("area", a.area)?;
        ad.set_item("quadratic", a.quadratic.as_slice().to_vec())?;
        d.set_item("aero", ad)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let i = self.inner.inertia();
        format!(
            "Params(mass={}, inertia=diag[{}, {}, {}], com=[{}, {}, {}], gravity={}, drag={})",
            self.inner.mass(),
            i[(0, 0)],
            i[(1, 1)],
            i[(2, 2)],
            self.inner.com().x,
            self.inner.com().y,
            self.inner.com().z,
            self.inner.gravity(),
            !self.inner.aero().is_zero()
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Params>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }
}

/// External influences on the plant: ``force`` (world frame, N),
/// ``torque`` (body frame, N m) and ``wind`` (world frame, m/s; acts
/// through the drag terms only).
///
/// >>> import quadctl
/// >>> quadctl.Disturbance(wind=[2.0, 0.0, 0.0]).wind.tolist()
/// [2.0, 0.0, 0.0]
#[pyclass(module = "quadctl", frozen, from_py_object)]
#[derive(Clone)]
pub struct Disturbance {
    pub inner: RDist<f64>,
}

#[pymethods]
impl Disturbance {
    #[new]
    #[pyo3(signature = (force = None, torque = None, wind = None))]
    fn new(
        force: Option<&Bound<'_, PyAny>>,
        torque: Option<&Bound<'_, PyAny>>,
        wind: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: RDist {
                force: vector_or::<3>(force, "force", Vector3::zeros())?,
                torque: vector_or::<3>(torque, "torque", Vector3::zeros())?,
                wind: vector_or::<3>(wind, "wind", Vector3::zeros())?,
            },
        })
    }
    /// External force (3,), world frame, N.
    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.force)
    }
    /// External torque (3,), body frame, N m.
    #[getter]
    fn torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.torque)
    }
    /// Wind velocity (3,), world frame, m/s.
    #[getter]
    fn wind<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.wind)
    }
    fn __repr__(&self) -> String {
        let d = &self.inner;
        format!(
            "Disturbance(force={:?}, torque={:?}, wind={:?})",
            d.force.as_slice(),
            d.torque.as_slice(),
            d.wind.as_slice()
        )
    }
}

pub fn dist_arg(d: Option<&Disturbance>) -> RDist<f64> {
    d.map(|d| d.inner).unwrap_or_else(RDist::none)
}

/// A `(N,)` float64 array.
pub type Arr1<'py> = Bound<'py, PyArray1<f64>>;
/// A 2-D float64 array.
pub type Arr2<'py> = Bound<'py, PyArray2<f64>>;
/// Rows of two batched arguments and the batch length.
type BatchPair<const A: usize, const B: usize> =
    (Vec<SVector<f64, A>>, Vec<SVector<f64, B>>, Option<usize>);

pub fn state_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<State<f64>> {
    Ok(State::from_vector(&vector::<12>(obj, name)?))
}

fn batch_pair<const A: usize, const B: usize>(
    x: &Bound<'_, PyAny>,
    xn: &str,
    u: &Bound<'_, PyAny>,
    un: &str,
) -> PyResult<BatchPair<A, B>> {
    let (xs, xb) = vector_or_batch::<A>(x, xn)?;
    let (us, ub) = vector_or_batch::<B>(u, un)?;
    let k = match (xb, ub) {
        (None, None) => None,
        (Some(k), None) | (None, Some(k)) => Some(k),
        (Some(a), Some(b)) if a == b => Some(a),
        (Some(a), Some(b)) => {
            return Err(value_error(format!(
                "{xn} has {a} rows but {un} has {b}: batches must be the same length"
            )))
        }
    };
    Ok((xs, us, k))
}

fn out_batch<'py, const N: usize>(
    py: Python<'py>,
    rows: Vec<SVector<f64, N>>,
    batch: Option<usize>,
) -> Bound<'py, PyAny> {
    match batch {
        None => vec_out(py, &rows[0]).into_any(),
        Some(k) => {
            let mut data = Vec::with_capacity(k * N);
            for r in &rows {
                data.extend_from_slice(r.as_slice());
            }
            rows_out(py, k, N, data).into_any()
        }
    }
}

/// State derivative (12,) of the nonlinear model at ``state`` (12,) with
/// rotor speeds (4,) in rad/s. Batched: ``state`` (k, 12) and/or
/// ``rotor_speeds`` (k, 4) give (k, 12).
///
/// >>> import numpy as np, quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> float(np.abs(quadctl.dynamics(p, np.zeros(12), p.hover())).max()) < 1e-12
/// True
#[pyfunction]
#[pyo3(signature = (params, state, rotor_speeds, disturbance = None))]
pub fn dynamics<'py>(
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    disturbance: Option<&Disturbance>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        let (xs, us, k) = batch_pair::<12, 4>(state, "state", rotor_speeds, "rotor_speeds")?;
        let d = dist_arg(disturbance);
        let n = k.unwrap_or(1);
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let x = State::from_vector(&xs[if xs.len() == 1 { 0 } else { i }]);
            let u = us[if us.len() == 1 { 0 } else { i }];
            out.push(qm::dynamics(&params.inner, &x, &u, &d).map_err(errors::model)?);
        }
        Ok(out_batch(py, out, k))
    })
}

/// State derivative (12,) for a wrench ``[T, tau_x, tau_y, tau_z]`` about
/// the centre of mass, with net rotor angular momentum ``rotor_momentum``
/// (kg m^2/s) in the gyroscopic term.
#[pyfunction]
#[pyo3(signature = (params, state, wrench, rotor_momentum = 0.0, disturbance = None))]
pub fn dynamics_wrench<'py>(
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    wrench: &Bound<'py, PyAny>,
    rotor_momentum: f64,
    disturbance: Option<&Disturbance>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    guarded(|| {
        let x = state_arg(state, "state")?;
        let w = qm::Wrench::from_vector(&vector::<4>(wrench, "wrench")?);
        let d = dist_arg(disturbance);
        let xd = qm::dynamics_wrench(&params.inner, &x, &w, rotor_momentum, &d)
            .map_err(errors::model)?;
        Ok(vec_out(py, &xd))
    })
}

/// One classical RK4 step of length ``dt`` holding ``rotor_speeds``
/// constant; returns the new state (12,). Batched like :func:`dynamics`.
///
/// >>> import numpy as np, quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> x = quadctl.rk4_step(p, np.zeros(12), p.hover() * 1.01, 0.1)
/// >>> bool(x[2] > 0)  # a little more thrust: climbs
/// True
#[pyfunction]
#[pyo3(signature = (params, state, rotor_speeds, dt, disturbance = None))]
pub fn rk4_step<'py>(
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    dt: f64,
    disturbance: Option<&Disturbance>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        let (xs, us, k) = batch_pair::<12, 4>(state, "state", rotor_speeds, "rotor_speeds")?;
        let d = dist_arg(disturbance);
        let n = k.unwrap_or(1);
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let x = State::from_vector(&xs[if xs.len() == 1 { 0 } else { i }]);
            let u = us[if us.len() == 1 { 0 } else { i }];
            out.push(
                qm::rk4_step(&params.inner, &x, &u, &d, dt)
                    .map_err(errors::model)?
                    .to_vector(),
            );
        }
        Ok(out_batch(py, out, k))
    })
}

/// Integrates ``steps`` RK4 steps of length ``dt`` from ``state`` without
/// leaving Rust. ``rotor_speeds`` is (4,) (held; then ``steps`` is
/// required) or (n, 4), one row per step. Returns the states (n + 1, 12),
/// the initial state first.
///
/// >>> import numpy as np, quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> xs = quadctl.rk4_rollout(p, np.zeros(12), p.hover(), 0.01, steps=100)
/// >>> xs.shape, float(np.abs(xs).max()) < 1e-9
/// ((101, 12), True)
#[pyfunction]
#[pyo3(signature = (params, state, rotor_speeds, dt, steps = None, disturbance = None))]
pub fn rk4_rollout<'py>(
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    dt: f64,
    steps: Option<usize>,
    disturbance: Option<&Disturbance>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    guarded(|| {
        let x0 = state_arg(state, "state")?;
        let (us, batch) = vector_or_batch::<4>(rotor_speeds, "rotor_speeds")?;
        let n = match (batch, steps) {
            (None, Some(s)) => s,
            (None, None) => {
                return Err(value_error(
                    "steps is required when rotor_speeds is a single (4,) vector",
                ))
            }
            (Some(k), None) => k,
            (Some(k), Some(s)) if s == k => k,
            (Some(k), Some(s)) => {
                return Err(value_error(format!(
                    "steps = {s} disagrees with the {k} rows of rotor_speeds"
                )))
            }
        };
        let d = dist_arg(disturbance);
        let p = &params.inner;
        let data = py.detach(|| -> Result<Vec<f64>, qm::ModelError> {
            let mut data = Vec::with_capacity((n + 1) * 12);
            let mut x = x0;
            data.extend_from_slice(x.to_vector().as_slice());
            for i in 0..n {
                let u = us[if us.len() == 1 { 0 } else { i }];
                x = qm::rk4_step(p, &x, &u, &d, dt)?;
                data.extend_from_slice(x.to_vector().as_slice());
            }
            Ok(data)
        });
        Ok(rows_out(py, n + 1, 12, data.map_err(errors::model)?))
    })
}

/// One step of the physical plant: the command is clamped to the rotor
/// limits, each rotor follows its motor lag, the body is integrated by RK4.
/// Returns ``(state, rotor_speeds)`` at the end of the step.
#[pyfunction]
#[pyo3(signature = (params, state, rotor_speeds, command, dt, disturbance = None))]
pub fn plant_step<'py>(
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    command: &Bound<'py, PyAny>,
    dt: f64,
    disturbance: Option<&Disturbance>,
) -> PyResult<(Arr1<'py>, Arr1<'py>)> {
    guarded(|| {
        let x = state_arg(state, "state")?;
        let w = vector::<4>(rotor_speeds, "rotor_speeds")?;
        let c = vector::<4>(command, "command")?;
        let d = dist_arg(disturbance);
        let (nx, nw) = qm::plant_step(&params.inner, &x, &w, &c, &d, dt).map_err(errors::model)?;
        Ok((vec_out(py, &nx.to_vector()), vec_out(py, &nw)))
    })
}

/// Analytic Jacobians ``(A, B)`` = (12, 12), (12, 4) of the model at
/// ``state``. Give either ``rotor_speeds`` (then ``B`` is with respect to
/// the four speeds) or ``wrench`` (``B`` with respect to ``[T, tau_x,
/// tau_y, tau_z]``; ``rotor_momentum`` enters the gyroscopic term).
///
/// >>> import numpy as np, quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> A, B = quadctl.linearize(p, np.zeros(12), p.hover())
/// >>> round(float(A[3, 7]), 2)   # pitch tilts thrust into +x: g
/// 9.81
#[pyfunction]
#[pyo3(signature = (params, state, rotor_speeds = None, *, wrench = None, rotor_momentum = 0.0, disturbance = None))]
pub fn linearize<'py>(
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: Option<&Bound<'py, PyAny>>,
    wrench: Option<&Bound<'py, PyAny>>,
    rotor_momentum: f64,
    disturbance: Option<&Disturbance>,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    guarded(|| {
        let x = state_arg(state, "state")?;
        let input = match (rotor_speeds, wrench) {
            (Some(w), None) => Input::Rotors(vector::<4>(w, "rotor_speeds")?),
            (None, Some(w)) => Input::Wrench {
                wrench: qm::Wrench::from_vector(&vector::<4>(w, "wrench")?),
                rotor_momentum: finite(rotor_momentum, "rotor_momentum")?,
            },
            _ => return Err(value_error("give exactly one of rotor_speeds and wrench")),
        };
        let lin = qm::linearize(&params.inner, &x, &input, &dist_arg(disturbance))
            .map_err(errors::model)?;
        Ok((mat_out(py, &lin.a), mat_out(py, &lin.b)))
    })
}

/// Trim rotor speeds (4,) of ``params`` (same as ``params.hover()``).
#[pyfunction]
pub fn hover<'py>(py: Python<'py>, params: &Params) -> PyResult<Bound<'py, PyArray1<f64>>> {
    params.hover(py)
}

/// The hover linearization ``(A, B)`` with the wrench as input at the trim
/// (what the LQR controllers design on), and the trim speeds:
/// ``(A, B, trim)``.
#[pyfunction]
pub fn hover_linearization<'py>(
    py: Python<'py>,
    params: &Params,
) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr1<'py>)> {
    guarded(|| {
        let (lin, trim) =
            quad_control::lqr::hover_linearization(&params.inner).map_err(errors::control)?;
        Ok((mat_out(py, &lin.a), mat_out(py, &lin.b), vec_out(py, &trim)))
    })
}

/// Hover at rest at ``position`` with yaw ``psi``: the state (12,).
#[pyfunction]
#[pyo3(signature = (position = None, yaw = 0.0))]
pub fn state_at_rest<'py>(
    py: Python<'py>,
    position: Option<&Bound<'py, PyAny>>,
    yaw: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = vector_or::<3>(position, "position", Vector3::zeros())?;
    Ok(vec_out(py, &State::at_rest(p, yaw).to_vector()))
}

#[allow(dead_code)]
pub fn wrench4(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector4<f64>> {
    vector::<4>(obj, name)
}
