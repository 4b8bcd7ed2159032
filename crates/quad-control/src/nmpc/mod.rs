//! Nonlinear MPC minimised by a bounded number of projected-gradient steps
//! (thesis section 2.3, eq. 59-62, with its soft limits on roll and pitch).
//!
//! DOCS
//!
//! ```
//! use nalgebra::Vector3;
//! use quad_control::nmpc::{NmpcConfig, NmpcSolver};
//! use quad_control::Reference;
//! use quad_model::{Params, State};
//!
//! let params = Params::<f64>::belkheiri2012();
//! let cfg = NmpcConfig::standard(&params);
//! let mut mpc = NmpcSolver::<f64, 20>::new(&params, &cfg)?;
//! // One solve towards (1, 1, 1) from hover at the origin.
//! let refs = [Reference::hover_at(Vector3::new(1.0, 1.0, 1.0), 0.0); 20];
//! let rep = mpc.solve(&State::default(), &refs)?;
//! assert!(rep.cost_after < rep.cost_before);
//! let (lo, hi) = mpc.bounds();
//! let u = mpc.first_input();
//! assert!((0..4).all(|i| lo[i] <= u[i] && u[i] <= hi[i]));
//! assert!(u[0] > 9.81); // climbs
//! # Ok::<(), quad_control::ControlError>(())
//! ```

mod config;
mod metric;
mod problem;
mod solver;
#[cfg(test)]
mod tests;

pub use config::{AttitudeReference, Decision, Method, NmpcConfig, StepRule, Terminal};
pub use solver::{NmpcSolver, SolveReport, Stop};

use crate::allocation::Allocator;
use crate::controller::{Command, ControlError, Controller, Diagnostics};
use crate::reference::Reference;
use crate::trajectory::Trajectory;
use nalgebra::Vector4;
use quad_model::scalar::{c, Real};
use quad_model::{Params, State, Wrench};

/// Where the references over the horizon come from.
pub trait Horizon<T: Real> {
    /// The reference for the predicted state at `t + (k + 1) dt`, given the
    /// sample passed to [`Controller::update`] at `t`.
    fn reference(
        &self,
        t: T,
        k: usize,
        dt: T,
        sample: &Reference<T>,
    ) -> Result<Reference<T>, ControlError>;
}

/// References sampled from a [`Trajectory`] at `t + (k + 1) dt` (the sample
/// passed to [`Controller::update`] is only checked for finiteness).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tracking<Tr>(pub Tr);

impl<T: Real, Tr: Trajectory<T>> Horizon<T> for Tracking<Tr> {
    fn reference(
        &self,
        t: T,
        k: usize,
        dt: T,
        _sample: &Reference<T>,
    ) -> Result<Reference<T>, ControlError> {
        let tk = t + dt * c::<T>((k + 1) as f64);
        self.0
            .sample(tk)
            .map_err(|_| ControlError::NonFinite { what: "reference" })
    }
}

/// No trajectory: the sample passed to [`Controller::update`] is
/// extrapolated over the horizon with its velocity and acceleration
/// (`p + v s + a s^2/2`, `v + a s`, yaw likewise), which is exact for a
/// set point and for constant-acceleration motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HoldReference;

impl<T: Real> Horizon<T> for HoldReference {
    fn reference(
        &self,
        _t: T,
        k: usize,
        dt: T,
        r: &Reference<T>,
    ) -> Result<Reference<T>, ControlError> {
        let s = dt * c::<T>((k + 1) as f64);
        let half = c::<T>(0.5);
        let mut out = *r;
        out.position = r.position + r.velocity * s + r.acceleration * (half * s * s);
        out.velocity = r.velocity + r.acceleration * s;
        out.yaw = r.yaw + r.yaw_rate * s + r.yaw_acceleration * (half * s * s);
        out.yaw_rate = r.yaw_rate + r.yaw_acceleration * s;
        if out.is_finite() {
            Ok(out)
        } else {
            Err(ControlError::NonFinite { what: "reference" })
        }
    }
}

/// The NMPC as a [`Controller`]: the solver, where its references come
/// from, and the allocator for wrench-mode decisions.
///
/// At each [`Controller::update`] the warm start is shifted by the time
/// elapsed since the previous update (in prediction steps), the horizon of
/// references is filled from `horizon` at `t + (k + 1) dt`, the problem is
/// solved within the iteration cap, and the first decision is applied:
/// directly in rotor-speed mode, through the allocator in wrench mode. The
/// rotor speeds of the returned command are inside the motor limits.
#[derive(Clone, Debug)]
pub struct Nmpc<T, const N: usize, H> {
    solver: NmpcSolver<T, N>,
    horizon: H,
    allocator: Allocator<T>,
    last_t: Option<T>,
}

impl<T: Real, const N: usize, Tr: Trajectory<T>> Nmpc<T, N, Tracking<Tr>> {
    /// The controller tracking `trajectory`, sampled over the horizon.
    /// Errors as [`NmpcSolver::new`].
    pub fn tracking(
        params: &Params<T>,
        config: &NmpcConfig<T>,
        trajectory: Tr,
    ) -> Result<Self, ControlError> {
        Self::new(params, config, Tracking(trajectory))
    }
}

impl<T: Real, const N: usize> Nmpc<T, N, HoldReference> {
    /// The controller that extrapolates the sample passed to
    /// [`Controller::update`] (see [`HoldReference`]). Errors as
    /// [`NmpcSolver::new`].
    pub fn holding(params: &Params<T>, config: &NmpcConfig<T>) -> Result<Self, ControlError> {
        Self::new(params, config, HoldReference)
    }
}

impl<T: Real, const N: usize, H: Horizon<T>> Nmpc<T, N, H> {
    /// The controller for `params` with `config`, taking its references
    /// from `horizon` ([`Tracking`] or [`HoldReference`]). Errors as
    /// [`NmpcSolver::new`].
    pub fn new(
        params: &Params<T>,
        config: &NmpcConfig<T>,
        horizon: H,
    ) -> Result<Self, ControlError> {
        Ok(Self {
            solver: NmpcSolver::new(params, config)?,
            horizon,
            allocator: Allocator::new(params),
            last_t: None,
        })
    }

    /// The solver (warm start, predictions, last report).
    pub fn solver(&self) -> &NmpcSolver<T, N> {
        &self.solver
    }

    /// The solver, mutably (e.g. to set a warm start).
    pub fn solver_mut(&mut self) -> &mut NmpcSolver<T, N> {
        &mut self.solver
    }

    /// The reference source.
    pub fn horizon(&self) -> &H {
        &self.horizon
    }

    /// The report of the last solve.
    pub fn report(&self) -> &SolveReport<T> {
        self.solver.report()
    }

    fn command(&self, u: &Vector4<T>) -> Result<Command<T>, ControlError> {
        let p = self.solver.params();
        match self.solver.config().decision {
            Decision::RotorSpeeds => {
                let (lo, hi) = self.solver.bounds();
                let w = Vector4::from_fn(|i, _| u[i].clamp(lo[i], hi[i]));
                if !w.iter().all(|v| v.is_finite()) {
                    return Err(ControlError::Solver {
                        reason: "non-finite rotor speeds",
                    });
                }
                let wrench = p.mixer().wrench(&w);
                let mut limits = crate::allocation::Limits::default();
                for i in 0..4 {
                    limits.low[i] = w[i] <= lo[i];
                    limits.high[i] = w[i] >= hi[i];
                }
                Ok(Command {
                    wrench,
                    achieved: wrench,
                    rotor_speeds: w,
                    limits,
                })
            }
            Decision::Wrench { .. } => {
                let wrench = Wrench::from_vector(u);
                let a = self.allocator.allocate(&wrench)?;
                Ok(Command::from_allocation(wrench, &a))
            }
        }
    }
}

impl<T: Real, const N: usize, H: Horizon<T>> Controller<T> for Nmpc<T, N, H> {
    fn update(
        &mut self,
        t: T,
        state: &State<T>,
        reference: &Reference<T>,
    ) -> Result<Command<T>, ControlError> {
        if !t.is_finite() {
            return Err(ControlError::NonFinite { what: "time" });
        }
        if !reference.is_finite() {
            return Err(ControlError::NonFinite { what: "reference" });
        }
        self.solver.set_initial_state(state)?;
        let dt = self.solver.config().dt;
        for k in 0..N {
            let r = self.horizon.reference(t, k, dt, reference)?;
            self.solver.set_reference(k, &r)?;
        }
        if let Some(t0) = self.last_t {
            self.solver.advance((t - t0) / dt);
        }
        self.solver.solve_current()?;
        let cmd = self.command(&self.solver.first_input())?;
        self.last_t = Some(t);
        Ok(cmd)
    }

    fn name(&self) -> &'static str {
        "nmpc"
    }

    fn reset(&mut self) {
        self.solver.reset();
        self.last_t = None;
    }

    fn diagnostics(&self) -> Diagnostics<T> {
        self.solver.report().diagnostics()
    }
}
