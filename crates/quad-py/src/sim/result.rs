//! The `SimResult` class: a run's series, metrics and end.

use crate::convert::{rows_out, vec1_out};
use nalgebra::Vector4;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_model::{State, Wrench};
use quad_sim::{End, Run};

/// A closed-loop run: time series as numpy arrays, metrics and how it
/// ended.
///
/// Arrays (n = recorded samples): ``t`` (n,), ``state`` and ``measured``
/// (n, 12), ``reference`` (n, 12) (:meth:`Reference.state_vector` form),
/// ``reference_position`` (n, 3), ``demanded``, ``achieved``, ``applied``
/// (n, 4) wrenches, ``rotor_command``, ``rotor_speeds`` (n, 4),
/// ``saturated`` (n,) bool, ``iterations`` (n,), ``solve_time`` (n,) s,
/// ``wind`` (n, 3). ``metrics`` is a dict of Beniak's Table 4 criteria
/// (and saturation share, solve times), or None if nothing was flown.
#[pyclass(module = "quadctl", frozen)]
pub struct SimResult {
    pub(super) run: Run,
    pub(super) mcap: Option<String>,
}

impl SimResult {
    /// A result of a run flown without a log.
    pub fn from_run(run: Run) -> Self {
        Self { run, mcap: None }
    }

    fn rows<const N: usize>(
        &self,
        py: Python<'_>,
        f: impl Fn(&quad_sim::Sample) -> [f64; N],
    ) -> Py<PyArray2<f64>> {
        let s = &self.run.series.samples;
        let mut data = Vec::with_capacity(s.len() * N);
        for x in s {
            data.extend_from_slice(&f(x));
        }
        rows_out(py, s.len(), N, &data).unbind()
    }
    fn col(&self, py: Python<'_>, f: impl Fn(&quad_sim::Sample) -> f64) -> Py<PyArray1<f64>> {
        vec1_out(py, self.run.series.samples.iter().map(f).collect()).unbind()
    }
}

fn arr12(v: &State<f64>) -> [f64; 12] {
    let x = v.to_vector();
    std::array::from_fn(|i| x[i])
}
fn arr4w(w: &Wrench<f64>) -> [f64; 4] {
    let x = w.to_vector();
    [x[0], x[1], x[2], x[3]]
}
fn arr4(v: &Vector4<f64>) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}

#[pymethods]
impl SimResult {
    /// Sample times (n,), s.
    #[getter]
    fn t(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.col(py, |s| s.t)
    }
    /// True plant state (n, 12).
    #[getter]
    fn state(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows(py, |s| arr12(&s.state))
    }
    /// State the controller saw (n, 12).
    #[getter]
    fn measured(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows(py, |s| arr12(&s.measured))
    }
    /// Reference as a 12-state (n, 12).
    #[getter]
    fn reference(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows::<12>(py, |s| {
            let x = s.reference.state_vector();
            std::array::from_fn(|i| x[i])
        })
    }
    /// Reference position (n, 3).
    #[getter]
    fn reference_position(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows(py, |s| {
            let p = s.reference.position;
            [p.x, p.y, p.z]
        })
    }
    /// Demanded wrench (n, 4).
    #[getter]
    fn demanded(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows(py, |s| arr4w(&s.demanded))
    }
    /// Wrench the allocated speeds give on the believed airframe (n, 4).
    #[getter]
    fn achieved(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows(py, |s| arr4w(&s.achieved))
    }
    /// Wrench the plant's rotors produce (n, 4).
    #[getter]
    fn applied(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows(py, |s| arr4w(&s.applied))
    }
    /// Commanded rotor speeds (n, 4), rad/s.
    #[getter]
    fn rotor_command(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows(py, |s| arr4(&s.rotor_command))
    }
    /// Actual rotor speeds (n, 4), rad/s.
    #[getter]
    fn rotor_speeds(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows(py, |s| arr4(&s.rotor_speeds))
    }
    /// Wind acting on the plant (n, 3), m/s.
    #[getter]
    fn wind(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.rows(py, |s| {
            let w = s.disturbance.wind;
            [w.x, w.y, w.z]
        })
    }
    /// Whether the allocation hit a limit (n,).
    #[getter]
    fn saturated(&self) -> Vec<bool> {
        self.run
            .series
            .samples
            .iter()
            .map(|s| s.limits.any())
            .collect()
    }
    /// Controller iterations of the last update (n,).
    #[getter]
    fn iterations(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.col(py, |s| s.diagnostics.iterations as f64)
    }
    /// Wall-clock time of the last controller update (n,), s.
    #[getter]
    fn solve_time(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.col(py, |s| s.solve_time)
    }
    /// The run's criteria (dict) or None.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(m) = &self.run.metrics else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        for c in quad_sim::CRITERIA.iter() {
            d.set_item(c.key, (c.value)(m))?;
        }
        d.set_item("max_tilt", m.max_tilt)?;
        d.set_item("rmse", m.rmse.to_vec())?;
        d.set_item("max_deviation_time", m.max_deviation_time)?;
        d.set_item("controller_updates", m.controller_updates)?;
        d.set_item("mean_solve_time", m.mean_solve_time)?;
        d.set_item("max_solve_time", m.max_solve_time)?;
        d.set_item("saturation_share", m.saturation_share)?;
        Ok(Some(d))
    }
    /// ``"completed"`` or the kind of error that stopped the run
    /// (``"crashed"``, ``"diverged"``, ...).
    #[getter]
    fn end(&self) -> &'static str {
        self.run.end.label()
    }
    /// Whether the run lasted the whole duration.
    #[getter]
    fn completed(&self) -> bool {
        self.run.end.is_completed()
    }
    /// The message of the error that stopped the run, or None.
    #[getter]
    fn error(&self) -> Option<String> {
        match &self.run.end {
            End::Completed => None,
            End::Stopped { error, .. } => Some(error.to_string()),
        }
    }
    /// Simulation time at which the run stopped (or ended), s.
    #[getter]
    fn stop_time(&self) -> f64 {
        match &self.run.end {
            End::Completed => self.run.steps as f64 / self.run.plant_rate,
            End::Stopped { time, .. } => *time,
        }
    }
    /// Plant steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.run.steps
    }
    /// Controller rate used, Hz.
    #[getter]
    fn controller_rate(&self) -> f64 {
        self.run.controller_rate
    }
    /// Plant rate, Hz.
    #[getter]
    fn plant_rate(&self) -> f64 {
        self.run.plant_rate
    }
    /// Wall-clock time of the run, s.
    #[getter]
    fn wall_time(&self) -> f64 {
        self.run.wall_time
    }
    /// Simulated seconds per wall-clock second.
    #[getter]
    fn real_time_factor(&self) -> f64 {
        self.run.real_time_factor()
    }
    /// Scenario name.
    #[getter]
    fn scenario(&self) -> String {
        self.run.scenario.clone()
    }
    /// Controller name.
    #[getter]
    fn controller(&self) -> String {
        self.run.controller.clone()
    }
    /// The MCAP file written, if any.
    #[getter]
    fn mcap(&self) -> Option<String> {
        self.mcap.clone()
    }
    fn __len__(&self) -> usize {
        self.run.series.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "SimResult(scenario={:?}, controller={:?}, end={:?}, samples={}, steps={}, real_time_factor={:.0})",
            self.run.scenario,
            self.run.controller,
            self.run.end.label(),
            self.run.series.len(),
            self.run.steps,
            self.run.real_time_factor()
        )
    }
}
