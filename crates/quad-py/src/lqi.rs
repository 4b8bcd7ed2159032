//! The LQIs (hover LQR with position and yaw integral action), each a
//! subclass of [`crate::controller::Controller`].

use crate::controller::{gain_controller, Controller};
use crate::convert::{matrix, value_error, vector};
use pyo3::prelude::*;
use quad_control::lqi::{DecentralizedLqi as RDlqi, Lqi as RLqi, LqiWeights};

/// The weights of a preset with ``Q``, ``R``, ``Qi`` (4,) and ``limits``
/// (4,) overriding it.
fn weights(
    preset: &str,
    q: Option<&Bound<'_, PyAny>>,
    r: Option<&Bound<'_, PyAny>>,
    qi: Option<&Bound<'_, PyAny>>,
    limits: Option<&Bound<'_, PyAny>>,
) -> PyResult<LqiWeights<f64>> {
    let mut w = match preset {
        "offset_free" => LqiWeights::offset_free(),
        "thesis" => LqiWeights::thesis(),
        "belkheiri" => LqiWeights::belkheiri(),
        _ => {
            return Err(value_error(format!(
                "weights must be \"offset_free\", \"thesis\" or \"belkheiri\", got {preset:?}"
            )))
        }
    };
    if let Some(q) = q {
        w.lqr.q = matrix::<12, 12>(q, "Q")?;
    }
    if let Some(r) = r {
        w.lqr.r = matrix::<4, 4>(r, "R")?;
    }
    if let Some(qi) = qi {
        w.integral = vector::<4>(qi, "Qi")?;
    }
    if let Some(l) = limits {
        w.integral_limit = vector::<4>(l, "limits")?;
    }
    Ok(w)
}

gain_controller! {
    /// Centralized LQI on the hover linearization augmented with the
    /// integrals of the x, y, z and yaw errors (16 states, one CARE):
    /// ``u = u_hover - K_x e - K_i xi``, anti-windup while the allocator
    /// reports limits, integrals clamped to ``limits`` (m s, rad s).
    ///
    /// ``weights``: ``"offset_free"`` (the thesis's Q with the altitude
    /// weight 100, Qi = (50, 50, 300, 10)), ``"thesis"`` (thesis Q, Qi = (20,
    /// 20, 60, 10)) or ``"belkheiri"`` (Belkheiri's Q and R, Qi = 0.05); all
    /// with limits 2. ``Q`` (12, 12), ``R`` (4, 4), ``Qi`` (4,) and
    /// ``limits`` (4,) override them. An airframe whose hover blocks couple
    /// (the asymmetric Beniak frame) raises :class:`CareError` with kind
    /// ``block_too_large``: use :class:`DecentralizedLqi` there.
    ///
    /// >>> import numpy as np, quadctl
    /// >>> c = quadctl.Lqi(quadctl.Params.belkheiri2012())
    /// >>> c.gain.shape
    /// (4, 16)
    /// >>> cmd = c.update(0.0, np.zeros(12), [0.0, 0.0, 0.0])
    /// >>> round(float(cmd.achieved[0]), 2)   # at the set point: hover thrust
    /// 9.81
    Lqi(RLqi<f64>, 16) {
        signature: (params, Q = None, R = None, Qi = None, limits = None, *, weights = "offset_free"),
        weights: self::weights,
        args: (Q, R, Qi, limits),
        gain: "The gain ``[K_x K_i]`` (4, 16).",
        residual: "Relative residual of the Riccati solution behind the gain.",
    }
}

gain_controller! {
    /// Decentralized LQI: one CARE per hover subsystem with its integral
    /// (x-theta-xi_x, y-phi-xi_y, z-xi_z, psi-xi_psi), cross-couplings
    /// ignored; same arguments as :class:`Lqi`.
    DecentralizedLqi(RDlqi<f64>, 16) {
        signature: (params, Q = None, R = None, Qi = None, limits = None, *, weights = "offset_free"),
        weights: self::weights,
        args: (Q, R, Qi, limits),
        gain: "The assembled block gain ``[K_x K_i]`` (4, 16).",
        residual: "Largest relative residual of the subsystems' Riccati solutions.",
    }
}
