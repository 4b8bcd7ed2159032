//! The time-varying LQR (Beniak and Gudzenko 3.2), synthesised by iLQR.

use crate::controller::{plain_controller, Controller};
use crate::convert::{array_any, guarded, rows_out, value_error};
use crate::errors;
use crate::model::{state_arg, Params};
use crate::trajectory::Trajectory;
use nalgebra::{SMatrix, SVector, Vector4};
use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_control::metrics::MetricWeights;
use quad_control::tvlqr::{StopReason, SynthesisReport, TvLqr as RTvLqr, TvLqrConfig};
use quad_model::State;

fn stop_str(s: StopReason) -> &'static str {
    match s {
        StopReason::Converged => "converged",
        StopReason::NoPredictedDecrease => "no_predicted_decrease",
        StopReason::LineSearchFailed => "line_search_failed",
        StopReason::IterationCap => "iteration_cap",
    }
}

/// A weight given as its diagonal (n,) or in full (n, n).
fn weight<const N: usize>(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<SMatrix<f64, N, N>> {
    let (shape, data) = array_any(obj, name)?;
    match shape.as_slice() {
        [n] if *n == N => Ok(SMatrix::from_diagonal(&SVector::from_column_slice(&data))),
        [r, c] if *r == N && *c == N => Ok(SMatrix::from_row_slice(&data)),
        _ => Err(value_error(format!(
            "{name} must have shape ({N},) (a diagonal) or ({N}, {N}), got {shape:?}"
        ))),
    }
}

/// Time-varying LQR along a trajectory (Beniak and Gudzenko 2016, 3.2):
/// a gain schedule and nominal trajectory on the control grid, synthesised
/// at construction by iterative LQR from the inverse-dynamics closed loop
/// over ``[0, horizon]`` starting at ``initial``.
///
/// ``Q`` (12,) or (12, 12) and ``P`` (4,) or (4, 4) are the weights of the
/// functional eq. 18 (default Q = diag(100, 100, 100, 10, 10, 10, 0, 0, 10,
/// 0, 0, 0), P = I on the wrench beyond hover); ``control_period`` (s, the
/// rate the controller must then run at; default 0.005), ``plant_substeps``
/// (5), ``max_iterations`` (50), ``max_backtracks`` (6),
/// ``regularization`` (1), ``max_regularization_increases`` (8),
/// ``speed_margin`` (0.05), ``tolerance`` (1e-4). :attr:`report` tells how
/// the synthesis went. The controller refuses to command outside
/// ``[0, horizon]``.
///
/// >>> import quadctl
/// >>> p = quadctl.Params.beniak2016_hoverable()
/// >>> target = quadctl.Trajectory.setpoint([0.0, 0.0, 0.2])
/// >>> c = quadctl.TvLqr(p, target, horizon=1.0, max_iterations=5)
/// >>> phi = c.report["functional"]
/// >>> phi[-1] < phi[0]          # better than inverse dynamics
/// True
#[pyclass(module = "quadctl", extends = Controller)]
pub struct TvLqr {
    period: f64,
    gains: Vec<f64>,
    states: Vec<f64>,
    wrenches: Vec<f64>,
    n: usize,
    report: SynthesisReport,
}

#[pymethods]
impl TvLqr {
    #[new]
    #[pyo3(signature = (
        params, trajectory, initial = None, horizon = 5.0, *, Q = None, P = None,
        control_period = None, plant_substeps = None, max_iterations = None,
        max_backtracks = None, regularization = None, max_regularization_increases = None,
        speed_margin = None, tolerance = None
    ))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        params: &Params,
        trajectory: &Trajectory,
        initial: Option<&Bound<'_, PyAny>>,
        horizon: f64,
        Q: Option<&Bound<'_, PyAny>>,
        P: Option<&Bound<'_, PyAny>>,
        control_period: Option<f64>,
        plant_substeps: Option<usize>,
        max_iterations: Option<usize>,
        max_backtracks: Option<usize>,
        regularization: Option<f64>,
        max_regularization_increases: Option<usize>,
        speed_margin: Option<f64>,
        tolerance: Option<f64>,
    ) -> PyResult<PyClassInitializer<Self>> {
        guarded(|| {
            let p = params.inner;
            let mut cfg = TvLqrConfig::new(&p).map_err(errors::control)?;
            if Q.is_some() || P.is_some() {
                let q = match Q {
                    Some(q) => weight::<12>(q, "Q")?,
                    None => *cfg.weights.q(),
                };
                let pw = match P {
                    Some(w) => weight::<4>(w, "P")?,
                    None => *cfg.weights.p(),
                };
                cfg.weights = MetricWeights::new(q, pw, *cfg.weights.control_offset())
                    .map_err(errors::metrics)?;
            }
            if let Some(v) = control_period {
                cfg.control_period = v;
            }
            if let Some(v) = plant_substeps {
                cfg.plant_substeps = v;
            }
            if let Some(v) = max_iterations {
                cfg.max_iterations = v;
            }
            if let Some(v) = max_backtracks {
                cfg.max_backtracks = v;
            }
            if let Some(v) = regularization {
                cfg.regularization = v;
            }
            if let Some(v) = max_regularization_increases {
                cfg.max_regularization_increases = v;
            }
            if let Some(v) = speed_margin {
                cfg.speed_margin = v;
            }
            if let Some(v) = tolerance {
                cfg.tolerance = v;
            }
            let x0 = match initial {
                Some(x) if !x.is_none() => state_arg(x, "initial")?,
                _ => State::default(),
            };
            let tr = trajectory.inner.clone();
            let (c, report) = py
                .detach(|| RTvLqr::synthesize(&p, &*tr, &x0, horizon, &cfg))
                .map_err(errors::control)?;
            let n = c.len();
            let mut gains = Vec::with_capacity(n * 48);
            let mut states = Vec::with_capacity(n * 12);
            let mut wrenches = Vec::with_capacity(n * 4);
            for k in 0..n {
                if let Some(g) = c.gain(k) {
                    for i in 0..4 {
                        for j in 0..12 {
                            gains.push(g[(i, j)]);
                        }
                    }
                }
                if let Some((x, u)) = c.nominal(k) {
                    states.extend_from_slice(x.to_vector().as_slice());
                    let u: Vector4<f64> = u.to_vector();
                    wrenches.extend_from_slice(u.as_slice());
                }
            }
            let me = TvLqr {
                period: c.control_period(),
                gains,
                states,
                wrenches,
                n,
                report,
            };
            Ok(PyClassInitializer::from(plain_controller(c)).add_subclass(me))
        })
    }

    /// Control period of the schedule, s (run the controller at this rate).
    #[getter]
    fn control_period(&self) -> f64 {
        self.period
    }

    /// End of the plan, s.
    #[getter]
    fn horizon(&self) -> f64 {
        self.n as f64 * self.period
    }

    /// The gains K_k on the grid (N, 4, 12).
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flat = rows_out(py, self.n, 48, &self.gains);
        flat.call_method1("reshape", ((self.n, 4, 12),))
    }

    /// Nominal states on the grid (N, 12).
    #[getter]
    fn nominal_states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_out(py, self.n, 12, &self.states)
    }

    /// Nominal commanded wrenches on the grid (N, 4).
    #[getter]
    fn nominal_wrenches<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_out(py, self.n, 4, &self.wrenches)
    }

    /// How the synthesis went: ``functional`` (eq. 18 per accepted
    /// iteration, the first guess first; non-increasing), ``accepted``,
    /// ``backward_passes``, ``rollouts``, ``stop``, ``elapsed`` (s),
    /// ``first_guess_rmse`` and ``rmse`` (per-axis position RMSE on the
    /// model, m).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.report;
        let d = PyDict::new(py);
        d.set_item("functional", r.functional())?;
        d.set_item("accepted", r.accepted())?;
        d.set_item("backward_passes", r.backward_passes())?;
        d.set_item("rollouts", r.rollouts())?;
        d.set_item("stop", stop_str(r.stop()))?;
        d.set_item("elapsed", r.elapsed().as_secs_f64())?;
        d.set_item("first_guess_rmse", r.first_guess().rmse.as_slice().to_vec())?;
        d.set_item("rmse", r.last().rmse.as_slice().to_vec())?;
        Ok(d)
    }
}
