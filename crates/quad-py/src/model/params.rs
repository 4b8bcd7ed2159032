//! `Params`: validated airframe parameters, presets and hover trim.

use super::rotor::{spin_str, Aero, Rotor};
use crate::convert::{guarded, mat_out, type_error, value_error, vec_out, vector, vector_or};
use crate::errors;
use nalgebra::{Matrix3, Vector3};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_model as qm;
use quad_model::{Params as RParams, RotorSpec};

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
    pub(super) fn hover<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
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

    /// Pickles as its airframe's numbers (:func:`_params_restore` validates
    /// them again, which derives the same mixer bit for bit).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (AirframeTuple,))> {
        let restore = py.import("quadctl._quadctl")?.getattr("_params_restore")?;
        Ok((restore, (airframe_tuple(self.inner.airframe()),)))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Params>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }
}

/// A rotor as pickled: position, spin (+1 ccw, -1 cw), k_thrust, k_torque,
/// speed_min, speed_max, inertia, time_constant.
type RotorTuple = ([f64; 3], i8, f64, f64, f64, f64, f64, Option<f64>);
/// Drag as pickled: c_a, c_b, c_dx, c_dy, rho, c_drag, area, quadratic.
type AeroTuple = (f64, f64, f64, f64, f64, f64, f64, [f64; 3]);
/// An airframe as pickled: mass, inertia (row-major), com, gravity,
/// rotors, aero.
type AirframeTuple = (f64, [f64; 9], [f64; 3], f64, [RotorTuple; 4], AeroTuple);

fn airframe_tuple(f: &qm::Airframe<f64>) -> AirframeTuple {
    let v3 = |v: &Vector3<f64>| [v.x, v.y, v.z];
    let i = f.inertia.transpose();
    let mut inertia = [0.0; 9];
    inertia.copy_from_slice(i.as_slice());
    let r = |r: &qm::Rotor<f64>| -> RotorTuple {
        (
            v3(&r.position),
            r.spin.sign::<f64>() as i8,
            r.k_thrust,
            r.k_torque,
            r.speed_min,
            r.speed_max,
            r.inertia,
            r.time_constant,
        )
    };
    let a = &f.aero;
    (
        f.mass,
        inertia,
        v3(&f.com),
        f.gravity,
        [
            r(&f.rotors[0]),
            r(&f.rotors[1]),
            r(&f.rotors[2]),
            r(&f.rotors[3]),
        ],
        (
            a.c_a,
            a.c_b,
            a.c_dx,
            a.c_dy,
            a.rho,
            a.c_drag,
            a.area,
            v3(&a.quadratic),
        ),
    )
}

/// Rebuilds a pickled :class:`Params` from its airframe's numbers (what
/// ``Params.__reduce__`` names), validating them as the constructor does.
#[pyfunction]
pub fn _params_restore(frame: AirframeTuple) -> PyResult<Params> {
    let (mass, inertia, com, gravity, rotors, aero) = frame;
    let rotor = |r: &RotorTuple| qm::Rotor {
        position: Vector3::from(r.0),
        spin: if r.1 < 0 { qm::Spin::Cw } else { qm::Spin::Ccw },
        k_thrust: r.2,
        k_torque: r.3,
        speed_min: r.4,
        speed_max: r.5,
        inertia: r.6,
        time_constant: r.7,
    };
    Params::build(qm::Airframe {
        mass,
        inertia: Matrix3::from_row_slice(&inertia),
        com: Vector3::from(com),
        gravity,
        rotors: [
            rotor(&rotors[0]),
            rotor(&rotors[1]),
            rotor(&rotors[2]),
            rotor(&rotors[3]),
        ],
        aero: qm::Aero {
            c_a: aero.0,
            c_b: aero.1,
            c_dx: aero.2,
            c_dy: aero.3,
            rho: aero.4,
            c_drag: aero.5,
            area: aero.6,
            quadratic: Vector3::from(aero.7),
        },
    })
}
