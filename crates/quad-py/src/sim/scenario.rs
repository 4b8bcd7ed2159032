//! The `Scenario` class: one closed-loop experiment, read-write.

use super::args::{
    fault_arg, noise_arg, sensor_faults_arg, settle_arg, stuck_arg, tuning, tuning_str,
};
use crate::convert::{guarded, vec_out, vector, vector_or};
use crate::errors;
use crate::model::{state_arg, Params};
use crate::trajectory::{Recipe, Trajectory};
use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_model::State;
use quad_sim::disturbance::{Disturbances, EstimateFault, Wind};
use quad_sim::estimation::{Estimation, EstimatorKind};
use quad_sim::latency::Latency;
use quad_sim::sensors::SensorSuite;
use quad_sim::{catalog, Envelope, Registry, Scenario as RScenario};

/// One closed-loop experiment: plant airframe, the airframe the controller
/// believes, trajectory, initial state, rates, disturbances and envelope.
///
/// Take a shipped one with :meth:`builtin` (names from :meth:`names`) or
/// build one: ``Scenario(name, plant, trajectory, initial=None,
/// duration=10.0, ...)``. Attributes are read-write; the simulator checks
/// them when it runs.
///
/// Keyword options: ``believed`` (Params; default the plant),
/// ``plant_rate`` (Hz, 1000), ``controller_rate`` (Hz, None: the
/// controller's default), ``record_rate`` (Hz, 100), ``motor_time_constant``
/// (s), ``wind`` (3,) constant wind (m/s), ``noise`` (``"typical"`` or a
/// dict of standard deviations ``position``, ``velocity``, ``attitude``,
/// ``rates``), ``fault`` (``(rotor, time, thrust_scale)``), ``stuck``
/// (``(rotor, time, speed)``: the rotor turns at ``speed`` rad/s from
/// ``time`` on, whatever it is commanded; ``speed`` None freezes it at its
/// speed then), ``sensor_faults`` (a list of ``(start, duration, kind)``,
/// kind ``"stale"``: the controller keeps seeing the last estimate, or
/// ``"nan"``: it sees NaN), ``floor`` (m), ``max_distance`` (m, 50),
/// ``settle`` (None, True for the default check or ``(window, max_speed,
/// max_tilt)``: the run must end in steady flight or it ends as
/// ``"unsettled"``), ``seed`` (0), ``tuning`` (``"thesis"``,
/// ``"belkheiri"``, ``"beniak"``), ``state_delay`` and ``command_delay``
/// (s, 0: pure delays on the state the controller sees and on the command
/// to the rotors, rounded to whole plant steps; a negative or non-finite
/// one raises :class:`DelayError` when the scenario runs).
///
/// A scenario pickles (so it goes to the workers of a process pool, Ray or
/// Dask): the copy is the shipped scenario it was taken from (if any) with
/// every attribute above set as in the original, and runs the same bits.
///
/// >>> import quadctl
/// >>> s = quadctl.Scenario.builtin("step-1m")
/// >>> s.duration, s.plant_rate
/// (6.0, 1000.0)
#[pyclass(module = "quadctl")]
#[derive(Clone)]
pub struct Scenario {
    pub inner: RScenario,
    /// The shipped scenario this one was taken from (`builtin`), for what
    /// Python cannot set (description, pulses, gusts, turbulence, the
    /// controllers it lists, a custom sensor suite).
    base: Option<String>,
    /// How the trajectory was made (it pickles through it).
    recipe: Recipe,
}

/// What `Scenario.__reduce__` returns: the restoring function and its
/// arguments (the base scenario's name, the state).
type Reduced<'py> = (Bound<'py, PyAny>, (Option<String>, Bound<'py, PyDict>));

/// What a pickled scenario records, in the order `_scenario_restore` sets
/// it: every read-write attribute.
const STATE: [&str; 23] = [
    "name",
    "plant",
    "believed",
    "trajectory",
    "initial",
    "duration",
    "plant_rate",
    "controller_rate",
    "record_rate",
    "motor_time_constant",
    "wind",
    "noise",
    "fault",
    "stuck",
    "sensor_faults",
    "estimation",
    "settle",
    "floor",
    "max_distance",
    "state_delay",
    "command_delay",
    "seed",
    "tuning",
];

/// Rebuilds a pickled :class:`Scenario` (what its ``__reduce__`` names):
/// the shipped scenario ``base`` (or, for None, one built with the
/// constructor's defaults) with the attributes in ``state`` set.
#[pyfunction]
pub fn _scenario_restore<'py>(
    py: Python<'py>,
    base: Option<String>,
    state: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, Scenario>> {
    let item = |k: &str| -> PyResult<Bound<'py, PyAny>> {
        state
            .get_item(k)?
            .ok_or_else(|| crate::convert::value_error(format!("scenario state lacks {k:?}")))
    };
    let s = match &base {
        Some(name) => Scenario::builtin(name)?,
        None => {
            let plant = item("plant")?;
            let traj = item("trajectory")?;
            Scenario::new(
                &item("name")?.extract::<String>()?,
                &plant.extract::<Params>()?,
                traj.cast::<Trajectory>()?.get(),
                None,
                item("duration")?.extract()?,
                None,
                1000.0,
                None,
                100.0,
                None,
                None,
                None,
                None,
                None,
                None,
                None,
                50.0,
                None,
                0,
                "thesis",
                0.0,
                0.0,
            )?
        }
    };
    let obj = Bound::new(py, s)?;
    for k in STATE {
        let v = item(k)?;
        // A sensor suite Python cannot name stays the base's.
        if k == "estimation" && !v.is_none() && v.get_item(1)?.extract::<String>()? == "custom" {
            continue;
        }
        obj.setattr(k, v)?;
    }
    Ok(obj)
}

#[pymethods]
impl Scenario {
    #[new]
    #[pyo3(signature = (
        name, plant, trajectory, initial = None, duration = 10.0, *, believed = None,
        plant_rate = 1000.0, controller_rate = None, record_rate = 100.0,
        motor_time_constant = None, wind = None, noise = None, fault = None, stuck = None,
        sensor_faults = None, floor = None, max_distance = 50.0, settle = None, seed = 0,
        tuning = "thesis", state_delay = 0.0, command_delay = 0.0
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        name: &str,
        plant: &Params,
        trajectory: &Trajectory,
        initial: Option<&Bound<'_, PyAny>>,
        duration: f64,
        believed: Option<&Params>,
        plant_rate: f64,
        controller_rate: Option<f64>,
        record_rate: f64,
        motor_time_constant: Option<f64>,
        wind: Option<&Bound<'_, PyAny>>,
        noise: Option<&Bound<'_, PyAny>>,
        fault: Option<&Bound<'_, PyAny>>,
        stuck: Option<&Bound<'_, PyAny>>,
        sensor_faults: Option<&Bound<'_, PyAny>>,
        floor: Option<f64>,
        max_distance: f64,
        settle: Option<&Bound<'_, PyAny>>,
        seed: u64,
        tuning: &str,
        state_delay: f64,
        command_delay: f64,
    ) -> PyResult<Self> {
        let initial = match initial {
            Some(x) if !x.is_none() => state_arg(x, "initial")?,
            _ => State::default(),
        };
        let mut s = RScenario::new(
            name,
            plant.inner,
            trajectory.inner.clone(),
            initial,
            duration,
        );
        if let Some(b) = believed {
            s.believed = b.inner;
        }
        s.plant_rate = plant_rate;
        s.controller_rate = controller_rate;
        s.record_rate = record_rate;
        s.motor_time_constant = motor_time_constant;
        s.disturbances = Disturbances {
            wind: Wind {
                constant: vector_or::<3>(wind, "wind", Vector3::zeros())?,
                ..Wind::default()
            },
            pulses: vec![],
        };
        if let Some(n) = noise {
            s.noise = noise_arg(n)?;
        }
        if let Some(f) = fault {
            s.fault = fault_arg(f)?;
        }
        if let Some(v) = stuck {
            s.stuck = stuck_arg(v)?;
        }
        if let Some(v) = sensor_faults {
            s.sensor_faults = sensor_faults_arg(v)?;
        }
        s.envelope = Envelope {
            floor,
            max_distance,
            settle: match settle {
                Some(v) => settle_arg(v)?,
                None => None,
            },
        };
        s.seed = seed;
        s.tuning = self::tuning(tuning)?;
        s.latency = Latency {
            state: state_delay,
            command: command_delay,
        };
        Ok(Self {
            inner: s,
            base: None,
            recipe: trajectory.recipe().clone(),
        })
    }

    /// A shipped scenario by name (see :meth:`names`).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        guarded(|| {
            Ok(Self {
                inner: catalog::scenario(name).map_err(errors::sim)?,
                base: Some(name.to_string()),
                recipe: Recipe::Builtin(name.to_string()),
            })
        })
    }

    /// The shipped scenarios' names.
    #[staticmethod]
    fn names() -> Vec<String> {
        catalog::names()
    }

    /// The controllers :func:`simulate` knows by name.
    #[staticmethod]
    fn controller_names() -> Vec<String> {
        Registry::builtin().names()
    }

    /// Short identifier.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }
    #[setter]
    fn set_name(&mut self, v: String) {
        self.inner.name = v;
    }
    /// One-line description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }
    /// The simulated airframe.
    #[getter]
    fn plant(&self) -> Params {
        Params {
            inner: self.inner.plant,
        }
    }
    #[setter]
    fn set_plant(&mut self, p: &Params) {
        self.inner.plant = p.inner;
    }
    /// The airframe the controller is designed for.
    #[getter]
    fn believed(&self) -> Params {
        Params {
            inner: self.inner.believed,
        }
    }
    #[setter]
    fn set_believed(&mut self, p: &Params) {
        self.inner.believed = p.inner;
    }
    /// Initial plant state (12,).
    #[getter]
    fn initial<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.initial.to_vector())
    }
    #[setter]
    fn set_initial(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.initial = state_arg(x, "initial")?;
        Ok(())
    }
    /// Run length, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }
    #[setter]
    fn set_duration(&mut self, v: f64) {
        self.inner.duration = v;
    }
    /// Plant RK4 rate, Hz.
    #[getter]
    fn plant_rate(&self) -> f64 {
        self.inner.plant_rate
    }
    #[setter]
    fn set_plant_rate(&mut self, v: f64) {
        self.inner.plant_rate = v;
    }
    /// Controller rate, Hz (None: the controller's default).
    #[getter]
    fn controller_rate(&self) -> Option<f64> {
        self.inner.controller_rate
    }
    #[setter]
    fn set_controller_rate(&mut self, v: Option<f64>) {
        self.inner.controller_rate = v;
    }
    /// Recording rate, Hz.
    #[getter]
    fn record_rate(&self) -> f64 {
        self.inner.record_rate
    }
    #[setter]
    fn set_record_rate(&mut self, v: f64) {
        self.inner.record_rate = v;
    }
    /// Motor time constant applied to every plant rotor, s, or None.
    #[getter]
    fn motor_time_constant(&self) -> Option<f64> {
        self.inner.motor_time_constant
    }
    #[setter]
    fn set_motor_time_constant(&mut self, v: Option<f64>) {
        self.inner.motor_time_constant = v;
    }
    /// Constant wind (3,), m/s.
    #[getter]
    fn wind<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.disturbances.wind.constant)
    }
    #[setter]
    fn set_wind(&mut self, w: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.disturbances.wind.constant = vector::<3>(w, "wind")?;
        Ok(())
    }
    /// Sensor noise standard deviations (dict) or None.
    #[getter]
    fn noise<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        match &self.inner.noise {
            None => Ok(None),
            Some(n) => {
                let d = PyDict::new(py);
                d.set_item("position", n.position)?;
                d.set_item("velocity", n.velocity)?;
                d.set_item("attitude", n.attitude)?;
                d.set_item("rates", n.rates)?;
                Ok(Some(d))
            }
        }
    }
    #[setter]
    fn set_noise(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.noise = noise_arg(v)?;
        Ok(())
    }
    /// Rotor fault ``(rotor, time, thrust_scale)`` or None.
    #[getter]
    fn fault(&self) -> Option<(usize, f64, f64)> {
        self.inner.fault.map(|f| (f.rotor, f.time, f.thrust_scale))
    }
    #[setter]
    fn set_fault(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.fault = fault_arg(v)?;
        Ok(())
    }
    /// Stuck rotor ``(rotor, time, speed)`` (speed None: frozen at onset) or None.
    #[getter]
    fn stuck(&self) -> Option<(usize, f64, Option<f64>)> {
        self.inner.stuck.map(|s| (s.rotor, s.time, s.speed))
    }
    #[setter]
    fn set_stuck(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.stuck = stuck_arg(v)?;
        Ok(())
    }
    /// State-estimate faults, a list of ``(start, duration, "stale" | "nan")``.
    #[getter]
    fn sensor_faults(&self) -> Vec<(f64, f64, &'static str)> {
        self.inner
            .sensor_faults
            .iter()
            .map(|f| {
                let kind = match f.kind {
                    EstimateFault::Stale => "stale",
                    EstimateFault::NotANumber => "nan",
                };
                (f.start, f.duration, kind)
            })
            .collect()
    }
    #[setter]
    fn set_sensor_faults(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.sensor_faults = sensor_faults_arg(v)?;
        Ok(())
    }
    /// Flying on an estimate built from simulated sensors instead of the
    /// true state: ``None`` (the default: the true state), ``"ekf"`` (the
    /// error-state EKF on the ``"mocap"`` suite) or ``(estimator,
    /// sensors)``, the sensors ``"mocap"`` (IMU at 1 kHz, mocap at 100 Hz
    /// with 10 ms latency) or ``"gps"`` (IMU, GPS at 10 Hz with 100 ms,
    /// barometer). Read back as ``(estimator, sensors)`` or None.
    #[getter]
    fn estimation(&self) -> Option<(&'static str, &'static str)> {
        self.inner.estimation.as_ref().map(|e| {
            let kind = match e.kind {
                EstimatorKind::Ekf => "ekf",
            };
            let suite = if e.sensors == SensorSuite::mocap() {
                "mocap"
            } else if e.sensors == SensorSuite::gps() {
                "gps"
            } else {
                "custom"
            };
            (kind, suite)
        })
    }
    #[setter]
    fn set_estimation(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.estimation = if v.is_none() {
            None
        } else {
            let (kind, sensors) = match v.extract::<String>() {
                Ok(kind) => (kind, "mocap".to_string()),
                Err(_) => v.extract::<(String, String)>().map_err(|_| {
                    pyo3::exceptions::PyTypeError::new_err(
                        "estimation must be None, an estimator name or (estimator, sensors)",
                    )
                })?,
            };
            Some(Estimation::named(&kind, &sensors).map_err(errors::sim)?)
        };
        Ok(())
    }
    /// The end-of-run steadiness check ``(window, max_speed, max_tilt)``
    /// (s, m/s, rad) or None.
    #[getter]
    fn settle(&self) -> Option<(f64, f64, f64)> {
        self.inner
            .envelope
            .settle
            .map(|s| (s.window, s.max_speed, s.max_tilt))
    }
    #[setter]
    fn set_settle(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.envelope.settle = settle_arg(v)?;
        Ok(())
    }
    /// Altitude below which the run stops as a crash, m, or None.
    #[getter]
    fn floor(&self) -> Option<f64> {
        self.inner.envelope.floor
    }
    #[setter]
    fn set_floor(&mut self, v: Option<f64>) {
        self.inner.envelope.floor = v;
    }
    /// Distance from the reference at which the run stops as diverged, m.
    #[getter]
    fn max_distance(&self) -> f64 {
        self.inner.envelope.max_distance
    }
    #[setter]
    fn set_max_distance(&mut self, v: f64) {
        self.inner.envelope.max_distance = v;
    }
    /// Delay of the state the controller sees, s.
    #[getter]
    fn state_delay(&self) -> f64 {
        self.inner.latency.state
    }
    #[setter]
    fn set_state_delay(&mut self, v: f64) {
        self.inner.latency.state = v;
    }
    /// Delay of the command on its way to the rotors, s.
    #[getter]
    fn command_delay(&self) -> f64 {
        self.inner.latency.command
    }
    #[setter]
    fn set_command_delay(&mut self, v: f64) {
        self.inner.latency.command = v;
    }
    /// Seed of the noise and turbulence.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }
    #[setter]
    fn set_seed(&mut self, v: u64) {
        self.inner.seed = v;
    }
    /// Whose published tuning the named controllers take.
    #[getter]
    fn tuning(&self) -> &'static str {
        tuning_str(self.inner.tuning)
    }
    #[setter]
    fn set_tuning(&mut self, v: &str) -> PyResult<()> {
        self.inner.tuning = self::tuning(v)?;
        Ok(())
    }
    /// The controllers this scenario lists as applicable.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        self.inner.controllers.clone()
    }
    /// The trajectory.
    #[getter]
    fn trajectory(&self) -> Trajectory {
        Trajectory::from_shared(self.inner.trajectory.clone(), self.recipe.clone())
    }
    #[setter]
    fn set_trajectory(&mut self, t: &Trajectory) {
        self.inner.trajectory = t.inner.clone();
        self.recipe = t.recipe().clone();
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    /// Pickles as the shipped scenario it came from (or None) and every
    /// read-write attribute (see the class documentation).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py>> {
        let py = slf.py();
        let state = PyDict::new(py);
        for k in STATE {
            state.set_item(k, slf.getattr(k)?)?;
        }
        let restore = py
            .import("quadctl._quadctl")?
            .getattr("_scenario_restore")?;
        Ok((restore, (slf.borrow().base.clone(), state)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, trajectory={:?}, duration={}, plant_rate={}, controller_rate={:?}, record_rate={})",
            self.inner.name,
            self.inner.trajectory.name(),
            self.inner.duration,
            self.inner.plant_rate,
            self.inner.controller_rate,
            self.inner.record_rate
        )
    }
}
