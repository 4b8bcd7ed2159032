//! The NMPC: a controller (subclass of `Controller`) that also exposes its
//! open-loop solver.
//!
//! The horizon is a const generic in Rust; [`build`] instantiates the
//! supported lengths ([`HORIZONS`]) behind the object-safe [`NmpcDyn`].

use crate::controller::{diagnostics_dict, Controller, Ctl};
use crate::convert::{
    array_any, guarded, horizon_array, mat_out, matrix, rows_out, value_error, vec_out, vector,
};
use crate::errors;
use crate::model::{dist_arg, state_arg, Disturbance, Params};
use crate::nmpc_dyn::{make_rti, nmpc_dyn_common, NmpcDyn, Report};
use crate::trajectory::{Reference, SharedTraj, Trajectory};
use nalgebra::{SMatrix, SVector, Vector4};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_control::nmpc::{
    AttitudeReference, Decision, HoldReference, Horizon, Method, Nmpc as RNmpc, NmpcConfig,
    RtiOptions, RtiReport, SolveReport, StepRule, Stop, Terminal, Tracking,
};
use quad_control::reference::Reference as RRef;
use quad_control::{ControlError, Controller as RController};
use quad_model::{Params as RParams, State};

/// Horizon lengths (prediction steps) the module is built for.
pub const HORIZONS: [usize; 12] = [1, 5, 10, 15, 20, 25, 30, 40, 50, 60, 80, 100];

/// Where the horizon's references come from.
#[derive(Clone)]
pub enum PyHorizon {
    Track(Tracking<SharedTraj>),
    Hold(HoldReference),
}

impl Horizon<f64> for PyHorizon {
    fn reference(
        &self,
        t: f64,
        k: usize,
        dt: f64,
        sample: &RRef<f64>,
    ) -> Result<RRef<f64>, ControlError> {
        match self {
            PyHorizon::Track(h) => h.reference(t, k, dt, sample),
            PyHorizon::Hold(h) => h.reference(t, k, dt, sample),
        }
    }
}

impl<const N: usize> NmpcDyn for RNmpc<f64, N, PyHorizon> {
    nmpc_dyn_common!(Gradient);
    fn rti_options(&self) -> Option<RtiOptions> {
        None
    }
    fn set_inputs(&mut self, u: &[Vector4<f64>]) -> Result<(), ControlError> {
        let arr: [Vector4<f64>; N] = horizon_array(u)?;
        self.solver_mut().set_inputs(&arr);
        Ok(())
    }
    fn scaling(&self) -> Option<Vec<Vector4<f64>>> {
        Some(self.solver().scaling().to_vec())
    }
}

fn make<const N: usize>(
    params: &RParams<f64>,
    cfg: &NmpcConfig<f64>,
    h: PyHorizon,
) -> Result<Box<dyn NmpcDyn>, ControlError> {
    Ok(Box::new(RNmpc::<f64, N, PyHorizon>::new(params, cfg, h)?))
}

macro_rules! build_table {
    ($($n:literal)*) => {
        /// The NMPC with horizon `n`, if `n` is one of [`HORIZONS`].
        pub fn build(
            n: usize,
            params: &RParams<f64>,
            cfg: &NmpcConfig<f64>,
            h: PyHorizon,
        ) -> Option<Result<Box<dyn NmpcDyn>, ControlError>> {
            match n {
                $($n => Some(make::<$n>(params, cfg, h)),)*
                _ => None,
            }
        }

        /// The RTI NMPC with horizon `n`, if `n` is one of [`HORIZONS`].
        pub fn build_rti(
            n: usize,
            params: &RParams<f64>,
            cfg: &NmpcConfig<f64>,
            opts: &RtiOptions,
            h: PyHorizon,
        ) -> Option<Result<Box<dyn NmpcDyn>, ControlError>> {
            match n {
                $($n => Some(make_rti::<$n>(params, cfg, opts, h)),)*
                _ => None,
            }
        }
    };
}

build_table!(1 5 10 15 20 25 30 40 50 60 80 100);

fn stop_str(s: Stop) -> &'static str {
    match s {
        Stop::Converged => "converged",
        Stop::Cap => "cap",
        Stop::LineSearch => "line_search",
    }
}

fn report_dict<'py>(py: Python<'py>, r: &Report) -> PyResult<Bound<'py, PyDict>> {
    match r {
        Report::Gradient(r) => gradient_report_dict(py, r),
        Report::Rti(r) => rti_report_dict(py, r),
    }
}

/// The RTI report: the keys shared with the gradient methods
/// (``iterations`` counts QP iterations, ``cap_hit`` means the QP was not
/// certified) and the RTI's own.
fn rti_report_dict<'py>(py: Python<'py>, r: &RtiReport<f64>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let g = r.diagnostics();
    d.set_item("cost_before", g.cost_before)?;
    d.set_item("cost_after", g.cost_after)?;
    d.set_item("iterations", g.iterations)?;
    d.set_item("cap_hit", g.cap_hit)?;
    d.set_item("stop", if g.cap_hit { "cap" } else { "converged" })?;
    d.set_item("violation", r.violation)?;
    d.set_item("sqp_iterations", r.sqp_iterations)?;
    d.set_item("qp_iterations", r.qp_iterations)?;
    d.set_item("factorizations", r.qp.factorizations)?;
    d.set_item("held", r.qp.held)?;
    d.set_item("defect", r.defect)?;
    d.set_item("step", r.step)?;
    Ok(d)
}

fn gradient_report_dict<'py>(
    py: Python<'py>,
    r: &SolveReport<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("cost_before", r.cost_before)?;
    d.set_item("cost_after", r.cost_after)?;
    d.set_item("iterations", r.iterations)?;
    d.set_item("cap_hit", r.cap_hit)?;
    d.set_item("stop", stop_str(r.stop))?;
    d.set_item("gradient_norm", r.gradient_norm)?;
    d.set_item("violation", r.violation)?;
    d.set_item("cost_evaluations", r.cost_evaluations)?;
    d.set_item("gradient_evaluations", r.gradient_evaluations)?;
    d.set_item("step", r.step)?;
    Ok(d)
}

/// Nonlinear MPC over an RK4 prediction of the full model, minimised by a
/// bounded number of projected-gradient steps (thesis 2.3; the default) or,
/// with ``method="rti"``, by a Gauss-Newton SQP in real-time-iteration
/// form (multiple shooting, exact RK4 Jacobians, a Riccati QP with the
/// input box inside it; bounded work per update).
///
/// Defaults are the workspace's standard problem (``dt = 0.05``, Q =
/// diag(10, 10, 30, 1, 1, 1, 1, 1, 1, 0.1, 0.1, 0.1), R = diag(0.1, 1, 1,
/// 1) on the wrench deviation from hover, box 0 <= T <= 2 m g, \|tau\| <=
/// 0.5, soft \|roll\|, \|pitch\| <= 0.5 with weight 1e3, CARE terminal
/// weight, at most 40 iterations per solve). ``horizon`` must be one of
/// 1, 5, 10, 15, 20, 25, 30, 40, 50, 60, 80, 100.
///
/// With a ``trajectory`` the horizon's references are sampled from it at
/// ``t + (k + 1) dt``; without one, the reference passed to :meth:`update`
/// is extrapolated with its velocity and acceleration.
///
/// Keyword options: ``dt``, ``Q`` (12, 12), ``R`` (4, 4), ``rate`` (4, 4)
/// weight on input changes, ``terminal`` (``"lqr"``, ``"stage"`` or a
/// (12, 12) matrix), ``angle_limit``, ``angle_weight``, ``decision``
/// (``"wrench"`` or ``"rotor_speeds"``; with rotor speeds the default R is
/// carried over to rotor speeds at hover), ``wrench_lo``/``wrench_hi`` (4,),
/// ``attitude`` (``"level"`` or ``"flat"``), ``max_iterations``,
/// ``max_backtracks``, ``tolerance``, ``method`` (``"two_metric"``, the
/// default: the gradient scaled by the inverse hover Hessian on the free
/// inputs; ``"spg"``: spectral projected gradient; ``"fista"``; ``"rti"``:
/// the real-time iteration, which takes ``sqp_iterations`` (SQP iterations
/// per update, default 1) and ``qp_iterations`` (cap on projected Newton
/// iterations, i.e. Riccati factorizations, per QP, default 8) and refuses
/// the gradient-only options ``max_iterations``, ``tolerance``,
/// ``step_rule``, ``memory``, ``step_min``, ``step_max``; its
/// :attr:`scaling` does not exist and its :attr:`report` counts QP
/// iterations, with ``sqp_iterations``, ``factorizations``, ``held``,
/// ``defect`` and ``step``; a QP that cannot be solved raises
/// :class:`QpError`),
/// ``step_rule`` (``"bb"`` or ``"armijo"``, for SPG), ``memory``
/// (non-monotone line-search memory; 1 is monotone), ``armijo``,
/// ``step_min``, ``step_max``, ``disturbance`` (assumed by the prediction
/// model).
///
/// >>> import numpy as np, quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> mpc = quadctl.Nmpc(p, horizon=20)
/// >>> sol = mpc.solve(np.zeros(12), quadctl.Reference([1.0, 1.0, 1.0]))
/// >>> sol["cost_after"] < sol["cost_before"], mpc.inputs.shape
/// (True, (20, 4))
/// >>> rti = quadctl.Nmpc(p, horizon=20, method="rti", qp_iterations=4)
/// >>> rep = rti.solve(np.zeros(12), quadctl.Reference([1.0, 1.0, 1.0]))
/// >>> rep["stop"], rti.config["qp_iterations"]
/// ('converged', 4)
#[pyclass(module = "quadctl", extends = Controller)]
pub struct Nmpc {
    n: usize,
}

fn nmpc_mut<'a>(slf: &'a mut PyRefMut<'_, Nmpc>) -> PyResult<&'a mut Box<dyn NmpcDyn>> {
    match &mut slf.as_super().ctl {
        Ctl::Nmpc(n) => Ok(n),
        _ => Err(value_error(
            "this NMPC's solver was moved into a Supervisor; use the supervisor",
        )),
    }
}

fn nmpc_ref<'a>(slf: &'a PyRef<'_, Nmpc>) -> PyResult<&'a dyn NmpcDyn> {
    match &slf.as_super().ctl {
        Ctl::Nmpc(n) => Ok(&**n),
        _ => Err(value_error(
            "this NMPC's solver was moved into a Supervisor; use the supervisor",
        )),
    }
}

fn inputs_arg(obj: &Bound<'_, PyAny>, n: usize, name: &str) -> PyResult<Vec<Vector4<f64>>> {
    let (shape, data) = array_any(obj, name)?;
    if shape != [n, 4] {
        return Err(value_error(format!(
            "{name} must have shape ({n}, 4) for the horizon of {n} steps, got {shape:?}"
        )));
    }
    Ok(data
        .chunks_exact(4)
        .map(Vector4::from_column_slice)
        .collect())
}

/// References for the horizon from a trajectory, one reference, a list of
/// references or an (N, 3) array of positions.
fn refs_arg(obj: &Bound<'_, PyAny>, n: usize, dt: f64, t0: f64) -> PyResult<Vec<RRef<f64>>> {
    if let Ok(tr) = obj.cast::<Trajectory>() {
        let tr = tr.get().inner.clone();
        return (0..n)
            .map(|k| {
                tr.sample(t0 + dt * (k + 1) as f64)
                    .map_err(errors::trajectory)
            })
            .collect();
    }
    if let Ok(r) = obj.cast::<Reference>() {
        return Ok(vec![r.get().inner; n]);
    }
    if let Ok(list) = obj.cast::<pyo3::types::PyList>() {
        if list.len() == n && list.iter().all(|x| x.cast::<Reference>().is_ok()) {
            return list
                .iter()
                .map(|x| {
                    x.cast::<Reference>()
                        .map(|r| r.get().inner)
                        .map_err(PyErr::from)
                })
                .collect();
        }
    }
    let (shape, data) = array_any(obj, "references")?;
    match shape.as_slice() {
        [3] => Ok(vec![RRef::hover_at(nalgebra::Vector3::from_column_slice(&data), 0.0); n]),
        [k, 3] if *k == n => Ok(data
            .chunks_exact(3)
            .map(|p| RRef::hover_at(nalgebra::Vector3::from_column_slice(p), 0.0))
            .collect()),
        _ => Err(value_error(format!(
            "references must be a Trajectory, a Reference, a list of {n} References, a position (3,) or positions ({n}, 3), got shape {shape:?}"
        ))),
    }
}

#[pymethods]
impl Nmpc {
    #[new]
    #[pyo3(signature = (
        params, horizon = 20, trajectory = None, *, dt = None, Q = None, R = None, rate = None,
        terminal = None, angle_limit = None, angle_weight = None, decision = "wrench",
        wrench_lo = None, wrench_hi = None, attitude = "level", max_iterations = None,
        max_backtracks = None, tolerance = None, method = None, step_rule = None, memory = None,
        armijo = None, step_min = None, step_max = None, disturbance = None,
        sqp_iterations = None, qp_iterations = None
    ))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        params: &Params,
        horizon: usize,
        trajectory: Option<&Trajectory>,
        dt: Option<f64>,
        Q: Option<&Bound<'_, PyAny>>,
        R: Option<&Bound<'_, PyAny>>,
        rate: Option<&Bound<'_, PyAny>>,
        terminal: Option<&Bound<'_, PyAny>>,
        angle_limit: Option<f64>,
        angle_weight: Option<f64>,
        decision: &str,
        wrench_lo: Option<&Bound<'_, PyAny>>,
        wrench_hi: Option<&Bound<'_, PyAny>>,
        attitude: &str,
        max_iterations: Option<u32>,
        max_backtracks: Option<u32>,
        tolerance: Option<f64>,
        method: Option<&str>,
        step_rule: Option<&str>,
        memory: Option<u32>,
        armijo: Option<f64>,
        step_min: Option<f64>,
        step_max: Option<f64>,
        disturbance: Option<&Disturbance>,
        sqp_iterations: Option<u32>,
        qp_iterations: Option<u32>,
    ) -> PyResult<PyClassInitializer<Self>> {
        guarded(|| {
            let p = &params.inner;
            let mut cfg = NmpcConfig::standard(p);
            match decision {
                "wrench" => {
                    if let Decision::Wrench { lo, hi } = &mut cfg.decision {
                        if let Some(v) = wrench_lo {
                            *lo = vector::<4>(v, "wrench_lo")?;
                        }
                        if let Some(v) = wrench_hi {
                            *hi = vector::<4>(v, "wrench_hi")?;
                        }
                    }
                }
                "rotor_speeds" => {
                    if wrench_lo.is_some() || wrench_hi.is_some() {
                        return Err(value_error(
                            "wrench_lo/wrench_hi apply to decision=\"wrench\" only (rotor speeds are boxed by the rotor limits)",
                        ));
                    }
                    cfg = cfg.to_rotor_speeds(p).map_err(errors::control)?;
                }
                _ => {
                    return Err(value_error(format!(
                        "decision must be \"wrench\" or \"rotor_speeds\", got {decision:?}"
                    )))
                }
            }
            if let Some(v) = dt {
                cfg.dt = v;
            }
            if let Some(v) = Q {
                cfg.q = matrix::<12, 12>(v, "Q")?;
            }
            if let Some(v) = R {
                cfg.r = matrix::<4, 4>(v, "R")?;
            }
            if let Some(v) = rate {
                cfg.rate = matrix::<4, 4>(v, "rate")?;
            }
            if let Some(t) = terminal {
                cfg.terminal = if let Ok(s) = t.extract::<String>() {
                    match s.as_str() {
                        "lqr" => Terminal::Lqr,
                        "stage" => Terminal::Stage,
                        _ => {
                            return Err(value_error(format!(
                            "terminal must be \"lqr\", \"stage\" or a (12, 12) matrix, got {s:?}"
                        )))
                        }
                    }
                } else {
                    Terminal::Matrix(matrix::<12, 12>(t, "terminal")?)
                };
            }
            if let Some(v) = angle_limit {
                cfg.angle_limit = v;
            }
            if let Some(v) = angle_weight {
                cfg.angle_weight = v;
            }
            cfg.attitude = match attitude {
                "level" => AttitudeReference::Level,
                "flat" => AttitudeReference::Flat,
                _ => {
                    return Err(value_error(format!(
                        "attitude must be \"level\" or \"flat\", got {attitude:?}"
                    )))
                }
            };
            if let Some(v) = max_iterations {
                cfg.max_iterations = v;
            }
            if let Some(v) = max_backtracks {
                cfg.max_backtracks = v;
            }
            if let Some(v) = tolerance {
                cfg.tolerance = v;
            }
            let rti = method == Some("rti");
            if rti {
                let gradient_only = [
                    ("max_iterations", max_iterations.is_some()),
                    ("tolerance", tolerance.is_some()),
                    ("step_rule", step_rule.is_some()),
                    ("memory", memory.is_some()),
                    ("step_min", step_min.is_some()),
                    ("step_max", step_max.is_some()),
                ];
                if let Some((name, _)) = gradient_only.iter().find(|(_, given)| *given) {
                    return Err(value_error(format!(
                        "{name} applies to the gradient methods; method=\"rti\" takes sqp_iterations and qp_iterations"
                    )));
                }
            } else if sqp_iterations.is_some() || qp_iterations.is_some() {
                return Err(value_error(
                    "sqp_iterations and qp_iterations apply to method=\"rti\" only",
                ));
            }
            if let Some(m) = method.filter(|_| !rti) {
                cfg.method = match m {
                    "two_metric" => Method::TwoMetric,
                    "spg" => Method::Spg,
                    "fista" => Method::Fista,
                    _ => {
                        return Err(value_error(format!(
                        "method must be \"two_metric\", \"spg\", \"fista\" or \"rti\", got {m:?}"
                    )))
                    }
                };
            }
            if let Some(v) = memory {
                cfg.memory = v;
            }
            if let Some(s) = step_rule {
                cfg.step_rule = match s {
                    "bb" | "barzilai_borwein" => StepRule::BarzilaiBorwein,
                    "armijo" => StepRule::Armijo,
                    _ => {
                        return Err(value_error(format!(
                            "step_rule must be \"bb\" or \"armijo\", got {s:?}"
                        )))
                    }
                };
            }
            if let Some(v) = armijo {
                cfg.armijo = v;
            }
            if let Some(v) = step_min {
                cfg.step_min = v;
            }
            if let Some(v) = step_max {
                cfg.step_max = v;
            }
            if let Some(d) = disturbance {
                cfg.disturbance = dist_arg(Some(d));
            }
            let h = match trajectory {
                Some(t) => PyHorizon::Track(Tracking(SharedTraj(t.inner.clone()))),
                None => PyHorizon::Hold(HoldReference),
            };
            let built = if rti {
                let mut opts = RtiOptions::default();
                if let Some(v) = sqp_iterations {
                    opts.sqp_iterations = v;
                }
                if let Some(v) = qp_iterations {
                    opts.qp_iterations = v;
                }
                build_rti(horizon, p, &cfg, &opts, h)
            } else {
                build(horizon, p, &cfg, h)
            };
            let ctl = match built {
                Some(r) => r.map_err(errors::control)?,
                None => {
                    return Err(value_error(format!(
                        "horizon must be one of {HORIZONS:?}, got {horizon}"
                    )))
                }
            };
            Ok(PyClassInitializer::from(Controller {
                ctl: Ctl::Nmpc(ctl),
            })
            .add_subclass(Nmpc { n: horizon }))
        })
    }

    /// Number of prediction steps N.
    #[getter]
    fn horizon(&self) -> usize {
        self.n
    }

    /// Prediction step, s.
    #[getter]
    fn dt(slf: PyRef<'_, Self>) -> PyResult<f64> {
        Ok(nmpc_ref(&slf)?.config().dt)
    }

    /// Stage weights and settings in use: a dict with ``Q``, ``R``,
    /// ``rate``, ``terminal_weight``, ``dt``, ``angle_limit``,
    /// ``angle_weight``, ``decision``, ``lo``, ``hi``, ``max_iterations``,
    /// ``tolerance``.
    #[getter]
    fn config<'py>(slf: PyRef<'py, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = nmpc_ref(&slf)?;
        let c = n.config();
        let d = PyDict::new(py);
        d.set_item("dt", c.dt)?;
        d.set_item("Q", mat_out(py, &c.q))?;
        d.set_item("R", mat_out(py, &c.r))?;
        d.set_item("rate", mat_out(py, &c.rate))?;
        d.set_item("terminal_weight", mat_out(py, &n.terminal_weight()))?;
        d.set_item("angle_limit", c.angle_limit)?;
        d.set_item("angle_weight", c.angle_weight)?;
        d.set_item(
            "decision",
            match c.decision {
                Decision::RotorSpeeds => "rotor_speeds",
                Decision::Wrench { .. } => "wrench",
            },
        )?;
        let (lo, hi) = n.bounds();
        d.set_item("lo", vec_out(py, &lo))?;
        d.set_item("hi", vec_out(py, &hi))?;
        d.set_item("hover_input", vec_out(py, &n.hover_input()))?;
        d.set_item("max_iterations", c.max_iterations)?;
        d.set_item("max_backtracks", c.max_backtracks)?;
        d.set_item("tolerance", c.tolerance)?;
        let rti = n.rti_options();
        d.set_item(
            "method",
            match (rti, c.method) {
                (Some(_), _) => "rti",
                (None, Method::TwoMetric) => "two_metric",
                (None, Method::Spg) => "spg",
                (None, Method::Fista) => "fista",
            },
        )?;
        if let Some(o) = rti {
            d.set_item("sqp_iterations", o.sqp_iterations)?;
            d.set_item("qp_iterations", o.qp_iterations)?;
        }
        d.set_item("memory", c.memory)?;
        d.set_item(
            "attitude",
            match c.attitude {
                AttitudeReference::Level => "level",
                AttitudeReference::Flat => "flat",
            },
        )?;
        Ok(d)
    }

    /// Sets the open-loop problem: initial ``state`` (12,) and the
    /// ``references`` of the predicted states x_1..x_N (a
    /// :class:`Trajectory` sampled at ``t0 + (k + 1) dt``, one
    /// :class:`Reference` for all, a list of N, a position (3,) or
    /// positions (N, 3)).
    #[pyo3(signature = (state, references, t0 = 0.0))]
    fn set_problem(
        mut slf: PyRefMut<'_, Self>,
        state: &Bound<'_, PyAny>,
        references: &Bound<'_, PyAny>,
        t0: f64,
    ) -> PyResult<()> {
        guarded(|| {
            let n = slf.n;
            let x = state_arg(state, "state")?;
            let m = nmpc_mut(&mut slf)?;
            let refs = refs_arg(references, n, m.config().dt, t0)?;
            m.set_problem(&x, &refs).map_err(errors::control)
        })
    }

    /// Sets the problem (as :meth:`set_problem`) and solves it from the
    /// current warm start (``warm_start=False`` starts from hover) within
    /// the iteration cap. Returns the report as a dict (``cost_before``,
    /// ``cost_after``, ``iterations``, ``stop``, ``gradient_norm``,
    /// ``violation``, ...); the solution is in :attr:`inputs` and
    /// :attr:`predicted`.
    #[pyo3(signature = (state, references, t0 = 0.0, *, warm_start = true))]
    fn solve<'py>(
        mut slf: PyRefMut<'py, Self>,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        references: &Bound<'py, PyAny>,
        t0: f64,
        warm_start: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            let n = slf.n;
            let x = state_arg(state, "state")?;
            let m = nmpc_mut(&mut slf)?;
            let refs = refs_arg(references, n, m.config().dt, t0)?;
            if !warm_start {
                m.reset_solver();
            }
            m.set_problem(&x, &refs).map_err(errors::control)?;
            let rep = py.detach(|| m.solve_current()).map_err(errors::control)?;
            report_dict(py, &rep)
        })
    }

    /// The cost of the problem last set at the inputs (N, 4), used as
    /// given (not projected on the box).
    fn cost(mut slf: PyRefMut<'_, Self>, inputs: &Bound<'_, PyAny>) -> PyResult<f64> {
        guarded(|| {
            let n = slf.n;
            let u = inputs_arg(inputs, n, "inputs")?;
            let m = nmpc_mut(&mut slf)?;
            Ok(m.cost(&u, false).map_err(errors::control)?.0)
        })
    }

    /// ``(cost, gradient)`` of the problem last set at the inputs (N, 4);
    /// the gradient (N, 4) is exact (adjoint through RK4).
    fn cost_and_gradient<'py>(
        mut slf: PyRefMut<'py, Self>,
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
    ) -> PyResult<(f64, Bound<'py, PyArray2<f64>>)> {
        guarded(|| {
            let n = slf.n;
            let u = inputs_arg(inputs, n, "inputs")?;
            let m = nmpc_mut(&mut slf)?;
            let (j, g) = m.cost(&u, true).map_err(errors::control)?;
            let data: Vec<f64> = g.iter().flat_map(|v| v.iter().copied()).collect();
            Ok((j, rows_out(py, n, 4, &data)))
        })
    }

    /// The decision sequence (N, 4): after a solve its result, between
    /// solves the warm start of the next.
    #[getter]
    fn inputs<'py>(slf: PyRef<'py, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = slf.n;
        let m = nmpc_ref(&slf)?;
        let data: Vec<f64> = m.inputs().iter().flat_map(|v| v.iter().copied()).collect();
        Ok(rows_out(py, n, 4, &data))
    }

    /// Replaces the warm start (N, 4) (projected on the box).
    fn set_inputs(mut slf: PyRefMut<'_, Self>, inputs: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = slf.n;
        let u = inputs_arg(inputs, n, "inputs")?;
        nmpc_mut(&mut slf)?.set_inputs(&u).map_err(errors::control)
    }

    /// The predicted states x_0..x_N (N + 1, 12) under :attr:`inputs` after
    /// the last solve.
    #[getter]
    fn predicted<'py>(
        slf: PyRef<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = slf.n;
        let m = nmpc_ref(&slf)?;
        let data: Vec<f64> = m
            .predicted()
            .iter()
            .flat_map(|v| v.iter().copied())
            .collect();
        Ok(rows_out(py, n + 1, 12, &data))
    }

    /// The report of the last solve (dict, see :meth:`solve`).
    #[getter]
    fn report<'py>(slf: PyRef<'py, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        report_dict(py, &nmpc_ref(&slf)?.report())
    }

    /// The terminal weight P_f (12, 12) in use.
    #[getter]
    fn terminal_weight<'py>(
        slf: PyRef<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(mat_out(py, &nmpc_ref(&slf)?.terminal_weight()))
    }

    /// The box of each decision vector, ``(lo, hi)``.
    #[getter]
    fn bounds<'py>(
        slf: PyRef<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<(crate::model::Arr1<'py>, crate::model::Arr1<'py>)> {
        let (lo, hi) = nmpc_ref(&slf)?.bounds();
        Ok((vec_out(py, &lo), vec_out(py, &hi)))
    }

    /// The decision at hover (hover wrench or trim speeds), clamped to the box.
    #[getter]
    fn hover_input<'py>(
        slf: PyRef<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(vec_out(py, &nmpc_ref(&slf)?.hover_input()))
    }

    /// The diagonal preconditioner D (N, 4) (``u = D z``).
    #[getter]
    fn scaling<'py>(slf: PyRef<'py, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = slf.n;
        let Some(scaling) = nmpc_ref(&slf)?.scaling() else {
            return Err(value_error(
                "scaling is the gradient methods' preconditioner; method=\"rti\" has none",
            ));
        };
        let data: Vec<f64> = scaling.iter().flat_map(|v| v.iter().copied()).collect();
        Ok(rows_out(py, n, 4, &data))
    }

    /// Diagnostics of the last solve (same as :attr:`Controller.diagnostics`).
    #[getter]
    fn last_diagnostics<'py>(
        slf: PyRef<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = nmpc_ref(&slf)?.controller_ref().diagnostics();
        diagnostics_dict(py, &d)
    }
}
