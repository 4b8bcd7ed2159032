//! [`SimController`]: what the engine flies, a [`Controller`] plus what the
//! log records of it beyond its solver statistics.
//!
//! A supervisor's switching state is not part of a controller's
//! [`quad_control::Diagnostics`]; the engine reads it from
//! [`Supervisor::status`] through [`SimController::supervision`], which is
//! `None` for every other controller. A controller of your own flies with
//! an empty implementation:
//!
//! ```
//! use quad_control::{Command, ControlError, Controller, Reference};
//! use quad_model::State;
//! use quad_sim::SimController;
//!
//! struct Mine;
//! impl Controller<f64> for Mine {
//!     fn update(&mut self, _t: f64, _x: &State<f64>, _r: &Reference<f64>)
//!         -> Result<Command<f64>, ControlError> {
//!         Err(ControlError::Solver { reason: "not a real controller" })
//!     }
//!     fn name(&self) -> &'static str { "mine" }
//! }
//! impl SimController for Mine {}
//! ```

use crate::series::Supervision;
use nalgebra::Vector3;
use quad_control::feedback_linearization::FlLqr;
use quad_control::geometric::Geometric;
use quad_control::inverse_dynamics::InverseDynamics;
use quad_control::lqi::{DecentralizedLqi, Lqi};
use quad_control::lqr::{DecentralizedLqr, Lqr};
use quad_control::nmpc::{Horizon, Nmpc, RtiNmpc};
use quad_control::observed::{DisturbanceFeedForward, Observed};
use quad_control::pid_cascade::PidCascade;
use quad_control::supervisor::Supervisor;
use quad_control::tvlqr::TvLqr;
use quad_control::{Command, ControlError, Controller, Reference};
use quad_model::State;

/// A controller the simulator can fly.
pub trait SimController: Controller<f64> {
    /// The switching status after the last update, for a supervisor.
    fn supervision(&self) -> Option<Supervision> {
        None
    }

    /// Whether the law reads Euler angles (as rates, errors or a
    /// linearization in them), so that it cannot fly through pitch +-90
    /// degrees: the engine then ends the run there with
    /// [`crate::SimError::EulerSingularity`]. The plant has no such limit;
    /// a law that reads the attitude only through the rotation matrix
    /// (`quad_model::rotation::rotation` of the angles is exact at any
    /// attitude) answers `false` and may fly through any attitude.
    fn needs_euler(&self) -> bool {
        true
    }

    /// One update with the gyro's body rates `gyro` beside the state
    /// estimate `state`. They differ only while a stale-estimate fault
    /// ([`crate::disturbance::EstimateFault::Stale`]) freezes the estimate: the gyro
    /// keeps streaming (see [`crate::disturbance::SensorFault`]). A law that closes
    /// its own rate loop on the gyro, as an autopilot's does, overrides
    /// this; the default flies the estimate alone.
    ///
    /// # Errors
    /// As [`Controller::update`].
    fn update_with_gyro(
        &mut self,
        t: f64,
        state: &State<f64>,
        gyro: &Vector3<f64>,
        reference: &Reference<f64>,
    ) -> Result<Command<f64>, ControlError> {
        let _ = gyro;
        self.update(t, state, reference)
    }
}

/// Needs Euler angles when either of its controllers does: either may be
/// in charge at any attitude.
impl<P: SimController, F: SimController> SimController for Supervisor<f64, P, F> {
    fn supervision(&self) -> Option<Supervision> {
        Some(Supervision::from(&self.status()))
    }
    fn needs_euler(&self) -> bool {
        self.primary().needs_euler() || self.fallback().needs_euler()
    }
}

impl SimController for Lqr<f64> {}
impl SimController for DecentralizedLqr<f64> {}
impl SimController for Lqi<f64> {}
impl SimController for DecentralizedLqi<f64> {}
impl SimController for FlLqr<f64> {}
impl SimController for InverseDynamics<f64> {}
impl SimController for TvLqr {}
/// Reads the attitude through the rotation matrix only.
impl SimController for Geometric<f64> {
    fn needs_euler(&self) -> bool {
        false
    }
}
/// Reads the attitude through the rotation matrix only (its attitude loop
/// works on the quaternion of that matrix).
impl SimController for PidCascade<f64> {
    fn needs_euler(&self) -> bool {
        false
    }
}
impl<const N: usize, H: Horizon<f64>> SimController for Nmpc<f64, N, H> {}
impl<const N: usize, H: Horizon<f64>> SimController for RtiNmpc<f64, N, H> {}
/// Needs Euler angles when the controller inside does.
impl<C: SimController + DisturbanceFeedForward<f64>> SimController for Observed<f64, C> {
    fn needs_euler(&self) -> bool {
        self.inner().needs_euler()
    }
}
