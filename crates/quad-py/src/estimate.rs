//! The estimators that feed a controller: the momentum-based disturbance
//! observer (`quad_control::disturbance`) and PX4's hover-thrust Kalman
//! filter (`quad_control::hover_thrust`).

use crate::convert::{guarded, vec_out, vector};
use crate::errors;
use crate::model::{state_arg, Disturbance, Params};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_control::disturbance::{DisturbanceObserver as RObserver, ObserverConfig};
use quad_control::hover_thrust::{
    HoverThrustConfig, HoverThrustEstimator as REstimator, HoverThrustStatus,
};
use quad_model::Wrench;

/// Momentum-based observer of the external force (world frame, N) and
/// torque (body frame, N m) on the vehicle (De Luca and Mattone 2003;
/// Tomić, Ott and Haddadin 2017): each :meth:`update` compares the
/// measured momentum change over a step with the model's, and the
/// estimate follows a constant disturbance with time constant
/// ``1 / bandwidth``, ``F <- F + (1 - exp(-K dt)) (e / dt - F)``, limited
/// to ``max_force`` and ``max_torque`` (norms).
///
/// Defaults (``None``): 10 rad/s for both bandwidths, forces up to half
/// the weight, torques up to half the weight times the longest arm.
/// Invalid numbers raise :class:`ParameterError` naming the field.
///
/// >>> import numpy as np, quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> obs = quadctl.DisturbanceObserver(p)
/// >>> push = quadctl.Disturbance(force=[0.5, 0.0, 0.0])
/// >>> w = p.hover(); x = np.zeros(12)
/// >>> for _ in range(100):   # 1 s of hover with a 0.5 N push along x
/// ...     x1 = quadctl.plant_step(p, x, w, w, 0.01, push)[0]
/// ...     _ = obs.update(0.01, x, x1, p.hover_wrench)
/// ...     x = x1
/// >>> round(float(obs.force[0]), 3)
/// 0.5
#[pyclass(module = "quadctl")]
pub struct DisturbanceObserver {
    inner: RObserver<f64>,
}

#[pymethods]
impl DisturbanceObserver {
    #[new]
    #[pyo3(signature = (params, *, force_bandwidth = None, torque_bandwidth = None, max_force = None, max_torque = None))]
    fn new(
        params: &Params,
        force_bandwidth: Option<f64>,
        torque_bandwidth: Option<f64>,
        max_force: Option<f64>,
        max_torque: Option<f64>,
    ) -> PyResult<Self> {
        guarded(|| {
            let d = ObserverConfig::standard(&params.inner);
            let cfg = ObserverConfig {
                force_bandwidth: force_bandwidth.unwrap_or(d.force_bandwidth),
                torque_bandwidth: torque_bandwidth.unwrap_or(d.torque_bandwidth),
                max_force: max_force.unwrap_or(d.max_force),
                max_torque: max_torque.unwrap_or(d.max_torque),
            };
            let inner = RObserver::new(&params.inner, &cfg).map_err(errors::control)?;
            Ok(Self { inner })
        })
    }

    /// One step of ``dt`` s from the measured state ``x_from`` (12,) to
    /// ``x_to`` (12,) under the held ``wrench`` (4,) with net rotor
    /// momentum ``rotor_momentum`` (kg m^2/s); returns the new estimate as
    /// a :class:`Disturbance` (wind zero). On error the estimate is left
    /// as it was.
    #[pyo3(signature = (dt, x_from, x_to, wrench, rotor_momentum = 0.0))]
    fn update(
        &mut self,
        dt: f64,
        x_from: &Bound<'_, PyAny>,
        x_to: &Bound<'_, PyAny>,
        wrench: &Bound<'_, PyAny>,
        rotor_momentum: f64,
    ) -> PyResult<Disturbance> {
        guarded(|| {
            let a = state_arg(x_from, "x_from")?;
            let b = state_arg(x_to, "x_to")?;
            let w = Wrench::from_vector(&vector::<4>(wrench, "wrench")?);
            let inner = self
                .inner
                .update(dt, &a, &b, &w, rotor_momentum)
                .map_err(errors::control)?;
            Ok(Disturbance { inner })
        })
    }

    /// The force estimate (3,), N, world frame.
    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.estimate().force)
    }

    /// The torque estimate (3,), N m, body frame.
    #[getter]
    fn torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.estimate().torque)
    }

    /// The estimate as a :class:`Disturbance` (wind zero).
    #[getter]
    fn estimate(&self) -> Disturbance {
        Disturbance {
            inner: self.inner.estimate(),
        }
    }

    /// ``force_bandwidth``, ``torque_bandwidth`` (rad/s), ``max_force``
    /// (N) and ``max_torque`` (N m).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.config();
        let d = PyDict::new(py);
        d.set_item("force_bandwidth", c.force_bandwidth)?;
        d.set_item("torque_bandwidth", c.torque_bandwidth)?;
        d.set_item("max_force", c.max_force)?;
        d.set_item("max_torque", c.max_torque)?;
        Ok(d)
    }

    /// Forgets the estimate (back to zero).
    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// PX4's hover-thrust estimator (``mc_hover_thrust_estimator``): a
/// one-state Kalman filter on the hover thrust ``h`` with the vertical
/// acceleration ``a_z = g (u / h - 1)`` (world z up) under the vertical
/// thrust ``u`` as measurement, an innovation gate and a learned
/// acceleration noise.
///
/// Without ``params`` the thrust is normalized (PX4's defaults: first
/// guess 0.5, hover thrust within ``[0.1, 0.9]``); with ``params`` it is in
/// newtons (the first guess ``m g``, the limits scaled by the thrust at
/// full speed). The keyword arguments override single fields; invalid
/// ones raise :class:`ParameterError` naming the field.
///
/// >>> import quadctl
/// >>> hte = quadctl.HoverThrustEstimator()
/// >>> for k in range(2000):   # true hover thrust 0.6
/// ...     u = 0.6 + 0.05 * ((k % 40) / 40.0 - 0.5)
/// ...     hte.predict(0.01)
/// ...     _ = hte.fuse(9.80665 * (u / 0.6 - 1.0), u)
/// >>> round(hte.hover_thrust, 3)
/// 0.6
#[pyclass(module = "quadctl")]
pub struct HoverThrustEstimator {
    inner: REstimator<f64>,
}

#[pymethods]
impl HoverThrustEstimator {
    #[new]
    #[pyo3(signature = (params = None, *, initial = None, initial_std = None, process_noise_std = None, accel_var = None, gate = None, min = None, max = None, gravity = None, unit = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        params: Option<&Params>,
        initial: Option<f64>,
        initial_std: Option<f64>,
        process_noise_std: Option<f64>,
        accel_var: Option<f64>,
        gate: Option<f64>,
        min: Option<f64>,
        max: Option<f64>,
        gravity: Option<f64>,
        unit: Option<f64>,
    ) -> PyResult<Self> {
        guarded(|| {
            let d = match params {
                Some(p) => HoverThrustConfig::newtons(&p.inner),
                None => HoverThrustConfig::normalized(),
            };
            let cfg = HoverThrustConfig {
                initial: initial.unwrap_or(d.initial),
                initial_std: initial_std.unwrap_or(d.initial_std),
                process_noise_std: process_noise_std.unwrap_or(d.process_noise_std),
                accel_var: accel_var.unwrap_or(d.accel_var),
                gate: gate.unwrap_or(d.gate),
                min: min.unwrap_or(d.min),
                max: max.unwrap_or(d.max),
                gravity: gravity.unwrap_or(d.gravity),
                unit: unit.unwrap_or(d.unit),
            };
            let inner = REstimator::new(&cfg).map_err(errors::control)?;
            Ok(Self { inner })
        })
    }

    /// The time update over ``dt`` s (finite, positive).
    fn predict(&mut self, dt: f64) -> PyResult<()> {
        guarded(|| self.inner.predict(dt).map_err(errors::control))
    }

    /// The measurement update with vertical acceleration ``acc_z``
    /// (m/s^2, world z up) under vertical thrust ``thrust_z`` (the thrust
    /// unit); returns ``innovation``, ``innovation_var``, ``test_ratio``
    /// and ``fused`` (whether the measurement passed the gate). On error
    /// nothing changes.
    fn fuse<'py>(
        &mut self,
        py: Python<'py>,
        acc_z: f64,
        thrust_z: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s: HoverThrustStatus<f64> =
            guarded(|| self.inner.fuse(acc_z, thrust_z).map_err(errors::control))?;
        let d = PyDict::new(py);
        d.set_item("innovation", s.innovation)?;
        d.set_item("innovation_var", s.innovation_var)?;
        d.set_item("test_ratio", s.test_ratio)?;
        d.set_item("fused", s.fused)?;
        Ok(d)
    }

    /// The hover-thrust estimate (the thrust unit).
    #[getter]
    fn hover_thrust(&self) -> f64 {
        self.inner.hover_thrust()
    }

    /// Its variance (the thrust unit squared).
    #[getter]
    fn variance(&self) -> f64 {
        self.inner.variance()
    }

    /// The learned acceleration noise variance, (m/s^2)^2.
    #[getter]
    fn accel_var(&self) -> f64 {
        self.inner.accel_var()
    }

    /// Back to the first guess.
    fn reset(&mut self) {
        self.inner.reset();
    }
}
