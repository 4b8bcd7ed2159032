//! The plant: `Disturbance`, dynamics, RK4, plant step, linearization and
//! hover trim as functions on (batched) numpy arrays.

use super::params::Params;
use crate::convert::{
    finite, guarded, mat_out, rows_out, value_error, vec_out, vector, vector_or, vector_or_batch,
};
use crate::errors;
use nalgebra::{SVector, Vector3, Vector4};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use quad_model as qm;
use quad_model::{Disturbance as RDist, Input, State};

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
pub(super) type BatchPair<const A: usize, const B: usize> =
    (Vec<SVector<f64, A>>, Vec<SVector<f64, B>>, Option<usize>);

pub fn state_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<State<f64>> {
    Ok(State::from_vector(&vector::<12>(obj, name)?))
}

/// Two arguments, each a vector or a batch of them; two batches must have
/// the same length.
pub(super) fn batch_pair<const A: usize, const B: usize>(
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

/// `f` on each pair of rows of a [`batch_pair`]; a single vector on either
/// side goes with every row of the other.
pub(super) fn each_pair<const A: usize, const B: usize, R>(
    (xs, us, k): &BatchPair<A, B>,
    mut f: impl FnMut(&SVector<f64, A>, &SVector<f64, B>) -> PyResult<R>,
) -> PyResult<Vec<R>> {
    let row = |n: usize, i: usize| if n == 1 { 0 } else { i };
    (0..k.unwrap_or(1))
        .map(|i| f(&xs[row(xs.len(), i)], &us[row(us.len(), i)]))
        .collect()
}

/// One output row as a vector, a batch of them as a `(k, N)` array.
pub(super) fn out_batch<'py, const N: usize>(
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
            rows_out(py, k, N, &data).into_any()
        }
    }
}

type Model<T> = Result<T, qm::ModelError>;
type P64 = qm::Params<f64>;
type W4 = Vector4<f64>;
type D64 = RDist<f64>;
type Stepped<S> = Model<(S, W4)>;

/// The plant in one chart as the bindings see it: reading and writing its
/// state of `N` numbers, and quad-model's dynamics, RK4 step and plant step
/// on it (argument lists as in quad-model). The Euler chart is [`EULER`],
/// the SO(3) one `rigid::RIGID`; the binding bodies below serve both.
pub(super) struct Chart<S, const N: usize> {
    pub read: fn(&SVector<f64, N>) -> PyResult<S>,
    pub write: fn(&S) -> SVector<f64, N>,
    pub dynamics: fn(&P64, &S, &W4, &D64) -> Model<SVector<f64, N>>,
    pub rk4_step: fn(&P64, &S, &W4, &D64, f64) -> Model<S>,
    pub plant_step: fn(&P64, &S, &W4, &W4, &D64, f64) -> Stepped<S>,
}

/// The Euler chart, `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`.
pub(super) const EULER: Chart<State<f64>, 12> = Chart {
    read: |x| Ok(State::from_vector(x)),
    write: State::to_vector,
    dynamics: qm::dynamics,
    rk4_step: qm::rk4_step,
    plant_step: qm::plant_step,
};

/// The body of [`dynamics`] in `chart`.
pub(super) fn dynamics_in<'py, S, const N: usize>(
    chart: &Chart<S, N>,
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    disturbance: Option<&Disturbance>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        let batch = batch_pair::<N, 4>(state, "state", rotor_speeds, "rotor_speeds")?;
        let d = dist_arg(disturbance);
        let out = each_pair(&batch, |x, u| {
            (chart.dynamics)(&params.inner, &(chart.read)(x)?, u, &d).map_err(errors::model)
        })?;
        Ok(out_batch(py, out, batch.2))
    })
}

/// The body of [`rk4_step`] in `chart`.
pub(super) fn rk4_step_in<'py, S, const N: usize>(
    chart: &Chart<S, N>,
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    dt: f64,
    disturbance: Option<&Disturbance>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        let batch = batch_pair::<N, 4>(state, "state", rotor_speeds, "rotor_speeds")?;
        let d = dist_arg(disturbance);
        let out = each_pair(&batch, |x, u| {
            (chart.rk4_step)(&params.inner, &(chart.read)(x)?, u, &d, dt)
                .map(|x| (chart.write)(&x))
                .map_err(errors::model)
        })?;
        Ok(out_batch(py, out, batch.2))
    })
}

/// The body of [`plant_step`] in `chart`.
pub(super) fn plant_step_in<'py, S, const N: usize>(
    chart: &Chart<S, N>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    command: &Bound<'py, PyAny>,
    dt: f64,
    disturbance: Option<&Disturbance>,
) -> PyResult<(Arr1<'py>, Arr1<'py>)> {
    guarded(|| {
        let py = state.py();
        let x = (chart.read)(&vector::<N>(state, "state")?)?;
        let w = vector::<4>(rotor_speeds, "rotor_speeds")?;
        let c = vector::<4>(command, "command")?;
        let d = dist_arg(disturbance);
        let (nx, nw) =
            (chart.plant_step)(&params.inner, &x, &w, &c, &d, dt).map_err(errors::model)?;
        Ok((vec_out(py, &(chart.write)(&nx)), vec_out(py, &nw)))
    })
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
    dynamics_in(&EULER, py, params, state, rotor_speeds, disturbance)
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
    rk4_step_in(&EULER, py, params, state, rotor_speeds, dt, disturbance)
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
        Ok(rows_out(py, n + 1, 12, &data.map_err(errors::model)?))
    })
}

/// One step of the physical plant: the command is clamped to the rotor
/// limits, each rotor follows its motor lag, the body is integrated by RK4.
/// Returns ``(state, rotor_speeds)`` at the end of the step.
#[pyfunction]
#[pyo3(signature = (params, state, rotor_speeds, command, dt, disturbance = None))]
pub fn plant_step<'py>(
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    command: &Bound<'py, PyAny>,
    dt: f64,
    disturbance: Option<&Disturbance>,
) -> PyResult<(Arr1<'py>, Arr1<'py>)> {
    plant_step_in(
        &EULER,
        params,
        state,
        rotor_speeds,
        command,
        dt,
        disturbance,
    )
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
