//! The controllers that keep attitude on SO(3): geometric SE(3) tracking
//! and the PX4-style P/PID cascade, each a subclass of
//! [`crate::controller::Controller`].

use crate::controller::{plain_controller, Controller};
use crate::convert::{guarded, value_error, vec_out, vector};
use crate::errors;
use crate::model::Params;
use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_control::geometric::{AttitudeError, Geometric as RGeometric, GeometricGains};
use quad_control::pid_cascade::{CascadeRates, PidCascade as RPidCascade, PidCascadeGains};

fn gain3(
    v: Option<&Bound<'_, PyAny>>,
    name: &str,
    default: Vector3<f64>,
) -> PyResult<Vector3<f64>> {
    match v {
        None => Ok(default),
        Some(v) => vector::<3>(v, name),
    }
}

/// Geometric tracking control on SE(3) (Lee, Leok and McClamroch, CDC
/// 2010) with the flatness feed-forward of the reference's jerk, snap, yaw
/// rate and yaw acceleration:
/// ``A = -kx (x - x_d) - kv (v - v_d) + a_d + g e3``, thrust
/// ``f = m A . R e3``, ``R_d`` from ``A`` and the yaw, and
/// ``M = J(-kr e_R - kw e_W - W x R'R_d W_d + R'R_d W_d') + W x J W``.
///
/// Gains per axis and normalised: ``kx`` (1/s^2) and ``kv`` (1/s) per
/// world axis, divided by the mass; ``kr`` (1/s^2) and ``kw`` (1/s) per
/// body axis, divided by the inertia. ``gains`` picks the preset the
/// others override: ``"belkheiri"`` (agile: ``kx = (6.25, 6.25, 16)``,
/// ``kv = (4.5, 4.5, 7.2)``, ``kr = (400, 400, 64)``,
/// ``kw = (36, 36, 14.4)``) or ``"beniak"`` (for an airframe with an
/// eighth of the torque: ``kx = (2.25, 2.25, 6.25)``,
/// ``kv = (2.7, 2.7, 4.5)``, ``kr = (36, 36, 16)``,
/// ``kw = (10.8, 10.8, 7.2)``). ``attitude_error``: ``"saturated"`` (the
/// paper's ``e_R = 1/2 vee(R_d'R - R'R_d)`` up to a quarter turn, the
/// unit axis beyond, so that upside down still turns over) or
/// ``"paper"``. ``min_lift``: the feedback may not bring the vertical
/// specific force below ``min_lift g`` (unless the reference does), or
/// None for no floor. ``attitude_error="paper", min_lift=None`` is the
/// paper's law, and with uniform ``kr``, ``kw`` rotorpy's ``SE3Control``.
///
/// >>> import numpy as np, quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> c = quadctl.Geometric(p)
/// >>> x = np.zeros(12); x[2] = 2.0; x[6] = np.pi        # upside down
/// >>> w = c.wrench(0.0, x, [0.0, 0.0, 2.0])
/// >>> bool(abs(w[1]) > 1.0)                            # full roll torque
/// True
/// >>> bool(np.allclose(c.wrench(0.0, np.zeros(12)), [9.81, 0, 0, 0]))  # hover
/// True
#[pyclass(module = "quadctl", extends = Controller)]
pub struct Geometric {
    gains: GeometricGains<f64>,
}

#[pymethods]
impl Geometric {
    #[new]
    #[pyo3(signature = (params, kx = None, kv = None, kr = None, kw = None, *, gains = "belkheiri", attitude_error = "saturated", min_lift = Some(0.1)))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        params: &Params,
        kx: Option<&Bound<'_, PyAny>>,
        kv: Option<&Bound<'_, PyAny>>,
        kr: Option<&Bound<'_, PyAny>>,
        kw: Option<&Bound<'_, PyAny>>,
        gains: &str,
        attitude_error: &str,
        min_lift: Option<f64>,
    ) -> PyResult<PyClassInitializer<Self>> {
        guarded(|| {
            let d = match gains {
                "belkheiri" => GeometricGains::<f64>::belkheiri(),
                "beniak" => GeometricGains::beniak(),
                _ => {
                    return Err(value_error(format!(
                        "gains must be \"belkheiri\" or \"beniak\", got {gains:?}"
                    )))
                }
            };
            let e = match attitude_error {
                "saturated" => AttitudeError::Saturated,
                "paper" => AttitudeError::Paper,
                _ => {
                    return Err(value_error(format!(
                        "attitude_error must be \"saturated\" or \"paper\", got {attitude_error:?}"
                    )))
                }
            };
            let gains = GeometricGains::new(
                gain3(kx, "kx", d.kx)?,
                gain3(kv, "kv", d.kv)?,
                gain3(kr, "kr", d.kr)?,
                gain3(kw, "kw", d.kw)?,
            )
            .with_attitude_error(e)
            .with_min_lift(min_lift);
            let c = RGeometric::new(&params.inner, &gains).map_err(errors::control)?;
            Ok(PyClassInitializer::from(plain_controller(c)).add_subclass(Geometric { gains }))
        })
    }

    /// The gains: ``kx``, ``kv``, ``kr``, ``kw`` (each (3,)),
    /// ``attitude_error`` and ``min_lift``.
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = &self.gains;
        let d = PyDict::new(py);
        d.set_item("kx", vec_out(py, &g.kx))?;
        d.set_item("kv", vec_out(py, &g.kv))?;
        d.set_item("kr", vec_out(py, &g.kr))?;
        d.set_item("kw", vec_out(py, &g.kw))?;
        let e = match g.attitude_error {
            AttitudeError::Saturated => "saturated",
            AttitudeError::Paper => "paper",
        };
        d.set_item("attitude_error", e)?;
        d.set_item("min_lift", g.min_lift)?;
        Ok(d)
    }
}

/// A cascade of P and PID loops like PX4's multicopter stack: position P
/// and velocity PID (with acceleration feed-forward, speed, tilt and
/// thrust limits) at ``position_rate``, tilt-prioritized quaternion
/// attitude P (Brescianini, Hehn and D'Andrea 2013; tilt first, then yaw
/// with weight 0.4) at ``attitude_rate``, and the body-rate PID (filtered
/// derivative, anti-windup from the allocator's limits) at ``rate``, all
/// in Hz. Call :meth:`update` at ``rate``: the slower loops run on every
/// n-th call (the nearest whole divisors) and hold their outputs in
/// between. Gains are PX4's defaults in physical units.
///
/// >>> import numpy as np, quadctl
/// >>> c = quadctl.PidCascade(quadctl.Params.belkheiri2012())
/// >>> c.rates
/// (1000.0, 4, 10)
/// >>> float(c.update(0.0, np.zeros(12)).wrench[0])
/// 9.81
#[pyclass(module = "quadctl", extends = Controller)]
pub struct PidCascade {
    rates: CascadeRates<f64>,
}

#[pymethods]
impl PidCascade {
    #[new]
    #[pyo3(signature = (params, *, rate = 1000.0, attitude_rate = 250.0, position_rate = 100.0))]
    fn new(
        params: &Params,
        rate: f64,
        attitude_rate: f64,
        position_rate: f64,
    ) -> PyResult<PyClassInitializer<Self>> {
        guarded(|| {
            for (x, name) in [
                (rate, "rate"),
                (attitude_rate, "attitude_rate"),
                (position_rate, "position_rate"),
            ] {
                if !(x.is_finite() && x > 0.0) {
                    return Err(value_error(format!(
                        "{name} must be positive and finite, got {x}"
                    )));
                }
            }
            let rates = CascadeRates::new(rate, attitude_rate, position_rate);
            let c = RPidCascade::new(&params.inner, &PidCascadeGains::px4(), &rates)
                .map_err(errors::control)?;
            Ok(PyClassInitializer::from(plain_controller(c)).add_subclass(PidCascade { rates }))
        })
    }

    /// ``(rate, attitude_every, position_every)``: the rate-loop rate (Hz)
    /// and the calls per attitude-loop and per position-loop run.
    #[getter]
    fn rates(&self) -> (f64, u32, u32) {
        (
            self.rates.base,
            self.rates.attitude_every,
            self.rates.position_every,
        )
    }
}
